"""Many runs of one scenario at once: the headless runner, vectorised over runs.

The runs differ only in what their seeds draw (plant parameter error, disturbance
phases, initial-pose spread, sensor noise): run r is `scenario` with seed s_r, and
its randomness is drawn exactly as a single headless run with that seed draws it
(world.plant_parts).  One FleetPlant holds every run's vessels (row r V + j) with one
noise generator per run, and one Formation with numpy maths (ARRAY_MATH) steps every
run of every vessel.  A run replayed alone with `scripts/simulate.sh` gives the same
metrics (to floating-point rounding: numpy and math may differ in the last bit).
"""
from __future__ import annotations

import dataclasses

import numpy as np

from usv_sim.core.disturbance import FleetDisturbance
from usv_sim.core.metrics import MetricsAccumulator, formation_errors
from usv_sim.core.plant import FleetPlant
from usv_sim.core.scenario import Scenario
from usv_sim.core.world import plant_parts

from .dssmc import ARRAY_MATH
from .formation import Formation


def run_batch(scenario: Scenario, seeds: list[int], lvtd: bool | None = None) -> list[dict]:
    """metrics.json of each run (the headless runner's schema, and its `seed`), in the order of `seeds`."""
    use_lvtd = scenario.lvtd if lvtd is None else lvtd
    R, V = len(seeds), len(scenario.vessels)
    parts = [plant_parts(dataclasses.replace(scenario, seed=int(s))) for s in seeds]
    names = [f"{r}:{v.name}" for r in range(R) for v in scenario.vessels]
    plant = FleetPlant(names=names, x0=np.concatenate([p[0] for p in parts]),
                       params=[prm for p in parts for prm in p[1]],
                       limits=[v.limits for _ in range(R) for v in scenario.vessels],
                       disturbance=FleetDisturbance([spec for p in parts for spec in p[2]]),
                       dt=scenario.control_period, substeps=scenario.plant_substeps,
                       noise=scenario.noise, noise_seed=[p[3] for p in parts], current=scenario.current,
                       wind=scenario.wind, wind_seed=[p[4] for p in parts])
    formation = Formation(scenario, use_lvtd, ARRAY_MATH)
    offsets = np.array(scenario.offsets)
    acc = MetricsAccumulator(names, [v.role for _ in range(R) for v in scenario.vessels],
                             scenario.control_period, scenario.band_m)
    for k in range(scenario.steps):
        measured = plant.measure().reshape(R, V, 6)
        x = plant.x.reshape(R, V, 6)
        out = formation.step(k, measured)
        err = np.hypot(x[:, :, 0] - out.desired[:, :, 0], x[:, :, 1] - out.desired[:, :, 1])
        form = formation_errors(x, offsets, out.desired[:, 0])
        acc.add(err.reshape(-1), plant.step(out.tau.reshape(R * V, 2)), formation_err=form.reshape(-1))
    runs = acc.result_per_run(scenario.name, use_lvtd, R)
    for m, seed in zip(runs, seeds):
        m["seed"] = int(seed)
    return runs
