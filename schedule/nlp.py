"""The CasADi NLPs: minimum-time monotone coordinations that avoid the chart obstacles.

Two formulations, run in turn by :func:`coordchart.schedule.solve`:

**Path-rate NLP** (:class:`CoordinationNlp`): one curve through the chart and
one time law along it. The curve is parametrized by ``sigma = (s1 + s2) / 2``
(its L1 arc length, which fixes the parametrization and needs only ``s1`` as a
variable), quadratic between ``K + 1`` uniform knots; ``c = dsigma/dt`` is the
path rate at the knots, with constant ``d2sigma/dt2`` between them (TOPPRA's
constant-acceleration law).

- monotone: ``0 <= ds1/dsigma <= 2`` (so both ``s1`` and ``s2`` never decrease);
- limits: ``dq_i/dt = q_i'(s_i) s_i' c`` and
  ``d2q_i/dt2 = (q_i'' s_i'^2 + q_i' s_i'') c^2 + q_i' s_i' dc/dt`` within
  every joint's limits at both ends of every interval, with the exact
  ``q'(s)`` and ``q''(s)`` sampled into linear interpolants;
- an arm reaching a sharp corner slows to rest there
  (``(ds/dt)^2 <= 2 A |s - s_c|``, ``A`` its largest path deceleration);
- clearance: the chart's signed distance (negative inside obstacles, so the
  constraint has a gradient back out) at least a margin at knots and
  interval midpoints;
- duration: ``sum 2 h / (c_k + c_{k+1})``.

It moves a whole route quickly (few variables, ~30 iterations), which is
what the routes the search finds need.

**Time-domain NLP** (:class:`TimeDomainNlp`): a time law per arm, ``s_i(t)``,
on a shared mesh in normalized time, with a piecewise-linear path
acceleration per arm and a free final time ``T``; the limits hold at four
points of every interval, each arm passes its path joints and rests at its
sharp corners at knots of its own, and the chart distance holds at the same
points. It refines the fastest schedule found: the arms no longer share a
time law, so one can hurry while the other waits or rests.

Both are built once per scenario and solved from warm starts. Neither's own
duration is exported: the coordination curve each produces is timed exactly
(:func:`~coordchart.schedule.motion.time_curve`) and verified on the exact geometry.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any, ClassVar

import casadi as ca
import numpy as np
from coordchart.chart.coordination import CoordinationChart
from coordchart.chart.scenario import Scenario
from coordchart.chart.types import FloatArray, IntArray
from coordchart.schedule.motion import Motion, QuadraticCurve
from coordchart.schedule.timelaw import TimeLaw

#: Curve intervals K.
KNOTS = 60
#: Grid of the joint-derivative interpolants in s.
DERIVATIVE_SAMPLES = 257
#: Chart columns at most in the signed-distance interpolant (every few columns of a finer chart).
SD_COLUMNS = 201
#: Rows of the signed-distance interpolant in s2.
SD_ROWS = 151
#: Weight of the curve-bending term relative to the duration.
SMOOTHING = 1e-6
#: IPOPT iteration cap; the last iterate is timed and verified like a converged one.
MAX_ITERATIONS = 60
#: Smoothing of |s - s_c| in the corner-rest constraint, units of s.
CORNER_SMOOTHING = 1e-4
#: Least path rate inside the curve, 1/s (keeps the duration finite and differentiable).
MIN_RATE = 1e-3


@dataclass(frozen=True)
class NlpSolution:
    """One NLP solve.

    Parameters
    ----------
    success : bool
        IPOPT reported a solved (or acceptable) problem.
    status : str
        IPOPT's return status.
    iterations : int
    seconds : float
        Wall time of the solve, s.
    duration : float
        The NLP's own duration, s (not exported).
    curve : QuadraticCurve or None
        The optimized coordination curve (also when IPOPT stopped early; ``None`` only if it diverged).
    """

    success: bool
    status: str
    iterations: int
    seconds: float
    duration: float
    curve: QuadraticCurve | None
    formulation: ClassVar[str] = "path-rate"


class CoordinationNlp:
    """The minimum-time coordination NLP of one scenario, built once.

    Parameters
    ----------
    scenario : Scenario
    chart : CoordinationChart
    knots : int
        ``K``, the number of curve intervals.
    options : dict, optional
        Extra ``nlpsol`` options (``"ipopt.*"``).
    distance : casadi.Function, optional
        The chart's :func:`chart_distance`, if already built.
    """

    def __init__(
        self,
        scenario: Scenario,
        chart: CoordinationChart,
        knots: int = KNOTS,
        options: dict | None = None,
        distance: ca.Function | None = None,
    ):
        self.knots = knots
        self.sigma = np.linspace(0.0, 1.0, knots + 1)
        self._solver, self._bounds = self._build(scenario, distance or chart_distance(chart), options or {})

    def _build(self, scenario: Scenario, signed: ca.Function, extra: dict):
        n, h = self.knots, 1.0 / self.knots
        sd = _columnwise(signed)
        derivatives = [_columnwise(_derivatives(robot)) for robot in scenario.robots]
        s1, d1, c = ca.MX.sym("s1", 1, n + 1), ca.MX.sym("d1", 1, n + 1), ca.MX.sym("c", 1, n + 1)
        s = ca.vertcat(s1, ca.DM(2.0 * self.sigma).T - s1)
        d = ca.vertcat(d1, 2.0 - d1)
        bend = (d[:, 1:] - d[:, :-1]) / h
        rate_change = (c[1:] ** 2 - c[:-1] ** 2) / (2.0 * h)
        g, lbg, ubg = [], [], []

        def bound(expr, lo, hi):
            g.append(ca.vec(expr))
            lbg.append(np.broadcast_to(lo, expr.shape).ravel(order="F"))
            ubg.append(np.broadcast_to(hi, expr.shape).ravel(order="F"))

        bound(s1[1:] - s1[:-1] - (d1[1:] + d1[:-1]) * h / 2, 0.0, 0.0)
        mid = s[:, :-1] + d[:, :-1] * h / 2 + bend * h**2 / 8
        for i, arm in enumerate(scenario.arms):
            vlim = np.asarray(arm.velocity_limit)[:, None]
            alim = np.asarray(arm.acceleration_limit)[:, None]
            dq, ddq = derivatives[i](s[i, :])
            slope = ca.repmat(d[i, :], 2, 1)
            bound(dq * slope * ca.repmat(c, 2, 1), -vlim, vlim)
            for end in (0, 1):
                at = slice(end, n + end)
                geometric = ddq[:, at] * slope[:, at] ** 2 + dq[:, at] * ca.repmat(bend[i, :], 2, 1)
                tangential = dq[:, at] * slope[:, at] * ca.repmat(rate_change, 2, 1)
                accel = geometric * ca.repmat(c[at] ** 2, 2, 1) + tangential
                bound(accel, -alim, alim)
        for i, robot in enumerate(scenario.robots):
            for corner, deceleration in _corner_decelerations(robot):
                # An arm reaching a sharp corner must be at rest there: (ds/dt)^2 <= 2 A |s - s_c|,
                # A the largest path deceleration its joints allow at the corner (smoothed |.|).
                speed2 = (d[i, :] * c) ** 2
                distance = ca.sqrt((s[i, :] - corner) ** 2 + CORNER_SMOOTHING**2) - CORNER_SMOOTHING
                bound(speed2 - 2.0 * deceleration * distance, -np.inf, 0.0)
        clearance_rows = sum(int(np.prod(e.shape)) for e in g)
        bound(sd(s), 0.0, np.inf)
        bound(sd(mid), 0.0, np.inf)
        self._clearance_rows = slice(clearance_rows, None)
        duration = ca.sum2(2.0 * h / (c[:-1] + c[1:]))
        objective = duration + SMOOTHING * h * ca.sumsqr(bend)
        # The NLP only shapes the curve (TOPPRA times it), so a loose tolerance loses nothing exported.
        options: dict[str, Any] = {
            "ipopt.print_level": 0,
            "print_time": False,
            "ipopt.sb": "yes",
            "ipopt.max_iter": MAX_ITERATIONS,
            "ipopt.tol": 1e-4,
            "ipopt.acceptable_tol": 1e-3,
        }
        options.update(extra)
        w = ca.vertcat(s1.T, d1.T, c.T)
        problem: dict[str, Any] = {"x": w, "f": objective, "g": ca.vertcat(*g)}
        solver = ca.nlpsol("coordination", "ipopt", problem, options)
        self._duration = ca.Function("duration", [w], [duration])
        lbx, ubx = self._variable_bounds()
        return solver, (lbx, ubx, np.concatenate(lbg), np.concatenate(ubg))

    def _variable_bounds(self) -> tuple[FloatArray, FloatArray]:
        s_lo = np.maximum(0.0, 2.0 * self.sigma - 1.0)
        s_hi = np.minimum(1.0, 2.0 * self.sigma)
        c_lo = np.full(self.knots + 1, MIN_RATE)
        c_hi = np.full(self.knots + 1, np.inf)
        c_lo[[0, -1]] = c_hi[[0, -1]] = 0.0
        d_lo, d_hi = np.zeros(self.knots + 1), np.full(self.knots + 1, 2.0)
        return np.concatenate([s_lo, d_lo, c_lo]), np.concatenate([s_hi, d_hi, c_hi])

    def warm_start(self, motion: Motion) -> FloatArray:
        """A schedule rewritten in the NLP's variables (curve by L1 arc length, path rate)."""
        times = np.linspace(0.0, motion.duration, 4001)
        s = motion.progress(times)[0]
        along = 0.5 * (s[:, 0] + s[:, 1]) + 1e-12 * times  # strictly increasing for interpolation
        s, sd, sdd = motion.progress(np.interp(self.sigma, along, times))
        rate = 0.5 * (sd[:, 0] + sd[:, 1])
        # ds1/dsigma = 2 s1' / (s1' + s2'); at rest (start, end) the ratio of accelerations takes over.
        moving, accelerating = sd.sum(axis=1), sdd.sum(axis=1)
        ratio = np.where(accelerating > 1e-12, sdd[:, 0] / np.where(accelerating > 1e-12, accelerating, 1.0), 0.5)
        ratio = np.where(moving > 1e-9, sd[:, 0] / np.where(moving > 1e-9, moving, 1.0), ratio)
        s1, slope = s[:, 0], np.clip(2.0 * ratio, 0.0, 2.0)
        lbx, ubx, _, _ = self._bounds
        return np.clip(np.concatenate([s1, slope, rate]), lbx, ubx)

    def solve(self, warm_start: Motion, margin: float) -> NlpSolution:
        """Solve from a feasible schedule, keeping a signed chart distance of at least ``margin`` (units of s)."""
        lbx, ubx, lbg, ubg = self._bounds
        lbg = lbg.copy()
        lbg[self._clearance_rows] = margin
        started = time.perf_counter()
        result = self._solver(x0=self.warm_start(warm_start), lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
        seconds = time.perf_counter() - started
        stats = self._solver.stats()
        status = str(stats.get("return_status", "unknown"))
        success = bool(stats.get("success", False)) or status == "Solved_To_Acceptable_Level"
        x = np.asarray(result["x"]).ravel()
        duration = float(self._duration(x))
        # An unconverged iterate is still a curve worth timing: TOPPRA and verification judge it.
        curve = self._curve(x) if np.all(np.isfinite(x)) else None
        return NlpSolution(success, status, int(stats.get("iter_count", -1)), seconds, duration, curve)

    def _curve(self, x: FloatArray) -> QuadraticCurve:
        """The solution's curve, made exactly monotone and consistent.

        IPOPT may leave slopes a hair outside [0, 2]; clipping them and
        integrating again (then scaling each coordinate to end at 1) keeps
        ``s`` non-decreasing and quadratic-consistent between knots.
        """
        n = self.knots + 1
        d1 = np.clip(x[n : 2 * n], 0.0, 2.0)
        slopes = np.column_stack([d1, 2.0 - d1])
        h = np.diff(self.sigma)[:, None]
        points = np.vstack([np.zeros((1, 2)), np.cumsum((slopes[:-1] + slopes[1:]) * h / 2, axis=0)])
        scale = points[-1]
        return QuadraticCurve(self.sigma, points / scale, slopes / scale)


#: Time intervals of the time-domain NLP, shared by both arms.
INTERVALS = 48
#: Where in each time interval (share of its length) limits and clearance are imposed. The ends are
#: taken just inside, so that at a knot on a path joint each side sees its own curvature.
CHECK_SHARES = (1e-3, 1.0 / 3.0, 2.0 / 3.0, 1.0 - 1e-3)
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
#: IPOPT options of the time-domain solves after the first. Each starts from the last solution and its
#: multipliers with a smaller margin, which relaxes the problem: that point is feasible and nearly optimal, so
#: it is pushed barely off its bounds and the barrier starts small (a cold start took ~60 iterations, this ~12).
#: The barrier then decreases monotonically: the adaptive update of the first solve stopped these after 3-9
#: iterations, short of the optimum (corridor 1.2480 s instead of 1.2470 s).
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
        Each arm's ``s_i(t)``, piecewise-constant path acceleration on the NLP's knots.
    """

    success: bool
    status: str
    iterations: int
    seconds: float
    duration: float
    laws: tuple[TimeLaw, TimeLaw] | None
    formulation: ClassVar[str] = "time-domain"

    @property
    def curve(self) -> QuadraticCurve | None:
        """The coordination the laws trace in the chart, parametrized by normalized time ``t / T``."""
        if self.laws is None:
            return None
        first, second = self.laws
        total = first.end
        points, rates = np.column_stack([first.x, second.x]), np.column_stack([first.v, second.v])
        return QuadraticCurve(first.t / total, points, rates * total)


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
    """Minimum time with a time law per arm, built once per scenario.

    In normalized time ``tau = t / T`` on a mesh of ``N`` intervals of fixed
    lengths ``w_k`` (a parameter: chosen per warm start so that a knot falls
    on every corner arrival, departure and arrival), each arm has ``s_i`` and
    ``ds_i/dtau`` at the knots and a linear ``d2s_i/dtau2`` in each interval
    (its two end values are free, so a bang-bang switch or a start from rest
    sits on a knot). The kinematics are then linear in the variables and the
    final time ``T`` enters only the limits::

        |q_i'(s) ds/dtau| <= vmax T,    |q_i''(s) (ds/dtau)^2 + q_i'(s) d2s/dtau2| <= amax T^2,

    imposed with the chart's signed distance (at least a margin) at
    :data:`CHECK_SHARES` of every interval. An arm meets each of its sharp
    corners at a knot, at rest there, while the other arm keeps moving.
    Minimizing ``T`` (plus a negligible weight on acceleration jumps) gives
    each arm its own time law; the laws are exported once they verify.

    Parameters
    ----------
    scenario : Scenario
    chart : CoordinationChart
    intervals : int
        ``N``.
    distance : casadi.Function, optional
        The chart's :func:`chart_distance`, if already built.
    """

    def __init__(
        self,
        scenario: Scenario,
        chart: CoordinationChart,
        intervals: int = INTERVALS,
        distance: ca.Function | None = None,
    ):
        self.intervals = intervals
        self.corners = [np.asarray(robot.corners, dtype=float) for robot in scenario.robots]
        self.joints = [np.asarray(robot.path.joints, dtype=float) for robot in scenario.robots]
        built = self._build(scenario, distance or chart_distance(chart))
        (self._solver, self._warm_solver), self._constraint_bounds, self._clearance_rows = built

    def _build(self, scenario: Scenario, signed: ca.Function):
        n = self.intervals
        sd = _columnwise(signed)
        total = ca.MX.sym("T")
        w = ca.MX.sym("w", 1, n)
        s = [ca.MX.sym(f"s{i}", 1, n + 1) for i in range(2)]
        v = [ca.MX.sym(f"v{i}", 1, n + 1) for i in range(2)]
        a = [ca.MX.sym(f"a{i}", 2, n) for i in range(2)]  # d2s/dtau2 at each interval's start and end
        # Elastic slacks (>= 0, penalized): an arm-interval's excess over its limits, an interval's clearance
        # deficit. A warm start that its discretization does not quite fit is then feasible, and IPOPT
        # walks from it instead of wandering; at the solution the exact penalty leaves them at 0.
        excess = ca.MX.sym("e", 2, n)
        deficit = ca.MX.sym("d", 1, n)
        rows = _Rows()
        inside: list[list] = [[], []]
        overs: list[list] = [[], []]
        for i, robot in enumerate(scenario.robots):
            start, end = a[i][0, :], a[i][1, :]
            rows.bound(v[i][1:] - v[i][:-1] - w * (start + end) / 2, 0.0, 0.0)
            rows.bound(s[i][1:] - s[i][:-1] - w * v[i][:-1] - w**2 * (2 * start + end) / 6, 0.0, 0.0)
            derivatives = _columnwise(_derivatives(robot))
            vlim = np.asarray(robot.arm.velocity_limit)[:, None]
            alim = np.asarray(robot.arm.acceleration_limit)[:, None]
            for share in CHECK_SHARES:
                tau = share * w
                accel = start + (end - start) * share
                rate = v[i][:-1] + start * tau + (end - start) * share * tau / 2
                position = s[i][:-1] + v[i][:-1] * tau + start * tau**2 / 2 + (end - start) * share * tau**2 / 6
                dq, ddq = derivatives(position)
                # Rows as shares of the limits times T or T^2: every joint on one scale.
                speed = dq * ca.repmat(rate, 2, 1) / vlim
                joint_accel = (ddq * ca.repmat(rate**2, 2, 1) + dq * ca.repmat(accel, 2, 1)) / alim
                # The end's speed is the next interval's start: imposed once, or the rows would be degenerate.
                last = share == CHECK_SHARES[-1]
                limited = ((joint_accel, 2), (-joint_accel, 2)) + ((((speed, 1), (-speed, 1))) if not last else ())
                for row, power in limited:
                    overs[i].append(row - total**power)
                    rows.bound(overs[i][-1] - ca.repmat(excess[i, :], 2, 1), -np.inf, 0.0)
                inside[i].append(position)
        clearance_start = rows.count
        points = [ca.vertcat(first, second) for first, second in zip(*inside, strict=True)]
        distances = [sd(point) for point in points]
        clear = []
        for distance in distances[:-1]:
            # Between check points the exact verification of the retimed curve decides.
            clear.append(distance)
            rows.bound(distance + deficit, 0.0, np.inf)
        jumps = sum(ca.sumsqr(ai[0, 1:] - ai[1, :-1]) for ai in a)
        core = ca.vertcat(total, *(z.T for z in s), *(z.T for z in v), *(ca.vec(z) for z in a))
        x = ca.vertcat(core, ca.vec(excess), deficit.T)
        self._violations = ca.Function(
            "violations", [core, w.T], [ca.vertcat(*overs[0]), ca.vertcat(*overs[1]), ca.vertcat(*clear)]
        )
        penalty = PENALTY * (ca.sum1(ca.sum2(excess)) + ca.sum2(deficit))
        options: dict[str, Any] = {
            "print_time": False,
            "ipopt.sb": "yes",
            "ipopt.max_iter": TIME_ITERATIONS,
            "ipopt.print_level": 0,
            "ipopt.tol": 1e-7,
            "ipopt.acceptable_tol": 1e-5,
            # The start is a verified schedule, close to the optimum: the adaptive barrier update brings mu
            # down in ~25 iterations where the monotone one took ~50-70 (same solutions on every bundled cell).
            "ipopt.mu_strategy": "adaptive",
        }
        problem = {"x": x, "p": w.T, "f": total + penalty + JUMP_WEIGHT * jumps, "g": rows.expression()}
        solvers = (
            ca.nlpsol("time_domain", "ipopt", problem, options),
            ca.nlpsol("time_domain_warm", "ipopt", problem, options | WARM_START),
        )
        return solvers, rows.limits(), slice(clearance_start, rows.count)

    def solve(self, warm_start: Motion, margins: tuple[float, ...]) -> list[ArmTimeLaws]:
        """Solve from a schedule for each chart-distance margin in turn (units of s), each from the last.

        The first solve starts from the schedule on a mesh fitted to it; every
        later one from the previous solution itself and its multipliers, on the
        same mesh, which is an exact warm start of the discretized problem
        (:data:`WARM_START`).
        """
        core, lbx, ubx, shares = self._start(warm_start)
        slack_bounds = np.zeros(3 * self.intervals), np.full(3 * self.intervals, np.inf)
        lbx, ubx = np.concatenate([lbx, slack_bounds[0]]), np.concatenate([ubx, slack_bounds[1]])
        solutions: list[ArmTimeLaws] = []
        multipliers: dict[str, Any] = {}
        for margin in margins:
            over = [np.asarray(part) for part in self._violations(core, shares)]
            excess = np.maximum(np.stack([over[0].max(axis=0), over[1].max(axis=0)]), 0.0)
            deficit = np.maximum(margin - over[2].min(axis=0), 0.0)
            x0 = np.clip(np.concatenate([core, excess.ravel(order="F"), deficit]), lbx, ubx)
            lbg, ubg = (limit.copy() for limit in self._constraint_bounds)
            lbg[self._clearance_rows] = margin
            solver = self._warm_solver if multipliers else self._solver
            started = time.perf_counter()
            result = solver(x0=x0, p=shares, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg, **multipliers)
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

    def _start(self, motion: Motion) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """Warm start, variable bounds and interval shares from a schedule, on a mesh with a knot at every event."""
        n, duration = self.intervals, motion.duration
        # Each arm reaches its sharp corners (at rest) and its path joints (where d2q/ds2 jumps) at knots
        # pinned there, so that no check point ever straddles a jump; knots where an arm sets off or
        # arrives let the piecewise-linear law follow the start closely.
        pins = [np.concatenate([self.corners[i], self.joints[i]]) for i in range(2)]
        arrivals = [[_arrival(motion, i, level) for level in pins[i]] for i in range(2)]
        moves = [_arrival(motion, i, level) for i in range(2) for level in (MOVED, 1.0)]
        times, pinned_knots = _mesh(duration, n, arrivals, moves)
        shares = np.diff(times) / duration
        s, rate, _ = motion.progress(times)
        s, rate = s.copy(), np.maximum(rate, 0.0) * duration
        accel = _matching_accelerations(s, rate, shares)
        lo = {"s": np.zeros((n + 1, 2)), "v": np.zeros((n + 1, 2))}
        hi = {"s": np.ones((n + 1, 2)), "v": np.full((n + 1, 2), np.inf)}
        for z in ("s", "v"):
            lo[z][[0, -1]] = hi[z][[0, -1]] = [[0.0, 0.0], [1.0, 1.0] if z == "s" else [0.0, 0.0]]
        for i, knots in enumerate(pinned_knots):
            for j, (k, level) in enumerate(zip(knots, pins[i], strict=True)):
                s[k, i] = lo["s"][k, i] = hi["s"][k, i] = level
                if j < len(self.corners[i]):
                    rate[k, i] = lo["v"][k, i] = hi["v"][k, i] = 0.0
        free = np.full((2, n, 2), np.inf)
        lbx = _pack(0.8 * duration, lo["s"], lo["v"], -free)
        ubx = _pack(1.05 * duration, hi["s"], hi["v"], free)
        x0 = _pack(duration, s, rate, accel)
        return np.clip(x0, lbx, ubx), lbx, ubx, shares

    def _laws(
        self, x: FloatArray, shares: FloatArray, lbx: FloatArray, ubx: FloatArray
    ) -> tuple[TimeLaw, TimeLaw] | None:
        """Each arm's law from a solution, as a fine piecewise-constant-acceleration :class:`TimeLaw`.

        The rates are taken exactly at :data:`SUBSTEPS` points per interval and
        the positions integrated again from them, so position, rate and time
        agree exactly; each stretch between fixed positions (the ends and the
        corners) is scaled to end exactly where it must.
        """
        n, total = self.intervals, x[0]
        knots = n + 1
        within = np.linspace(0.0, 1.0, SUBSTEPS, endpoint=False)
        tau = (np.concatenate([[0.0], np.cumsum(shares)])[:-1, None] + shares[:, None] * within).ravel()
        tau = np.append(tau, 1.0)
        laws = []
        for i in range(2):
            positions = slice(1 + i * knots, 1 + (i + 1) * knots)
            rates = slice(1 + (2 + i) * knots, 1 + (3 + i) * knots)
            at_rest = (lbx[positions] == ubx[positions]) & (lbx[rates] == ubx[rates])
            v = x[rates]
            accel = x[1 + 4 * knots + 2 * i * n : 1 + 4 * knots + 2 * (i + 1) * n].reshape(n, 2)
            step = shares[:, None] * within
            rate = v[:-1, None] + accel[:, :1] * step + (accel[:, 1:] - accel[:, :1]) * step**2 / (2 * shares[:, None])
            rate = np.maximum(np.append(rate.ravel(), v[-1]), 0.0) / total
            law = _anchored(tau * total, rate, np.flatnonzero(at_rest) * SUBSTEPS, lbx[positions][at_rest])
            if law is None:
                return None
            laws.append(law)
        return laws[0], laws[1]


def _corner_decelerations(robot) -> list[tuple[float, float]]:
    """``(s_c, A)`` per sharp corner: the largest ``|d2s/dt2|`` the joint limits allow at rest there."""
    pairs = []
    limits = np.asarray(robot.arm.acceleration_limit)
    for corner in robot.corners:
        _, before, _ = robot.evaluate(np.array([corner - 1e-7]))
        _, after, _ = robot.evaluate(np.array([corner + 1e-7]))
        steepest = np.maximum(np.abs(before[0]), np.abs(after[0]))
        pairs.append((float(corner), float(np.min(limits / np.maximum(steepest, 1e-12)))))
    return pairs


def _derivatives(robot) -> ca.Function:
    """``s -> (dq/ds (2,), d2q/ds2 (2,))``, linear between exact samples.

    The samples bracket every path joint and corner, where ``d2q/ds2`` (or
    ``dq/ds``) jumps: a B-spline through such a jump rings and gives the NLP
    acceleration limits that are not there.
    """
    breaks = np.concatenate([robot.path.joints, robot.corners])
    grid = np.unique(np.concatenate([np.linspace(0.0, 1.0, DERIVATIVE_SAMPLES), breaks - 1e-6, breaks + 1e-6]))
    grid = grid[(grid >= 0.0) & (grid <= 1.0)]
    _, dq, ddq = robot.evaluate(grid)
    # One table of the four columns: one interval lookup per evaluation instead of four.
    table = ca.interpolant(f"{robot.arm.name}_dq_ddq", "linear", [grid], np.column_stack([dq, ddq]).ravel())
    s = ca.MX.sym("s", 1, 1)
    values = table(ca.fmin(ca.fmax(s, 0.0), 1.0))
    return ca.Function(f"{robot.arm.name}_derivatives", [s], [values[:2], values[2:]])


def chart_distance(chart: CoordinationChart) -> ca.Function:
    """``(s1, s2) -> signed chart distance``, arguments clamped to the chart (built once, shared by the NLPs)."""
    rows = np.linspace(0.0, 1.0, SD_ROWS)
    # The fit costs grow faster than the grid, so its size is fixed whatever the chart's resolution.
    s1, distance = chart.signed_distance(rows, column_step=max(1, (chart.columns - 1) // (SD_COLUMNS - 1)))
    point = ca.MX.sym("p", 2, 1)
    return ca.Function("sd", [point], [_cubic_interpolant(ca.fmin(ca.fmax(point, 0.0), 1.0), [s1, rows], distance)])


def _cubic_interpolant(point, grids: list[FloatArray], values: FloatArray):
    """The tensor-product cubic B-spline through ``values`` on ``grids`` (not-a-knot ends), at ``point``.

    The same spline as ``ca.interpolant(..., "bspline", ...)``, fitted one axis
    at a time: the collocation matrix of a tensor-product spline is the
    Kronecker product of the axes' matrices, so two small sparse solves give
    the coefficients that CasADi finds by LSQR on the whole grid (0.3 s for
    the chart's 201 x 151, against a few ms).
    """
    knots = [np.concatenate([np.full(4, g[0]), g[2:-2], np.full(4, g[-1])]) for g in grids]
    first, second = (ca.bspline_dual(list(g), [list(k)], [3], {}) for g, k in zip(grids, knots, strict=True))
    # values[i, j] = sum B1[i, a] C[a, b] B2[j, b], so C = B1^-1 values B2^-T.
    coefficients = ca.solve(first, ca.solve(second, ca.DM(values.T), "csparse").T, "csparse")
    return ca.bspline(point, ca.vec(coefficients).T, [list(k) for k in knots], [3, 3], 1, {})


def _columnwise(scalar: ca.Function):
    """Apply a function of one column to every column of its argument (``Function.map``)."""

    def apply(points):
        return scalar.map(points.shape[1])(points)

    return apply


def _pack(total: float, s: FloatArray, v: FloatArray, accel: FloatArray) -> FloatArray:
    """The variable vector from ``T``, ``s`` and ``ds/dtau`` (N + 1, 2), and ``d2s/dtau2`` (2, N, 2).

    ``accel[e, k, i]``: arm ``i``'s acceleration at the start (``e = 0``) or end of interval ``k``.
    """
    per_arm = [accel[:, :, i].T.ravel() for i in range(2)]  # (N, 2) per arm, column-major as ca.vec of (2, N)
    return np.concatenate([[total], s.T.ravel(), v.T.ravel(), *per_arm])


def _matching_accelerations(s: FloatArray, rate: FloatArray, shares: FloatArray) -> FloatArray:
    """Start and end accelerations (2, N, 2) of each interval's linear law that meets ``s`` and ``rate`` exactly.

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


def _arrival(motion: Motion, arm: int, level: float) -> float:
    """First time arm ``arm`` of ``motion`` reaches ``s = level``, s (to 1e-12 of the duration)."""
    times = np.linspace(0.0, motion.duration, 2001)
    reached = motion.progress(times)[0][:, arm] >= level
    k = int(np.argmax(reached))
    lo, hi = times[max(k - 1, 0)], times[k]
    while hi - lo > 1e-12 * motion.duration:
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if motion.progress(np.array([mid]))[0][0, arm] >= level else (mid, hi)
    return float(hi)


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


class _Rows:
    """Constraint rows ``lo <= g <= hi`` collected for ``nlpsol``."""

    def __init__(self) -> None:
        self._g: list = []
        self._lo: list[FloatArray] = []
        self._hi: list[FloatArray] = []
        self.count = 0

    def bound(self, expr, lo, hi) -> None:
        """Add ``lo <= expr <= hi`` (bounds broadcast to ``expr``'s shape, column-major)."""
        self._g.append(ca.vec(expr))
        self._lo.append(np.broadcast_to(lo, expr.shape).ravel(order="F"))
        self._hi.append(np.broadcast_to(hi, expr.shape).ravel(order="F"))
        self.count += int(np.prod(expr.shape))

    def expression(self):
        """All rows as one column."""
        return ca.vertcat(*self._g)

    def limits(self) -> tuple[FloatArray, FloatArray]:
        """Lower and upper bounds of all rows."""
        return np.concatenate(self._lo), np.concatenate(self._hi)
