"""Plant model eq. (1)-(3) and the RK4 integrator against hand-computed references."""
import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from usv_sim.core.actuator import ActuatorLimits, limit_command
from usv_sim.core.model import VesselParams, body_acceleration, dynamics, rk4_step, stack_params

P = VesselParams()


def test_paper_default_parameters():
    assert (P.m11, P.m22, P.m33) == (25.8, 33.8, 2.76)
    assert P.damping(2.0, -1.0, 0.5) == (12 + 2.5 * 2, 17 + 4.5 * 1, 0.5 + 0.1 * 0.5)


def test_dynamics_matches_eq3_by_hand():
    x = np.array([1.0, 2.0, 0.3, 1.2, -0.4, 0.2])
    tau, d = np.array([10.0, 2.0]), np.array([1.0, 0.5, -0.3])
    u, v, r, psi = 1.2, -0.4, 0.2, 0.3
    d1, d2, d3 = 12 + 2.5 * u, 17 + 4.5 * abs(v), 0.5 + 0.1 * r
    expected = [u * math.cos(psi) - v * math.sin(psi), u * math.sin(psi) + v * math.cos(psi), r,
                (33.8 / 25.8) * v * r - d1 / 25.8 * u + 10 / 25.8 + 1 / 25.8,
                -(25.8 / 33.8) * u * r - d2 / 33.8 * v + 0.5 / 33.8,
                (25.8 - 33.8) / 2.76 * u * v - d3 / 2.76 * r + 2 / 2.76 - 0.3 / 2.76]
    x_copy = x.copy()
    assert_allclose(dynamics(0.0, x, tau, d, P), expected, rtol=1e-14)
    assert_allclose(x, x_copy)   # inputs untouched


def test_body_acceleration_equals_M_inverse_of_forces():
    """M v' = tau + d - C(v) v - D(v) v with the matrices of eq. (2)."""
    u, v, r = 0.7, 0.2, -0.3
    tau, d = np.array([5.0, 0.0, -1.0]), np.array([0.4, -0.2, 0.1])
    M = np.diag([P.m11, P.m22, P.m33])
    C = np.array([[0, 0, -P.m22 * v], [0, 0, P.m11 * u], [P.m22 * v, -P.m11 * u, 0]])
    D = np.diag(P.damping(u, v, r))
    nu = np.array([u, v, r])
    expected = np.linalg.solve(M, tau + d - C @ nu - D @ nu)
    assert_allclose(body_acceleration(u, v, r, tau[0], tau[2], *d, P), expected, rtol=1e-13)


def test_rk4_decay_matches_exponential():
    """Pure surge with linear damping only: u(t) = u0 exp(-d11 t / m11)."""
    p = VesselParams(d11_abs=0.0)
    x = np.array([0.0, 0.0, 0.0, 2.0, 0.0, 0.0])
    h, n = 0.01, 500
    for k in range(n):
        x = rk4_step(dynamics, k * h, x, h, np.zeros(2), np.zeros(3), p)
    u_exact = 2.0 * math.exp(-p.d11 / p.m11 * n * h)
    x_exact = 2.0 * p.m11 / p.d11 * (1 - math.exp(-p.d11 / p.m11 * n * h))
    assert_allclose([x[3], x[0]], [u_exact, x_exact], rtol=1e-9)


def test_fleet_vectorised_equals_one_by_one():
    rng = np.random.default_rng(1)
    xs, taus, ds = rng.normal(size=(4, 6)), rng.normal(size=(4, 2)), rng.normal(size=(4, 3))
    params = [P.scaled(1 + 0.1 * i, 1 - 0.05 * i) for i in range(4)]
    fleet = dynamics(0.0, xs, taus, ds, stack_params(params))
    for i in range(4):
        assert_allclose(fleet[i], dynamics(0.0, xs[i], taus[i], ds[i], params[i]), rtol=1e-14)


def test_limit_command_saturates_and_rate_limits():
    lim = ActuatorLimits(30.0, 20.0, 150.0, 100.0)
    # rate: at most 1.5 N and 1 N m per 0.01 s
    assert_allclose(limit_command(100.0, -100.0, 0.0, 0.0, lim, 0.01), (1.5, -1.0))
    # magnitude, starting next to the bound
    assert_allclose(limit_command(100.0, 100.0, 29.9, 19.9, lim, 0.01), (30.0, 20.0))
    # within both: unchanged
    assert_allclose(limit_command(10.5, 5.2, 10.0, 5.0, lim, 0.01), (10.5, 5.2))


