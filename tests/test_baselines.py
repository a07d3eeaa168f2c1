"""The baseline laws (core/baselines.py, core/nmpc.py): hand-checked steps, limits, bad input,
closed loops on a paper case, the solver-failure rule, and the scenario's `controller.law`."""
import dataclasses
import json
import math

import numpy as np
import pytest
import yaml

from usv_formation.core import nmpc
from usv_formation.core.baselines import Backstepping, PidLos
from usv_formation.core.batch import run_batch
from usv_formation.core.dssmc import ARRAY_MATH
from usv_formation.core.geometry import Reference
from usv_formation.core.laws import LAW_GAINS, BacksteppingGains, NmpcGains, PidLosGains
from usv_formation.core.runner import run_headless
from usv_formation.headless import main as simulate_main
from usv_formation.scenario import ScenarioError, load_scenario, parse_scenario, read_scenario_data
from usv_sim.core.actuator import ActuatorLimits
from usv_sim.core.model import VesselParams

MODEL = VesselParams()
WIDE = ActuatorLimits(tau_u_max=1e3, tau_r_max=1e3, dtau_u_max=1e7, dtau_r_max=1e7)   # never limits here
TIGHT = ActuatorLimits(tau_u_max=5.0, tau_r_max=2.0, dtau_u_max=20.0, dtau_r_max=10.0)
H = 0.01
LAWS = ("pid_los", "backstepping", "nmpc")


def make(law, limits=WIDE, **gains):
    g = LAW_GAINS[law](**gains)
    cls = {"pid_los": PidLos, "backstepping": Backstepping, "nmpc": nmpc.Nmpc}[law]
    return cls(g, limits, MODEL, (10.0, 10.0, 10.0), H)


def law_yaml(law, **gains) -> str:
    """A scenario's controller section for `law` with its default gains (and `gains` over them)."""
    g = dataclasses.asdict(LAW_GAINS[law](**gains))
    return yaml.safe_dump({"controller": {"law": law, law: g}}, default_flow_style=False)


def test_pid_los_first_step_by_hand():
    """At rest at the origin, heading 0, the point at rest at (3, 4): constant bearing gives
    v_d = U_a (3, 4) / sqrt(25 + delta^2), course atan2(4, 3), surge |v_d| cos(course)."""
    g = PidLosGains()
    tau_u, tau_r = make("pid_los").step((0.0, 0.0, 0.0, 0.0, 0.0, 0.0), Reference(3.0, 4.0, 0.0, 0.0, 0.0, 0.0))
    k = g.U_a / math.sqrt(25.0 + g.delta ** 2)
    chi = math.atan2(4.0, 3.0)
    u_d = 5.0 * k * math.cos(chi)
    assert tau_u == pytest.approx((g.kff_u + g.kp_u) * u_d, rel=1e-12)
    assert tau_r == pytest.approx(g.kp_psi * chi, rel=1e-12)       # r_d = 0 (no acceleration), r = 0


def test_backstepping_first_steps_by_hand():
    """Ahead on the x axis: u_d = k_p 10 / sqrt(100 + C), no turn; to port: psi_d = pi/2 and
    the yaw law of step 3 with the command filters' first outputs."""
    g, m = BacksteppingGains(), MODEL
    k = g.k_p / math.sqrt(100.0 + g.C)
    tau_u, tau_r = make("backstepping").step((0.0,) * 6, Reference(10.0, 0.0, 0.0, 0.0, 0.0, 0.0))
    assert tau_u == pytest.approx(m.m11 * g.k_u * 10.0 * k, rel=1e-12)   # z_u = -u_d, u_d' = 0
    assert tau_r == pytest.approx(0.0, abs=1e-12)
    _, tau_r = make("backstepping").step((0.0,) * 6, Reference(0.0, 10.0, 0.0, 0.0, 0.0, 0.0))
    z_psi = -math.pi / 2
    a = -g.k_psi * z_psi                           # r_d's filter input (psi_d' = 0 at its first step)
    R, R_dot = H * a / (g.T_f + H), a / (g.T_f + H)
    assert tau_r == pytest.approx(m.m33 * (R_dot + g.k_r * R) - z_psi, rel=1e-12)


