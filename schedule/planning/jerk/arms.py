"""Each arm alone on its own jerk-limited time-optimal law: the anchor of what a jerk limit costs.

``T_k^J`` is arm ``k``'s least duration along its path from rest to rest
within its velocity, acceleration and jerk limits, resting where its path
turns a sharp corner or its curvature jumps (as every jerk-limited schedule
does). Each rest-to-rest segment is solved by :class:`~.segment.SegmentNlp`
in ``u = s`` with every limit imposed in full at its knots and step
midpoints, checked densely, slowed uniformly by the measured excess, and
solved again on twice the steps, from the coarser solution, until the
duration moves by less than :data:`ARM_CONVERGENCE`. The laws also make the jerk-limited baselines
(minimum delay and sequential with each arm on its own law).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, replace
from functools import partial

import numpy as np

from ....chart.paths import JointPath
from ....chart.scenario import Scenario
from ....chart.types import FloatArray
from ....errors import PlanningError
from ...checking.verify import MOTION_CHECK_RATE
from ...io.forked import Forked
from ...model.motion import IndependentMotion
from ...timing.arms import arm_law
from .curve import HERMITE, HermiteLaw
from .segment import MAX_INTERVALS, MIN_INTERVALS, Geometry, Limits, SegmentNlp, ZSpline, scenario_limits

#: Relative change of an arm's jerk-limited duration between two step counts that ends the refinement.
ARM_CONVERGENCE = 1e-3
#: A piece's first step count: one step per this much of its acceleration-limited time (s), within the
#: segment NLP's bounds; then it is doubled, and the pieces are doubled in turn at most :data:`MOST_DOUBLINGS`
#: times each on average.
ARM_STEP = 0.012
MOST_DOUBLINGS = 2
#: The first step counts a piece may take (the least one at or above what it wants): pieces then share step counts,
#: and each count's solver is built once per process.
STEP_LADDER = np.array([40, 48, 64, 80, 96, 128, 160, 192, 256])
#: A segment's steps at its rests over its mean step: the law is slowest, and most sensitive to its steps, there.
ARM_GRADING = 0.1
#: Least excess over a limit between sites (share) for which a segment is solved again; a smaller one is taken out
#: by the uniform slowdown, which costs at most about a third of it in time.
RESOLVE_EXCESS = 1e-3
#: Solves of a segment at most, each with the steps that exceeded a limit between sites tightened.
TIGHTENING_ROUNDS = 2
#: How far inside a piece (units of s) its geometry is taken at its ends.
PIECE_INSET = 1e-9
#: Niceness of the processes solving the arms' own laws beside the plan: the plan, which is needed first, keeps
#: its core, and they share the other.
BACKGROUND = 10
#: Bisection steps of :meth:`ArmJerkLaw.times_at`.
TIME_BISECTIONS = 52


@dataclass(frozen=True)
class ArmJerkLaw:
    """One arm's ``s(t)``: a :class:`~.curve.HermiteLaw` in ``s`` from rest at 0 to rest at 1, started ``delay`` s late.

    It has a :class:`~coordchart.schedule.model.timelaw.TimeLaw`'s interface, so the baselines and
    :class:`~coordchart.schedule.model.motion.IndependentMotion` take it as they take a law of constant
    accelerations.
    """

    law: HermiteLaw
    delay: float = 0.0
    #: Relative change of the duration between the last two step counts of every segment, summed (the share of
    #: the duration it is converged to).
    refinement: float = np.nan

    @property
    def t(self) -> FloatArray:
        """Node times, s."""
        return self.law.t + self.delay

    @property
    def start(self) -> float:
        """When the arm sets off, s."""
        return self.delay

    @property
    def end(self) -> float:
        """When the arm arrives at rest at ``s = 1``, s."""
        return self.delay + self.law.end

    @property
    def duration(self) -> float:
        """``end - start``, s."""
        return self.law.end

    def delayed(self, delay: float) -> ArmJerkLaw:
        """The same motion ``delay`` s later."""
        return ArmJerkLaw(self.law, self.delay + delay, self.refinement)

    def scaled(self, factor: float) -> ArmJerkLaw:
        """Slowed uniformly by ``factor`` about t = 0."""
        return ArmJerkLaw(self.law.scaled(factor), self.delay * factor, self.refinement)

    def derivatives(self, times: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """``s`` and its first three time derivatives at ``times`` (shape (n,)), each shape (n,)."""
        times = np.asarray(times, dtype=float)
        # At and after its own end (``delay + T``, which the shift back may miss by an ulp) the arm rests at 1.
        local = np.where(times >= self.end, self.law.end, times - self.delay)
        return self.law.evaluate(local)

    def evaluate(self, times: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """``s``, ``ds/dt`` and ``d2s/dt2`` at ``times`` (shape (n,)), each shape (n,)."""
        return self.derivatives(times)[:3]

    def time_at(self, x: float) -> float:
        """First time ``s`` reaches ``x``, s (:meth:`times_at` of one)."""
        return float(self.times_at(np.array([x], dtype=float))[0])

    def times_at(self, xs: FloatArray) -> FloatArray:
        """First time ``s`` reaches each of ``xs`` (shape (m,)), s: bisection within the node step that holds it
        (``s`` is monotone)."""
        law, xs = self.law, np.asarray(xs, dtype=float)
        k = np.clip(np.searchsorted(law.u, xs, side="left") - 1, 0, len(law.u) - 2)
        h = law.t[k + 1] - law.t[k]
        data = np.stack([law.u[k], h * law.v[k], h**2 * law.a[k], law.u[k + 1], h * law.v[k + 1], h**2 * law.a[k + 1]])
        # Each step's polynomial as one vector-matrix product, highest power first for Horner.
        coefficients = np.array([row @ HERMITE for row in data.T]).T[::-1]
        lo, hi = np.zeros_like(xs), np.ones_like(xs)
        for _ in range(TIME_BISECTIONS):
            mid = 0.5 * (lo + hi)
            value = np.zeros_like(xs)
            for c in coefficients:
                value = value * mid + c
            reached = value >= xs
            lo, hi = np.where(reached, lo, mid), np.where(reached, mid, hi)
        times = np.minimum(self.delay + law.t[k] + h * hi, self.end)
        return np.where(xs <= law.u[0], self.start, np.where(xs >= law.u[-1], self.end, times))


def arm_jerk_law(scenario: Scenario, arm: int) -> ArmJerkLaw:
    """Arm ``arm``'s own jerk-limited time-optimal law along its whole path, converged to :data:`ARM_CONVERGENCE`.

    Raises
    ------
    PlanningError
        IPOPT could not time a segment.
    """
    robot = scenario.robots[arm]
    every = scenario_limits(scenario)
    joints = slice(2 * arm, 2 * arm + 2)
    limits = Limits(every.velocity[joints], every.acceleration[joints], every.jerk[joints])

    stops = np.unique(np.concatenate([[0.0, 1.0], robot.path.joints]))
    pieces = [
        _Piece.first(_arm_geometry(robot, (float(lo), float(hi))), (float(lo), float(hi)), limits, scenario, arm)
        for lo, hi in itertools.pairwise(stops)
    ]
    # The piece whose last doubling moved it most is doubled again, until the whole law moved by less than the
    # convergence share.
    for _ in range(MOST_DOUBLINGS * len(pieces)):
        total = sum(piece.law.end for piece in pieces)
        if sum(piece.change for piece in pieces) <= ARM_CONVERGENCE * total:
            break
        worst = max(range(len(pieces)), key=lambda k: pieces[k].change)
        if not pieces[worst].refinable:
            break
        pieces[worst] = pieces[worst].doubled(limits)
    law = pieces[0].law
    for piece in pieces[1:]:
        law = law.then(piece.law)
    return ArmJerkLaw(law, refinement=sum(piece.change for piece in pieces) / law.end)


def _arm_geometry(robot: JointPath, piece: tuple[float, float]) -> Geometry:
    """An arm's joint path's derivatives in its own ``s`` on one rest-to-rest piece, taken just inside it.

    At a rest on a path joint the law's last samples round onto the joint
    itself, where the path returns the next piece's derivatives; inside the
    piece they are this piece's.
    """
    lo, hi = piece

    def geometry(s: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        return robot.evaluate_with_third(np.clip(s, lo + PIECE_INSET, hi - PIECE_INSET))[1:]

    return geometry


@dataclass(frozen=True)
class _Piece:
    """One rest-to-rest piece of an arm's law, at its latest step count, and how much its last doubling moved it."""

    geometry: Geometry
    bounds: tuple[float, float]
    steps: int
    law: HermiteLaw
    spline: ZSpline
    change: float
    refinable: bool = True

    @classmethod
    def first(cls, geometry: Geometry, bounds: tuple[float, float], limits: Limits, scenario: Scenario, arm: int):
        """The piece on one step per :data:`ARM_STEP` of its acceleration-limited time, started from that law
        slowed a little, then doubled once."""
        rough = arm_law(scenario, arm, bounds, convergence=1e-2)
        wanted = np.clip(np.ceil(rough.duration / ARM_STEP), MIN_INTERVALS, MAX_INTERVALS)
        steps = int(STEP_LADDER[np.searchsorted(STEP_LADDER, wanted)])  # the ladder reaches MAX_INTERVALS
        guess = ZSpline.of_law(rough, SegmentNlp(geometry, *bounds, limits, steps, grading=ARM_GRADING).knots())
        coarse = cls(geometry, bounds, steps, *_feasible(geometry, *bounds, limits, steps, guess), np.inf)
        return coarse.doubled(limits)

    def doubled(self, limits: Limits) -> _Piece:
        """The piece solved on twice its steps; a solve that fails (IPOPT, or a law that does not move) leaves this
        one, no longer refinable."""
        steps = 2 * self.steps
        try:
            finer, spline = _feasible(self.geometry, *self.bounds, limits, steps, self.spline)
        except PlanningError:
            return replace(self, refinable=False)
        fastest = min(self.law, finer, key=lambda law: law.end)
        return _Piece(self.geometry, self.bounds, steps, fastest, spline, abs(self.law.end - finer.end))