def test_a_current_alone_carries_the_vessel_at_its_velocity():
    """No thrust, a current of 0.3 m/s towards 30 deg: the damping acts on the velocity
    relative to the water, so the vessel ends drifting with the current, over ground
    (R(psi) [u, v] = V_c), no longer turning (r -> 0)."""
    import math
    from usv_sim.core.actuator import ActuatorLimits
    from usv_sim.core.disturbance import DisturbanceSpec, FleetDisturbance
    from usv_sim.core.model import VesselParams
    from usv_sim.core.plant import FleetPlant
    Vc = (0.3 * math.cos(math.pi / 6), 0.3 * math.sin(math.pi / 6))
    lim = ActuatorLimits(30.0, 20.0, 150.0, 100.0)
    plant = FleetPlant(["a"], np.array([[0.0, 0.0, 1.0, 0.0, 0.0, 0.0]]), [VesselParams()], [lim],
                       FleetDisturbance([DisturbanceSpec()]), dt=0.05, current=Vc)
    assert plant.backend == "python"                 # the C step has no current
    for _ in range(2000):                            # 100 s: many times m/d (about 2 s)
        plant.step(np.zeros((1, 2)))
    x, y, psi, u, v, r = plant.x[0]
    ground = (u * math.cos(psi) - v * math.sin(psi), u * math.sin(psi) + v * math.cos(psi))
    np.testing.assert_allclose(ground, Vc, atol=1e-9)
    assert abs(r) < 1e-6           # no relative velocity left, so no Munk moment (it turned the hull while spinning up)
    np.testing.assert_allclose((x, y), np.array(Vc) * 100.0, atol=1.0)     # the spin-up lag: about Vc times 2-3 s


def test_a_scenario_current_reaches_the_plant_and_is_checked(tmp_path, line_path):
    import math
    from usv_formation.scenario import ScenarioError, load_scenario
    from usv_sim.core.world import build_plant
    p = tmp_path / "c.yaml"
    p.write_text(f"base: {line_path}\nenvironment: {{current: {{speed: 0.2, direction: pi/2}}}}\n")
    s = load_scenario(p)
    np.testing.assert_allclose(s.current, (0.0, 0.2), atol=1e-15)
    assert build_plant(s).backend == "python" and build_plant(load_scenario(line_path)).current is None
    p.write_text(f"base: {line_path}\nenvironment: {{current: {{speed: -1}}}}\n")
    with pytest.raises(ScenarioError, match=r"environment\.current\.speed: must be >= 0, got -1"):
        load_scenario(p)


def test_wind_loads_by_hand():
    """Blendermann's coefficients at the two angles one can do by hand: wind on the bow
    (a drag aft, no side force or moment) and on the port beam (a side force to starboard)."""
    from usv_sim.core.wind import RHO_AIR, Wind, loads
    w = Wind(speed=10.0, direction=math.pi)                  # blowing towards the west: on the bow of a hull facing east
    at_rest = np.zeros(6)
    q = 0.5 * RHO_AIR * 100.0
    assert_allclose(loads(at_rest, 10.0, w), [q * -0.55 * w.frontal_area, 0.0, 0.0], atol=1e-12)
    beam = Wind(speed=10.0, direction=-math.pi / 2)          # blowing towards the south: from port
    f = loads(at_rest, 10.0, beam)
    assert_allclose(f[:2], [0.0, q * -0.90 * beam.lateral_area], atol=1e-12)
    # moving into still air is a head wind of the same speed
    moving = np.array([0.0, 0.0, 0.0, 10.0, 0.0, 0.0])
    assert_allclose(loads(moving, 0.0, w), loads(at_rest, 10.0, w), atol=1e-12)


def test_gusts_have_their_std_and_time_constant():
    from usv_sim.core.wind import Gusts, Wind
    w = Wind(speed=5.0, gust_std=1.5, gust_time_constant=4.0)
    g = Gusts(w, 0.1, [3])
    series = []
    for _ in range(200_000):
        series.append(g.speed()[0])
        g.advance()
    s = np.array(series) - 5.0
    assert s.std() == pytest.approx(1.5, rel=0.05)
    lag = 40                                                  # one time constant
    rho = np.corrcoef(s[:-lag], s[lag:])[0, 1]
    assert rho == pytest.approx(math.exp(-1.0), abs=0.05)


def test_a_scenario_wind_reaches_the_plant_and_the_batch_draws_its_gusts_as_a_single_run(tmp_path, line_path):
    import dataclasses
    from usv_formation.core.batch import run_batch
    from usv_formation.core.runner import run_headless
    from usv_formation.scenario import ScenarioError, load_scenario
    from usv_sim.core.world import build_plant
    p = tmp_path / "w.yaml"
    p.write_text(f"base: {line_path}\nduration: 6.0\n"
                 "environment: {wind: {speed: 8.0, direction: 0.5, gust_std: 2.0, gust_time_constant: 3.0}}\n")
    s = load_scenario(p)
    assert s.wind.speed == 8.0 and build_plant(s).backend == "python"
    batch = run_batch(s, [4, 5])
    for seed, m in zip([4, 5], batch):
        single = run_headless(dataclasses.replace(s, seed=seed)).metrics
        for name, v in single["vessels"].items():
            assert m["vessels"][name]["final_error_m"] == pytest.approx(v["final_error_m"], rel=1e-9), (seed, name)
    calm = run_headless(dataclasses.replace(s, wind=dataclasses.replace(s.wind, speed=0.0, gust_std=0.0))).metrics
    assert calm["vessels"]["leader"]["final_error_m"] != pytest.approx(
        batch[0]["vessels"]["leader"]["final_error_m"], rel=1e-3)
    p.write_text(f"base: {line_path}\nenvironment: {{wind: {{speed: 8, gust_time_constant: 0}}}}\n")
    with pytest.raises(ScenarioError, match=r"environment\.wind\.gust_time_constant: must be > 0, got 0"):
        load_scenario(p)
