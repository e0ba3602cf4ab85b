"""Time-optimal laws of a path parameter at the physical limits, and provable lower bounds.

toppra only sees a callable path; the exact joint path and its derivatives
come from :mod:`chart` (for one arm) or from the chain rule through a
coordination curve (for both arms), never from a spline through samples.

Write ``x = (dx/dt)^2`` for the squared path rate and ``u = d2x/dt2`` for the
path acceleration, so ``dx/ds = 2 u`` along the path. Joint ``j`` moves with
``qd_j = q_j' sqrt(x)`` and ``qdd_j = q_j' u + q_j'' x``. Between two grid
points ``s_k < s_{k+1}`` (``Delta_k`` apart) a law of constant ``u_k`` has
``x`` linear in ``s`` (TOPPRA's own model), which is a
:class:`~coordchart.schedule.model.timelaw.TimeLaw` of piecewise-constant acceleration.

Two discretizations of the same limits are built on a grid:

- **inner** (a feasible law): the acceleration limit at both ends of every
  segment with the segment's ``u_k`` (TOPPRA's interpolation scheme) and the
  velocity limit at every grid point. Between grid points the law is then
  checked densely, and wherever it exceeds a limit the limit is tightened at
  that segment alone and the law solved again (:func:`feasible_law`);
- **outer** (a relaxation, for bounds): every continuous law satisfies it.
  Averaging ``qdd_j = (q_j' x)'/2 + q_j'' x/2`` over a segment in ``s`` gives
  ``(q_j'(s_{k+1}) x_{k+1} - q_j'(s_k) x_k) / (2 Delta_k) + avg(q_j'' x)/2``
  in ``[-A_j, A_j]``; the average differs from the trapezoid of its end
  values by at most ``L Delta_k / 4``, ``L`` a bound on ``|(q_j'' x)'|`` over
  the segment, and the relaxed rows allow exactly that much more. The
  velocity limit holds pointwise, at the grid points too (:func:`law_bound`).

Both are solved the same way: TOPPRA's controllable sets (backward pass,
its seidel LP solver), then an exact greedy forward pass that takes the
largest ``x_{k+1}`` the rows and the controllable set allow (toppra's own
forward pass shaves 0.01 % off ``x`` at every step, which compounds along
accelerating stretches).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ...chart.types import FloatArray

PathFunction = Callable[[FloatArray], tuple[FloatArray, FloatArray, FloatArray]]
NO_JOINTS = np.empty(0)
#: Path joints closer than twice this to a piece's end are left to the end; grid points closer than half of it
#: to the one before are dropped (stages of almost no length).
JOINT_GAP = 1e-7
#: Half-width (units of s) of the finer grid around each path joint, and how much finer it is.
JOINT_WINDOW = 0.03
JOINT_REFINEMENT = 4
#: Grid spacing at a piece's ends relative to its mean spacing.
END_GRADING = 0.02
#: Grid points of the first refinement level on a unit of path parameter (at least :data:`MIN_SEGMENTS`).
INITIAL_DENSITY = 256
#: Fewest segments of any piece's grid.
MIN_SEGMENTS = 64
#: The grid is doubled until the duration moves by less than this share.
CONVERGENCE = 1e-4
#: Finest grid tried, segments per unit of path parameter.
MAX_DENSITY = 32768
#: Interior points per segment of the samples of each grid level: the midpoint.
LEVEL_POINTS = 1
#: Interior points per segment of the lower bounds' samples: the level's samples and the points halfway
#: between them (:func:`_halved_samples`).
CHECK_POINTS = 2 * LEVEL_POINTS + 1
#: Halvings of the level's samples in the dense check of a law (7 interior points per segment): a law
#: that rides a velocity and an acceleration limit at once bends between the quarter points by more
#: than the rows' margin.
CHECK_HALVINGS = 2
#: Share of each limit the rows use.
LIMIT_TARGET = 1.0 - 1e-5
#: Share of each limit the dense check accepts, between the rows' share and 1: round-off at the rows
#: passes, and the law's exact values stay below the limit between the samples too.
CHECK_SHARE = 1.0 - 5e-6
#: Rounds of reading the binding maps off a guess before the passes run step by step.
SCAN_ROUNDS = 12
#: Relative agreement of every step with a closed-form pass for it to stand.
SCAN_TOLERANCE = 1e-12
#: Steps run one by one where a closed-form pass first disagrees, before it is solved again.
SCAN_WINDOW = 64
#: Largest squared path rate considered (an unconstrained stage is capped here).
LARGEST_X = 1e12
#: Rounds of local tightening after a dense check found an excess.
CORRECTION_ROUNDS = 6
#: Factor on bounds taken from samples inside a segment (the sampled maximum is a hair below the supremum).
SAMPLING_SAFETY = 1.25


@dataclass(frozen=True)
class _Rows:
    """Discretized constraints of segment ``k`` at grid point ``k``: ``lower <= a u + b x <= upper``.

    Parameters
    ----------
    grid : ndarray, shape (N + 1,)
    a, b, lower, upper : ndarray, shape (N + 1, r)
    x_max : ndarray, shape (N + 1,)
        Upper bound of ``x`` at each grid point.
    """

    grid: FloatArray
    a: FloatArray
    b: FloatArray
    lower: FloatArray
    upper: FloatArray
    x_max: FloatArray


def _maximal_profile(rows: _Rows, guess: tuple[FloatArray, FloatArray] | None = None) -> tuple[FloatArray, FloatArray]:
    """The pointwise largest ``x`` at the grid points that the rows allow from rest to rest.

    TOPP-RA: the controllable sets backward from rest at the end, then the
    greedy forward pass from rest at the start (both exact, no shaving).

    Parameters
    ----------
    rows : _Rows
    guess : (ndarray, ndarray), optional
        Near values of the controllable sets' upper ends and of ``x`` (shape (N + 1,) each, e.g. from a
        coarser grid); they only speed the passes up.

    Returns
    -------
    x, controllable : ndarray, shape (N + 1,)
        The law and the upper ends of the controllable sets (their lower ends are 0).
    """
    return _stage_profile(_StageRows.of(rows), guess)


def _stage_profile(
    stage: _StageRows, guess: tuple[FloatArray, FloatArray] | None = None
) -> tuple[FloatArray, FloatArray]:
    """:func:`_maximal_profile` of rows already solved for ``u``."""
    controllable = _controllable_upper(stage, None if guess is None else guess[0])
    return _forward_pass(stage, controllable, None if guess is None else guess[1]), controllable


@dataclass(frozen=True)
class _StageRows:
    """Each stage's active rows solved for ``u``: ``lowest_r(x) <= u <= highest_r(x)``, all shape (N + 1, r).

    With ``nu = b / a``: ``highest_r(x) = top_r - nu_r x`` and ``lowest_r(x) = bottom_r - nu_r x``.
    Inactive rows (``a = 0`` or unbounded limits) hold ``nu = 0``, ``top = inf`` and ``bottom = -inf``.

    Attributes
    ----------
    twice_delta : ndarray, shape (N,)
        ``2 Delta_k``.
    static_cap : ndarray, shape (N + 1,)
        Largest ``x`` at stage ``k`` for which some ``u`` satisfies every row (and ``x_max``).
    """

    nu: FloatArray
    top: FloatArray
    bottom: FloatArray
    twice_delta: FloatArray
    static_cap: FloatArray

    @classmethod
    def of(cls, rows: _Rows) -> _StageRows:
        a, b = rows.a, rows.b
        active = (a != 0.0) & np.isfinite(rows.lower) & np.isfinite(rows.upper)
        safe_a = np.where(active, a, 1.0)
        nu = np.where(active, b / safe_a, 0.0)
        top = np.where(active, np.where(a > 0.0, rows.upper, rows.lower) / safe_a, np.inf)
        bottom = np.where(active, np.where(a > 0.0, rows.lower, rows.upper) / safe_a, -np.inf)
        twice_delta = 2.0 * np.diff(rows.grid)
        return cls(nu, top, bottom, twice_delta, _static_cap(rows, nu, top, bottom, twice_delta))

    def capped(self, x_max: FloatArray) -> _StageRows:
        """The same rows with their ``x_max`` lowered to ``x_max`` (shape (N + 1,), at most the old one).

        The static cap is the clipped least of the rows' caps and ``x_max``; with
        ``x_max >= 0`` taking the least with the lower one commutes with the clip.
        """
        return dataclasses.replace(self, static_cap=np.minimum(self.static_cap, x_max))


def _static_cap(
    rows: _Rows, nu: FloatArray, top: FloatArray, bottom: FloatArray, twice_delta: FloatArray
) -> FloatArray:
    """Largest ``x`` per stage with ``max_r lowest_r(x) <= min_r highest_r(x)`` and ``x + 2 Delta u >= 0`` possible.

    ``x = 0`` meets every condition (all limits bracket zero), and each is
    linear in ``x``, so each caps ``x`` from above or not at all.

    Parameters
    ----------
    rows : _Rows
    nu, top, bottom : ndarray, shape (N + 1, r)
        As in :class:`_StageRows`.
    twice_delta : ndarray, shape (N,)

    Returns
    -------
    ndarray, shape (N + 1,)
    """
    caps = rows.x_max.copy()
    # Rows first: numpy reduces along a short last axis slowly, and elementwise across rows fast.
    nu_rows, top_rows, bottom_rows = nu.T.copy(), top.T.copy(), bottom.T.copy()
    first, second = np.triu_indices(len(nu_rows), 1)
    with np.errstate(invalid="ignore", divide="ignore"):
        # lowest_r(x) <= highest_s(x):  x (nu_s - nu_r) <= top_s - bottom_r. Of the pairs (r, s) and (s, r)
        # only the one with positive growth can bind, and a row with itself never does (top >= bottom).
        growth = nu_rows[second] - nu_rows[first]
        room = np.where(growth > 0.0, top_rows[second] - bottom_rows[first], top_rows[first] - bottom_rows[second])
        room /= np.abs(growth)
        room[growth == 0.0] = np.inf
        np.minimum(caps, np.min(room, axis=0), out=caps)
        # highest_r(x) >= -x / (2 Delta):  x (nu_r - 1 / (2 Delta)) <= top_r.
        steep = nu_rows - 1.0 / np.append(twice_delta, np.inf)
        stop_caps = top_rows / steep
        stop_caps[~(steep > 0.0)] = np.inf
        np.minimum(caps, np.min(stop_caps, axis=0), out=caps)
        # Rows with a = 0 bound b x directly.
        flat = (rows.a == 0.0) & (rows.b != 0.0)
        if flat.any():
            flat_caps = np.where(
                flat, np.where(rows.b > 0.0, rows.upper, rows.lower) / np.where(flat, rows.b, 1.0), np.inf
            )
            np.minimum(caps, _least(flat_caps), out=caps)
    return np.clip(caps, 0.0, LARGEST_X)


def _least(values: FloatArray, axis: int = -1) -> FloatArray:
    """``np.min(values, axis)`` for a short axis (:func:`_across_slices`)."""
    return _across_slices(np.minimum, values, axis)


def _greatest(values: FloatArray, axis: int = -1) -> FloatArray:
    """``np.max(values, axis)`` for a short axis (:func:`_across_slices`)."""
    return _across_slices(np.maximum, values, axis)


def _across_slices(pick: np.ufunc, values: FloatArray, axis: int) -> FloatArray:
    """``pick`` (``np.minimum`` or ``np.maximum``) reduced over a short axis, slice by whole slice.

    numpy reduces along a short axis one tiny row at a time, many times slower
    than an elementwise operation over a few whole arrays; the values are the same.
    """
    slices = np.moveaxis(values, axis, 0)
    picked = slices[0].copy()
    for other in slices[1:]:
        pick(picked, other, out=picked)
    return picked


def _controllable_upper(stage: _StageRows, guess: FloatArray | None = None) -> FloatArray:
    """Upper ends of the controllable sets: the largest ``x_k`` from which the law can still stop at the end.

    From ``x_k`` the least reachable ``x_{k+1}`` is ``x_k + 2 Delta max_r lowest_r(x_k)``, so ``x_k`` is
    controllable while ``x_k (1 - 2 Delta nu_r) + 2 Delta bottom_r <= K_{k+1}`` for every row; rows with
    ``1 - 2 Delta nu_r <= 0`` never bind (``bottom_r <= 0``).

    Returns
    -------
    ndarray, shape (N + 1,)
    """
    slope = 1.0 - stage.twice_delta[:, None] * stage.nu[:-1]
    binding = slope > 0.0
    scale = np.where(binding, 1.0 / np.where(binding, slope, 1.0), 1.0)
    offset = np.where(binding, -stage.twice_delta[:, None] * stage.bottom[:-1] * scale, np.inf)
    reversed_guess = None if guess is None else guess[::-1]
    return _recursion(scale[::-1], offset[::-1], stage.static_cap[-2::-1], reversed_guess)[::-1]


def _forward_pass(stage: _StageRows, controllable: FloatArray, guess: FloatArray | None = None) -> FloatArray:
    """Greedy forward pass: from each ``x_k`` the largest ``u_k`` the rows allow, capped by the controllable set.

    ``x_{k+1} = min(K_{k+1}, min_r (x_k (1 - 2 Delta nu_r) + 2 Delta top_r))``.
    """
    slope = 1.0 - stage.twice_delta[:, None] * stage.nu[:-1]
    offset = stage.twice_delta[:, None] * stage.top[:-1]
    x = _recursion(slope, offset, controllable[1:].copy(), guess)
    x[-1] = 0.0
    return x


def _recursion(slope: FloatArray, offset: FloatArray, cap: FloatArray, guess: FloatArray | None) -> FloatArray:
    """``z_0 = 0``, ``z_{j+1} = max(min(cap_j, min_r (slope_jr z_j + offset_jr)), 0)`` for ``j < M``.

    With a guess, the map that binds at each step is read off the guess and
    the affine recursion of those maps is solved in closed form
    (:func:`_affine_scan`). Its steps are checked against the true maps; up
    to the first that disagrees it stands, a short stretch from there runs
    step by step, and the rest is solved again with the new values as the
    guess. Without a guess every step runs one by one.

    Parameters
    ----------
    slope, offset : ndarray, shape (M, r)
    cap : ndarray, shape (M,)
    guess : ndarray, shape (M + 1,), optional

    Returns
    -------
    ndarray, shape (M + 1,)
    """
    count = len(cap)
    z = np.zeros(count + 1)
    begin = 0
    if guess is not None:
        guess = guess.copy()
        for _ in range(SCAN_ROUNDS):
            part = slice(begin, count)
            solved = _scan_from(slope[part], offset[part], cap[part], z[begin], guess[begin:])
            agree = np.isclose(
                _step(slope[part], offset[part], cap[part], solved[:-1]), solved[1:], rtol=SCAN_TOLERANCE, atol=0.0
            )
            if agree.all():
                z[begin:] = solved
                return z
            first = int(np.argmin(agree))
            z[begin : begin + first + 1] = solved[: first + 1]
            guess[begin:] = solved
            begin += first
            end = min(begin + SCAN_WINDOW, count)
            z[begin : end + 1] = _recursion_by_steps(slope[begin:end], offset[begin:end], cap[begin:end], z[begin])
            begin = end
            if begin == count:
                return z
    z[begin:] = _recursion_by_steps(slope[begin:], offset[begin:], cap[begin:], z[begin])
    return z


def _step(slope: FloatArray, offset: FloatArray, cap: FloatArray, z: FloatArray) -> FloatArray:
    """One step of :func:`_recursion` from every ``z_j`` (shape (M,))."""
    return np.maximum(np.minimum(cap, _least(slope * z[:, None] + offset)), 0.0)


def _scan_from(slope: FloatArray, offset: FloatArray, cap: FloatArray, start: float, guess: FloatArray) -> FloatArray:
    """The recursion from ``z_0 = start`` with each step's map chosen where it binds at ``guess``, shape (M + 1,)."""
    steps = np.arange(len(cap))
    values = slope * guess[:-1, None] + offset
    choice = np.argmin(values, axis=1)
    chosen = values[steps, choice]
    held = cap <= chosen
    floored = np.minimum(cap, chosen) < 0.0
    a = np.where(held | floored, 0.0, slope[steps, choice])
    b = np.where(floored, 0.0, np.where(held, cap, offset[steps, choice]))
    return _affine_scan(a, b, start)