def _feasible(
    geometry: Geometry, start: float, stop: float, limits: Limits, steps: int, guess: ZSpline | None = None
) -> tuple[HermiteLaw, ZSpline]:
    """The segment's law on ``steps`` within every limit at dense samples, and the NLP's spline it was made from.

    ``guess``: where the first solve starts (a coarser solution, whose knots are
    every other knot of twice its steps, or a rough law); each later solve starts
    from the one before.

    The limits are imposed in full at the sites; a step whose law exceeds one
    between them has its limits tightened by that ratio and the segment is
    solved again (:data:`TIGHTENING_ROUNDS` at most), and what excess is left
    is taken out by a uniform slowdown.
    """
    shares = np.ones(steps)
    for round_ in range(TIGHTENING_ROUNDS):
        nlp = SegmentNlp(geometry, start, stop, limits, steps, share=shares, grading=ARM_GRADING, guess=guess)
        solved = nlp.solve_spline()[0]
        law, guess = solved.law(), solved
        if round_ == TIGHTENING_ROUNDS - 1:
            break
        excess = _step_excess(geometry, law, limits, nlp.knots())
        if not np.any(excess > 1.0 + RESOLVE_EXCESS):
            break
        over = excess > 1.0
        shares[over] /= excess[over]
    return _within(geometry, law, limits), solved


