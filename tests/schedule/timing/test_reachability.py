"""TOPP-RA passes: the closed-form stage solutions against toppra's own LP solver and against step-by-step runs."""

from __future__ import annotations

import numpy as np
import pytest
import toppra
import toppra.algorithm as ta
import toppra.constraint as constraint
from coordchart.schedule.timing.laws import piece_grid
from coordchart.schedule.timing.passes import (
    _affine_scan,
    _controllable_upper,
    _forward_pass,
    _inner_rows,
    _recursion,
    _recursion_by_steps,
    _segment_samples,
    _StageRows,
)
from hypothesis import given, settings
from hypothesis import strategies as st
from support.cells import scenario


class _Rows(constraint.LinearConstraint):
    """The same rows, ``lower <= a u + b x <= upper`` and ``x <= x_max``, in toppra's canonical form."""

    def __init__(self, rows) -> None:
        super().__init__()
        self.rows = rows

    def compute_constraint_params(self, path, gridpoints, *args, **kwargs):
        rows, count = self.rows, self.rows.a.shape[1]
        selector = np.broadcast_to(np.vstack([np.eye(count), -np.eye(count)]), (len(gridpoints), 2 * count, count))
        limits = np.hstack([rows.upper, -rows.lower])
        xbound = np.column_stack([np.zeros(len(gridpoints)), rows.x_max])
        return rows.a, rows.b, np.zeros_like(rows.a), selector, limits, None, xbound


class _Interval(toppra.interpolator.AbstractGeometricPath):
    def __init__(self, grid):
        self.grid = grid

    def __call__(self, path_positions, order=0):  # pragma: no cover - the rows are precomputed
        raise NotImplementedError

    @property
    def dof(self):
        return 1

    @property
    def path_interval(self):
        return np.array([self.grid[0], self.grid[-1]])


@pytest.mark.parametrize(("name", "arm", "hi"), [("swap_c", 0, None), ("swap_b", 1, 1.0), ("corridor", 0, 1.0)])
def test_controllable_sets_match_toppras_seidel_solver(name, arm, hi):
    robot = scenario(name).robots[arm]
    end = robot.corners[0] if hi is None else hi
    grid = piece_grid(0.0, end, 400, robot.path.joints)
    dq, ddq = _segment_samples(robot.evaluate, grid, interior=1)
    rows = _inner_rows(grid, dq, ddq, np.asarray(robot.arm.velocity_limit), np.asarray(robot.arm.acceleration_limit))
    reference = ta.TOPPRA([_Rows(rows)], _Interval(grid), gridpoints=grid, solver_wrapper="seidel")
    expected = reference.compute_controllable_sets(0.0, 0.0)[:, 1]
    stage = _StageRows.of(rows)
    ours = _controllable_upper(stage)
    assert np.allclose(ours, expected, rtol=1e-9, atol=1e-12)
    # The scan, guessed from a perturbed copy, lands on the step-by-step answer.
    assert np.allclose(_controllable_upper(stage, ours * 1.01), ours, rtol=1e-10, atol=1e-14)
    x = _forward_pass(stage, ours)
    assert np.allclose(_forward_pass(stage, ours, x * 0.99), x, rtol=1e-10, atol=1e-14)
    assert np.all(x <= ours + 1e-12) and x[0] == 0.0 and x[-1] == 0.0


@settings(max_examples=60, deadline=None)
@given(
    st.lists(st.floats(-1.5, 1.5), min_size=1, max_size=40),
    st.lists(st.floats(-2.0, 2.0), min_size=40, max_size=40),
    st.floats(-3.0, 3.0),
)
def test_affine_scan_equals_the_recursion_step_by_step(slopes, offsets, start):
    a = np.array(slopes)
    a[np.abs(a) < 0.05] = 0.0  # some restarts
    b = np.array(offsets[: len(a)])
    expected = [start]
    for slope, offset in zip(a, b, strict=True):
        expected.append(slope * expected[-1] + offset)
    assert np.allclose(_affine_scan(a, b, start), expected, rtol=1e-9, atol=1e-9)


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**31 - 1))
def test_guessed_recursion_equals_the_recursion_step_by_step(seed):
    rng = np.random.default_rng(seed)
    count, rows = 300, 3
    slope = rng.uniform(0.95, 1.05, (count, rows))
    offset = rng.uniform(0.0, 0.02, (count, rows))
    cap = rng.uniform(0.5, 3.0, count)
    exact = _recursion_by_steps(slope, offset, cap, 0.0)
    guess = exact * rng.uniform(0.9, 1.1, count + 1)
    assert np.allclose(_recursion(slope, offset, cap, guess), exact, rtol=1e-10, atol=1e-13)
