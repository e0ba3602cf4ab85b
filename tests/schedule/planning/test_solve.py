"""Planning: verified schedules, baselines, NLP against exhaustive search, CLI outputs."""

from __future__ import annotations

import sys

import numpy as np
import pytest
from coordchart.chart import NoCoordinationError, PlanningError, ScenarioError, build_chart, bundled_scenario_path
from coordchart.schedule import solve, verify_trajectory
from coordchart.schedule.best_known import BEST_KNOWN
from coordchart.schedule.cli.main import main
from coordchart.schedule.pipeline.solve import FINE_INTERVALS
from coordchart.schedule.planning.search import cheapest_staircase, find_routes, smooth_curve
from coordchart.schedule.timing.arms import time_curve
from hypothesis import given, settings
from hypothesis import strategies as st
from support.cells import FEASIBLE, INDEPENDENT_CHECK, scenario, solved, variant

CHECK = INDEPENDENT_CHECK


@pytest.mark.parametrize("name", FEASIBLE)
def test_result_is_never_slower_than_a_verified_baseline(name):
    result = solved(name)
    for baseline, duration in result.baselines.items():
        if duration is not None:
            assert result.duration <= duration + 1e-12, baseline
    assert verify_trajectory(result.scenario, result.trajectory).passed


def test_corridor_needs_real_coordination():
    result = solved("corridor")
    assert result.baselines["min_delay_robot1_first"] is None and result.baselines["min_delay_robot2_first"] is None
    assert result.method in ("path-rate NLP", "search", "time-domain NLP")


def test_nlp_improves_on_the_searched_route_in_the_corridor():
    """The searched route, timed at full convergence here, is far slower: solve() no longer times it finely."""
    result = solved("corridor")
    routes = find_routes(result.scenario, result.chart, result.robot_durations)
    searched = min(time_curve(result.scenario, route.curve).duration for route in routes)
    nlp = min(c.planned_duration for c in result.candidates if c.method == "path-rate NLP")
    assert nlp < 0.9 * searched
    searched_labels = (f"search (route {route.label.removeprefix('route ')})" for route in routes)
    assert all(label in result.rejected for label in searched_labels)
    assert any(s.success for s in result.nlp)


def test_no_candidate_at_all_is_a_planning_error(monkeypatch):
    """Every baseline refused and no route found: the one-sentence PlanningError, not a crash."""
    module = sys.modules["coordchart.schedule.pipeline.solve"]
    monkeypatch.setattr(module, "BASELINES", {name: lambda *_: None for name in module.BASELINES})
    monkeypatch.setattr(module, "find_routes", lambda *_: [])
    with pytest.raises(PlanningError, match="no candidate schedule passed verification"):
        solve(scenario("corridor"))


@pytest.mark.slow
def test_time_domain_nlp_starts_from_the_route_when_the_path_rate_nlp_gives_nothing(monkeypatch):
    """No baseline verifies in the corridor; with no path-rate curve the route is timed finely and refined."""
    from coordchart.schedule.planning.nlp.common import NlpSolution
    from coordchart.schedule.planning.nlp.path_rate import PathRateNlp

    def diverged(self, warm_start, offset):
        return NlpSolution(False, "Diverging_Iterates", 1, 0.0, np.nan, None)

    monkeypatch.setattr(PathRateNlp, "solve", diverged)
    result = solve(scenario("corridor"))
    route = next(c for c in result.candidates if c.method == "search")
    assert result.method == "time-domain NLP" and result.provenance.steps[0] == route.provenance.steps[0]
    assert result.best.planned_duration < 0.9 * route.planned_duration
    assert route.name not in result.rejected  # judged too slow to time at first, then timed and accepted


def test_nlp_curve_stays_off_the_exhaustively_sampled_chart():
    """The NLP's curve against brute-force geometry on a fine grid of its own points."""
    result = solved("corridor")
    nlp = next(c for c in result.candidates if c.method == "path-rate NLP")
    curve = nlp.motion.curve
    s = curve.evaluate(np.linspace(0.0, 1.0, 20001))[0]
    assert result.scenario.slack(s[:, 0], s[:, 1]).min() > 0.0
    assert np.all(np.diff(s, axis=0) >= -1e-12)


