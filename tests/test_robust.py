"""The robust scenarios (docs/robust.md): the paper's cases with other options and gains only,
and scripts/levers.sh's table."""
import json
from pathlib import Path

import pytest

from usv_formation import levers
from usv_formation.scenario import load_scenario, parse_scenario, read_scenario_data

from refusals import assert_refused

CASES = ("circle_parallel", "straight_triangle")


@pytest.mark.unit
@pytest.mark.parametrize("suffix", ["_robust", "_robust_rtk", "_robust_mb"])
@pytest.mark.parametrize("case", CASES)
def test_a_robust_scenario_is_the_paper_case_with_other_options_and_gains(repo, case, suffix):
    """_robust: tuned on the exact state; _robust_rtk: tuned on RTK sensing through the EKF, and
    it runs with those sensors; _robust_mb: on standalone receivers with a moving-base RTK,
    scored in a 1 m band."""
    paper, robust = (read_scenario_data(repo / "scenarios" / f"{case}{s}.yaml") for s in ("", suffix))
    assert robust["name"] == f"{case}{suffix}"
    for key in set(paper) | set(robust):
        if key not in ("name", "controller", "vessels", "sensors") + (("band_m",) if suffix == "_robust_mb" else ()):
            assert robust.get(key) == paper.get(key), key          # path, disturbance, model, timing ...
    for pv, rv in zip(paper["vessels"], robust["vessels"], strict=True):
        assert {k: v for k, v in rv.items() if k != "gains"} == {k: v for k, v in pv.items() if k != "gains"}
    sc = load_scenario(repo / "scenarios" / f"{case}{suffix}.yaml")
    assert sc.lvtd                                                  # the method keeps its LVTD
    preset = {"_robust": "ideal", "_robust_rtk": "rtk", "_robust_mb": "standalone"}[suffix]
    assert sc.sensors.preset == preset and (sc.controller["estimator"] == "ekf") == (preset != "ideal")
    assert sc.sensors.gnss.moving_base == (suffix == "_robust_mb")
    if suffix == "_robust_mb":      # the RTK file's configuration, its leader softer and not integrating
        rtk = read_scenario_data(repo / "scenarios" / f"{case}_robust_rtk.yaml")
        # its own noise model, no integral (so no form), its own forward_only (case 1: off)
        mine = ("estimator_gnss_std", "leader_position_integral", "position_integral_form", "forward_only")
        assert {k: v for k, v in robust["controller"].items() if k not in mine} == \
            {k: v for k, v in rtk["controller"].items() if k not in mine}
        assert sc.controller["leader_position_integral"] == 0.0
        assert sc.controller["forward_only"] is (case == "straight_triangle")   # case 1's backs onto its slot
        assert sc.band_m == 1.0 and sc.controller["estimator_gnss_std"] > sc.sensors.gnss.noise_std
        assert robust["vessels"][0]["gains"]["k1"] < rtk["vessels"][0]["gains"]["k1"]


# docs/robust.md's targets without noise: (settled by [s], steady formation RMS [m])
NO_NOISE_TARGETS = {"circle_parallel": (20.0, 0.02), "straight_triangle": (20.0, 0.01)}


@pytest.mark.parametrize("case", CASES)
def test_the_exact_state_files_meet_the_targets_without_noise(repo, case):
    """Every vessel within the band by 20 s, the steady formation RMS at most 2 cm (circle) or
    1 cm (line), and the yaw moment's total variation at most the paper configuration's: the
    single run of levers.sh's table."""
    def run(suffix):
        r = levers.no_noise_run(read_scenario_data(repo / "scenarios" / f"{case}{suffix}.yaml"), case)
        return r["settle_max_s"], r["rms_max_m"], r["tau_r_tv"]
    settle, rms, tv = run("_robust")
    paper_tv = run("")[2]
    settle_max, rms_max = NO_NOISE_TARGETS[case]
    assert settle <= settle_max and rms <= rms_max and tv <= paper_tv, (settle, rms, tv / paper_tv)


@pytest.mark.unit
def test_case_1s_rtk_levers_include_the_ekfs_slow_sway_disturbance(repo):
    rtk, paper = (read_scenario_data(repo / "scenarios" / f"circle_parallel{s}.yaml") for s in ("_robust_rtk", ""))
    rows = levers.levers(rtk, paper)
    back = rows["the EKF's slow sway disturbance (estimator_disturbance_rate)"]
    d = json.loads(json.dumps(rtk))
    back(d)
    assert list(d["controller"]["estimator_disturbance_rate"]) == [3.0, 1.0, 3.0]      # the estimator's default