def test_nmpc_at_rest_on_its_point_commands_nothing():
    c = make("nmpc", limits=ActuatorLimits(30.0, 20.0, 150.0, 100.0))
    tau = c.step((0.0,) * 6, Reference(0.0, 0.0, 0.0, 0.0, 0.0, 0.0))
    assert np.allclose(tau, 0.0, atol=1e-6) and c.stats()["solver_failures"] == 0


def test_nmpc_plans_within_the_limits():
    """A point 5 m ahead: the plan's first command pushes forward, no more than the rate limit
    allows over one MPC period; the applied command ramps to it at the control rate."""
    lim = ActuatorLimits(30.0, 20.0, 150.0, 100.0)
    c = make("nmpc", limits=lim)
    ref = Reference(5.0, 0.0, 0.5, 0.0, 0.0, 0.0)
    first = c.step((0.0,) * 6, ref)
    assert 0.0 < c.command[0] <= lim.dtau_u_max * c.g.period + 1e-6
    assert first[0] == pytest.approx(min(c.command[0], lim.dtau_u_max * H))
    assert abs(c.command[1]) <= lim.dtau_r_max * c.g.period + 1e-6


@pytest.mark.parametrize("law", LAWS)
def test_commands_respect_magnitude_and_rate_limits(law):
    rng = np.random.default_rng(3)
    c = make(law, limits=TIGHT)
    prev = (0.0, 0.0)
    for k in range(40):
        state = tuple(rng.normal(0.0, [20, 20, 3, 2, 1, 1]))
        ref = Reference(*rng.normal(0.0, [30, 30, 2, 2, 1, 1]))
        tau = c.step(state, ref)
        assert abs(tau[0]) <= TIGHT.tau_u_max and abs(tau[1]) <= TIGHT.tau_r_max
        assert abs(tau[0] - prev[0]) <= TIGHT.dtau_u_max * H + 1e-12
        assert abs(tau[1] - prev[1]) <= TIGHT.dtau_r_max * H + 1e-12
        prev = tau


@pytest.mark.parametrize("law", LAWS)
def test_no_nan_from_degenerate_or_bad_input(law):
    """On its point at rest (no course to steer), heading at +-pi, and a NaN state: every
    command finite (a non-finite input is no thrust; the MPC counts a failed solve)."""
    c = make(law, limits=TIGHT)
    cases = [((0.0,) * 6, Reference(0.0, 0.0, 0.0, 0.0, 0.0, 0.0)),
             ((1.0, 0.0, math.pi, 0.0, 0.0, 0.0), Reference(0.0, 0.0, -1.0, 1e-9, 0.0, 0.0)),
             ((1.0, 0.0, -math.pi, 0.0, 0.0, 0.0), Reference(0.0, 0.0, -1.0, -1e-9, 0.0, 0.0)),
             ((float("nan"), 0.0, 0.0, 0.0, 0.0, 0.0), Reference(1.0, 0.0, 0.0, 0.0, 0.0, 0.0))]
    for state, ref in cases:
        for _ in range(10):
            tau = c.step(state, ref)
            assert all(math.isfinite(t) for t in tau), (state, tau)
    if law == "nmpc":
        assert c.stats()["solver_failures"] >= 1


def test_the_array_laws_equal_their_scalar_runs():
    """pid_los and backstepping on a batch (ARRAY_MATH) step each run as the scalar law does."""
    rng = np.random.default_rng(5)
    for law, cls in (("pid_los", PidLos), ("backstepping", Backstepping)):
        g = LAW_GAINS[law]()
        batch = cls(g, TIGHT, MODEL, (10.0, 10.0, 10.0), H, ARRAY_MATH)
        single = [cls(g, TIGHT, MODEL, (10.0, 10.0, 10.0), H) for _ in range(3)]
        for k in range(20):
            states, refs = rng.normal(0, 3, (6, 3)), rng.normal(0, 3, (6, 3))
            tb = batch.step(tuple(states), Reference(*refs))
            for r, c in enumerate(single):
                ts = c.step(tuple(states[:, r]), Reference(*refs[:, r]))
                assert np.allclose([tb[0][r], tb[1][r]], ts, rtol=1e-12, atol=1e-12), (law, k)