def test_time_domain_nlp_refines_its_warm_start_in_the_corridor():
    """A time law per arm beats the path-rate NLP schedule it starts from, within 0.2 % of the best known
    corridor schedule (BEST_KNOWN.md, itself a time-domain NLP on a finer mesh)."""
    result = solved("corridor")
    refined = [c for c in result.candidates if c.method == "time-domain NLP"]
    assert refined, f"no time-domain schedule verified: {result.rejected}"
    steps = refined[0].provenance.steps
    first_refinement = next(k for k, step in enumerate(steps) if step.method == "time-domain NLP")
    start = next(c for c in result.candidates if c.provenance.steps == steps[:first_refinement])
    assert min(c.duration for c in refined) < start.duration
    assert result.best.planned_duration <= 1.002 * BEST_KNOWN["corridor"][0]
    assert result.duration >= result.chart_lower_bound
    assert [s.formulation for s in result.nlp].count("time-domain") >= 2


@pytest.mark.slow
def test_the_most_effort_brings_the_corridor_within_one_step_of_the_best_known_schedule():
    """effort="max" refines the default's schedule on a finer mesh (its steps say so), within 0.05 % of the best
    known plan and one 1 ms step of its export; the default plans 1.2467 s."""
    default, most = solved("corridor"), solved("corridor", effort="max")
    assert most.best.planned_duration <= 1.0005 * BEST_KNOWN["corridor"][0]
    assert most.duration <= BEST_KNOWN["corridor"][0] + most.dt
    assert most.best.planned_duration < default.best.planned_duration
    assert ("intervals", FINE_INTERVALS) in most.best.provenance.steps[-1].parameters
    assert most.duration >= most.chart_lower_bound


def test_an_unknown_effort_is_refused():
    with pytest.raises(ValueError, match="effort must be"):
        solve(scenario("transit_a"), effort="most")


@pytest.mark.slow
def test_a_time_law_per_arm_lets_the_other_arm_move_through_a_sharp_corner():
    """transit_a with a sharp corner on robot 1's path (at s1 = 0.4987), both NLPs started from minimum delay.

    The path-rate NLP's curve passes the corner while robot 2 moves, so its one time law stops both arms
    there: 1.418 s. The time-domain NLP pins robot 1 at rest at the corner on a knot of its own while
    robot 2 keeps moving: 1.249 s (12 % faster; measured). Minimum delay, 1.238 s, stays fastest here:
    the NLPs' discretization costs them about 1 %.
    """
    cornered = variant(
        "transit_a", robot1__path={"type": "polyline", "points": [[41.14, 20.66], [10.0, 40.0], [-24.36, 26.69]]}
    )
    result = solve(cornered, nlp="always")
    (corner,) = cornered.robots[0].corners
    per_arm = min((c for c in result.candidates if c.method == "time-domain NLP"), key=lambda c: c.duration)
    shared = min((c for c in result.candidates if c.method == "path-rate NLP"), key=lambda c: c.duration)
    assert per_arm.duration < 0.95 * shared.duration
    times = np.linspace(0.0, per_arm.motion.duration, 20001)
    s, sd, _ = per_arm.motion.progress(times)
    at_corner = np.argmin(np.abs(s[:, 0] - corner))
    assert sd[at_corner, 0] < 1e-3 and sd[at_corner, 1] > 0.1, (sd[at_corner], s[at_corner])