def _recursion_by_steps(slope: FloatArray, offset: FloatArray, cap: FloatArray, start: float) -> FloatArray:
    """:func:`_recursion` from ``z_0 = start`` one step at a time, shape (M + 1,)."""
    values, current = [start], start
    # Plain loops over Python floats: this recursion is sequential, and numpy's per-call cost would dominate.
    for slopes, offsets, ceiling in zip(slope.tolist(), offset.tolist(), cap.tolist(), strict=True):
        least = ceiling
        for s, o in zip(slopes, offsets, strict=True):
            value = current * s + o
            if value < least:
                least = value
        current = 0.0 if 0.0 > least else least
        values.append(current)
    return np.array(values)


def _affine_scan(a: FloatArray, b: FloatArray, start: float) -> FloatArray:
    """``z_0 = start``, ``z_{j+1} = a_j z_j + b_j`` in closed form (``a_j = 0`` restarts at ``b_j``).

    Within a stretch between restarts starting at ``m``,
    ``z_j = (P_j / P_m) (z_m + sum_{m <= i < j} b_i P_m / P_{i+1})`` with ``P_j = prod_{i<j} a_i``;
    the products are kept as logarithms and signs, relative to the stretch's start, and a
    stretch whose products would leave the floating-point range restarts where they would.

    Returns
    -------
    ndarray, shape (M + 1,)
    """
    restart = a == 0.0
    logs = np.concatenate([[0.0], np.cumsum(np.log(np.where(restart, 1.0, np.abs(a))))])
    negatives = np.concatenate([[0], np.cumsum((a < 0.0) & ~restart)])
    sign = 1.0 - 2.0 * (negatives % 2)
    index = np.arange(len(a) + 1)
    start_index = np.maximum.accumulate(np.where(np.concatenate([[True], restart]), index, 0))
    start_value = np.where(start_index == 0, start, b[np.maximum(start_index - 1, 0)])
    relative = sign * sign[start_index] * np.exp(logs - logs[start_index])
    terms = np.where(restart, 0.0, b / relative[1:])
    partial = np.concatenate([[0.0], np.cumsum(terms)])
    return relative * (start_value + partial - partial[start_index])


