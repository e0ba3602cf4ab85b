"""pytest set-up: hypothesis profiles and the fixtures every test folder shares."""

from __future__ import annotations

import os

import pytest
from coordchart.chart import Arm
from hypothesis import settings

# No deadlines: a property's examples take what they take on a loaded machine. CI replays a fixed set of
# examples (no flaky runs); local runs keep exploring new ones.
settings.register_profile("default", deadline=None)
settings.register_profile("ci", derandomize=True, deadline=None)
settings.load_profile("default")
if os.environ.get("CI"):
    settings.load_profile("ci")


@pytest.fixture
def seed_arm() -> Arm:
    """The seed paper's arm of Fig. 1: l1 = 37 cm, l2 = 23 cm, at the origin."""
    return Arm("robot", (0.0, 0.0), (37.0, 23.0))


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """The slow tests first (a stable sort): the workers then finish together, not one alone on a long test."""
    items.sort(key=lambda item: item.get_closest_marker("slow") is None)