@pytest.mark.slow
@pytest.mark.parametrize("name", ["corridor", "swap_a"])
def test_time_domain_derivatives_are_casadis_ad_of_its_rows(name):
    """The assembled Jacobian and Lagrangian Hessian (``SiteRows``) against CasADi's AD of the NLP's
    own rows, at the warm start of a verified schedule moved off it at random, random multipliers."""
    import casadi as ca
    from coordchart.schedule.planning.nlp.time_domain import TimeDomainNlp

    result = solved(name)
    nlp = TimeDomainNlp.of_scenario(result.scenario, result.chart)
    core, _, _, shares = nlp._start(result.best.motion)
    rng = np.random.default_rng(7)
    x = np.concatenate([core, np.zeros(3 * nlp.intervals)])
    x += 1e-3 * rng.standard_normal(x.size) * np.maximum(np.abs(x), 1e-2)
    solver = nlp._solver
    X, P = ca.MX.sym("x", x.size), ca.MX.sym("p", shares.size)
    f, g = solver.oracle()(X, P)[:2]
    jacobian = np.asarray(ca.densify(ca.Function("ad", [X, P], [ca.jacobian(g, X)])(x, shares)))
    assembled = np.asarray(ca.densify(solver.get_function("nlp_jac_g")(x, shares)[1]))
    assert np.allclose(assembled, jacobian, rtol=1e-9, atol=1e-9 * np.abs(jacobian).max())
    lam_f, lam_g = ca.MX.sym("lam_f"), ca.MX.sym("lam_g", g.shape[0])
    ad = ca.Function("ad", [X, P, lam_f, lam_g], [ca.hessian(lam_f * f + ca.dot(lam_g, g), X)[0]])
    # The objective's own (tiny) curvature alone, then with the rows'.
    for weights in (np.zeros(g.shape[0]), rng.standard_normal(g.shape[0])):
        hessian = np.triu(np.asarray(ca.densify(ad(x, shares, 0.7, weights))))
        assembled = np.asarray(ca.densify(solver.get_function("nlp_hess_l")(x, shares, 0.7, weights)))
        assert np.abs(hessian).max() > 0.0
        assert np.allclose(assembled, hessian, rtol=1e-8, atol=1e-9 * np.abs(hessian).max())


#: Largest error of the NLP's linear derivative tables, share of the largest value.
TABLE_ERROR = 5e-3


@pytest.mark.parametrize("name", ["corridor", "swap_c"])
def test_time_domain_limit_rows_are_the_joint_kinematics(name):
    """The time-domain NLP's limit rows against the exact joint path (``JointPath.evaluate``) on a law written
    by hand: both arms at ``s = tau^2``, so ``ds/dtau = 2 tau`` and ``d2s/dtau2 = 2`` at every check point,
    and each row plus ``T`` (or ``T^2``) is a joint's speed (or acceleration) over its limit, to the error of
    the NLP's derivative tables (linear between exact samples: under 0.5 % of the largest value where the path
    bends fastest)."""
    from coordchart.schedule.planning.nlp.time_domain import _TD_ARM_ROWS, CHECK_SHARES, TimeDomainNlp

    result = solved(name)
    nlp = TimeDomainNlp.of_scenario(result.scenario, result.chart)
    n, total = nlp.intervals, 1.3
    shares = np.random.default_rng(3).uniform(0.5, 1.5, n)
    shares /= shares.sum()
    knots = np.concatenate([[0.0], np.cumsum(shares)])
    core = np.concatenate([[total], knots**2, knots**2, 2 * knots, 2 * knots, np.full(4 * n, 2.0)])
    rows = np.asarray(nlp._violations(core, shares)).reshape(nlp.site_rows, len(CHECK_SHARES), n)
    for i, robot in enumerate(result.scenario.robots):
        arm = robot.arm
        for k, share in enumerate(CHECK_SHARES):
            tau = knots[:-1] + share * shares
            _, dq, ddq = robot.evaluate(tau**2)
            speed = dq * (2 * tau)[:, None] / np.asarray(arm.velocity_limit)
            accel = (ddq * (2 * tau)[:, None] ** 2 + 2 * dq) / np.asarray(arm.acceleration_limit)
            block = rows[_TD_ARM_ROWS * i : _TD_ARM_ROWS * (i + 1), k].T  # accel +, accel -, speed +, speed -
            scale = np.abs(accel).max()
            assert np.allclose(block[:, 0:2] + total**2, accel, atol=TABLE_ERROR * scale)
            assert np.allclose(block[:, 2:4] + total**2, -accel, atol=TABLE_ERROR * scale)
            assert np.allclose(block[:, 4:6] + total, speed, atol=TABLE_ERROR * np.abs(speed).max())
            assert np.allclose(block[:, 6:8] + total, -speed, atol=TABLE_ERROR * np.abs(speed).max())


def test_time_domain_curve_stays_off_the_exhaustively_sampled_chart():
    """The time-domain NLP's timed curve against brute-force geometry on 20,001 of its own points."""
    result = solved("corridor")
    refined = next(c for c in result.candidates if c.method == "time-domain NLP")
    s = refined.motion.curve.evaluate(np.linspace(0.0, 1.0, 20001))[0]
    assert result.scenario.slack(s[:, 0], s[:, 1]).min() > 0.0
    assert np.all(np.diff(s, axis=0) >= 0.0)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["transit_a", "swap_b", "corridor"])
