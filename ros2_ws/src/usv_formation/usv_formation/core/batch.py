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

from usv_sim.core.metrics import MetricsAccumulator, formation_errors
from usv_sim.core.scenario import Scenario
from usv_sim.core.world import build_plant, build_sensors, plant_parts

from .dssmc import ARRAY_MATH
from .formation import Formation
from .runner import add_law_stats


def run_batch(scenario: Scenario, seeds: list[int], lvtd: bool | None = None, astern: bool = False) -> list[dict]:
    """metrics.json of each run (the headless runner's schema, and its `seed`), in the order of `seeds`;
    `astern`: also `astern_share`, per vessel the share of the steady window it sailed astern (u < 0)."""
    use_lvtd = scenario.lvtd if lvtd is None else lvtd
    R, V = len(seeds), len(scenario.vessels)
    parts = [plant_parts(dataclasses.replace(scenario, seed=int(s))) for s in seeds]
    plant = build_plant(scenario, parts)
    sensors = build_sensors(scenario, parts)
    names = plant.names
    formation = Formation(scenario, use_lvtd, ARRAY_MATH)
    offsets = np.array(scenario.offsets)
    acc = MetricsAccumulator(names, [v.role for _ in range(R) for v in scenario.vessels],
                             scenario.control_period, scenario.band_m)
    k_steady = scenario.steps - acc.window_samples(scenario.steps)      # the steady window's first step
    astern_steps = np.zeros((R, V))
    for k in range(scenario.steps):
        measured = plant.measure().reshape(R, V, 6) if sensors is None else sensors.step(k, plant.x)
        x = plant.x.reshape(R, V, 6)
        if astern and k >= k_steady:
            astern_steps += x[:, :, 3] < 0.0
        out = formation.step(k, measured)
        err = np.hypot(x[:, :, 0] - out.desired[:, :, 0], x[:, :, 1] - out.desired[:, :, 1])
        form = formation_errors(x, offsets, out.desired[:, 0])
        acc.add(err.reshape(-1), plant.step(out.tau.reshape(R * V, 2)), formation_err=form.reshape(-1))
    runs = acc.result_per_run(scenario.name, use_lvtd, R)
    for r, (m, seed) in enumerate(zip(runs, seeds)):
        m["seed"] = int(seed)
        if astern:
            m["astern_share"] = {v.name: float(astern_steps[r, i] / (scenario.steps - k_steady))
                                 for i, v in enumerate(scenario.vessels)}
        add_law_stats(m, formation, r)
    return runs
