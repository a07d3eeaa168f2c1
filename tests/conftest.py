"""Shared fixtures.  The packages come from the colcon overlay (scripts/test.sh sources it)."""
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
SCENARIOS = REPO / "scenarios"


@pytest.fixture(scope="session")
def repo() -> Path:
    return REPO


@pytest.fixture(scope="session")
def circle_path() -> Path:
    return SCENARIOS / "circle_parallel.yaml"


@pytest.fixture(scope="session")
def line_path() -> Path:
    return SCENARIOS / "straight_triangle.yaml"
