"""The CasADi NLP: minimum-time monotone coordination that avoids the chart obstacles.

Direct transcription in time with ``N`` intervals of equal length ``T / N``:
each arm's ``s`` is a double integrator with piecewise-constant acceleration;
``ds/dt >= 0`` keeps the curve monotone; all four joints keep their velocity
and acceleration limits at every node (through exact ``dq/ds`` and
``d2q/ds2`` sampled into B-spline interpolants); the chart's signed distance
(negative inside obstacles, so it has a gradient there) stays above a margin
at nodes and interval midpoints. The problem is built once per scenario
(``casadi.Function`` objects inside one ``nlpsol``) and re-solved from each
warm start.

The NLP only shapes the curve: its timing is an estimate, and the exported
duration always comes from TOPPRA on the exact combined path.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import casadi as ca
import numpy as np
from numpy.typing import NDArray

from chart.coordination import CoordinationChart
from chart.scenario import Scenario
from schedule.motion import MonotoneCurve, Motion

FloatArray = NDArray[np.float64]

#: Time intervals of the transcription.
INTERVALS = 30
#: Grid of the joint-derivative interpolants in s.
DERIVATIVE_SAMPLES = 257
#: Every this many chart columns feed the signed-distance interpolant.
SD_COLUMN_STEP = 4
#: Rows of the signed-distance interpolant in s2.
SD_ROWS = 101
#: Weight of the acceleration smoothing term relative to the duration.
SMOOTHING = 1e-5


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
        The NLP's own estimate of the duration, s (not exported).
    curve : MonotoneCurve or None
        The optimized coordination curve.
    """

    success: bool
    status: str
    iterations: int
    seconds: float
    duration: float
    curve: MonotoneCurve | None


