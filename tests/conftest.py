"""Shared fixtures.  The packages come from the colcon overlay (scripts/test.sh sources it)."""
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
if str(REPO) not in sys.path:          # the lab tools (tools/perf) are not installed
    sys.path.insert(0, str(REPO))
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


# --- layers: `scripts/test.sh -m unit` runs the fast core tests alone ---------------
LAYERS = {
    "unit": "pure core: blocks, models, scenario files, the lock-step rules (no ROS, no processes)",
    "integration": "ROS nodes spun in-process, on their own context and domain",
    "system": "processes and the user's scripts",
    "perf": "the lab tools (tools/perf): benchmarks, studies, probes",
}
FILE_LAYER = {
    "test_blocks.py": "unit", "test_dssmc.py": "unit", "test_model.py": "unit", "test_geometry_paths.py": "unit",
    "test_native.py": "unit", "test_cdr.py": "unit", "test_closed_loop.py": "unit", "test_scenario.py": "unit",
    "test_lockstep.py": "unit", "test_launcher.py": "unit", "test_sea.py": "unit", "test_sensing.py": "unit",
    "test_link.py": "unit", "test_scene.py": "unit", "test_baselines.py": "unit",
    "test_ros_graph.py": "integration", "test_fleet.py": "integration", "test_bag.py": "integration",
    "test_reliability.py": "integration",
    "test_headless_cli.py": "system", "test_run_scripts.py": "system", "test_faults.py": "system",
    "test_hosts.py": "system",
    "test_scale.py": "system", "test_report.py": "system", "test_viewer.py": "system",
    "test_cluster.py": "system", "test_tune.py": "system", "test_robust.py": "system", "test_formations.py": "system", "test_compare.py": "system",
}
# tests of the lab tools, wherever they stand (by name)
PERF_WORDS = ("bench", "recorder_study", "chain_probe", "cpu_latency", "repeat_test", "soak", "_a_study_",
              "a_script_reads_a_relative_path")


def pytest_configure(config):
    for name, what in LAYERS.items():
        config.addinivalue_line("markers", f"{name}: {what}")


def pytest_collection_modifyitems(config, items):
    for item in items:
        if any(item.get_closest_marker(layer) for layer in LAYERS):
            continue
        perf = any(w in item.name for w in PERF_WORDS) or "tools.perf" in item.name
        item.add_marker("perf" if perf else FILE_LAYER.get(Path(str(item.fspath)).name, "system"))