def test_the_lever_table_has_a_row_per_lever(tmp_path):
    assert levers.main(["--runs", "2", "--cases", "straight_triangle", "--workers", "1", "--out", str(tmp_path)]) == 0
    table = json.loads((tmp_path / "levers.json").read_text())["table"]["straight_triangle"]
    rows = list(table)
    assert rows[0] == "robust, as shipped" and rows[-1] == "the paper's configuration"
    assert any("lvtd_rr" in r for r in rows) and any("tried, not kept" in r for r in rows)
    assert not any("gains" in r for r in rows)          # case 2's robust file keeps the paper's gains
    assert table["the paper's configuration"]["tv_over_paper"] == 1.0
    for r in table.values():
        assert 0.0 <= r["mc_converged"] <= 1.0 and r["rms_max_m"] > 0


@pytest.mark.unit
def test_a_with_row_of_a_form_names_the_form_it_tries():
    """A lever row switched off names what the file has; a --with row of a form key sets
    another form, so its words must not name the file's (`with the complementary form ...
    (leader_heading_filter_form: "tracker")` read as the opposite of what ran); so must a
    --with row of the EKF's rates, whose words name the slow sway rate the files set."""
    assert levers.lever_name("leader_heading_filter_form") == "the complementary form of the heading filter"
    assert levers.lever_name("leader_heading_filter_form", tried=True) == "the heading filter in another form"
    assert levers.lever_name("position_integral_form", tried=True) == "the leader's integral in another form"
    assert levers.lever_name("estimator_disturbance_rate", tried=True) == "the EKF's disturbance rates"
    assert levers.lever_name("soft_start_s", tried=True) == levers.lever_name("soft_start_s")
    assert levers.lever_name("gains.eta1", tried=True) == "every vessel's gain eta1"
    assert levers.lever_name("leader.gains.C", tried=True) == "the leader's gain C"
    assert levers.lever_name("followers.gains.k1", tried=True) == "every follower's gain k1"


@pytest.mark.unit
def test_a_gain_key_sets_the_gain_of_the_vessels_it_names(circle_path):
    """--with gains.NAME: every vessel's; leader.gains.NAME: the leader's alone;
    followers.gains.NAME: every follower's; any other key: a controller option."""
    data = read_scenario_data(circle_path)
    C = [v["gains"]["C"] for v in data["vessels"]]
    assert [v["gains"]["C"] for v in levers.with_controller(data, "gains.C", 50.0)["vessels"]] == [50.0] * 3
    assert [v["gains"]["C"] for v in levers.with_controller(data, "leader.gains.C", 50.0)["vessels"]] == [50.0] + C[1:]
    assert [v["gains"]["C"] for v in levers.with_controller(data, "followers.gains.C", 50.0)["vessels"]] == C[:1] + [50.0] * 2
    assert levers.with_controller(data, "lvtd_rr", 21.5)["controller"]["lvtd_rr"] == 21.5
    assert [v["gains"]["C"] for v in data["vessels"]] == C         # the data given is not changed


def test_shipped_only_in_another_condition_and_band(tmp_path, capsys):
    out = tmp_path / "o"
    assert levers.main(["--runs", "1", "--cases", "straight_triangle", "--workers", "1", "--condition", "standalone",
                        "--band", "1.0", "--shipped-only", "--with", "lvtd_rr=20", "--out", str(out)]) == 0
    rep = json.loads((out / "levers.json").read_text())
    assert rep["condition"] == "standalone" and rep["band_m"] == 1.0
    table = rep["table"]["straight_triangle"]
    tried = "with the LVTD's rate (lvtd_rr: 20), tried, not kept"           # the --with row
    assert list(table) == ["robust, as shipped", tried, "the paper's configuration"]
    assert table[tried]["tau_r_tv"] != table["robust, as shipped"]["tau_r_tv"]      # it runs the changed file
    row = table["robust, as shipped"]
    assert 0.0 <= row["followers_converged"] <= 1.0 and row["leader_gnss_rms_m"] > 0.1   # a standalone receiver's
    assert "followers converged" in capsys.readouterr().out
    assert levers.main(["--band", "0", "--out", str(out)]) == 2
    assert "--band must be in [0.01, 100] m" in capsys.readouterr().err


