"""The compiled kernels (plant_native.c, dssmc_native.c) against their Python references.

The C does the same IEEE-754 operations in the same order with the same libm, so
everything here is compared for exact equality: a difference in the last bit is a
bug (an operation reordered, a term dropped), not rounding.
"""
import math

import numpy as np
import pytest

from usv_formation.core import dssmc_native
from usv_formation.core.dssmc import ControllerConfig, DSSMCController, Gains
from usv_formation.core.dssmc_native import NativeDSSMCController
from usv_formation.core.formation import make_controller
from usv_formation.core.geometry import Reference
from usv_formation.core.runner import run_headless
from usv_sim.core import native
from usv_sim.core.actuator import ActuatorLimits
from usv_sim.core.disturbance import AxisDisturbance, DisturbanceSpec, FleetDisturbance, Sinusoid
from usv_sim.core.model import VesselParams, dynamics, rk4_step
from usv_sim.core.plant import DivergenceError, FleetPlant, MeasurementNoise
from usv_formation.scenario import load_scenario, parse_scenario, read_scenario_data
from usv_sim.core.world import build_plant

P = VesselParams()
LIM = ActuatorLimits(30.0, 10.0, 150.0, 100.0)


@pytest.fixture(autouse=True)
def _fresh_native(monkeypatch):
    """Each test chooses USV_NATIVE itself; forget libraries loaded under another setting."""
    monkeypatch.delenv("USV_NATIVE", raising=False)
    native.forget()
    yield
    native.forget()


def _random_fleet(n, k_terms, rng, substeps=1):
    specs = [DisturbanceSpec(*[AxisDisturbance(rng.normal(), tuple(
        Sinusoid(*rng.uniform(0.0, 3.0, 3)) for _ in range(k_terms))) for _ in range(3)]) for _ in range(n)]
    params = [P.scaled(rng.uniform(0.8, 1.2, 3), rng.uniform(0.8, 1.2, 6)) for _ in range(n)]
    x0 = rng.uniform(-5.0, 5.0, (n, 6)) * [10, 10, 1, 0.3, 0.3, 0.3]
    lims = [ActuatorLimits(*rng.uniform([20, 5, 50, 50], [40, 15, 200, 150])) for _ in range(n)]

    def make(use_native):
        return FleetPlant([f"v{i}" for i in range(n)], x0, params, lims, FleetDisturbance(specs), 0.01,
                          substeps, MeasurementNoise(position=0.1, heading=0.01), noise_seed=7,
                          use_native=use_native)
    return make(True), make(False)


@pytest.mark.parametrize("n,k_terms,substeps", [(3, 1, 1), (5, 3, 2), (2, 7, 1), (1, 0, 3)])
def test_plant_step_equals_python_bit_for_bit(n, k_terms, substeps):
    rng = np.random.default_rng(n * 10 + k_terms)
    c, py = _random_fleet(n, k_terms, rng, substeps)
    assert (c.backend, py.backend) == ("c", "python")
    for k in range(1500):
        tau = rng.uniform(-60.0, 60.0, (n, 2))
        if k % 97 == 5:
            tau[k % n, k % 2] = np.nan if k % 2 else np.inf      # refused command: zero thrust
        np.testing.assert_array_equal(c.measure(), py.measure())
        np.testing.assert_array_equal(c.true_disturbance(), py.true_disturbance())
        np.testing.assert_array_equal(c.step(tau), py.step(tau))
        np.testing.assert_array_equal(c.x, py.x)
        assert c.t == py.t and c.k == py.k


def test_plant_with_eight_or_more_sinusoids_runs_the_python_reference():
    """numpy regroups long sums (pairwise); the C sums in order, so it steps aside."""
    c, _ = _random_fleet(2, 8, np.random.default_rng(0))
    assert c.backend == "python"


def test_plant_divergence_names_the_same_vessel_quantity_and_step():
    errors = []
    for use_native in (True, False):
        plant = FleetPlant(["a", "b"], np.zeros((2, 6)), [P, P], [ActuatorLimits(1e9, 1e9, 1e12, 1e12)] * 2,
                           FleetDisturbance([DisturbanceSpec()] * 2), 0.01, use_native=use_native)
        with pytest.raises(DivergenceError) as exc:
            for _ in range(1000):
                plant.step([[0.0, 0.0], [1e7, 0.0]])
        errors.append(str(exc.value))
    assert errors[0] == errors[1] and "'b'" in errors[0] and ": u =" in errors[0]


CONFIGS = [ControllerConfig(), ControllerConfig(use_lvtd=False), ControllerConfig(anti_windup=True),
           ControllerConfig(sway_estimate_in_vdot=True, alpha_u_min=0.5, observer_bandwidth=(3.0, 5.0, 20.0)),
           ControllerConfig(position_integral=0.2, position_integral_zone=1.0),
           ControllerConfig(position_integral=0.2, position_integral_zone=1.0, position_integral_form="reference"),
           ControllerConfig(forward_only=True, alpha_u_min=0.3), ControllerConfig(soft_start_s=3.0),
           ControllerConfig(soft_start_s=3.0, approach_gain=1.5, approach_s=5.0)]


