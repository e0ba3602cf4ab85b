"""The time-domain NLP: a time law per arm on a shared mesh in normalized time.

Each arm has a piecewise-linear path acceleration and the final time ``T``
is free; the limits hold at four points of every interval, each arm passes
its path joints and rests at its sharp corners at knots of its own, and the
chart distance of every pair of arms whose chart has obstacles holds at the
same points. It refines the fastest schedule found: the arms no longer share
a time law, so one can hurry while another waits or rests. The same NLP
serves two arms (one chart) and a cell of N arms (a chart per pair).

Every nonlinear row depends only on the few coordinates of one check point,
which are linear in the variables: the Jacobian and Hessian are assembled
from each point's small symbolic derivatives (:class:`SiteRows`) and handed
to IPOPT, rather than taken by CasADi's AD through the table lookups.
"""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, ClassVar

import casadi as ca
import numpy as np

from ....chart.coordination import CoordinationChart
from ....chart.paths import JointPath
from ....chart.scenario import Scenario
from ....chart.types import FloatArray, IntArray
from ....errors import raise_if_interrupted
from ...model.curves import QuadraticCurve
from ...model.motion import Motion
from ...model.timelaw import TimeLaw
from .common import _derivatives, chart_distance
from .site_rows import Site, SiteRows

#: Time intervals of the time-domain NLP, shared by every arm.
INTERVALS = 48
#: Where in each time interval (share of its length) limits and clearance are imposed. The ends are
#: taken just inside, so that at a knot on a path joint each side sees its own curvature.
CHECK_SHARES = (1e-3, 0.25, 0.5, 0.75, 1.0 - 1e-3)
#: Shortest interval of the fitted mesh, share of the mean (events closer than this share a knot).
SHORTEST_INTERVAL = 0.25
#: Weight of the acceleration jumps at knots (keeps the exported accelerations from chattering; negligible
#: in time).
JUMP_WEIGHT = 1e-7
#: Constant-acceleration steps per interval in the laws and curve taken from a solution.
SUBSTEPS = 16
#: Weight of the elastic slacks against the duration (s per unit of slack): large enough to be exact.
PENALTY = 100.0
#: Progress at which an arm counts as set off, units of s.
MOVED = 1e-9
#: IPOPT iteration cap of the time-domain NLP.
TIME_ITERATIONS = 150
#: Rows of the time-domain NLP per site (an interval's check point) and arm: the accelerations and the speeds of
#: both joints, each both ways (the speeds the second half). The chart distance of each pair follows every arm's.
_TD_ARM_ROWS = 8
#: Variables of a site per arm (``s``, ``ds/dtau``, ``d2s/dtau2``), and lookups per arm and per pair.
_TD_ARM_COORDINATES = 3
_TD_ARM_DATA = 8
_TD_PAIR_DATA = 6
#: IPOPT options of the time-domain solves after the first. Each starts from the last solution and its
#: multipliers with a smaller offset, which relaxes the problem: that point is feasible and nearly optimal, so
#: it is pushed barely off its bounds and the barrier starts small, which saves most of a cold start's
#: iterations. The barrier then decreases monotonically: the adaptive update of the first solve stops such
#: warm solves early, short of the optimum.
WARM_START: dict[str, Any] = {
    "ipopt.mu_strategy": "monotone",
    "ipopt.warm_start_init_point": "yes",
    "ipopt.warm_start_bound_push": 1e-8,
    "ipopt.warm_start_slack_bound_push": 1e-8,
    "ipopt.warm_start_mult_bound_push": 1e-8,
    "ipopt.mu_init": 1e-6,
}


@dataclass(frozen=True)
class ArmTimeLaws:
    """One time-domain NLP solve.

    Parameters
    ----------
    success, status, iterations, seconds, duration
        As in :class:`NlpSolution` (``duration`` the NLP's own, s).
    laws : tuple of TimeLaw or None
        Each arm's ``s_i(t)``, piecewise-constant path acceleration on the NLP's knots (all on the same knots).
    """

    success: bool
    status: str
    iterations: int
    seconds: float
    duration: float
    laws: tuple[TimeLaw, ...] | None
    formulation: ClassVar[str] = "time-domain"

    @property
    def curve(self) -> QuadraticCurve | None:
        """The coordination the laws trace (in the chart for two arms), parametrized by normalized time ``t / T``;
        points and slopes shape (m, arms)."""
        if self.laws is None:
            return None
        total = self.laws[0].end
        points = np.column_stack([law.x for law in self.laws])
        rates = np.column_stack([law.v for law in self.laws])
        return QuadraticCurve(self.laws[0].t / total, points, rates * total)