def test_a_bad_with_exits_2_before_any_run(tmp_path, capsys):
    for bad, says in (("lvtd_rr", "--with must be KEY=VALUE"), ("lvtd_rr=-1", "controller.lvtd_rr: must be > 0"),
                      ("nonsense=1", "controller.nonsense: unknown key"), ("lvtd_rr=[1", "the value is not YAML")):
        assert levers.main(["--cases", "straight_triangle", "--with", bad, "--out", str(tmp_path / "bad")]) == 2
        assert says in capsys.readouterr().err
    assert not (tmp_path / "bad").exists()                # nothing ran, nothing written


@pytest.mark.unit
def test_the_heading_filter_passes_a_steady_turn_and_smooths_jitter():
    """A leader turning at 0.05 rad/s (case 1's rate) through +-pi, its heading with 0.01 rad
    of jitter: the filtered heading follows the turn with no steady lag (type 2), its
    jitter at least five times smaller, and the rate it gives is the turn's."""
    import math

    import numpy as np

    from usv_formation.core.formation import HeadingFilter
    from usv_formation.core.geometry import LeaderState
    f, rng = HeadingFilter(2.0, 0.01), np.random.default_rng(1)
    err, rate = [], []
    for k in range(12000):                                   # 120 s: the heading wraps once
        true = math.remainder(0.05 * 0.01 * k + 2.0, 2 * math.pi)
        out = f(LeaderState(0.0, 0.0, math.remainder(true + rng.normal(0.0, 0.01), 2 * math.pi), 1.0, 0.0,
                            0.05 + rng.normal(0.0, 0.05), 0.0, 0.0, rng.normal(0.0, 1.0)))
        if k > 6000:
            err.append(math.remainder(out.psi - true, 2 * math.pi))
            rate.append(out.r)
    assert abs(np.mean(err)) < 1e-3 and np.std(err) < 0.01 / 5
    assert np.mean(rate) == pytest.approx(0.05, abs=2e-3)


@pytest.mark.unit
@pytest.mark.parametrize("T, gain, lag_deg, miss", [(0.776, 1.10, 4.6, 0.13), (3.0, 0.973, 41.0, 0.69)])
def test_the_tracker_answers_a_yaw_swing_as_its_transfer_function_says(T, gain, lag_deg, miss):
    """docs/robust.md, "The complementary heading filter in case 1": at the leader's 0.5 rad/s
    yaw swing the tracker form's (2ws + w^2)/(s + w)^2 has these gains, lags and misses
    |H - 1| (the formula, then the filter itself: a sine through it, fitted after the
    transient); the complementary form, given the swing's own rate, passes it whole."""
    import math

    import numpy as np

    from usv_formation.core.formation import HeadingFilter
    from usv_formation.core.geometry import LeaderState
    w, s = 1.0 / T, 0.5j
    H = (2 * w * s + w * w) / (s + w) ** 2
    assert abs(H) == pytest.approx(gain, abs=0.005) and abs(H - 1) == pytest.approx(miss, abs=0.005)
    assert -math.degrees(np.angle(H)) == pytest.approx(lag_deg, abs=0.1)
    dt, a = 0.01, 0.05
    for form, expect in (("tracker", H), ("complementary", 1.0)):
        f, t, out = HeadingFilter(T, dt, form), np.arange(0.0, 120.0, dt), []
        for tk in t:
            out.append(f(LeaderState(0.0, 0.0, a * math.sin(0.5 * tk), 1.0, 0.0, 0.5 * a * math.cos(0.5 * tk),
                                     0.0, 0.0, 0.0)).psi)
        keep = t >= 60.0                                    # the transient is gone by then
        basis = np.stack([np.sin(0.5 * t[keep]), np.cos(0.5 * t[keep])], axis=1)
        (c_sin, c_cos), *_ = np.linalg.lstsq(basis, np.array(out)[keep], rcond=None)
        measured = (c_sin + 1j * c_cos) / a                 # a sin(wt) -> |H| a sin(wt + arg H)
        assert abs(measured - expect) < 0.01, (form, measured, expect)