def _step_excess(geometry: Geometry, law: HermiteLaw, limits: Limits, knots: FloatArray) -> FloatArray:
    """Largest ratio of a joint's velocity, acceleration or jerk to its limit within each step, shape (N,)."""
    times = np.linspace(0.0, law.end, max(int(law.end * MOTION_CHECK_RATE), 2) + 1)
    derivatives = law.evaluate(times)
    rates = joint_rates(geometry, derivatives)
    ratio = np.max(
        np.hstack(
            [
                np.abs(rate) / limit
                for rate, limit in zip(rates, (limits.velocity, limits.acceleration, limits.jerk), strict=True)
            ]
        ),
        axis=1,
    )
    step = np.clip(np.searchsorted(knots, derivatives[0], side="right") - 1, 0, len(knots) - 2)
    excess = np.zeros(len(knots) - 1)
    np.maximum.at(excess, step, ratio)
    return excess


def _within(geometry: Geometry, law: HermiteLaw, limits: Limits) -> HermiteLaw:
    """``law`` slowed uniformly by :meth:`~.segment.Limits.slowdown` of its rates at dense samples."""
    times = np.linspace(0.0, law.end, max(int(law.end * MOTION_CHECK_RATE), 2) + 1)
    factor = limits.slowdown(limits.ratios(*joint_rates(geometry, law.evaluate(times))))
    return law.scaled(factor) if factor > 1.0 else law


