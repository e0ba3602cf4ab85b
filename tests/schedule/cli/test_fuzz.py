"""A fuzzer of whole runs: random cells, odd values and sample steps through the command line.

Every outcome must be one of: exit 0 with outputs that pass the independent
check; exit 2 or 3 with one sentence and no files; exit 1 only when writing
fails. The default budget is small; ``COORDCHART_FUZZ_EXAMPLES=500`` runs a
long campaign.
"""

from __future__ import annotations

import os
import subprocess
import sys
import tomllib

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from support.cells import INDEPENDENT_CHECK, toml_text

CHECK = INDEPENDENT_CHECK
EXAMPLES = int(os.environ.get("COORDCHART_FUZZ_EXAMPLES", "12"))

# Points where the bundled arms' workspaces overlap, so that many cells are reachable and get planned.
point = st.tuples(st.floats(-15.0, 75.0), st.floats(15.0, 48.0)).map(list)
odd = st.sampled_from([0.0, -1.0, 1e-9, 1e12, float("inf"), float("nan"), 10**400, "x", [], True])


@st.composite
def path_tables(draw) -> dict:
    kind = draw(st.sampled_from(["line", "arc", "polyline"]))
    if kind == "line":
        return {"type": "line", "start": draw(point), "end": draw(point)}
    if kind == "arc":
        return {"type": "arc", "start": draw(point), "via": draw(point), "end": draw(point)}
    points = draw(st.lists(point, min_size=2, max_size=5))
    return {"type": "polyline", "points": points, "blend": draw(st.sampled_from([0.0, 0.5, 2.0]))}


@st.composite
def robots(draw, base: list) -> dict:
    return {
        "base": base,
        "links": [draw(st.floats(34.0, 40.0)), draw(st.floats(22.0, 28.0))],
        "radius": draw(st.sampled_from([0.0, 1.0, 2.5])),
        "elbow": draw(st.sampled_from([-1, 1])),
        "velocity_limit": [draw(st.floats(0.5, 5.0)), draw(st.floats(0.5, 5.0))],
        "acceleration_limit": [draw(st.floats(2.0, 25.0)), draw(st.floats(2.0, 25.0))],
        "path": draw(path_tables()),
    }


@st.composite
def scenarios(draw) -> dict:
    data = {
        "schedule": {"clearance": draw(st.sampled_from([0.0, 0.5, 1.0]))},
        "robot1": draw(robots([0.0, 0.0])),
        "robot2": draw(robots([draw(st.floats(50.0, 70.0)), draw(st.floats(-5.0, 5.0))])),
    }
    if draw(st.integers(0, 5)) == 0:  # now and then the tips touch at rest: at the start or at the goal
        end = draw(st.sampled_from([0, -1]))
        _set_end(data["robot2"]["path"], end, _path_end(data["robot1"]["path"], end))
    if draw(st.integers(0, 3)) == 0:  # now and then one odd value somewhere
        robot = draw(st.sampled_from(["robot1", "robot2"]))
        key = draw(st.sampled_from(["radius", "heading", "velocity_limit", "links"]))
        data[robot][key] = draw(odd)
    return data


def _path_end(path: dict, end: int) -> list:
    """The first (``end`` 0) or last (-1) point of a path table."""
    return path["points"][end] if "points" in path else path["start" if end == 0 else "end"]


def _set_end(path: dict, end: int, point: list) -> None:
    if "points" in path:
        path["points"][end] = point
    else:
        path["start" if end == 0 else "end"] = point


@pytest.mark.slow
@settings(max_examples=EXAMPLES, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(scenarios(), st.sampled_from(["0.001", "0.004", "0.02", "0.05"]))
def test_every_run_ends_in_an_outcome_the_contract_allows(tmp_path_factory, data, dt):
    folder = tmp_path_factory.mktemp("fuzz")
    scenario = folder / "cell.toml"
    scenario.write_text(toml_text(data))
    tomllib.loads(scenario.read_text())  # the fuzzer itself writes valid TOML
    out = folder / "out"
    result = subprocess.run(
        [
            sys.executable,
            "-c",
            "import sys; from coordchart.schedule.cli.main import main; sys.exit(main(sys.argv[1:]))",
            "solve",
            str(scenario),
            "--out",
            str(out),
            "--dt",
            dt,
            "--no-figures",
        ],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert "Traceback" not in result.stderr, result.stderr
    if result.returncode == 0:
        audit = subprocess.run([sys.executable, str(CHECK), str(scenario), str(out)], capture_output=True, text=True)
        assert audit.returncode == 0, audit.stdout
    else:
        assert result.returncode in (2, 3), result.stderr
        assert result.stderr.count("\n") == 1
        assert not out.exists() or not any(out.iterdir())


def test_the_fuzzer_writes_the_bundled_format():
    """Its TOML writer round-trips a bundled-like cell exactly."""
    data = {
        "schedule": {"clearance": 0.5},
        "robot1": {"base": [0.0, 0.0], "path": {"type": "line", "start": [1.0, 2.0], "end": [3.0, 4.0]}},
    }
    assert tomllib.loads(toml_text(data)) == data