def test_a_failed_solve_holds_then_zero_thrust_and_is_counted(monkeypatch):
    """After a failed solve the last feasible command is held until it is hold_s old, then
    zero thrust until a solve succeeds; failures, held and zeroed time are counted."""
    lim = ActuatorLimits(30.0, 20.0, 1e6, 1e6)
    c = make("nmpc", limits=lim, hold_s=0.25)
    ref = Reference(5.0, 2.0, 0.5, 0.0, 0.0, 0.0)
    for _ in range(10):                                    # one good solve
        good = c.step((0.0,) * 6, ref)
    assert c.stats()["solver_failures"] == 0 and good != (0.0, 0.0)

    class Failing:
        def __call__(self, **kw):
            return {"x": np.zeros_like(kw["x0"])}

        def stats(self):
            return {"success": False}

    monkeypatch.setattr(c, "solver", Failing())
    seen = [c.step((0.0,) * 6, ref) for _ in range(60)]     # steps 10..69: a failed solve every 0.1 s
    assert seen[:16] == [good] * 16                          # held while at most 0.25 s old (steps 10..25)
    assert seen[16] != good and all(t == (0.0, 0.0) for t in seen[17:])   # then ramps down to nothing
    s = c.stats()
    assert s["solver_failures"] == 6 and s["held_s"] == pytest.approx(0.16) and s["zero_thrust_s"] == pytest.approx(0.44)


def _variant(tmp_path, base, text, name="variant.yaml"):
    p = tmp_path / name
    p.write_text(f"base: {base}\n{text}\n")
    return p


@pytest.mark.parametrize("law", LAWS)
def test_closed_loop_on_case_1(tmp_path, circle_path, law):
    """Each law, default gains, on the paper's case 1 (60 s): every vessel closes on its point
    from the paper's starts, with the limits held."""
    sc = load_scenario(_variant(tmp_path, circle_path, f"duration: 60.0\n{law_yaml(law)}"))
    result = run_headless(sc)
    m = result.metrics
    start = result.series[0, :, -1]
    for i, (name, v) in enumerate(m["vessels"].items()):
        assert v["final_error_m"] < 0.5 * start[i] and v["final_error_m"] < 1.5, (law, name, v)
        lim = sc.vessels[i].limits
        assert v["max_abs_tau_u"] <= lim.tau_u_max and v["max_abs_tau_r"] <= lim.tau_r_max
    assert m["vessels"]["leader"]["steady_rms_error_m"] < 0.3, law
    if law == "nmpc":
        assert m["vessels"]["leader"]["controller"]["solver_failures"] == 0


@pytest.mark.parametrize("law", ("pid_los", "nmpc"))
def test_the_batch_runs_a_baseline_as_single_runs_do(tmp_path, line_path, law):
    p = _variant(tmp_path, line_path, f"duration: 4.0\nplant_error: {{mass: 0.2, damping: 0.2}}\n{law_yaml(law)}")
    sc = load_scenario(p)
    batch = run_batch(sc, [1, 2])
    for m, seed in zip(batch, (1, 2)):
        single = run_headless(dataclasses.replace(sc, seed=seed)).metrics
        assert m["formation"]["steady_rms_error_m"] == pytest.approx(single["formation"]["steady_rms_error_m"],
                                                                     rel=1e-9)
        assert m["vessels"]["leader"].get("controller") == single["vessels"]["leader"].get("controller")


