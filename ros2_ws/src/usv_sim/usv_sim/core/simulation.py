"""One simulated run as the simulator node drives it, without ROS.

`Simulation` holds the fleet's plant, the lock-step barrier and the metrics: the node
gives it the answers it receives and the wall time, publishes what it returns, and
nothing of the run's arithmetic lives in the node.
"""
from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .lockstep import StepBarrier
from .metrics import MetricsAccumulator, formation_errors, write_metrics
from .scenario import Scenario
from .world import build_plant, build_sensors


@dataclass
class StepRecord:
    """What happened in step k: for /simulator/truth and /simulator/missed."""

    k: int
    x: np.ndarray | None         # true state at t_k (n, 6), if asked for
    d: np.ndarray | None         # true disturbance d(t_k) (n, 3), if asked for
    applied: np.ndarray          # the wrench the actuators delivered (n, 2)
    missing: np.ndarray          # the vessels given zero thrust (bool, n)
    desired: np.ndarray          # the desired points scored (n, 2)


class Simulation:
    def __init__(self, scenario: Scenario, barrier: StepBarrier, steps: int):
        self.scenario, self.barrier, self.steps = scenario, barrier, steps
        self.plant = build_plant(scenario)
        self.sensors = build_sensors(scenario)       # None: the (noisy) exact state on odometry
        self.names = [v.name for v in scenario.vessels]
        self.acc = MetricsAccumulator(self.names, [v.role for v in scenario.vessels], scenario.control_period,
                                      scenario.band_m)
        self._measured, self._measured_k = None, -1
        self.offsets = np.array(scenario.offsets)

    @property
    def done(self) -> bool:
        return self.barrier.k >= self.steps

    def measured(self):
        """Step k's measurement (n, 6), or with sensors the samples it delivers (a
        sensors.Delivery); a retry of the step gets the same one (the same noise)."""
        k = self.barrier.k
        if self._measured_k != k:
            self._measured = self.plant.measure() if self.sensors is None else self.sensors.step(k, self.plant.x)
            self._measured_k = k
        return self._measured

    def advance(self, missing: np.ndarray, now: float, truth: bool) -> StepRecord:
        """Close step k (the barrier's commands; zero thrust for `missing`), score it against
        the desired points and integrate to k + 1.  DivergenceError if the state leaves its bounds."""
        k = self.barrier.k
        tau, desired = self.barrier.close(missing, now)
        x = self.plant.x
        err = np.hypot(x[:, 0] - desired[:, 0], x[:, 1] - desired[:, 1])
        form = formation_errors(x, self.offsets, desired[0])
        x_k, d_k = (x.copy(), self.plant.true_disturbance()) if truth else (None, None)
        applied = self.plant.step(tau)
        self.acc.add(err, applied, missing, formation_err=form)
        return StepRecord(k, x_k, d_k, applied, missing, desired)

    def finish(self, lvtd: bool, metrics_path: str, wall_s: float, mode: str, extra: dict | None) -> dict:
        """metrics.json (the headless run's schema) and, beside it, run_info.json (timing)."""
        metrics = self.acc.result(self.scenario.name, lvtd, extra=extra)
        if metrics_path:
            write_metrics(metrics, metrics_path)
            sim_t = self.barrier.k * self.scenario.control_period
            Path(metrics_path).with_name("run_info.json").write_text(json.dumps({
                "mode": mode, "steps": self.barrier.k, "sim_time_s": sim_t, "wall_time_s": wall_s,
                "real_time_factor": sim_t / max(wall_s, 1e-9), "recorder_wait_s": self.barrier.held_s,
                "missed_steps": metrics["missed_steps"]}, indent=2) + "\n")
        return metrics

    def progress_line(self, wall_s: float) -> str:
        t, h = self.barrier.k * self.scenario.control_period, self.scenario.control_period
        return f"t = {t:.1f} / {self.steps * h:g} s, real-time factor {t / max(wall_s, 1e-9):.1f}"

    def done_line(self, metrics: dict, wall_s: float) -> str:
        sim_t, held = self.barrier.k * self.scenario.control_period, self.barrier.held_s
        missed = {k: v for k, v in metrics["missed_steps"].items() if v}
        return (f"done: {sim_t:g} s simulated in {wall_s:.1f} s wall ({sim_t / max(wall_s, 1e-9):.1f}x real time)"
                + (f", {held:.1f} s of it waiting for the recorder" if held else "")
                + (f"; DEGRADED, missed steps {missed}" if missed else ""))