@pytest.mark.parametrize("cfg", CONFIGS, ids=["default", "no-lvtd", "anti-windup", "sway-estimate",
                                              "position-integral", "position-integral-reference", "forward-only",
                                              "soft-start", "approach"])
def test_controller_step_equals_python_bit_for_bit(cfg):
    """Closed loop on a line with a disturbance, saturating at first: commands and every term equal."""
    gains = Gains(T1=1e-5, T2=1e-5, lambda3=0.55)
    c = NativeDSSMCController(gains, LIM, P, cfg, 0.01)
    py = DSSMCController(gains, LIM, P, cfg, 0.01)
    x = np.array([0.0, 6.0, 0.4, 0.2, -0.1, 0.05])
    d = np.array([1.0, 0.3, 1.0])
    for k in range(2000):
        t = k * 0.01
        ref = Reference(t, 0.5 * math.sin(0.1 * t), 1.0, 0.05 * math.cos(0.1 * t), 0.0, -0.005 * math.sin(0.1 * t))
        tau = c.step(tuple(x), ref)
        assert tau == py.step(tuple(x), ref), k
        assert c.terms == py.terms and c.d_hat == py.d_hat
        assert c.model_acceleration(tuple(x), tau) == py.model_acceleration(tuple(x), tau)
        if k == 700:
            for ctrl in (c, py):
                ctrl.set_gains(k1=2.0, T1=0.05, lambda2=10.0)
        if k == 1500:
            tracked = math.hypot(c.terms["xe"], c.terms["ye"])
            c.reset(), py.reset()
        x = rk4_step(dynamics, t, x, 0.01, np.array(tau), d + np.array([4 * math.sin(0.5 * t), 0, 0]), P)
    assert tracked < 2.0         # from 6 m: the loop did track (not two idle runs compared)


@pytest.mark.parametrize("name", ["circle_parallel", "straight_triangle", "straight_triangle_noise",
                                  "circle_parallel+leader_position_integral"])
@pytest.mark.parametrize("lvtd", [True, False])
def test_headless_run_equals_python_reference(name, lvtd, monkeypatch, repo):
    """(`+KEY`: with that controller option on: its state and branches in both.)"""
    name, _, option = name.partition("+")
    data = read_scenario_data(repo / "scenarios" / f"{name}.yaml")
    if option:
        data["controller"] = {**data.get("controller", {}), option: 0.05, "position_integral_zone": 2.0}
    scenario = parse_scenario(data, name)
    monkeypatch.setenv("USV_NATIVE", "on")
    assert build_plant(scenario).backend == "c"
    assert isinstance(make_controller(scenario, scenario.leader), NativeDSSMCController)
    fast = run_headless(scenario, lvtd, steps=3000)
    monkeypatch.setenv("USV_NATIVE", "off")
    native.forget()
    assert build_plant(scenario).backend == "python"
    assert type(make_controller(scenario, scenario.leader)) is DSSMCController
    ref = run_headless(scenario, lvtd, steps=3000)
    np.testing.assert_array_equal(fast.series, ref.series)
    assert fast.metrics == ref.metrics


def test_native_mode_errors_are_clear(monkeypatch, tmp_path):
    monkeypatch.setenv("USV_NATIVE", "maybe")
    with pytest.raises(native.NativeBuildError, match="USV_NATIVE='maybe': expected auto, 0/off or 1/on"):
        native.mode()
    # a compiler that fails: 'auto' falls back to Python with a warning, 'on' names the source
    monkeypatch.setenv("USV_NATIVE_CACHE", str(tmp_path / "cache"))
    monkeypatch.setenv("CC", "false")
    monkeypatch.setenv("USV_NATIVE", "auto")
    with pytest.warns(RuntimeWarning, match="running the Python reference instead"):
        assert dssmc_native.native_lib() is None
    native.forget()
    monkeypatch.setenv("USV_NATIVE", "on")
    with pytest.raises(native.NativeBuildError, match=r"dssmc_native\.c: false failed"):
        dssmc_native.native_lib()
    with pytest.raises(native.NativeBuildError, match="switched off"):
        monkeypatch.setenv("USV_NATIVE", "off")
        native.forget()
        NativeDSSMCController(Gains(), LIM, P, ControllerConfig(), 0.01)


def test_compiled_library_is_cached_by_source_hash(monkeypatch, tmp_path):
    monkeypatch.setenv("USV_NATIVE_CACHE", str(tmp_path))
    monkeypatch.setenv("USV_NATIVE", "on")
    assert dssmc_native.native_lib() is not None
    built = sorted(p.name for p in tmp_path.iterdir())
    assert len(built) == 1 and built[0].startswith("dssmc_native-") and built[0].endswith(".so")
    native.forget()
    monkeypatch.setenv("CC", "false")        # a second load compiles nothing
    assert dssmc_native.native_lib() is not None
