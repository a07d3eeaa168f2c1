"""Waves (usv_sim.core.waves): the spectrum, the Froude-Krylov loads, the mean drift, the scenario."""
import math

import numpy as np
import pytest

from usv_sim.core.waves import G, RHO_WATER, Sea, Waves, components, spectrum


def _m0(w: Waves, lo=0.05, hi=60.0, n=400_000):
    om = np.linspace(lo, hi, n)
    return np.trapezoid(spectrum(om, w), om)


def test_pierson_moskowitz_integrates_to_its_significant_height():
    """gamma = 1: the spectrum's zeroth moment is H_s^2 / 16 exactly (H_s = 4 sqrt(m0))."""
    w = Waves(significant_height=0.05, peak_period=1.2, gamma=1.0)
    assert 4.0 * math.sqrt(_m0(w)) == pytest.approx(0.05, rel=1e-4)


def test_jonswap_integrates_to_its_significant_height_within_its_normalisation():
    """gamma = 3.3: the factor 1 - 0.287 ln(gamma) keeps H_s within 1 % (DNV-RP-C205)."""
    w = Waves(significant_height=0.05, peak_period=1.2, gamma=3.3)
    assert 4.0 * math.sqrt(_m0(w)) == pytest.approx(0.05, rel=0.01)
    wp = 2 * math.pi / 1.2
    om = np.linspace(0.3 * wp, 3 * wp, 20001)
    assert om[np.argmax(spectrum(om, w))] == pytest.approx(wp, rel=1e-3)     # the peak at T_p


def test_the_components_carry_the_sea_states_energy():
    w = Waves(significant_height=0.03, peak_period=1.0, components=60)
    om, dw, zeta, k = components(w)
    assert 4.0 * math.sqrt(np.sum(zeta ** 2) / 2) == pytest.approx(0.03, rel=0.02)
    np.testing.assert_allclose(k, om ** 2 / G)                    # deep water


def _pressure_loads(sea: Sea, t, state, n=400):
    """The Froude-Krylov loads by brute force: the undisturbed pressure summed over a fine grid
    of the box's four walls, depth integrated exactly."""
    w, (x0, y0, psi) = sea.w, state[:3]
    L, B, b = w.length, w.beam, w.direction
    c, s = math.cos(psi), math.sin(psi)

    def p(xb, yb):     # rho g sum zeta D_i cos(theta) at body points (depth-integrated pressure)
        X, Y = x0 + xb * c - yb * s, y0 + xb * s + yb * c
        th = sea.k * ((X * math.cos(b) + Y * math.sin(b))[..., None]) - sea.omega * t + sea.phase[0]
        return RHO_WATER * G * np.sum(sea.zeta * sea.depth * np.cos(th), axis=-1)

    xs = (np.arange(n) + 0.5) / n * L - L / 2
    ys = (np.arange(n) + 0.5) / n * B - B / 2
    dx, dy = L / n, B / n
    stern, bow = p(np.full(n, -L / 2), ys), p(np.full(n, L / 2), ys)
    port_side, star = p(xs, np.full(n, -B / 2)), p(xs, np.full(n, B / 2))
    fx = np.sum(stern - bow) * dy
    fy = np.sum(port_side - star) * dx
    mz = np.sum(xs * (port_side - star)) * dx - np.sum(ys * (stern - bow)) * dy
    return np.array([fx, fy, mz])


@pytest.mark.parametrize("heading", [0.0, 0.4, 1.2, math.pi / 2, 2.5, -2.0])
def test_froude_krylov_closed_form_equals_the_pressure_integral(heading):
    w = Waves(significant_height=0.04, peak_period=1.1, direction=0.3, components=12)
    sea = Sea(w, [5])
    sea.drift[:] = 0.0                                            # first order only
    state = np.array([[1.7, -0.6, heading, 0.0, 0.0, 0.0]])
    for t in (0.0, 0.37, 2.9):
        ours = sea.loads(t, state, np.zeros(1, int))[0]
        ref = _pressure_loads(sea, t, state[0])
        np.testing.assert_allclose(ours, ref, rtol=2e-4, atol=1e-6 * np.abs(ref).max())


def test_head_seas_give_no_sway_or_yaw_and_beam_seas_no_surge():
    w = Waves(significant_height=0.04, peak_period=1.1, direction=0.0)
    sea = Sea(w, [1])
    sea.drift[:] = 0.0
    head = sea.loads(0.7, np.array([[0.0, 0.0, 0.0, 0, 0, 0]]), np.zeros(1, int))[0]
    beam = sea.loads(0.7, np.array([[0.0, 0.0, math.pi / 2, 0, 0, 0]]), np.zeros(1, int))[0]
    assert abs(head[0]) > 0.1 and abs(head[1]) < 1e-12 and abs(head[2]) < 1e-12
    assert abs(beam[0]) < 1e-12 and abs(beam[1]) > 0.1 and abs(beam[2]) < 1e-12


def test_the_mean_drift_is_what_is_left_on_average_and_pushes_along_the_waves():
    """Over many wave periods the first-order loads average out; the mean is the drift force,
    sum 1/2 rho g zeta_i^2 W (1 - exp(-2 k_i T)) along the waves (here beam on: W = L)."""
    w = Waves(significant_height=0.05, peak_period=1.0, direction=math.pi / 2)
    sea = Sea(w, [3])
    x = np.array([[0.0, 0.0, 0.0, 0, 0, 0]])
    t = np.arange(0.0, 600.0, 0.01)
    mean_fy = np.mean([sea.loads(tt, x, np.zeros(1, int))[0, 1] for tt in t[::7]])
    expect = w.length * np.sum(0.5 * RHO_WATER * G * sea.zeta ** 2 * (1 - np.exp(-2 * sea.k * w.draft)))
    assert mean_fy == pytest.approx(expect, rel=0.05) and expect > 0


def test_a_scenario_sea_reaches_the_plant_and_breaking_waves_are_refused(tmp_path, line_path):
    from usv_formation.scenario import ScenarioError, load_scenario
    from usv_sim.core.world import build_plant
    p = tmp_path / "w.yaml"
    p.write_text(f"base: {line_path}\nenvironment: {{waves: {{significant_height: 0.03, peak_period: 1.0}}}}\n")
    s = load_scenario(p)
    plant = build_plant(s)
    assert plant.backend == "python" and plant.waves.significant_height == 0.03
    calm = build_plant(load_scenario(line_path))
    assert not np.array_equal(plant.true_disturbance(), calm.true_disturbance())
    p.write_text(f"base: {line_path}\nenvironment: {{waves: {{significant_height: 0.5, peak_period: 1.0}}}}\n")
    with pytest.raises(ScenarioError, match=r"environment\.waves\.significant_height: .*steepness .* 1/7"):
        load_scenario(p)
    p.write_text(f"base: {line_path}\nenvironment: {{waves: {{significant_height: 0.03, peak_period: 0.1}}}}\n")
    with pytest.raises(ScenarioError, match=r"environment\.waves\.peak_period: must be >= 0\.3"):
        load_scenario(p)
