"""``python -m coordchart.schedule.study.bench`` (``make bench-study``): a study's throughput, overhead, projection.

Solves a side x side grid of robot 2's base on ``transit_a`` (100 cases by
default) bare, one ``solve()`` after another in this process, then with
:func:`coordchart.schedule.study.runner.run_study` on 1, 2 and 4 local worker processes (a fresh
output folder each time, so nothing is read back). Prints the cases per
second, the overhead per case against the bare loop, and the projected time
of 10,000 cases on a 64-core Dask cluster with its arithmetic. Speed is
measured here, never asserted in tests.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time

from ...chart.scenario import bundled_scenario_path, parse_scenario
from .runner import run_study, solve_case
from .spec import Study, parse_study

WORKERS = (1, 2, 4)
CLUSTER_CORES = 64
CLUSTER_CASES = 10_000


def bench_study(side: int) -> Study:
    """A side x side grid of robot 2's base around its place in ``transit_a`` (cm)."""
    grid = {"x": {"from": 52.0, "to": 64.0, "steps": side}, "y": {"from": -6.0, "to": 0.0, "steps": side}}
    vary = {"robot2.base": grid}
    return parse_study({"scenario": "transit_a.toml", "vary": vary}, bundled_scenario_path("transit_a").parent)


def bare_seconds(study: Study) -> tuple[float, dict[str, int]]:
    """Wall time of solving every case in this process, one after another, s; and the status counts."""
    from ..pipeline.solve import solve

    counts: dict[str, int] = {}
    started = time.perf_counter()
    for case in study.cases():
        try:
            solve(parse_scenario(case.data), **study.solve_options)
            status = "ok"
        except Exception as exc:  # the bare loop only needs the time; solve_case names the statuses
            status = type(exc).__name__
        counts[status] = counts.get(status, 0) + 1
    return time.perf_counter() - started, counts


def study_seconds(study: Study, workers: int) -> tuple[float, float]:
    """Wall time of :func:`run_study` on ``workers`` local processes into a fresh folder, s; and the
    total of its cases' ``solve_seconds`` (the time inside ``solve()`` on the workers), s."""
    with tempfile.TemporaryDirectory() as out:
        started = time.perf_counter()
        result = run_study(study, out=out, workers=workers, figures=False)
        return time.perf_counter() - started, sum(result.column("solve_seconds"))


def main(argv: list[str] | None = None) -> None:
    """Print the study benchmark."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--side", type=int, default=10, help="grid side: side**2 cases (default 10: 100 cases)")
    args = parser.parse_args(argv)
    study = bench_study(args.side)
    n = len(study)
    solve_case(study.cases()[0].data, study.solve_options)  # imports and caches outside the timings
    bare, counts = bare_seconds(study)
    print(f"{n}-case study (transit_a, robot2.base grid) on {os.cpu_count()} CPUs; statuses {counts}")
    print(f"bare solve() loop: {bare:.1f} s, {n / bare:.2f} cases/s, {bare / n:.3f} s per case")
    walls, inside = {}, {}
    for workers in WORKERS:
        walls[workers], inside[workers] = study_seconds(study, workers)
        print(
            f"run_study, {workers} local worker(s): {walls[workers]:.1f} s, {n / walls[workers]:.2f} cases/s, "
            f"speed-up {walls[1] / walls[workers]:.2f} over 1 worker",
            flush=True,
        )
    overhead = (walls[1] - bare) / n
    within = (walls[1] - inside[1]) / n
    print(
        f"overhead per case, 1 worker: {1000 * overhead:+.1f} ms against the bare loop; {1000 * within:+.1f} ms "
        "against the solve time inside the same run (pool start-up, pickling, one case file and the table, "
        "spread over the cases; the second is immune to load that changes between the runs)"
    )
    _projection(bare / n, max(within, 0.0), walls[1] / walls[2])


def _projection(per_case: float, overhead: float, speedup2: float) -> None:
    """Print the 10,000-case, 64-core projection: with no loss to parallelism, and with the loss measured here."""
    per_task = per_case + overhead
    for efficiency, why in (
        (1.0, "independent single-process solves, one per core"),
        (min(1.0, speedup2 / 2), "the 2-worker speed-up here / 2"),
    ):
        seconds = CLUSTER_CASES * per_task / (CLUSTER_CORES * efficiency)
        print(
            f"projected {CLUSTER_CASES} cases on a {CLUSTER_CORES}-core Dask cluster: {CLUSTER_CASES} x "
            f"({per_case:.3f} s solve + {overhead:.3f} s overhead) / ({CLUSTER_CORES} cores x {efficiency:.2f} "
            f"efficiency: {why}) = {seconds:.0f} s = {seconds / 60:.1f} min"
        )
    print("assuming cores as fast as these; Dask adds about 1 ms of scheduling per task, inside the overhead's noise")


if __name__ == "__main__":
    main()
