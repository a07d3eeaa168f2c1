"""Scenario files as the controller side reads them: every section checked.

usv_sim.core.scenario reads the file's frame and the plant's sections; the
controller's sections are checked by core/config.py.  Every tool of this package and
every controller node loads scenarios through here.
"""
from __future__ import annotations

from pathlib import Path
from typing import Any

from usv_sim.core.scenario import Scenario, ScenarioError, VesselSpec, read_scenario_data  # noqa: F401
from usv_sim.core import scenario as _plant_side

from usv_sim.core.sensors import KINDS as SENSOR_KINDS

from .core.config import CONTROLLER_SECTIONS


def parse_scenario(data: Any, source: str) -> Scenario:
    """Validate already-parsed YAML data; `source` names the file in messages."""
    s = _plant_side.parse_scenario(data, source, CONTROLLER_SECTIONS)
    if s.controller["estimator"] == "ekf":
        if s.sensors.ideal:
            raise ScenarioError(f"{source}: controller.estimator: ekf needs sensors to fuse; with sensors: ideal "
                                "(the exact state) use estimator: none, or set sensors: rtk | standalone")
        for kind in SENSOR_KINDS:
            if not s.sensors.sensor(kind).noise_std > 0.0:
                raise ScenarioError(f"{source}: sensors.{kind}.noise_std: must be > 0 with controller.estimator: "
                                    "ekf (a zero measurement noise makes the filter's noise model singular)")
    return s


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a scenario file; raises ScenarioError with file, field and bound."""
    return parse_scenario(read_scenario_data(path), str(path))
