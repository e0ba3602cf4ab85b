"""The path-rate NLP: one curve through the chart and one time law along it.

The curve is parametrized by ``sigma = (s1 + s2) / 2`` (its L1 arc length,
which fixes the parametrization and needs only ``s1`` as a variable),
quadratic between ``K + 1`` uniform knots; ``c = dsigma/dt`` is the path rate
at the knots, with constant ``d2sigma/dt2`` between them (TOPPRA's
constant-acceleration law).

- monotone: ``0 <= ds1/dsigma <= 2`` (so both ``s1`` and ``s2`` never decrease);
- limits: ``dq_i/dt = q_i'(s_i) s_i' c`` and
  ``d2q_i/dt2 = (q_i'' s_i'^2 + q_i' s_i'') c^2 + q_i' s_i' dc/dt`` within
  every joint's limits at both ends of every interval, with the exact
  ``q'(s)`` and ``q''(s)`` sampled into linear interpolants;
- an arm reaching a sharp corner slows to rest there
  (``(ds/dt)^2 <= 2 A |s - s_c|``, ``A`` its largest path deceleration);
- clearance: the chart's signed distance at least a chart offset at knots and
  interval midpoints;
- duration: ``sum 2 h / (c_k + c_{k+1})``.

Few variables: it moves a whole route, which is what the searched routes need.
"""

from __future__ import annotations

import time
from typing import Any

import casadi as ca
import numpy as np

from ....chart.coordination import CoordinationChart
from ....chart.scenario import Scenario
from ....chart.types import FloatArray
from ....errors import raise_if_interrupted
from ...model.curves import QuadraticCurve
from ...model.motion import Motion
from .common import NlpSolution, _columnwise, _corner_decelerations, _derivatives, chart_distance

#: Curve intervals K.
KNOTS = 60
#: Weight of the curve-bending term relative to the duration.
SMOOTHING = 1e-6
#: IPOPT iteration cap; the last iterate is timed and verified like a converged one.
MAX_ITERATIONS = 60
#: Smoothing of |s - s_c| in the corner-rest constraint, units of s.
CORNER_SMOOTHING = 1e-4
#: Least path rate inside the curve, 1/s (keeps the duration finite and differentiable).
MIN_RATE = 1e-3


class PathRateNlp:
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

    def solve(self, warm_start: Motion, offset: float) -> NlpSolution:
        """Solve from a feasible schedule, keeping a signed chart distance of at least ``offset`` (units of s)."""
        lbx, ubx, lbg, ubg = self._bounds
        lbg = lbg.copy()
        lbg[self._clearance_rows] = offset
        started = time.perf_counter()
        result = self._solver(x0=self.warm_start(warm_start), lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
        raise_if_interrupted()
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
