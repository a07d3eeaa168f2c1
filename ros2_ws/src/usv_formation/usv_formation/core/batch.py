"""Many runs of one scenario at once: the headless runner, vectorised over runs.

The runs differ only in what their seeds draw (plant parameter error, disturbance
phases, initial-pose spread, sensor noise): run r is `scenario` with seed s_r, and
its randomness is drawn exactly as a single headless run with that seed draws it
(world.plant_parts; the noise in blocks from the same generator).  One FleetPlant
holds every run's vessels (row r V + j), and one DSSMCController per vessel, with
numpy maths (ARRAY_MATH), steps all runs of that vessel.  A run replayed alone
with `scripts/simulate.sh` gives the same metrics (to floating-point rounding:
numpy and math may differ in the last bit).
"""
from __future__ import annotations

import dataclasses

import numpy as np

from usv_sim.core.disturbance import FleetDisturbance
from usv_sim.core.metrics import MetricsAccumulator
from usv_sim.core.model import PSI
from usv_sim.core.plant import FleetPlant
from usv_sim.core.scenario import Scenario
from usv_sim.core.world import plant_parts

from .dssmc import ARRAY_MATH
from .formation import FollowerControl, LeaderControl

NOISE_BLOCK = 500


def _roundtrip(psi: np.ndarray) -> np.ndarray:
    """Heading through a quaternion, as odometry carries it (world.heading_roundtrip, vectorised)."""
    return 2.0 * np.arctan2(np.sin(0.5 * psi), np.cos(0.5 * psi))


def run_batch(scenario: Scenario, seeds: list[int], lvtd: bool | None = None) -> list[dict]:
    """metrics.json of each run (same schema as the headless runner), in the order of `seeds`."""
    use_lvtd = scenario.lvtd if lvtd is None else lvtd
    R, V = len(seeds), len(scenario.vessels)
    runs = [dataclasses.replace(scenario, seed=int(s)) for s in seeds]
    parts = [plant_parts(r) for r in runs]
    plant = FleetPlant(names=[f"{r}:{v.name}" for r in range(R) for v in scenario.vessels],
                       x0=np.concatenate([p[0] for p in parts]),
                       params=[prm for p in parts for prm in p[1]],
                       limits=[v.limits for _ in range(R) for v in scenario.vessels],
                       disturbance=FleetDisturbance([spec for p in parts for spec in p[2]]),
                       dt=scenario.control_period, substeps=scenario.plant_substeps)
    noisy = scenario.noise.any()
    noise_rngs = [np.random.default_rng(p[3]) for p in parts] if noisy else []
    std = scenario.noise.std()
    leader = LeaderControl(scenario, use_lvtd, ARRAY_MATH)
    followers = [FollowerControl(scenario, v, use_lvtd, ARRAY_MATH) for v in scenario.followers]
    h, K = scenario.control_period, scenario.steps
    acc = MetricsAccumulator([f"{r}:{v.name}" for r in range(R) for v in scenario.vessels],
                             [v.role for _ in range(R) for v in scenario.vessels], h, scenario.band_m)
    tau = np.zeros((R, V, 2))
    err = np.zeros((R, V))
    block = None
    for k in range(K):
        x = plant.x.reshape(R, V, 6)
        if noisy:
            if k % NOISE_BLOCK == 0:
                block = np.stack([g.standard_normal((NOISE_BLOCK, V, 6)) for g in noise_rngs], axis=1)
            meas = x + block[k % NOISE_BLOCK] * std
        else:
            meas = x.copy()
        meas[:, :, PSI] = _roundtrip(meas[:, :, PSI])
        t = k * h
        s0 = tuple(meas[:, 0, c] for c in range(6))
        (tu, tr), ref, ls = leader.step(t, s0)
        ls = ls._replace(psi=_roundtrip(ls.psi))
        tau[:, 0, 0], tau[:, 0, 1] = tu, tr
        err[:, 0] = np.hypot(x[:, 0, 0] - ref.x, x[:, 0, 1] - ref.y)
        for j, f in enumerate(followers, start=1):
            (tu, tr), rf = f.step(tuple(meas[:, j, c] for c in range(6)), ls)
            tau[:, j, 0], tau[:, j, 1] = tu, tr
            err[:, j] = np.hypot(x[:, j, 0] - rf.x, x[:, j, 1] - rf.y)
        applied = plant.step(tau.reshape(R * V, 2))
        acc.add(err.reshape(-1), applied)
    m = acc.result(scenario.name, use_lvtd)
    out = []
    for r, seed in enumerate(seeds):
        vessels = {v.name: m["vessels"][f"{r}:{v.name}"] for v in scenario.vessels}
        out.append({"scenario": scenario.name, "lvtd": use_lvtd, "duration_s": m["duration_s"],
                    "control_period_s": h, "band_m": scenario.band_m, "seed": int(seed), "vessels": vessels,
                    "formation": {"settling_time_s": max(v["settling_time_s"] for v in vessels.values()),
                                  "steady_rms_error_m": max(v["steady_rms_error_m"] for v in vessels.values())}})
    return out
