"""Build the simulated fleet of a scenario: true plant parameters, disturbances, noise.

Randomness is drawn from one seed (`scenario.seed`), split into independent
streams, so a scenario and its seed fix every number of a run:
  stream 0: plant parameter error   stream 1: disturbance phases   stream 2: sensor noise
  stream 3: initial-pose spread     stream 4: wind gusts
"""
from __future__ import annotations

import numpy as np

from .disturbance import FleetDisturbance
from .model import VesselParams
from .plant import FleetPlant
from .scenario import Scenario


def rng_streams(seed: int, n: int = 5) -> list[np.random.Generator]:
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


def plant_parts(scenario: Scenario):
    """(x0, true params, disturbance specs, noise seed, wind seed) drawn from the scenario's seed."""
    r_params, r_phase, r_noise, r_init, r_wind = rng_streams(scenario.seed)
    specs = [v.disturbance for v in scenario.vessels]
    if scenario.random_phases:
        specs = [s.with_random_phases(r_phase) for s in specs]
    return (initial_states(scenario, r_init), true_params(scenario, r_params), specs,
            int(r_noise.integers(2**63)), int(r_wind.integers(2**63)))


def build_plant(scenario: Scenario) -> FleetPlant:
    x0, params, specs, noise_seed, wind_seed = plant_parts(scenario)
    return FleetPlant(
        names=[v.name for v in scenario.vessels], x0=x0, params=params,
        limits=[v.limits for v in scenario.vessels],
        disturbance=FleetDisturbance(specs),
        dt=scenario.control_period, substeps=scenario.plant_substeps,
        noise=scenario.noise, noise_seed=noise_seed, current=scenario.current,
        wind=scenario.wind, wind_seed=wind_seed)