@pytest.mark.unit
def test_the_complementary_heading_filter_follows_a_turns_start_and_smooths_jitter():
    """A leader at rest that turns at 0.3 rad/s from 5 s to 10 s, its rate exact and its
    heading with 0.01 rad of jitter, through filters of T = 3.8 s: the complementary form
    follows the turn within 5 mrad all along and smooths the jitter at least five times;
    the tracker, from the heading alone, is still more than 0.1 rad behind or past it
    (the slot of a follower 5 m off, 0.5 m) at some point after the turn."""
    import math

    import numpy as np

    from usv_formation.core.formation import HeadingFilter
    from usv_formation.core.geometry import LeaderState
    rng = np.random.default_rng(2)
    comp, tracker = HeadingFilter(3.8, 0.01, "complementary"), HeadingFilter(3.8, 0.01, "tracker")
    psi, err_c, err_t = 3.0, [], []
    for k in range(3000):                                    # 30 s; the heading wraps at +-pi
        r = 0.3 if 500 <= k < 1000 else 0.0
        psi = math.remainder(psi + 0.01 * r, 2 * math.pi)
        seen = LeaderState(0.0, 0.0, math.remainder(psi + rng.normal(0.0, 0.01), 2 * math.pi), 1.0, 0.0,
                           r, 0.0, 0.0, 0.0)
        err_c.append(math.remainder(comp(seen).psi - psi, 2 * math.pi))
        err_t.append(math.remainder(tracker(seen).psi - psi, 2 * math.pi))
    assert np.max(np.abs(err_c[100:])) < 5e-3 and np.std(err_c[100:]) < 0.01 / 5
    assert np.max(np.abs(err_t[1000:])) > 0.1


@pytest.mark.unit
def test_the_heading_filter_is_off_by_default(circle_path):
    from usv_formation.core.formation import Formation
    sc = load_scenario(circle_path)
    assert sc.controller["leader_heading_filter_s"] == 0.0
    assert all(f.heading_filter is None for f in Formation(sc).followers)


@pytest.mark.unit
def test_the_position_integral_is_the_leaders_only_and_off_by_default(circle_path, repo, tmp_path):
    from usv_formation.core.formation import Formation
    assert Formation(load_scenario(circle_path)).leader.controller.cfg.position_integral == 0.0
    f = Formation(load_scenario(repo / "scenarios" / "circle_parallel_robust_rtk.yaml"))
    assert f.leader.controller.cfg.position_integral > 0.0
    assert all(c.controller.cfg.position_integral == 0.0 for c in f.followers)
    assert_refused(tmp_path, circle_path, "controller: {leader_position_integral: -0.1}",
                   "controller.leader_position_integral", ">= 0")
    assert_refused(tmp_path, circle_path, "controller: {position_integral_zone: 0}",
                   "controller.position_integral_zone", "> 0")
    assert_refused(tmp_path, circle_path, "controller: {position_integral_form: derivative}",
                   "controller.position_integral_form", "exact")
    assert_refused(tmp_path, circle_path, "controller: {leader_heading_filter_form: kalman}",
                   "controller.leader_heading_filter_form", "complementary")


@pytest.mark.unit
def test_the_approach_is_the_leaders_only_and_off_by_default(circle_path, tmp_path):
    from usv_formation.core.formation import Formation
    from usv_formation.scenario import parse_scenario
    f = Formation(load_scenario(circle_path))
    assert f.leader.controller.cfg.approach_gain == 1.0 and f.leader.controller.cfg.approach_s == 0.0
    sc = load_scenario(circle_path)
    data = levers.with_controller(levers.with_controller(read_scenario_data(circle_path), "leader_approach_gain", 3.0),
                                  "leader_approach_s", 20.0)
    f = Formation(parse_scenario(data, "approach"))
    assert (f.leader.controller.cfg.approach_gain, f.leader.controller.cfg.approach_s) == (3.0, 20.0)
    assert all((c.controller.cfg.approach_gain, c.controller.cfg.approach_s) == (1.0, 0.0) for c in f.followers)
    assert sc.controller["leader_approach_gain"] == 1.0
    assert_refused(tmp_path, circle_path, "controller: {leader_approach_gain: 0.5}",
                   "controller.leader_approach_gain", ">= 1")
    assert_refused(tmp_path, circle_path, "controller: {leader_approach_s: -1}",
                   "controller.leader_approach_s", ">= 0")


