"""The distribution: one import name, ``coordchart``, in a built wheel as in the editable install."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import coordchart
import pytest
from support.cells import ROOT

#: What the distribution is built from (a copy, so that no earlier build/ folder can leak into it).
SOURCES = (
    *("pyproject.toml", "README.md", "__init__.py", "__main__.py", "py.typed", "errors.py", "version.py", "lazy.py"),
    *("chart", "schedule"),
)


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    """``pip wheel .`` of a copy of the sources (no dependencies; the build backend from the test extra)."""
    source, folder = tmp_path_factory.mktemp("source"), tmp_path_factory.mktemp("wheel")
    for name in SOURCES:
        if (ROOT / name).is_dir():
            shutil.copytree(ROOT / name, source / name, ignore=shutil.ignore_patterns("__pycache__"))
        else:
            shutil.copy2(ROOT / name, source / name)
    command = [sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q", "-w", str(folder)]
    subprocess.run([*command, str(source)], check=True, capture_output=True, cwd=folder)
    (built,) = folder.glob("coordchart-*.whl")
    return built


@pytest.mark.slow
def test_the_wheel_installs_nothing_but_coordchart(wheel: Path):
    names = zipfile.ZipFile(wheel).namelist()
    tops = {name.split("/")[0] for name in names}
    assert tops == {"coordchart", f"coordchart-{coordchart.__version__}.dist-info"}, tops
    for expected in (
        "coordchart/__init__.py",
        "coordchart/__main__.py",
        "coordchart/py.typed",
        "coordchart/chart/scenario.py",
        "coordchart/chart/scenarios/swap_b.toml",
        "coordchart/chart/scenarios/cells/table4.toml",
        "coordchart/errors.py",
        "coordchart/schedule/cli/main.py",
        "coordchart/schedule/planning/nlp/time_domain.py",
    ):
        assert expected in names
    entry_points = zipfile.ZipFile(wheel).read(f"coordchart-{coordchart.__version__}.dist-info/entry_points.txt")
    assert b"coordchart = coordchart.schedule.cli:command" in entry_points


@pytest.mark.slow
def test_the_installed_wheel_runs_from_anywhere(wheel: Path, tmp_path: Path):
    site = tmp_path / "site"
    subprocess.run(
        [sys.executable, "-m", "pip", "install", "-q", "--no-deps", "--target", str(site), str(wheel)],
        check=True,
        capture_output=True,
    )
    env = {**os.environ, "PYTHONPATH": str(site)}
    script = (
        "import coordchart, coordchart.chart, coordchart.schedule; "
        "print(coordchart.__version__, coordchart.__file__, coordchart.chart.__file__, coordchart.schedule.__file__)"
    )
    shown = subprocess.run(
        [sys.executable, "-c", script], check=True, capture_output=True, text=True, cwd=tmp_path, env=env
    )
    version, *files = shown.stdout.split()
    assert version == coordchart.__version__
    assert all(Path(f).is_relative_to(site) for f in files), files
    checked = subprocess.run(
        [sys.executable, "-m", "coordchart", "check", str(site / "coordchart/chart/scenarios/swap_b.toml")],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        env=env,
    )
    assert checked.returncode == 0, checked.stderr


def test_one_import_exposes_the_api():
    from coordchart.errors import NoCoordinationError

    assert coordchart.NoCoordinationError is NoCoordinationError
    scenario = coordchart.load_scenario(coordchart.bundled_scenario_path("swap_b"))
    assert isinstance(scenario, coordchart.Scenario)
    assert coordchart.solve.__module__ == "coordchart.schedule.pipeline.solve"
    assert set(coordchart.__all__) <= set(dir(coordchart))
    with pytest.raises(AttributeError, match="no attribute 'nothing'"):
        coordchart.nothing  # noqa: B018


def test_version_on_the_command_line():
    for command in (["-m", "coordchart", "--version"], ["-m", "coordchart.schedule.cli.main", "--version"]):
        shown = subprocess.run([sys.executable, *command], capture_output=True, text=True, check=True)
        assert shown.stdout.strip() == f"coordchart {coordchart.__version__}"
    assert coordchart.__version__ != "unknown"