def _segment_samples(
    evaluate: PathFunction, grid: FloatArray, interior: int = CHECK_POINTS, jumps: FloatArray = NO_JOINTS
) -> tuple[FloatArray, FloatArray]:
    """``dq/ds`` and ``d2q/ds2`` at both ends and ``interior`` (odd) evenly spaced inner points of each segment.

    The path returns the derivatives after a point where they jump. The
    ends of the grid may be rest points at sharp corners, and grid points in
    ``jumps`` (path joints, where ``d2q/ds2`` jumps) end one segment and start
    the next: there the segment before takes its end from just inside, so
    each segment sees only its own side and the law's path acceleration may
    switch exactly at the jump.

    Returns
    -------
    dq, ddq : ndarray, shape (N, interior + 2, dof)
    """
    fractions = np.linspace(0.0, 1.0, interior + 2)
    positions = grid[:-1, None] + np.diff(grid)[:, None] * fractions[None, :]
    nudge = 1e-12 * max(1.0, abs(grid[-1]))
    positions[0, 0] += nudge
    positions[-1, -1] -= nudge
    positions[:-1, -1] -= nudge * np.isin(grid[1:-1], jumps)
    # A segment's end is the next one's start (to the bit, nearly always): the path is evaluated there once.
    shared = np.append(positions[:-1, -1] == positions[1:, 0], False)
    fresh = np.ones(positions.shape, dtype=bool)
    fresh[:, -1] = ~shared
    _, dq_fresh, ddq_fresh = evaluate(positions[fresh])
    samples = []
    for values in (dq_fresh, ddq_fresh):
        full = np.empty((*positions.shape, values.shape[1]))
        full[fresh] = values
        full[shared, -1] = full[1:, 0][shared[:-1]]
        samples.append(full)
    return samples[0], samples[1]