def test_forward_only_keeps_case_2s_followers_from_sailing_astern(repo, tmp_path, capsys):
    """Seed 1 of montecarlo.sh's draws on case 2's RTK file: as shipped (forward_only) neither
    follower sails astern; without forward_only follower 2 backs onto its slot and sails
    astern, heading flipped, to the end of the run (montecarlo.sh counts it)."""
    import dataclasses

    import numpy as np
    import yaml

    from usv_formation import montecarlo
    from usv_formation.core.runner import run_headless
    from usv_formation.scenario import parse_scenario
    seed = 1                # one of the draws in which follower 2 backs onto its slot without the floor
    path = repo / "scenarios" / "straight_triangle_robust_rtk.yaml"
    shipped = read_scenario_data(path)
    assert load_scenario(path).controller["forward_only"] is True
    backward = tmp_path / "backward.yaml"
    backward.write_text(yaml.safe_dump(levers.with_controller(shipped, "forward_only", False)))
    out = tmp_path / "mc"
    assert montecarlo.main([str(backward), "--runs", "1", "--seed", str(seed), "--workers", "1", "--out", str(out)]) == 0
    astern = json.loads((out / "summary.json").read_text())["astern"]
    assert astern == {"runs": 1, "by_vessel": {"leader": 0, "follower_1": 0, "follower_2": 1}}
    assert "astern: 1 run(s) with a vessel sailing astern" in capsys.readouterr().out
    run = run_headless(dataclasses.replace(
        parse_scenario(montecarlo.merged(shipped, montecarlo.DEFAULT_DRAWS), str(path)), seed=seed))
    steady = slice(-int(50.0 / run.scenario.control_period), None)
    assert all(np.all(run.column(f, "u")[steady] > 0.0) for f in ("follower_1", "follower_2"))


@pytest.mark.unit
def test_the_accel_filter_passes_a_steady_turn_and_smooths_jitter():
    """A leader on case 1's circle (1 m/s, 0.05 rad/s): its centripetal acceleration, 0.05
    m/s^2, turns with it.  Through the filter (T = 2 s) it lags by about r T of itself, and
    noise on it is at least five times smaller."""
    import math

    import numpy as np

    from usv_formation.core.formation import AccelFilter
    from usv_formation.core.geometry import LeaderState
    f, rng = AccelFilter(2.0, 0.01), np.random.default_rng(2)
    err, noise = [], []
    for k in range(6000):
        a = 0.05 * np.array([math.cos(0.05 * 0.01 * k), math.sin(0.05 * 0.01 * k)])
        n = rng.normal(0.0, 0.05, 2)
        out = f(LeaderState(0.0, 0.0, 0.0, 1.0, 0.0, 0.05, *(a + n), 0.3))
        if k > 3000:
            err.append(np.hypot(out.x_ddot - a[0], out.y_ddot - a[1]))
            noise.append(out.x_ddot - a[0])
    assert out.r_dot == 0.3 and out.x_dot == 1.0                 # only the acceleration is filtered
    assert np.mean(err) < 0.05 * 0.05 * 2.0 * 2 + 0.01
    assert np.std(noise) < 0.05 / 5


@pytest.mark.unit
def test_the_velocity_filter_follows_an_accelerating_leader_without_lag_and_smooths_noise():
    """A leader accelerating at 0.05 m/s^2 along x, its velocity with 0.05 m/s of noise: the
    complementary filter (T = 2 s) has no steady lag, its noise at least five times smaller;
    a first-order low-pass filter of the same T would lag by T a = 0.1 m/s."""
    import numpy as np

    from usv_formation.core.formation import VelocityFilter
    from usv_formation.core.geometry import LeaderState
    f, rng, err = VelocityFilter(2.0, 0.01), np.random.default_rng(3), []
    for k in range(6000):
        v = 0.5 + 0.05 * 0.01 * k
        out = f(LeaderState(0.0, 0.0, 0.0, v + rng.normal(0.0, 0.05), rng.normal(0.0, 0.05), 0.0, 0.05, 0.0, 0.0))
        if k > 3000:
            err.append(out.x_dot - v)
    assert abs(np.mean(err)) < 0.005 and np.std(err) < 0.05 / 5
    assert out.x_ddot == 0.05 and out.psi == 0.0                     # only the velocity is filtered


