"""Headless runner: a whole scenario through the pure core, no ROS.

Per control step k (t_k = k h), in the same order as the ROS lock-step graph:
  1. the plant's state is measured (noise, heading via quaternion);
  2. the leader computes its command and shares its state (pose, velocity, accel);
  3. each follower computes its command from its state and the leader's;
  4. the plant integrates all vessels over [t_k, t_k + h).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from usv_sim.core.metrics import MetricsAccumulator
from usv_sim.core.model import STATE_NAMES
from usv_sim.core.scenario import Scenario
from usv_sim.core.world import as_measured, build_plant, heading_roundtrip

from .formation import FollowerControl, LeaderControl

SERIES = STATE_NAMES + ("x_d", "y_d", "tau_u", "tau_r", "d_hat_u", "d_hat_v", "d_hat_r", "d_u", "d_v", "d_r", "err")


@dataclass
class RunResult:
    scenario: Scenario
    lvtd: bool
    t: np.ndarray               # (K,) sample times [s]
    series: np.ndarray          # (K, n_vessels, len(SERIES)), columns named by SERIES
    metrics: dict

    def column(self, vessel: str, name: str) -> np.ndarray:
        i = [v.name for v in self.scenario.vessels].index(vessel)
        return self.series[:, i, SERIES.index(name)]


def run_headless(scenario: Scenario, lvtd: bool | None = None, steps: int | None = None) -> RunResult:
    """Run `steps` control periods (default: the scenario's duration)."""
    use_lvtd = scenario.lvtd if lvtd is None else lvtd
    plant = build_plant(scenario)
    leader = LeaderControl(scenario, use_lvtd)
    followers = [FollowerControl(scenario, v, use_lvtd) for v in scenario.followers]
    n, K, h = plant.n, scenario.steps if steps is None else steps, scenario.control_period
    log = np.zeros((K, n, len(SERIES)))
    c_xd, c_tau, c_dhat, c_d, c_err = 6, 8, 10, 13, 16
    # per step: true state, true disturbance, applied command, and (x_d, y_d, d_hat) per vessel
    states, dists, applied, extra = [], [], [], []
    tau = np.zeros((n, 2))
    for k in range(K):
        t = k * h
        measured = plant.measure()
        states.append(plant.x.copy())
        dists.append(plant.true_disturbance())
        s0 = as_measured(measured[0])
        tau[0], ref, lstate = leader.step(t, s0)
        extra.append((ref.x, ref.y, *leader.controller.d_hat))
        # the followers receive the leader's heading through a quaternion, as over ROS
        lstate = lstate._replace(psi=heading_roundtrip(lstate.psi))
        for i, f in enumerate(followers, start=1):
            tau[i], rf = f.step(as_measured(measured[i]), lstate)
            extra.append((rf.x, rf.y, *f.controller.d_hat))
        applied.append(plant.step(tau))
    if K:
        log[:, :, :6] = states
        log[:, :, c_d:c_d + 3] = dists
        log[:, :, c_tau:c_tau + 2] = applied
        extra = np.reshape(extra, (K, n, 5))
        log[:, :, c_xd:c_xd + 2] = extra[:, :, :2]
        log[:, :, c_dhat:c_dhat + 3] = extra[:, :, 2:]
    log[:, :, c_err] = np.hypot(log[:, :, 0] - log[:, :, c_xd], log[:, :, 1] - log[:, :, c_xd + 1])
    acc = MetricsAccumulator([v.name for v in scenario.vessels], [v.role for v in scenario.vessels],
                             h, scenario.band_m)
    for k in range(K):
        acc.add(log[k, :, c_err], log[k, :, c_tau:c_tau + 2])
    return RunResult(scenario, use_lvtd, np.arange(K) * h, log, acc.result(scenario.name, use_lvtd))


def write_timeseries_csv(result: RunResult, path) -> None:
    """t, then for each vessel the SERIES columns as '<vessel>.<column>'."""
    names = [v.name for v in result.scenario.vessels]
    header = ["t"] + [f"{nm}.{c}" for nm in names for c in SERIES]
    flat = np.column_stack([result.t, result.series.reshape(len(result.t), -1)])
    np.savetxt(path, flat, delimiter=",", header=",".join(header), comments="", fmt="%.10g")