@pytest.mark.parametrize("text, field", [
    ("controller: {law: lqr}", "controller.law: must be one of dssmc, pid_los, backstepping, nmpc"),
    ("controller: {law: pid_los}", "controller.pid_los: missing: law pid_los needs its gains here"),
    ("controller: {law: backstepping, backstepping: {k_p: 1.0}}", "controller.backstepping.C: missing"),
    ("controller: {law: nmpc, nmpc: {period: 0.1, horizon: 2.5, q_pos: 1, q_vel: 1, r_rate: 1, r_effort: 1, "
     "hold_s: 1, max_iter: 10}}", "controller.nmpc.horizon: must be an integer"),
    ("controller: {law: pid_los, pid_los: {U_a: 0, delta: 1, kff_u: 0, kp_u: 1, ki_u: 1, kp_psi: 1, ki_psi: 1, "
     "kd_psi: 1}}", "controller.pid_los.U_a"),
])
def test_a_bad_law_section_is_one_line_naming_the_field(tmp_path, circle_path, text, field):
    p = _variant(tmp_path, circle_path, text)
    with pytest.raises(ScenarioError) as err:
        load_scenario(p)
    assert field in str(err.value) and str(p) in str(err.value) and "\n" not in str(err.value)


def test_an_mpc_period_off_the_control_grid_is_refused(tmp_path, circle_path):
    p = _variant(tmp_path, circle_path, law_yaml("nmpc", period=0.015))
    with pytest.raises(ScenarioError, match=r"controller\.nmpc\.period: must be a whole number of control periods"):
        run_headless(load_scenario(p), steps=1)


def test_an_mpc_horizon_it_cannot_hold_is_one_line(tmp_path, circle_path, capsys):
    """A 400-step horizon solved every control period (10 ms) cannot keep up: simulate stops
    after the first solves with one line naming controller.nmpc.horizon, exit 2."""
    p = _variant(tmp_path, circle_path, "duration: 1.0\n" + law_yaml("nmpc", period=0.01, horizon=400))
    assert simulate_main([str(p), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("error: ") and "controller.nmpc.horizon: 400 steps take" in err and "\n" not in err


def test_the_paper_scenarios_still_run_the_dssmc(repo):
    for name in ("circle_parallel", "straight_triangle"):
        assert load_scenario(repo / "scenarios" / f"{name}.yaml").controller["law"] == "dssmc"


@pytest.mark.parametrize("case", ("circle_parallel", "straight_triangle"))
@pytest.mark.parametrize("law", LAWS)
def test_the_shipped_law_files_are_the_paper_case_with_another_law(repo, case, law):
    data = read_scenario_data(repo / "scenarios" / f"{case}_{law}.yaml")
    paper = read_scenario_data(repo / "scenarios" / f"{case}.yaml")
    assert {k for k in set(data) | set(paper) if data.get(k) != paper.get(k)} <= {"name", "controller"}
    sc = parse_scenario(data, f"{case}_{law}")
    assert sc.controller["law"] == law and set(sc.controller[law]) == set(dataclasses.asdict(LAW_GAINS[law]()))


@pytest.mark.integration
@pytest.mark.parametrize("law", LAWS)
def test_a_law_through_the_ros_graph_equals_the_headless_run(tmp_path, circle_path, law):
    """The leader and follower nodes run the scenario's law: the lock-step graph gives the
    headless numbers bit for bit (the MPC's counts are in the headless metrics only)."""
    from rosutil import private_domain
    from test_ros_graph import assert_same_metrics
    from usv_formation.inprocess import run_graph
    p = _variant(tmp_path, circle_path, "duration: 2.0\n" + law_yaml(law))
    with private_domain() as domain:
        assert run_graph(p, domain, tmp_path / "metrics.json") == 0
    ros = json.loads((tmp_path / "metrics.json").read_text())
    headless = run_headless(load_scenario(p)).metrics
    for v in headless["vessels"].values():
        v.pop("controller", None)
    assert_same_metrics(ros, headless, tol=0.0)