def joint_rates(
    geometry: Geometry, derivatives: tuple[FloatArray, FloatArray, FloatArray, FloatArray]
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Joint velocity, acceleration and jerk (each (n, dof)) from a parameter's ``(u, du/dt, d2u/dt2, d3u/dt3)``."""
    u, v, a, j = derivatives
    q1, q2, q3 = geometry(u)
    v, a, j = v[:, None], a[:, None], j[:, None]
    return q1 * v, q2 * v**2 + q1 * a, q3 * v**3 + 3.0 * q2 * v * a + q1 * j


@dataclass(frozen=True)
class JerkProfiles:
    """Each arm alone on its own jerk-limited time-optimal law (:func:`arm_jerk_law`)."""

    laws: tuple[ArmJerkLaw, ArmJerkLaw]

    @property
    def durations(self) -> tuple[float, float]:
        """``(T1^J, T2^J)``, s."""
        return self.laws[0].duration, self.laws[1].duration

    @property
    def refinements(self) -> tuple[float, float]:
        """Each law's :attr:`ArmJerkLaw.refinement`."""
        return self.laws[0].refinement, self.laws[1].refinement


@dataclass
class PendingJerkProfiles:
    """Both arms' own jerk-limited laws being solved, each in a forked process, while this process plans.

    The laws need nothing from the plan, and each takes about a second: a
    solve with a jerk limit starts them first, at a lower priority
    (:data:`BACKGROUND`), and they share the other core meanwhile, leaving
    the plan its own. Where no process can be forked (no ``fork`` start
    method, or a daemonic process, as a pool's worker is) :meth:`result`
    solves them here. ``with`` ends the children that were not asked for
    their result.
    """

    scenario: Scenario
    children: tuple[Forked[ArmJerkLaw] | None, ...]

    @classmethod
    def start(cls, scenario: Scenario) -> PendingJerkProfiles:
        """Both laws started (robot 2's first: it is often the slower)."""
        second = Forked.start(partial(arm_jerk_law, scenario, 1), "robot 2's own jerk-limited law", BACKGROUND)
        first = Forked.start(partial(arm_jerk_law, scenario, 0), "robot 1's own jerk-limited law", BACKGROUND)
        return cls(scenario, (first, second))

    def __enter__(self) -> PendingJerkProfiles:
        return self

    def __exit__(self, *exc_info: object) -> None:
        for child in self.children:
            if child is not None:
                child.cancel()

    def result(self) -> JerkProfiles:
        """Both laws, waited for (or solved here where they were not forked)."""
        laws = [
            child.result() if child is not None else arm_jerk_law(self.scenario, arm)
            for arm, child in enumerate(self.children)
        ]
        self.children = (None, None)
        return JerkProfiles((laws[0], laws[1]))


@dataclass(frozen=True)
class OwnJerkLawsMotion(IndependentMotion):
    """Each arm on its own jerk-limited law (:class:`ArmJerkLaw`), each maybe delayed: a jerk-limited baseline."""

    laws: tuple[ArmJerkLaw, ArmJerkLaw]

    def scaled(self, factor: float) -> OwnJerkLawsMotion:
        """Both arms slowed uniformly by ``factor`` about t = 0."""
        return OwnJerkLawsMotion((self.laws[0].scaled(factor), self.laws[1].scaled(factor)))

    def joint_rates(self, scenario: Scenario, times: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Exact joint velocity, acceleration and jerk at ``times``, each shape (n, 4) (rad/s, /s^2, /s^3)."""
        parts = []
        for robot, law in zip(scenario.robots, self.laws, strict=True):
            derivatives = law.derivatives(times)
            rates = [np.empty((len(times), 2)) for _ in range(3)]
            # Each sample takes the geometry of the piece the arm is on at that time (a rest ends one and starts
            # the next): from the times it reaches each path joint.
            stops = np.unique(np.concatenate([[0.0, 1.0], robot.path.joints]))
            reached = law.times_at(stops[1:-1])
            piece = np.searchsorted(reached, times, side="right")
            for k, bounds in enumerate(itertools.pairwise(stops)):
                on = piece == k
                if on.any():
                    part = joint_rates(_arm_geometry(robot, bounds), tuple(d[on] for d in derivatives))
                    for whole, values in zip(rates, part, strict=True):
                        whole[on] = values
            parts.append(tuple(rates))
        return tuple(np.hstack([part[k] for part in parts]) for k in range(3))  # type: ignore[return-value]
