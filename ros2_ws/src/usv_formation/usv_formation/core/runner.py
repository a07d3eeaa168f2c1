"""Headless runner: a whole scenario through the pure core, no ROS.

Per control step k (t_k = k h), in the same order as the ROS lock-step graph:
  1. the plant's state is measured (noise), or, with sensors, they sample it and deliver
     what is due;
  2. Formation.step: the leader computes its command and shares its state (pose,
     velocity, acceleration; heading through a quaternion, as over ROS), then each
     follower computes its command from its state and the leader's;
  3. the plant integrates all vessels over [t_k, t_k + h).
"""
from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from usv_sim.core.metrics import MetricsAccumulator, formation_errors
from usv_sim.core.model import STATE_NAMES
from usv_sim.core.scenario import Scenario
from usv_sim.core.world import build_plant, build_sensors

from .formation import Formation

SERIES = STATE_NAMES + ("x_d", "y_d", "tau_u", "tau_r", "d_hat_u", "d_hat_v", "d_hat_r", "d_u", "d_v", "d_r", "err")


@dataclass
class RunResult:
    scenario: Scenario
    lvtd: bool
    t: np.ndarray               # (K,) sample times [s]
    series: np.ndarray          # (K, n_vessels, len(SERIES)), columns named by SERIES
    metrics: dict
    sensing: dict | None = None  # with sensors: "estimate" (K, V, 6), "gnss" (K, V, 2; NaN between fixes)
    control_wall_s: float = 0.0  # wall time in Formation.step, all steps (not in metrics: those are deterministic)
    solve_s: tuple = ()          # the MPC's wall time of every solve, all vessels (nmpc.py)

    def column(self, vessel: str, name: str) -> np.ndarray:
        i = [v.name for v in self.scenario.vessels].index(vessel)
        return self.series[:, i, SERIES.index(name)]


def run_headless(scenario: Scenario, lvtd: bool | None = None, steps: int | None = None) -> RunResult:
    """Run `steps` control periods (default: the scenario's duration)."""
    use_lvtd = scenario.lvtd if lvtd is None else lvtd
    plant = build_plant(scenario)
    sensors = build_sensors(scenario)
    formation = Formation(scenario, use_lvtd)
    n, K = plant.n, scenario.steps if steps is None else steps
    log = np.zeros((K, n, len(SERIES)))
    col = {c: SERIES.index(c) for c in ("x_d", "tau_u", "d_hat_u", "d_u", "err")}
    offsets = np.array(scenario.offsets)
    acc = MetricsAccumulator([v.name for v in scenario.vessels], [v.role for v in scenario.vessels],
                             scenario.control_period, scenario.band_m)
    sensing = None if sensors is None else {"estimate": np.zeros((K, n, 6)), "gnss": np.full((K, n, 2), np.nan)}
    wall = 0.0
    for k in range(K):
        row = log[k]
        measured = plant.measure() if sensors is None else sensors.step(k, plant.x)
        row[:, :6] = plant.x
        row[:, col["d_u"]:col["d_u"] + 3] = plant.true_disturbance()
        t0 = time.perf_counter()
        out = formation.step(k, measured)
        wall += time.perf_counter() - t0
        row[:, col["x_d"]:col["x_d"] + 2] = out.desired
        if sensing is not None:
            sensing["estimate"][k] = formation.estimate
            if "gnss" in measured.samples:
                j, mask, fix = measured.samples["gnss"]
                sensing["gnss"][j] = np.where(mask[:, None], fix, np.nan)
        row[:, col["d_hat_u"]:col["d_hat_u"] + 3] = [c.d_hat for c in formation.controllers]
        row[:, col["tau_u"]:col["tau_u"] + 2] = plant.step(out.tau)
        row[:, col["err"]] = np.hypot(row[:, 0] - out.desired[:, 0], row[:, 1] - out.desired[:, 1])
        acc.add(row[:, col["err"]], row[:, col["tau_u"]:col["tau_u"] + 2],
                formation_err=formation_errors(row[:, :6], offsets, out.desired[0]))
    metrics = acc.result(scenario.name, use_lvtd)
    add_law_stats(metrics, formation)
    solves = tuple(t for c in formation.controllers for t in getattr(c, "solve_s", ()))
    return RunResult(scenario, use_lvtd, np.arange(K) * scenario.control_period, log, metrics, sensing, wall, solves)


def add_law_stats(metrics: dict, formation: Formation, run: int | None = None) -> None:
    """A law's own counts (the MPC's solver failures, nmpc.py) under each vessel's "controller"
    in metrics.json; `run`: that run of a batch.  Nothing for a law without counts."""
    names = [v.name for v in formation.scenario.vessels]
    for c, i in zip(formation.controllers, formation.rows):
        if hasattr(c, "stats_per_run"):
            metrics["vessels"][names[i]]["controller"] = c.stats_per_run()[run]
        elif hasattr(c, "stats"):
            metrics["vessels"][names[i]]["controller"] = c.stats()


def write_timeseries_csv(result: RunResult, path) -> None:
    """t, then for each vessel the SERIES columns as '<vessel>.<column>'."""
    names = [v.name for v in result.scenario.vessels]
    header = ["t"] + [f"{nm}.{c}" for nm in names for c in SERIES]
    flat = np.column_stack([result.t, result.series.reshape(len(result.t), -1)])
    np.savetxt(path, flat, delimiter=",", header=",".join(header), comments="", fmt="%.10g")
