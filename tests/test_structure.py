"""The package's shape: no import cycles, short modules, every subpackage shipped."""

from __future__ import annotations

import tomllib

import grimp
import pytest
from support.cells import ROOT

#: The longest module the layout allows, lines.
LONGEST_MODULE = 600


@pytest.fixture(scope="module")
def graph() -> grimp.ImportGraph:
    """Every import between coordchart's modules, those inside functions and under TYPE_CHECKING included."""
    return grimp.build_graph("coordchart")


def _cycle(graph: grimp.ImportGraph) -> list[str] | None:
    """One import cycle among the package's modules, or ``None`` (depth-first search over direct imports)."""
    modules = {m for m in graph.modules if m == "coordchart" or m.startswith("coordchart.")}
    state: dict[str, int] = {}  # 1: on the current path, 2: finished
    path: list[str] = []

    def visit(module: str) -> list[str] | None:
        state[module] = 1
        path.append(module)
        for imported in sorted(graph.find_modules_directly_imported_by(module) & modules):
            if state.get(imported) == 1:
                return [*path[path.index(imported) :], imported]
            if imported not in state and (found := visit(imported)):
                return found
        path.pop()
        state[module] = 2
        return None

    for module in sorted(modules):
        if module not in state and (found := visit(module)):
            return found
    return None


def test_no_module_imports_itself_back(graph):
    assert _cycle(graph) is None


def test_a_planted_cycle_is_found():
    planted = grimp.ImportGraph()
    for module in ("coordchart", "coordchart.a", "coordchart.b"):
        planted.add_module(module)
    planted.add_import(importer="coordchart.a", imported="coordchart.b")
    planted.add_import(importer="coordchart.b", imported="coordchart.a")
    assert _cycle(planted) in (
        ["coordchart.a", "coordchart.b", "coordchart.a"],
        ["coordchart.b", "coordchart.a", "coordchart.b"],
    )


def test_no_module_is_longer_than_the_layout_allows():
    modules = [p for top in ("chart", "schedule") for p in (ROOT / top).rglob("*.py")]
    modules += [p for p in ROOT.glob("*.py")]
    long = {str(p.relative_to(ROOT)): n for p in modules if (n := len(p.read_text().splitlines())) > LONGEST_MODULE}
    assert not long


def test_every_subpackage_is_shipped():
    listed = set(tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"])
    found = {"coordchart"} | {
        "coordchart." + ".".join(init.parent.relative_to(ROOT).parts)
        for top in ("chart", "schedule")
        for init in (ROOT / top).rglob("__init__.py")
    }
    assert found <= listed, found - listed