def _halved_samples(
    evaluate: PathFunction, grid: FloatArray, dq: FloatArray, ddq: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """:func:`_segment_samples` with ``2 interior + 1`` inner points from those with ``interior``.

    The samples already taken are every other one of the finer set (their
    positions agree to the bit, the fractions being multiples of a power of
    two), so only the points halfway between them are evaluated.

    Parameters
    ----------
    dq, ddq : ndarray, shape (N, P, dof)
        From :func:`_segment_samples` on ``grid``, with ``P - 1`` a power of two.

    Returns
    -------
    dq, ddq : ndarray, shape (N, 2 P - 1, dof)
    """
    count = 2 * dq.shape[1] - 1
    fractions = np.linspace(0.0, 1.0, count)[1::2]
    positions = grid[:-1, None] + np.diff(grid)[:, None] * fractions[None, :]
    _, dq_new, ddq_new = evaluate(positions.ravel())
    samples = []
    for old, new in ((dq, dq_new), (ddq, ddq_new)):
        full = np.empty((len(old), count, old.shape[2]))
        full[:, ::2] = old
        full[:, 1::2] = new.reshape((*positions.shape, -1))
        samples.append(full)
    return samples[0], samples[1]


def _checked_samples(
    evaluate: PathFunction, grid: FloatArray, dq: FloatArray, ddq: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """The dense check's samples: a level's (:func:`_segment_samples`) halved :data:`CHECK_HALVINGS` times."""
    for _ in range(CHECK_HALVINGS):
        dq, ddq = _halved_samples(evaluate, grid, dq, ddq)
    return dq, ddq


def _sample_offsets(grid: FloatArray, count: int) -> FloatArray:
    """``s - s_k`` of the ``count`` samples per segment of :func:`_segment_samples`, shape (N, count)."""
    return np.diff(grid)[:, None] * np.linspace(0.0, 1.0, count)[None, :]


def _inner_rows(
    grid: FloatArray,
    dq: FloatArray,
    ddq: FloatArray,
    vlim: FloatArray,
    alim: FloatArray,
    shrink: FloatArray | float = LIMIT_TARGET,
) -> _Rows:
    """The feasible rows: acceleration at the start, middle and end of each segment; velocity at the grid points.

    With ``x = x_k + 2 u (s - s_k)`` on segment ``k``, ``qdd_j(s) = (q_j'(s) + 2 (s - s_k) q_j''(s)) u +
    q_j''(s) x_k`` is linear in ``(u, x_k)`` at every ``s``. ``x_k`` is capped by the velocity limit at
    grid point ``k`` itself, so the law rides a velocity limit as closely as an acceleration limit; where
    the linear ``x`` rises above the cap between grid points (by the cap's curvature, a second-order
    amount), the dense check tightens that segment (:func:`~coordchart.schedule.timing.laws.feasible_law`).
    A cap taken as the least over whole segments would lag the limit by a segment, and the law would
    drop onto it in one short brake: a needle in the joint accelerations. ``shrink`` (scalar or
    shape (N,)) scales segment ``k``'s limits.
    """
    count = dq.shape[1]
    offsets = _sample_offsets(grid, count)
    chosen = [0, (count - 1) // 2, count - 1]
    a = dq[:, chosen] + 2.0 * offsets[:, chosen, None] * ddq[:, chosen]
    b = ddq[:, chosen]
    count = len(chosen) * dq.shape[2]
    a, b = a.reshape(len(a), count), b.reshape(len(b), count)
    share = np.broadcast_to(shrink, (len(dq),))
    upper = share[:, None] * np.tile(alim, len(chosen))[None, :]
    pad = np.zeros((1, count))
    return _Rows(
        grid,
        np.vstack([a, pad]),
        np.vstack([b, pad]),
        np.vstack([-upper, pad]),
        np.vstack([upper, pad]),
        _grid_velocity_cap(dq, vlim, share),
    )


def _grid_velocity_cap(dq: FloatArray, vlim: FloatArray, share: FloatArray) -> FloatArray:
    """The feasible rows' ``x_max``: the velocity cap at each grid point, seen from both segments that meet there.

    Parameters
    ----------
    dq : ndarray, shape (N, P, dof)
    vlim : ndarray, shape (dof,)
    share : ndarray, shape (N,)
        Each segment's share of the limits.

    Returns
    -------
    ndarray, shape (N + 1,)
    """
    limits = share[:, None] * vlim
    starts, ends = _velocity_cap(dq[:, 0], limits), _velocity_cap(dq[:, -1], limits)
    return np.minimum(np.append(starts, np.inf), np.insert(ends, 0, np.inf))


def _velocity_cap(dq: FloatArray, vlim: FloatArray) -> FloatArray:
    """Largest ``x`` with every ``|q_j' sqrt(x)| <= vlim_j``; ``dq`` (..., dof), ``vlim`` broadcastable; shape (...)."""
    with np.errstate(divide="ignore"):
        return _least((vlim / np.abs(dq)) ** 2)


def _excess(
    grid: FloatArray, x: FloatArray, dq: FloatArray, ddq: FloatArray, vlim: FloatArray, alim: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """Largest velocity and acceleration ratio to the limit at the samples of each segment, each shape (N,)."""
    u = np.diff(x) / (2.0 * np.diff(grid))
    x_inside = np.maximum(x[:-1, None] + 2.0 * u[:, None] * _sample_offsets(grid, dq.shape[1]), 0.0)
    velocity = np.abs(dq) * np.sqrt(x_inside)[:, :, None] / vlim
    accel = np.abs(dq * u[:, None, None] + ddq * x_inside[:, :, None]) / alim
    return _greatest(_greatest(velocity)), _greatest(_greatest(accel))


@dataclass(frozen=True)
class _Level:
    """A grid level's maximal profile of the feasible rows, shrunk by :data:`LIMIT_TARGET` everywhere.

    Parameters
    ----------
    stage : _StageRows
        The rows solved for ``u``.
    x, controllable : ndarray, shape (N + 1,)
        From :func:`_maximal_profile`.
    """

    stage: _StageRows
    x: FloatArray
    controllable: FloatArray

    def first_round(self, x_max: FloatArray) -> tuple[FloatArray, FloatArray]:
        """The profile of :func:`feasible_law`'s first round on the level's grid, ``x`` and controllable.

        Its rows pick the same start, middle and end of every segment, so they
        are the level's, with ``x_max`` (shape (N + 1,)): only the passes run
        again, from the level's profile. (They run even where no cap moved, so
        that the law is the passes' to the bit: the search downstream takes
        discrete decisions on the laws' durations.)
        """
        return _stage_profile(self.stage.capped(x_max), (self.controllable, self.x))