def blended(clear: QuadraticCurve, bolder: QuadraticCurve, share: float) -> QuadraticCurve:
    """``(1 - share) clear + share bolder``, knot by knot (both on the same knots).

    A mix of two monotone curves from (0, 0) to (1, 1) is one too, and an arm at
    rest at a knot in both (a sharp corner) rests there in the mix.
    """
    return QuadraticCurve(
        clear.sigma,
        (1.0 - share) * clear.points + share * bolder.points,
        (1.0 - share) * clear.slopes + share * bolder.slopes,
    )


class TimeDomainNlp:
    """Minimum time with a time law per arm, built once per scenario or cell.

    In normalized time ``tau = t / T`` on a mesh of ``N`` intervals of fixed
    lengths ``w_k`` (a parameter: chosen per warm start so that a knot falls
    on every corner arrival, departure and arrival), each arm has ``s_i`` and
    ``ds_i/dtau`` at the knots and a linear ``d2s_i/dtau2`` in each interval
    (its two end values are free, so a bang-bang switch or a start from rest
    sits on a knot). The kinematics are then linear in the variables and the
    final time ``T`` enters only the limits::

        |q_i'(s) ds/dtau| <= vmax T,    |q_i''(s) (ds/dtau)^2 + q_i'(s) d2s/dtau2| <= amax T^2,

    imposed with each pair's chart signed distance (at least a offset) at
    :data:`CHECK_SHARES` of every interval. An arm meets each of its sharp
    corners at a knot, at rest there, while the others keep moving.
    Minimizing ``T`` (plus a negligible weight on acceleration jumps) gives
    each arm its own time law; the laws are exported once they verify.

    Parameters
    ----------
    robots : sequence of JointPath
        The arms on their paths (two of a scenario, or the N of a cell).
    distances : mapping
        The :func:`chart_distance` of every pair ``(i, j)`` (arm indices from 0, ``i < j``, robot ``i`` on
        ``s1``) whose chart has obstacles, in the order the rows impose them.
    intervals : int
        ``N``.
    """

    def __init__(
        self, robots: Sequence[JointPath], distances: Mapping[tuple[int, int], ca.Function], intervals: int = INTERVALS
    ):
        self.intervals = intervals
        self.arms, self.pairs = len(robots), list(distances)
        self.corners = [np.asarray(robot.corners, dtype=float) for robot in robots]
        self.joints = [np.asarray(robot.path.joints, dtype=float) for robot in robots]
        built = self._build(robots, list(distances.values()))
        (self._solver, self._warm_solver), self._constraint_bounds, self._clearance_rows = built

    @classmethod
    def of_scenario(
        cls,
        scenario: Scenario,
        chart: CoordinationChart,
        intervals: int = INTERVALS,
        distance: ca.Function | None = None,
    ) -> TimeDomainNlp:
        """The NLP of a two-arm scenario on its chart (``distance``: the chart's :func:`chart_distance`, if
        already built)."""
        return cls(scenario.robots, {(0, 1): distance or chart_distance(chart)}, intervals)

    @property
    def site_rows(self) -> int:
        """Rows per site: :data:`_TD_ARM_ROWS` per arm, then one chart distance per pair."""
        return _TD_ARM_ROWS * self.arms + len(self.pairs)

    def _build(self, robots: Sequence[JointPath], signed: list[ca.Function]):
        n, shares, arms = self.intervals, len(CHECK_SHARES), self.arms
        total = ca.SX.sym("T")
        w = ca.SX.sym("w", 1, n)
        s = [ca.SX.sym(f"s{i}", 1, n + 1) for i in range(arms)]
        v = [ca.SX.sym(f"v{i}", 1, n + 1) for i in range(arms)]
        a = [ca.SX.sym(f"a{i}", 2, n) for i in range(arms)]  # d2s/dtau2 at each interval's start and end
        # Elastic slacks (>= 0, penalized): an arm-interval's excess over its limits, a pair-interval's clearance
        # deficit. A warm start that its discretization does not quite fit is then feasible, and IPOPT
        # walks from it instead of wandering; at the solution the exact penalty leaves them at 0.
        excess = ca.SX.sym("e", arms, n)
        deficit = ca.SX.sym("d", len(signed), n)
        kinematics, sites = [], []
        for i in range(arms):
            start, end = a[i][0, :], a[i][1, :]
            kinematics.append(v[i][1:] - v[i][:-1] - w * (start + end) / 2)
            kinematics.append(s[i][1:] - s[i][:-1] - w * v[i][:-1] - w**2 * (2 * start + end) / 6)
        for share in CHECK_SHARES:
            site = []
            for i in range(arms):
                start, end, tau = a[i][0, :], a[i][1, :], share * w
                site.append(s[i][:-1] + v[i][:-1] * tau + start * tau**2 / 2 + (end - start) * share * tau**2 / 6)
                site.append(v[i][:-1] + start * tau + (end - start) * share * tau / 2)
                site.append(start + (end - start) * share)
            sites.append(ca.vertcat(*site, ca.repmat(total, 1, n), excess, deficit))
        core = ca.vertcat(total, *(z.T for z in s), *(z.T for z in v), *(ca.vec(z) for z in a))
        x = ca.vertcat(core, ca.vec(excess), ca.vec(deficit))
        jumps = sum(ca.sumsqr(ai[0, 1:] - ai[1, :-1]) for ai in a)
        objective = total + PENALTY * (ca.sum1(ca.sum2(excess)) + ca.sum1(ca.sum2(deficit))) + JUMP_WEIGHT * jumps
        rows = SiteRows(_time_domain_site(robots, self.pairs), _time_domain_lookups(robots, self.pairs, signed, n))
        # Every row of the site function is imposed except at the last share, just before the next knot: its
        # speeds there would repeat the next interval's first share's (degenerate rows), and its clearance is
        # not looked up (:func:`_time_domain_lookups`); the exact verification covers what lies between.
        keep = np.ones((self.site_rows, shares, n), dtype=bool)
        speeds = [i * _TD_ARM_ROWS + row for i in range(arms) for row in range(_TD_ARM_ROWS // 2, _TD_ARM_ROWS)]
        keep[[*speeds, *range(_TD_ARM_ROWS * arms, self.site_rows)], -1, :] = False
        linear = ca.vertcat(*(ca.vec(k.T) for k in kinematics))
        coordinates, imposed = ca.horzcat(*sites), keep.reshape(self.site_rows, -1)
        problem, functions = rows.problem(x, w.T, objective, linear, coordinates, imposed)
        self._violations, self._kept = rows.values(x, w.T, core, coordinates), keep
        options: dict[str, Any] = {
            "print_time": False,
            "ipopt.sb": "yes",
            "ipopt.max_iter": TIME_ITERATIONS,
            "ipopt.print_level": 0,
            "ipopt.tol": 1e-7,
            "ipopt.acceptable_tol": 1e-5,
            # The start is a verified schedule, close to the optimum: the adaptive barrier update lowers mu
            # as fast as the start allows instead of following the monotone schedule from a large mu.
            "ipopt.mu_strategy": "adaptive",
            **functions,
        }
        solvers = (
            ca.nlpsol("time_domain", "ipopt", problem, options),
            ca.nlpsol("time_domain_warm", "ipopt", problem, options | WARM_START),
        )
        lbg, ubg, clearance_rows = rows.bounds(linear.shape[0], imposed)
        return solvers, (lbg, ubg), clearance_rows

    def solve(self, warm_start: Motion, offsets: tuple[float, ...]) -> list[ArmTimeLaws]:
        """Solve from a schedule for each chart-distance offset in turn (units of s), each from the last.

        The first solve starts from the schedule on a mesh fitted to it; every
        later one from the previous solution itself and its multipliers, on the
        same mesh, which is an exact warm start of the discretized problem
        (:data:`WARM_START`).
        """
        core, lbx, ubx, shares = self._start(warm_start)
        slacks = (self.arms + len(self.pairs)) * self.intervals
        slack_bounds = np.zeros(slacks), np.full(slacks, np.inf)
        lbx, ubx = np.concatenate([lbx, slack_bounds[0]]), np.concatenate([ubx, slack_bounds[1]])
        solutions: list[ArmTimeLaws] = []
        multipliers: dict[str, Any] = {}
        for offset in offsets:
            excess, deficit = self._slacks(core, shares, offset)
            x0 = np.clip(np.concatenate([core, excess.ravel(order="F"), deficit.ravel(order="F")]), lbx, ubx)
            lbg, ubg = (limit.copy() for limit in self._constraint_bounds)
            lbg[self._clearance_rows] = offset
            solver = self._warm_solver if multipliers else self._solver
            started = time.perf_counter()
            result = solver(x0=x0, p=shares, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg, **multipliers)
            raise_if_interrupted()
            seconds = time.perf_counter() - started
            stats = solver.stats()
            status = str(stats.get("return_status", "unknown"))
            success = bool(stats.get("success", False)) or status == "Solved_To_Acceptable_Level"
            x = np.asarray(result["x"]).ravel()
            if not np.all(np.isfinite(x)):
                solutions.append(ArmTimeLaws(False, status, int(stats.get("iter_count", -1)), seconds, np.nan, None))
                break
            core = x[: len(core)]
            multipliers = {"lam_x0": result["lam_x"], "lam_g0": result["lam_g"]}
            laws = self._laws(x, shares, lbx, ubx)
            solutions.append(ArmTimeLaws(success, status, int(stats.get("iter_count", -1)), seconds, float(x[0]), laws))
        return solutions

    def _slacks(self, core: FloatArray, shares: FloatArray, offset: float) -> tuple[FloatArray, FloatArray]:
        """The least elastic slacks that make ``core`` feasible: each arm-interval's excess (arms, N) over its
        limits, each pair-interval's clearance deficit (pairs, N) below ``offset``."""
        n, limits = self.intervals, _TD_ARM_ROWS * self.arms
        rows = np.asarray(self._violations(core, shares)).reshape(self.site_rows, len(CHECK_SHARES), n)
        kept = np.where(self._kept, rows, np.nan)
        excess = np.stack(
            [np.nanmax(kept[_TD_ARM_ROWS * i : _TD_ARM_ROWS * (i + 1)], axis=(0, 1)) for i in range(self.arms)]
        )
        return np.maximum(excess, 0.0), np.maximum(offset - np.nanmin(kept[limits:], axis=1), 0.0)

    def _start(self, motion: Motion) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """Warm start, variable bounds and interval shares from a schedule, on a mesh with a knot at every event."""
        n, duration, arms = self.intervals, motion.duration, self.arms
        # Each arm reaches its sharp corners (at rest) and its path joints (where d2q/ds2 jumps) at knots
        # pinned there, so that no check point ever straddles a jump; knots where an arm sets off or
        # arrives let the piecewise-linear law follow the start closely.
        pins = [np.concatenate([self.corners[i], self.joints[i]]) for i in range(arms)]
        arrivals = [list(_arrivals(motion, i, pins[i])) for i in range(arms)]
        moves = [t for i in range(arms) for t in _arrivals(motion, i, np.array([MOVED, 1.0]))]
        times, pinned_knots = _mesh(duration, n, arrivals, moves)
        shares = np.diff(times) / duration
        s, rate, _ = motion.progress(times)
        s, rate = s.copy(), np.maximum(rate, 0.0) * duration
        accel = _matching_accelerations(s, rate, shares)
        lo = {"s": np.zeros((n + 1, arms)), "v": np.zeros((n + 1, arms))}
        hi = {"s": np.ones((n + 1, arms)), "v": np.full((n + 1, arms), np.inf)}
        for z in ("s", "v"):
            lo[z][[0, -1]] = hi[z][[0, -1]] = [np.zeros(arms), np.ones(arms) if z == "s" else np.zeros(arms)]
        for i, knots in enumerate(pinned_knots):
            for j, (k, level) in enumerate(zip(knots, pins[i], strict=True)):
                s[k, i] = lo["s"][k, i] = hi["s"][k, i] = level
                if j < len(self.corners[i]):
                    rate[k, i] = lo["v"][k, i] = hi["v"][k, i] = 0.0
        free = np.full((2, n, arms), np.inf)
        lbx = _pack(0.8 * duration, lo["s"], lo["v"], -free)
        ubx = _pack(1.05 * duration, hi["s"], hi["v"], free)
        x0 = _pack(duration, s, rate, accel)
        return np.clip(x0, lbx, ubx), lbx, ubx, shares

    def _laws(self, x: FloatArray, shares: FloatArray, lbx: FloatArray, ubx: FloatArray) -> tuple[TimeLaw, ...] | None:
        """Each arm's law from a solution, as a fine piecewise-constant-acceleration :class:`TimeLaw`.

        The rates are taken exactly at :data:`SUBSTEPS` points per interval and
        the positions integrated again from them, so position, rate and time
        agree exactly; each stretch between fixed positions (the ends and the
        corners) is scaled to end exactly where it must.
        """
        n, total, arms = self.intervals, x[0], self.arms
        knots = n + 1
        within = np.linspace(0.0, 1.0, SUBSTEPS, endpoint=False)
        tau = (np.concatenate([[0.0], np.cumsum(shares)])[:-1, None] + shares[:, None] * within).ravel()
        tau = np.append(tau, 1.0)
        laws = []
        for i in range(arms):
            positions = slice(1 + i * knots, 1 + (i + 1) * knots)
            rates = slice(1 + (arms + i) * knots, 1 + (arms + i + 1) * knots)
            at_rest = (lbx[positions] == ubx[positions]) & (lbx[rates] == ubx[rates])
            v = x[rates]
            first = 1 + 2 * arms * knots
            accel = x[first + 2 * i * n : first + 2 * (i + 1) * n].reshape(n, 2)
            step = shares[:, None] * within
            rate = v[:-1, None] + accel[:, :1] * step + (accel[:, 1:] - accel[:, :1]) * step**2 / (2 * shares[:, None])
            rate = np.maximum(np.append(rate.ravel(), v[-1]), 0.0) / total
            law = _anchored(tau * total, rate, np.flatnonzero(at_rest) * SUBSTEPS, lbx[positions][at_rest])
            if law is None:
                return None
            laws.append(law)
        return tuple(laws)


def _time_domain_site(robots: Sequence[JointPath], pairs: list[tuple[int, int]]) -> Site:
    """The time-domain NLP's rows at one site (an interval's check point): :data:`_TD_ARM_ROWS` per arm, then
    each pair's chart distance (17 for two arms).

    ``z`` holds ``(s, ds/dtau, d2s/dtau2)`` of each arm, ``T``, each arm's
    excess and each pair's deficit (10 for two arms); ``data`` holds each
    arm's ``(dq/ds, d2q/ds2)`` and their slopes in ``s`` at ``z_ref``, then per
    pair the chart distance, its gradient and its Hessian ``(d11, d12, d22)``
    there (22 for two arms; see :func:`_time_domain_lookups`). The lookups
    enter as their local models about ``z_ref``, so at ``z = z_ref`` value,
    gradient and Hessian are the exact ones (the derivative tables are linear
    between their samples).
    """
    arms, width = len(robots), _TD_ARM_COORDINATES * len(robots)
    size, data_size = width + 1 + arms + len(pairs), _TD_ARM_DATA * arms + _TD_PAIR_DATA * len(pairs)
    z, reference, data = ca.SX.sym("z", size), ca.SX.sym("z_ref", size), ca.SX.sym("data", data_size)
    total, rows = z[width], []
    for i, robot in enumerate(robots):
        position, rate, accel = (z[_TD_ARM_COORDINATES * i + k] for k in range(3))
        step = position - reference[_TD_ARM_COORDINATES * i]
        values = data[_TD_ARM_DATA * i : _TD_ARM_DATA * i + 4]
        slopes = data[_TD_ARM_DATA * i + 4 : _TD_ARM_DATA * (i + 1)]
        dq, ddq = values[:2] + slopes[:2] * step, values[2:] + slopes[2:] * step
        # Rows as shares of the limits times T or T^2: every joint on one scale.
        speed = dq * rate / np.asarray(robot.arm.velocity_limit)
        joint_accel = (ddq * rate**2 + dq * accel) / np.asarray(robot.arm.acceleration_limit)
        slack = z[width + 1 + i]
        rows += [joint_accel - total**2 - slack, -joint_accel - total**2 - slack]
        rows += [speed - total - slack, -speed - total - slack]
    for p, (i, j) in enumerate(pairs):
        first, second = _TD_ARM_COORDINATES * i, _TD_ARM_COORDINATES * j
        delta = ca.vertcat(z[first] - reference[first], z[second] - reference[second])
        lookup = data[_TD_ARM_DATA * arms + _TD_PAIR_DATA * p : _TD_ARM_DATA * arms + _TD_PAIR_DATA * (p + 1)]
        curvature = lookup[3] * delta[0] ** 2 + 2.0 * lookup[4] * delta[0] * delta[1] + lookup[5] * delta[1] ** 2
        rows.append(lookup[0] + ca.dot(lookup[1:3], delta) + 0.5 * curvature + z[width + 1 + arms + p])
    limits = _TD_ARM_ROWS * arms
    lower = np.append(np.full(limits, -np.inf), np.zeros(len(pairs)))
    upper = np.append(np.zeros(limits), np.full(len(pairs), np.inf))
    site = ca.Function("time_domain_site", [z, reference, data], [ca.vertcat(*rows)])
    return Site(site, lower, upper, tuple(range(limits, limits + len(pairs))))


def _time_domain_lookups(
    robots: Sequence[JointPath], pairs: list[tuple[int, int]], signed: list[ca.Function], intervals: int
) -> tuple[ca.Function, ...]:
    """``Z (z, S N) -> data (d, S N)`` of :func:`_time_domain_site` at every site (``S`` check shares), to
    each order of :func:`_lookup_orders`.

    Sites are share-major (``share * N + interval``); the last share's sites have no clearance rows, so
    their chart distances are not looked up.
    """
    count, cleared = len(CHECK_SHARES) * intervals, (len(CHECK_SHARES) - 1) * intervals
    sites = ca.MX.sym("Z", _TD_ARM_COORDINATES * len(robots) + 1 + len(robots) + len(pairs), count)
    lookups = []
    for tables, distances in _lookup_orders(robots, signed):
        rows: list[Any] = [
            ca.vertcat(*table.map(count)(sites[_TD_ARM_COORDINATES * i, :])) for i, table in enumerate(tables)
        ]
        for (i, j), distance in zip(pairs, distances, strict=True):
            points = sites[[_TD_ARM_COORDINATES * i, _TD_ARM_COORDINATES * j], :cleared]
            rows.append(ca.horzcat(distance.map(cleared)(points), ca.DM.zeros(_TD_PAIR_DATA, count - cleared)))
        lookups.append(ca.Function("lookups", [sites], [ca.vertcat(*rows)]))
    return tuple(lookups)


def _lookup_orders(
    robots: Sequence[JointPath], signed: list[ca.Function]
) -> list[tuple[list[ca.Function], list[ca.Function]]]:
    """The lookups of the site functions to order 0, 1 and 2, the higher terms zero.

    Per order: each arm's ``s -> ((dq/ds, d2q/ds2) (4,), their slopes in s (4,))`` from
    :func:`_derivatives`' tables, and per pair ``p -> (chart distance, its gradient (2,), its Hessian
    (d11, d12, d22))``. The rows need order 0, their Jacobian order 1 and the Hessian order 2.
    """
    s, point = ca.MX.sym("s"), ca.MX.sym("p", 2, 1)
    tables = [ca.vertcat(*_derivatives(robot)(s)) for robot in robots]
    models = []
    for distance in signed:
        value = distance(point)
        hessian, gradient = ca.hessian(value, point)
        models.append((value, gradient, ca.vertcat(hessian[0, 0], hessian[0, 1], hessian[1, 1])))
    orders = []
    for order in range(3):
        arms = [ca.Function("table", [s], [t, ca.jacobian(t, s) if order else ca.MX.zeros(4, 1)]) for t in tables]
        distances = [
            ca.Function(
                "distance",
                [point],
                [
                    ca.vertcat(
                        value, gradient if order else ca.MX.zeros(2, 1), curvature if order > 1 else ca.MX.zeros(3, 1)
                    )
                ],
            )
            for value, gradient, curvature in models
        ]
        orders.append((arms, distances))
    return orders


def _pack(total: float, s: FloatArray, v: FloatArray, accel: FloatArray) -> FloatArray:
    """The variable vector from ``T``, ``s`` and ``ds/dtau`` (N + 1, arms), and ``d2s/dtau2`` (2, N, arms).

    ``accel[e, k, i]``: arm ``i``'s acceleration at the start (``e = 0``) or end of interval ``k``.
    """
    per_arm = [
        accel[:, :, i].T.ravel() for i in range(accel.shape[2])
    ]  # (N, 2) per arm, column-major as ca.vec of (2, N)
    return np.concatenate([[total], s.T.ravel(), v.T.ravel(), *per_arm])


def _matching_accelerations(s: FloatArray, rate: FloatArray, shares: FloatArray) -> FloatArray:
    """Start and end accelerations (2, N, arms) of each interval's linear law that meets ``s`` and ``rate`` exactly.

    With ``dv = w (a0 + a1) / 2`` and ``ds - w v0 = w^2 (2 a0 + a1) / 6`` the
    warm start satisfies the NLP's kinematics to rounding, wherever the
    schedule switched inside an interval.
    """
    w = shares[:, None]
    mean = 2.0 * np.diff(rate, axis=0) / w
    weighted = 6.0 * (np.diff(s, axis=0) - w * rate[:-1]) / w**2
    return np.stack([weighted - mean, 2.0 * mean - weighted])


def _anchored(t: FloatArray, rate: FloatArray, anchors: IntArray, target: FloatArray) -> TimeLaw | None:
    """A law through ``(t, rate)`` whose positions are integrated and equal ``target`` at ``anchors``.

    ``anchors`` index the samples where the arm rests at a known position (its
    ends and sharp corners). Each stretch between them is scaled to end exactly
    at its position; the rates vanish at both ends, so the scaling keeps rates
    and positions consistent. ``None`` if a stretch that must move does not.
    """
    steps = np.diff(t) * (rate[:-1] + rate[1:]) / 2
    rate = rate.copy()
    for first, last, start, end in zip(anchors[:-1], anchors[1:], target[:-1], target[1:], strict=True):
        travelled = steps[first:last].sum()
        if end > start and travelled <= 0.0:
            return None
        scale = (end - start) / travelled if travelled > 0.0 else 0.0
        steps[first:last] *= scale
        rate[first + 1 : last] *= scale
    position = np.concatenate([[0.0], np.cumsum(steps)])
    position[anchors] = target
    return TimeLaw(t, position, rate)


def _arrivals(motion: Motion, arm: int, levels: FloatArray) -> FloatArray:
    """First time arm ``arm`` of ``motion`` reaches each of ``levels`` (shape (m,)), s (to 1e-12 of the duration).

    Each level is bisected on its own bracket; the brackets are halved together, each until it is short enough.
    """
    levels = np.asarray(levels, dtype=float)
    times = np.linspace(0.0, motion.duration, 2001)
    reached = motion.progress(times)[0][:, arm][:, None] >= levels
    k = np.argmax(reached, axis=0)
    lo, hi = times[np.maximum(k - 1, 0)], times[k]
    open_ = hi - lo > 1e-12 * motion.duration
    while open_.any():
        mid = 0.5 * (lo[open_] + hi[open_])
        above = motion.progress(mid)[0][:, arm] >= levels[open_]
        hi[open_], lo[open_] = np.where(above, mid, hi[open_]), np.where(above, lo[open_], mid)
        open_ = hi - lo > 1e-12 * motion.duration
    return hi


def _mesh(
    duration: float, n: int, arrivals: list[list[float]], moves: list[float]
) -> tuple[FloatArray, list[list[int]]]:
    """``n + 1`` knot times over ``[0, duration]`` with a knot at every corner arrival, and those knots per arm.

    Arrivals closer than the shortest allowed interval share a knot; the
    stretches between them get knots in proportion to their length.
    """
    shortest = SHORTEST_INTERVAL * duration / n
    events: list[float] = []
    for t in sorted([*moves, *(t for times in arrivals for t in times)]):
        if (not events or t - events[-1] >= shortest) and duration - t >= shortest:
            events.append(t)
    edges = np.array([0.0, *events, duration])
    ideal = np.diff(edges) / duration * n
    counts = np.maximum(np.floor(ideal).astype(int), 1)
    while counts.sum() < n:
        counts[int(np.argmax(ideal - counts))] += 1
    while counts.sum() > n:
        counts[int(np.argmax(np.where(counts > 1, counts - ideal, -np.inf)))] -= 1
    stretches = zip(edges[:-1], edges[1:], counts, strict=True)
    times = np.concatenate([np.linspace(a, b, c, endpoint=False) for a, b, c in stretches])
    times = np.append(times, duration)
    knots = np.concatenate([[0], np.cumsum(counts)])
    per_arm = [[int(knots[np.argmin(np.abs(edges - t))]) for t in times_i] for times_i in arrivals]
    return times, per_arm