def test_nlp_beats_the_exhaustive_grid_search_on_a_finer_chart(name):
    """Exhaustive DP over a 400 x 400 raster of an independently built 401-column chart, timed by the same
    TOPPRA, against the NLP's exported schedule: the optimizer must do at least as well."""
    result = solved(name, nlp="always")
    fine = build_chart(scenario(name), columns=401)
    free = ~fine.occupancy(cells1=400, cells2=400)
    staircase = cheapest_staircase(free, result.robot_durations)
    assert staircase is not None
    curve = smooth_curve(scenario(name), free, staircase[0])
    assert curve is not None
    exhaustive = time_curve(scenario(name), curve).duration
    nlp = [c.duration for c in result.candidates if c.method in ("path-rate NLP", "time-domain NLP")]
    assert nlp, f"the NLP produced no verified schedule: {result.rejected}"
    assert min(nlp) <= exhaustive


def test_free_diagonal_is_within_half_a_percent_of_the_lower_bound():
    far = variant(
        "transit_a",
        robot2__base=[157.9, -2.7],
        robot2__path={"type": "line", "start": [168.94, 21.29], "end": [121.6, 27.02]},
    )
    result = solve(far)
    assert result.chart.is_free()
    assert result.duration <= 1.005 * result.arms_alone_bound


def test_deadlock_raises_and_cli_exits_3_without_files(tmp_path, capsys):
    with pytest.raises(NoCoordinationError, match="no monotone collision-free coordination exists"):
        solve(scenario("deadlock"))
    out = tmp_path / "out"
    assert main(["solve", str(bundled_scenario_path("deadlock")), "--out", str(out)]) == 3
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "enclosed" in err
    assert not (out / "trajectory.csv").exists() and not (out / "summary.json").exists()


@pytest.mark.slow
def test_a_failed_run_keeps_the_earlier_files(tmp_path):
    assert main(["solve", str(bundled_scenario_path("transit_b")), "--out", str(tmp_path), "--no-figures"]) == 0
    before = (tmp_path / "trajectory.csv").read_bytes()
    assert main(["solve", str(bundled_scenario_path("deadlock")), "--out", str(tmp_path), "--no-figures"]) == 3
    assert (tmp_path / "trajectory.csv").read_bytes() == before
    assert not list(tmp_path.glob(".*tmp*"))


def test_dt_sets_the_sample_step_and_the_last_row_is_the_duration():
    result = solve(scenario("transit_b"), dt=0.004)
    t = result.trajectory.t
    assert np.allclose(np.diff(t), 0.004) and t[-1] == result.duration


@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(0.0, 2.0), min_size=4, max_size=20))
def test_quadratic_curve_is_monotone_consistent_and_finds_its_crossings(raw_slopes):
    from coordchart.schedule.model.curves import QuadraticCurve

    sigma = np.linspace(0.0, 1.0, len(raw_slopes))
    slopes = np.column_stack([raw_slopes, 2.0 - np.asarray(raw_slopes)])
    h = np.diff(sigma)[:, None]
    points = np.vstack([np.zeros((1, 2)), np.cumsum((slopes[:-1] + slopes[1:]) * h / 2, axis=0)])
    if np.any(points[-1] <= 1e-3):
        return
    curve = QuadraticCurve(sigma, points / points[-1], slopes / points[-1])
    s, ds, _ = curve.evaluate(np.linspace(0.0, 1.0, 2001))
    assert np.all(np.diff(s, axis=0) >= -1e-12) and np.all(ds >= -1e-12)
    assert np.allclose(curve.evaluate(sigma)[0], curve.points)
    for level in (0.25, 0.5, 0.75):
        crossing = curve.crossings(0, np.array([level]))
        assert crossing.size == 1
        assert curve.evaluate(crossing)[0][0, 0] == pytest.approx(level, abs=1e-9)


def test_chart_screen_agrees_with_its_columns():
    chart = solved("transit_a").chart
    s2 = np.linspace(0.0, 1.0, 301)
    for k in (0, 50, 100, 200):
        assert np.array_equal(chart.collides(np.full_like(s2, chart.s1[k]), s2), chart.blocked(k, s2))


