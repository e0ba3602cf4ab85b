"""Time laws of piecewise-constant acceleration, the form TOPPRA's solution takes.

A :class:`TimeLaw` moves a scalar path parameter ``x`` (an arm's ``s`` or the
combined path's ``sigma``) through knots ``(t_i, x_i, v_i)``; between knots the
acceleration is constant, so ``x_{i+1} = x_i + (v_i + v_{i+1}) (t_{i+1} - t_i) / 2``.
Before the first knot and after the last the parameter holds still.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from ...chart.types import FloatArray
from ...errors import PlanningError


class ArmLaw(Protocol):
    """One arm's progress ``s(t)`` from rest at 0 to rest at 1, as the baselines and
    :class:`~coordchart.schedule.model.motion.IndependentMotion` use it (a :class:`TimeLaw`, or a jerk-limited law)."""

    @property
    def t(self) -> FloatArray:
        """Knot times, s."""
        ...

    @property
    def start(self) -> float:
        """When the arm sets off, s."""
        ...

    @property
    def end(self) -> float:
        """When it rests at s = 1, s."""
        ...

    @property
    def duration(self) -> float:
        """``end - start``, s."""
        ...

    def evaluate(self, times: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """``s``, ``ds/dt``, ``d2s/dt2`` at ``times`` (shape (m,)), each shape (m,)."""
        ...

    def time_at(self, x: float) -> float:
        """First time ``s`` reaches ``x``, s."""
        ...

    def times_at(self, xs: FloatArray) -> FloatArray:
        """First time ``s`` reaches each of ``xs`` (shape (m,)), s."""
        ...

    def delayed(self, delay: float) -> ArmLaw:
        """The same motion ``delay`` s later."""
        ...

    def scaled(self, factor: float) -> ArmLaw:
        """Slowed uniformly by ``factor`` about t = 0."""
        ...


@dataclass(frozen=True)
class TimeLaw:
    """Knots of a piecewise-constant-acceleration motion.

    Parameters
    ----------
    t : ndarray, shape (n,)
        Knot times, s, non-decreasing.
    x : ndarray, shape (n,)
        Parameter at the knots.
    v : ndarray, shape (n,)
        Parameter rate at the knots, 1/s, >= 0.
    """

    t: FloatArray
    x: FloatArray
    v: FloatArray

    @classmethod
    def from_grid(cls, grid: FloatArray, rate: FloatArray, start_time: float = 0.0) -> TimeLaw:
        """The constant-acceleration law through ``(grid_i, rate_i)`` (TOPPRA's ``ss``, ``sd``).

        Raises
        ------
        PlanningError
            If the rate vanishes at two neighbouring grid points (the motion stalls).
        """
        grid = np.asarray(grid, dtype=float)
        rate = np.maximum(np.asarray(rate, dtype=float), 0.0)
        mean = rate[:-1] + rate[1:]
        if np.any(mean <= 0.0):
            k = int(np.argmin(mean))
            raise PlanningError(f"the time law stalls between path positions {grid[k]:.6g} and {grid[k + 1]:.6g}")
        dt = 2.0 * np.diff(grid) / mean
        return cls(start_time + np.concatenate([[0.0], np.cumsum(dt)]), grid, rate)

    @classmethod
    def hold(cls, x: float, start: float, end: float) -> TimeLaw:
        """Resting at ``x`` from ``start`` to ``end``."""
        return cls(np.array([start, end]), np.array([x, x]), np.zeros(2))

    @property
    def start(self) -> float:
        """Time of the first knot, s."""
        return float(self.t[0])

    @property
    def end(self) -> float:
        """Time of the last knot, s."""
        return float(self.t[-1])

    @property
    def duration(self) -> float:
        """``end - start``, s."""
        return self.end - self.start

    def delayed(self, delay: float) -> TimeLaw:
        """The same motion ``delay`` seconds later."""
        return TimeLaw(self.t + delay, self.x, self.v)

    def scaled(self, factor: float) -> TimeLaw:
        """The motion slowed uniformly about t = 0 by ``factor`` >= 1 (rates / factor, accelerations / factor**2)."""
        return TimeLaw(self.t * factor, self.x, self.v / factor)

    def then(self, other: TimeLaw) -> TimeLaw:
        """This motion followed by ``other`` started at this one's end (both at rest there)."""
        shifted = other.delayed(self.end - other.start)
        return TimeLaw(
            np.concatenate([self.t, shifted.t[1:]]),
            np.concatenate([self.x, shifted.x[1:]]),
            np.concatenate([self.v, shifted.v[1:]]),
        )

    def evaluate(self, times: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Parameter, rate and acceleration at ``times`` (shape (m,)), each shape (m,)."""
        times = np.asarray(times, dtype=float)
        dt = np.diff(self.t)
        accel = np.divide(np.diff(self.v), dt, out=np.zeros_like(dt), where=dt > 0.0)
        k = np.clip(np.searchsorted(self.t, times, side="right") - 1, 0, len(dt) - 1)
        tau = np.clip(times - self.t[k], 0.0, dt[k])
        x = self.x[k] + self.v[k] * tau + 0.5 * accel[k] * tau**2
        v = self.v[k] + accel[k] * tau
        a = accel[k].copy()
        # The ends are set exactly, so a law that starts and ends at rest gives exact zeros there.
        before, after = times <= self.t[0], times >= self.t[-1]
        x = np.where(before, self.x[0], np.where(after, self.x[-1], x))
        v = np.where(before, self.v[0], np.where(after, self.v[-1], v))
        return x, v, np.where(before | after, 0.0, a)

    def time_at(self, x: float) -> float:
        """First time the parameter reaches ``x`` (clipped to the law's range), s (:meth:`times_at` of one)."""
        return float(self.times_at(np.array([x], dtype=float))[0])

    def times_at(self, xs: FloatArray) -> FloatArray:
        """First time the parameter reaches each of ``xs`` (shape (m,), clipped to the law's range), s."""
        xs = np.asarray(xs, dtype=float)
        k = np.clip(np.searchsorted(self.x, xs, side="left") - 1, 0, len(self.t) - 2)
        dt = self.t[k + 1] - self.t[k]
        with np.errstate(divide="ignore", invalid="ignore"):
            accel = np.where(dt > 0.0, (self.v[k + 1] - self.v[k]) / dt, 0.0)
            dx = xs - self.x[k]
            # tau solves dx = v tau + a tau^2 / 2; this form has no cancellation as a -> 0.
            root = np.sqrt(np.maximum(self.v[k] ** 2 + 2.0 * accel * dx, 0.0))
            denominator = self.v[k] + root
            tau = np.where(denominator > 0.0, 2.0 * dx / denominator, 0.0)
        times = self.t[k] + np.clip(tau, 0.0, dt)
        arrival = self.t[int(np.argmax(self.x >= self.x[-1]))]
        return np.where(xs <= self.x[0], self.start, np.where(xs >= self.x[-1], arrival, times))
