"""Build the simulated fleet of a scenario: true plant parameters, disturbances, noise.

Randomness is drawn from one seed (`scenario.seed`), split into independent
streams, so a scenario and its seed fix every number of a run:
  stream 0: plant parameter error   stream 1: disturbance phases   stream 2: sensor noise
  stream 3: initial-pose spread     stream 4: wind gusts          stream 5: wave phases
  stream 6: the sensors (sensors.py)   stream 7: the leader-to-follower link (one seed per vessel)
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .disturbance import FleetDisturbance
from .model import VesselParams
from .plant import FleetPlant
from .scenario import Scenario
from .sensors import FleetSensors


class PlantParts(NamedTuple):
    """What a scenario's seed draws for one run."""

    x0: np.ndarray                  # (V, 6) initial states
    params: list[VesselParams]      # true parameters
    specs: list                     # disturbance specs (phases drawn if asked)
    noise_seed: int
    wind_seed: int
    wave_seed: int
    sensor_seed: int


def link_seeds(scenario: Scenario) -> list[int]:
    """One seed per vessel for its end of the leader's link (usv_formation.core.link)."""
    seq = np.random.SeedSequence(scenario.seed).spawn(8)[7]
    return [int(np.random.default_rng(s).integers(2**63)) for s in seq.spawn(len(scenario.vessels))]


def rng_streams(seed: int, n: int = 7) -> list[np.random.Generator]:
    return [np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(n)]


def true_params(scenario: Scenario, rng: np.random.Generator) -> list[VesselParams]:
    """The plant's parameters: nominal, or each mass and damping coefficient scaled by 1 + U(-f, f)."""
    fm, fd = scenario.plant_error["mass"], scenario.plant_error["damping"]
    out = []
    for _ in scenario.vessels:
        mass = 1.0 + rng.uniform(-fm, fm, 3) if fm > 0 else np.ones(3)
        damp = 1.0 + rng.uniform(-fd, fd, 6) if fd > 0 else np.ones(6)
        out.append(scenario.model.scaled(mass, damp))
    return out


def initial_states(scenario: Scenario, rng: np.random.Generator) -> np.ndarray:
    """(n, 6): each vessel's initial state, its pose moved by U(-spread, spread) if asked."""
    x0 = np.array([v.initial for v in scenario.vessels], float)
    dp, dh = scenario.initial_spread["position"], scenario.initial_spread["heading"]
    if dp > 0:
        x0[:, 0:2] += rng.uniform(-dp, dp, (len(x0), 2))
    if dh > 0:
        x0[:, 2] += rng.uniform(-dh, dh, len(x0))
    return x0


def plant_parts(scenario: Scenario) -> PlantParts:
    """What the scenario's seed draws (the first five streams as they always were)."""
    r_params, r_phase, r_noise, r_init, r_wind, r_wave, r_sensor = rng_streams(scenario.seed)
    specs = [v.disturbance for v in scenario.vessels]
    if scenario.random_phases:
        specs = [s.with_random_phases(r_phase) for s in specs]
    return PlantParts(initial_states(scenario, r_init), true_params(scenario, r_params), specs,
                      *(int(r.integers(2**63)) for r in (r_noise, r_wind, r_wave, r_sensor)))


def build_plant(scenario: Scenario, runs: list[PlantParts] | None = None) -> FleetPlant:
    """The scenario's plant; `runs`: one PlantParts per run of a batch (vessels of run r in
    rows r V .. r V + V - 1, named "r:<vessel>")."""
    batch = runs is not None
    runs = runs if batch else [plant_parts(scenario)]
    names = [f"{r}:{v.name}" if batch else v.name for r in range(len(runs)) for v in scenario.vessels]
    return FleetPlant(
        names=names, x0=np.concatenate([p.x0 for p in runs]), params=[prm for p in runs for prm in p.params],
        limits=[v.limits for _ in runs for v in scenario.vessels],
        disturbance=FleetDisturbance([spec for p in runs for spec in p.specs]),
        dt=scenario.control_period, substeps=scenario.plant_substeps,
        noise=scenario.noise, noise_seed=[p.noise_seed for p in runs], current=scenario.current,
        wind=scenario.wind, wind_seed=[p.wind_seed for p in runs],
        waves=scenario.waves, wave_seed=[p.wave_seed for p in runs])


def build_sensors(scenario: Scenario, runs: list[PlantParts] | None = None) -> FleetSensors | None:
    """The vessels' sensors (None with sensors: ideal: the exact state on odometry)."""
    if scenario.sensors.ideal:
        return None
    runs = [plant_parts(scenario)] if runs is None else runs
    return FleetSensors(scenario.sensors, len(runs) * len(scenario.vessels), scenario.control_period,
                        [p.sensor_seed for p in runs])