@pytest.mark.slow
def test_animation_writes_a_gif(tmp_path):
    from coordchart.schedule.report.animation import animate

    path = animate(solved("transit_b"), tmp_path / "a.gif", frames=4)
    assert path.read_bytes()[:6] in (b"GIF87a", b"GIF89a")
    assert not list(tmp_path.glob(".*tmp*"))


@pytest.mark.slow
def test_the_gif_plays_in_real_time_and_only_the_arms_move(tmp_path):
    from coordchart.schedule.report.animation import FPS, animate, frame_count
    from PIL import Image, ImageChops

    result = solved("transit_b")
    with Image.open(animate(result, tmp_path / "a.gif")) as gif:
        frames = []
        for k in range(gif.n_frames):
            gif.seek(k)
            frames.append((gif.convert("RGB"), gif.info["duration"]))
    assert len(frames) == frame_count(result) == round(result.duration * FPS) + 1
    assert sum(d for _, d in frames[:-1]) / 1000 == pytest.approx(result.duration, abs=1.0 / FPS)
    first, last = (frame.crop((0, 0, frame.width // 2, frame.height)) for frame, _ in (frames[0], frames[-1]))
    assert ImageChops.difference(first, last).getbbox() is not None  # the arms moved
    # The chart and paths are drawn once; what a frame adds, the next one removes: nothing piles up.
    from coordchart.schedule.report.animation import _draw_moving, _draw_still
    from matplotlib.figure import Figure

    axes = Figure().subplots(1, 2)
    _draw_still(result, axes)
    still = [(len(ax.lines), len(ax.patches)) for ax in axes]
    for share in (0.0, 0.5, 1.0):
        moving = _draw_moving(result, axes, share)
        assert moving
        for artist in moving:
            artist.remove()
    assert [(len(ax.lines), len(ax.patches)) for ax in axes] == still


@pytest.mark.slow
def test_unwritable_output_is_one_sentence_and_exit_2(tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    assert main(["solve", str(bundled_scenario_path("transit_b")), "--out", str(blocker), "--no-figures"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "cannot write the outputs" in err and "Traceback" not in err


def test_arms_with_l1_shorter_than_l2_are_planned():
    sc = variant(
        "transit_a",
        robot1__links=[25.0, 37.0],
        robot2__links=[25.0, 37.0],
        robot2__base=[70.0, -2.7],
        robot2__path={"type": "line", "start": [75.0, 30.0], "end": [25.0, 30.0]},
    )
    result = solve(sc)
    assert result.verification.passed and result.duration >= result.arms_alone_bound


def test_chart_bound_tightens_the_swap_cells():
    result = solved("swap_a")
    assert result.chart_lower_bound > 1.2 * result.arms_alone_bound
    assert result.duration <= 1.02 * result.chart_lower_bound


def test_auto_skips_the_nlp_only_when_nothing_is_left_to_gain():
    skipped = solved("transit_b")
    assert not skipped.nlp and skipped.duration <= 1.02 * skipped.chart_lower_bound
    assert solved("corridor").nlp


def test_result_plot_helpers_return_their_axes():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    result = solved("transit_b")
    axes = result.plot()
    assert axes.shape == (3, 3)
    assert len(axes[0, 0].lines) >= 1 + len(result.candidates)  # one curve per verified schedule, at least
    # What the README promises: a (3, 2) grid, rows position / velocity / acceleration, a column per robot.
    joints = result.plot_joints()
    assert joints.shape == (3, 2)
    assert [ax.get_title() for ax in joints[:, 1]] == [f"robot 2 {n}" for n in ("position", "velocity", "acceleration")]
    plt.close("all")


@pytest.mark.slow
def test_solve_without_a_scenario_uses_the_built_in_default(tmp_path, capsys):
    """What `make demo` runs."""
    assert main(["solve", "--out", str(tmp_path), "--no-figures"]) == 0
    out = capsys.readouterr().out
    assert "built-in default scenario transit_a" in out and "wrote" in out
    assert (tmp_path / "trajectory.csv").exists() and (tmp_path / "summary.json").exists()


def test_a_sample_step_out_of_range_is_named_as_python_spells_it():
    with pytest.raises(ScenarioError, match=r"^dt must be between 0.0001 and 0.05 s, got 1.0"):
        solve(scenario("transit_b"), dt=1.0)