class CoordinationNlp:
    """The minimum-time coordination NLP of one scenario, built once.

    Parameters
    ----------
    scenario : Scenario
    chart : CoordinationChart
    margin : float
        Least signed chart distance kept from obstacles, in units of s.
    intervals : int
        ``N``, the number of time intervals.
    options : dict, optional
        Extra ``nlpsol`` options (``"ipopt.*"``).
    """

    def __init__(
        self,
        scenario: Scenario,
        chart: CoordinationChart,
        margin: float,
        intervals: int = INTERVALS,
        options: dict | None = None,
    ):
        self.intervals = intervals
        self.options = options or {}
        self.margin = margin
        started = time.perf_counter()
        self._solver, self._bounds = self._build(scenario, chart)
        self.build_seconds = time.perf_counter() - started

    def _build(self, scenario: Scenario, chart: CoordinationChart):
        n = self.intervals
        sd = _signed_distance_function(chart)
        derivatives = [_derivative_function(robot) for robot in scenario.robots]
        vlim = [np.asarray(arm.velocity_limit) for arm in scenario.arms]
        alim = [np.asarray(arm.acceleration_limit) for arm in scenario.arms]
        duration = ca.MX.sym("T")
        s = ca.MX.sym("s", 2, n + 1)
        v = ca.MX.sym("v", 2, n + 1)
        a = ca.MX.sym("a", 2, n)
        h = duration / n
        g, lbg, ubg = [], [], []

        def bound(expr, lo, hi):
            g.append(expr)
            lbg.append(np.broadcast_to(lo, expr.shape).ravel(order="F"))
            ubg.append(np.broadcast_to(hi, expr.shape).ravel(order="F"))

        bound(s[:, 1:] - s[:, :-1] - v[:, :-1] * h - a * h**2 / 2, 0.0, 0.0)
        bound(v[:, 1:] - v[:, :-1] - a * h, 0.0, 0.0)
        for i in range(2):
            dq, ddq = derivatives[i](s[i, :])
            bound(dq * ca.repmat(v[i, :], 2, 1), -vlim[i][:, None], vlim[i][:, None])
            for shift in (0, 1):
                nodes = slice(shift, n + shift)
                accel = ddq[:, nodes] * ca.repmat(v[i, nodes] ** 2, 2, 1) + dq[:, nodes] * ca.repmat(a[i, :], 2, 1)
                bound(accel, -alim[i][:, None], alim[i][:, None])
        mid = s[:, :-1] + v[:, :-1] * h / 2 + a * h**2 / 8
        bound(sd(s), self.margin, np.inf)
        bound(sd(mid), self.margin, np.inf)
        w = ca.vertcat(duration, ca.vec(s), ca.vec(v), ca.vec(a))
        options = {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes", "ipopt.max_iter": 400}
        options.update(self.options)
        objective = duration + SMOOTHING * h * ca.sumsqr(a)
        solver = ca.nlpsol(
            "coordination",
            "ipopt",
            {"x": w, "f": objective, "g": ca.vertcat(*[ca.vec(e) for e in g])},
            options,
        )
        lbx, ubx = self._variable_bounds()
        return solver, (lbx, ubx, np.concatenate(lbg), np.concatenate(ubg))

    def _variable_bounds(self) -> tuple[FloatArray, FloatArray]:
        n = self.intervals
        s_lo, s_hi = np.zeros((2, n + 1)), np.ones((2, n + 1))
        s_hi[:, 0] = 0.0
        s_lo[:, -1] = 1.0
        v_lo, v_hi = np.zeros((2, n + 1)), np.full((2, n + 1), np.inf)
        v_hi[:, [0, -1]] = 0.0
        a_lo, a_hi = np.full((2, n), -np.inf), np.full((2, n), np.inf)
        pack = [
            np.concatenate([[lo_t], *(x.ravel(order="F") for x in parts)])
            for lo_t, parts in ((1e-3, (s_lo, v_lo, a_lo)), (np.inf, (s_hi, v_hi, a_hi)))
        ]
        return pack[0], pack[1]

    def solve(self, warm_start: Motion) -> NlpSolution:
        """Solve from a feasible schedule sampled at the transcription's nodes."""
        n = self.intervals
        times = np.linspace(0.0, warm_start.duration, n + 1)
        s, v, _ = warm_start.progress(times)
        h = warm_start.duration / n
        a = np.diff(v, axis=0) / h
        x0 = np.concatenate([[warm_start.duration], s.T.ravel(order="F"), v.T.ravel(order="F"), a.T.ravel(order="F")])
        lbx, ubx, lbg, ubg = self._bounds
        started = time.perf_counter()
        result = self._solver(x0=np.clip(x0, lbx, ubx), lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
        seconds = time.perf_counter() - started
        stats = self._solver.stats()
        status = str(stats.get("return_status", "unknown"))
        success = bool(stats.get("success", False)) or status == "Solved_To_Acceptable_Level"
        x = np.asarray(result["x"]).ravel()
        curve = _curve(x, n) if success else None
        return NlpSolution(success, status, int(stats.get("iter_count", -1)), seconds, float(x[0]), curve)


def _curve(x: FloatArray, n: int) -> MonotoneCurve:
    """The chart curve of a solution: nodes and the piecewise-quadratic points between them."""
    duration = x[0]
    s = x[1 : 1 + 2 * (n + 1)].reshape(n + 1, 2)
    v = x[1 + 2 * (n + 1) : 1 + 4 * (n + 1)].reshape(n + 1, 2)
    a = x[1 + 4 * (n + 1) :].reshape(n, 2)
    h = duration / n
    tau = np.linspace(0.0, h, 4, endpoint=False)[None, :, None]
    inner = s[:-1, None, :] + v[:-1, None, :] * tau + 0.5 * a[:, None, :] * tau**2
    points = np.vstack([inner.reshape(-1, 2), s[-1:]])
    return MonotoneCurve(np.maximum.accumulate(np.clip(points, 0.0, 1.0), axis=0))


def _derivative_function(robot):
    """``s (1, m) -> (dq/ds (2, m), d2q/ds2 (2, m))`` as B-spline interpolants of the exact joint path."""
    grid = np.linspace(0.0, 1.0, DERIVATIVE_SAMPLES)
    _, dq, ddq = robot.evaluate(grid)
    splines = [
        ca.interpolant(f"{robot.arm.name}_{name}{j}", "bspline", [grid], values[:, j])
        for name, values in (("dq", dq), ("ddq", ddq))
        for j in range(2)
    ]
    s = ca.MX.sym("s", 1, 1)
    clamped = ca.fmin(ca.fmax(s, 0.0), 1.0)
    scalar = ca.Function(
        f"{robot.arm.name}_derivatives",
        [s],
        [ca.vertcat(splines[0](clamped), splines[1](clamped)), ca.vertcat(splines[2](clamped), splines[3](clamped))],
    )
    return _columnwise(scalar)


def _signed_distance_function(chart: CoordinationChart):
    """``s (2, m) -> signed chart distance (1, m)``, arguments clamped to the chart."""
    rows = np.linspace(0.0, 1.0, SD_ROWS)
    s1, distance = chart.signed_distance(rows, column_step=SD_COLUMN_STEP)
    # "smooth_linear" takes the samples as B-spline coefficients: smooth and built in milliseconds,
    # where fitting an interpolating B-spline costs most of a second.
    spline = ca.interpolant(
        "chart_sd", "bspline", [s1, rows], distance.ravel(order="F"), {"algorithm": "smooth_linear"}
    )
    point = ca.MX.sym("p", 2, 1)
    return _columnwise(ca.Function("sd", [point], [spline(ca.fmin(ca.fmax(point, 0.0), 1.0))]))


def _columnwise(scalar: ca.Function):
    """Apply a function of one column to every column of its argument (``Function.map``)."""

    def apply(points):
        return scalar.map(points.shape[1])(points)

    return apply