@pytest.mark.unit
def test_the_accel_filter_is_off_by_default_and_bounded(circle_path, tmp_path, capsys):
    from usv_formation.core.formation import Formation
    from usv_formation.scenario import ScenarioError
    sc = load_scenario(circle_path)
    assert sc.controller["leader_accel_filter_s"] == 0.0
    assert sc.controller["leader_velocity_filter_s"] == 0.0
    assert all(f.accel_filter is None and f.velocity_filter is None for f in Formation(sc).followers)
    bad = tmp_path / "bad.yaml"
    bad.write_text(f"base: {circle_path}\ncontroller: {{leader_accel_filter_s: 20.0}}\n")
    with pytest.raises(ScenarioError, match="leader_accel_filter_s"):
        load_scenario(bad)


@pytest.mark.integration
def test_the_robust_configuration_on_rtk_through_the_ros_graph_equals_the_headless_run(tmp_path, repo):
    """Case 2's robust file for RTK sensing (RTK sensors, the EKF; the followers' three filters
    of the leader's state on, the heading's in its complementary form, the acceleration's
    switched on here): the lock-step graph's nodes give the headless numbers bit for bit."""
    from rosutil import private_domain
    from test_ros_graph import assert_same_metrics

    from usv_formation.core.runner import run_headless
    from usv_formation.inprocess import run_graph
    p = tmp_path / "robust_rtk.yaml"
    p.write_text(f"base: {repo / 'scenarios' / 'straight_triangle_robust_rtk.yaml'}\nname: robust_rtk\nduration: 2.0\n"
                 "controller: {leader_accel_filter_s: 1.0}\n")
    sc = load_scenario(p)
    assert all(sc.controller[f"leader_{x}_filter_s"] > 0 for x in ("heading", "accel", "velocity"))
    assert sc.controller["leader_heading_filter_form"] == "complementary" and sc.controller["estimator"] == "ekf"
    with private_domain() as domain:
        assert run_graph(p, domain, tmp_path / "metrics.json") == 0
    assert_same_metrics(json.loads((tmp_path / "metrics.json").read_text()), run_headless(sc).metrics, tol=0.0)


def test_the_split_table_scores_the_followers_apart_from_the_leader():
    from usv_formation.levers import split_summary
    from usv_formation.montecarlo import CONDITIONS, merged

    def run(lead, f1, f2, st=(10.0, 20.0, 30.0)):
        names = ("leader", "follower_1", "follower_2")
        return {"vessels": {n: {"formation_steady_rms_error_m": e, "formation_settling_time_s": s}
                            for n, e, s in zip(names, (lead, f1, f2), st)}}
    runs = [run(1.5, 0.2, 0.3), run(2.5, 0.4, 0.1), run(0.5, 1.2, 0.1, (5.0, None, 9.0))]
    s = split_summary(runs, 1.0)
    assert s["followers_converged"] == pytest.approx(2 / 3) and s["followers_held_after_60s"] == pytest.approx(2 / 3)
    assert split_summary([run(0.1, 0.2, 0.3, (1.0, 61.0, 2.0))], 1.0)["followers_held_after_60s"] == 0.0
    assert s["followers_rms_median_m"] == 0.4 and s["followers_rms_p90_m"] == 1.2
    assert s["leader_rms_median_m"] == 1.5 and s["followers_settle_p99_s"] == float("inf")
    # a file's sensors preset by name is replaced by the condition's mapping
    assert merged({"sensors": "rtk"}, CONDITIONS["moving_base"])["sensors"]["gnss"] == {"moving_base": True}


def test_the_exact_state_conditions_drop_a_files_sensors():
    """`ideal` and `plant_error` are the exact state (docs/comparison.md), also on a file tuned
    on RTK sensing: its sensors and EKF give way; the sensing conditions keep or set theirs."""
    from usv_formation.montecarlo import CONDITIONS, merged
    data = read_scenario_data(Path(__file__).resolve().parents[1] / "scenarios" / "circle_parallel_robust_rtk.yaml")
    for cond, preset, estimator in (("ideal", "ideal", "none"), ("plant_error", "ideal", "none"),
                                    ("rtk", "rtk", "ekf"), ("standalone", "standalone", "ekf")):
        s = parse_scenario(merged(data, CONDITIONS[cond]), cond)
        assert (s.sensors.preset, s.controller["estimator"]) == (preset, estimator), cond
        assert s.controller["observer_bandwidth"] == tuple(data["controller"]["observer_bandwidth"])
    assert parse_scenario(merged(data, CONDITIONS["plant_error"]), "p").plant_error["mass"] == 0.2
