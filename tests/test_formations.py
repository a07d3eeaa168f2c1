"""scripts/formations.sh (usv_formation/formations.py): the robust configuration on generated
larger formations, on case 1's circle and the wide circle."""
import json

import pytest

from usv_formation import formations
from usv_formation.scenario import load_scenario, read_scenario_data


def test_the_table_has_a_row_per_path_shape_and_size(tmp_path):
    out = tmp_path / "f"
    assert formations.main(["--runs", "2", "--followers", "2", "3", "--shapes", "line", "--paths", "circle", "wide",
                            "--duration", "8", "--condition", "plant_error", "--workers", "1", "--out", str(out)]) == 0
    rep = json.loads((out / "formations.json").read_text())
    assert [(r["path"], r["followers"], r["vessels"]) for r in rep["table"]] == [
        ("circle", 2, 3), ("circle", 3, 4), ("wide", 2, 3), ("wide", 3, 4)]
    for r in rep["table"]:
        assert 0.0 <= r["converged"] <= 1.0 and (r["rms_median_m"] is None or r["rms_median_m"] > 0)
        assert len(r["headroom_by_seed_mps"]) == 2 and r["headroom_min_mps"] == min(r["headroom_by_seed_mps"])
    # the wide circle's path with the robust file's controller and gains
    wide = load_scenario(out / "scenarios" / "wide_line3.yaml")
    robust = read_scenario_data(formations.robust_file("_robust_rtk"))
    assert wide.reference["radius"] == 100.0 and wide.duration == 8.0
    assert wide.controller["lvtd_rr"] == robust["controller"]["lvtd_rr"]
    assert all(v.gains["C"] == pytest.approx(robust["vessels"][1]["gains"]["C"]) for v in wide.followers)


def test_with_sets_a_controller_option_on_both_paths(tmp_path):
    out = tmp_path / "f"
    assert formations.main(["--runs", "1", "--followers", "2", "--shapes", "line", "--paths", "circle", "wide",
                            "--duration", "4", "--condition", "plant_error", "--workers", "1",
                            "--with", "lvtd_rr=21.5", "--out", str(out)]) == 0
    for name in ("circle_line2", "wide_line2"):
        assert load_scenario(out / "scenarios" / f"{name}.yaml").controller["lvtd_rr"] == 21.5


def test_the_formation_leader_has_gentler_guidance_unless_base_leader(tmp_path):
    """Every generated formation's leader takes FORMATION_LEADER_GAINS and the approach of
    FORMATION_LEADER_OPTIONS (its followers keep the robust file's gains); --with
    leader.gains.NAME comes after them; --base-leader keeps the file's leader."""
    robust = read_scenario_data(formations.robust_file("_robust_rtk"))
    common = ["--runs", "1", "--followers", "2", "--shapes", "line", "--paths", "circle", "wide", "--duration", "2",
              "--condition", "plant_error", "--workers", "1"]
    out = tmp_path / "f"
    assert formations.main(common + ["--with", "leader.gains.C=900", "--out", str(out)]) == 0
    for name in ("circle_line2", "wide_line2"):
        s = load_scenario(out / "scenarios" / f"{name}.yaml")
        assert s.leader.gains == {**robust["vessels"][0]["gains"], **formations.FORMATION_LEADER_GAINS, "C": 900.0}
        assert all(f.gains == robust["vessels"][1]["gains"] for f in s.followers)
        assert all(s.controller[k] == v for k, v in formations.FORMATION_LEADER_OPTIONS.items())
    rep = json.loads((out / "formations.json").read_text())
    assert rep["leader_gains"] == formations.FORMATION_LEADER_GAINS
    assert rep["leader_options"] == formations.FORMATION_LEADER_OPTIONS
    assert rep["wide_leader_options"] == formations.FORMATION_WIDE_LEADER_OPTIONS
    out = tmp_path / "b"
    assert formations.main(common + ["--base-leader", "--out", str(out)]) == 0
    for name in ("circle_line2", "wide_line2"):
        s = load_scenario(out / "scenarios" / f"{name}.yaml")
        assert s.leader.gains == robust["vessels"][0]["gains"] and s.controller["leader_approach_gain"] == 1.0
        assert s.controller["leader_position_integral"] == robust["controller"]["leader_position_integral"]


def test_the_wide_circle_leader_has_a_gentler_integral_and_with_comes_after(tmp_path):
    """On the wide circle the formation's leader takes FORMATION_WIDE_LEADER_OPTIONS (its
    integral of the path error); on case 1's circle it keeps the robust file's; a --with of
    the option sets it on both paths."""
    robust = read_scenario_data(formations.robust_file("_robust_rtk"))
    k_i = robust["controller"]["leader_position_integral"]
    assert formations.FORMATION_WIDE_LEADER_OPTIONS["leader_position_integral"] < k_i
    common = ["--runs", "1", "--followers", "2", "--shapes", "line", "--paths", "circle", "wide", "--duration", "2",
              "--condition", "plant_error", "--workers", "1"]
    out = tmp_path / "f"
    assert formations.main(common + ["--out", str(out)]) == 0
    control = {n: load_scenario(out / "scenarios" / f"{n}.yaml").controller for n in ("circle_line2", "wide_line2")}
    assert control["circle_line2"]["leader_position_integral"] == k_i
    assert all(control["wide_line2"][k] == v for k, v in formations.FORMATION_WIDE_LEADER_OPTIONS.items())
    out = tmp_path / "w"
    assert formations.main(common + ["--with", "leader_position_integral=0.02", "--out", str(out)]) == 0
    for name in ("circle_line2", "wide_line2"):
        assert load_scenario(out / "scenarios" / f"{name}.yaml").controller["leader_position_integral"] == 0.02


def test_every_vessel_takes_the_formation_sway_settings_and_with_comes_after(tmp_path):
    """FORMATION_SWAY sets the sway element of the observer's bandwidth and of the EKF's
    acceleration noise on every generated file (--base-leader too), the file's surge and yaw
    elements kept; a --with of the whole vector comes after (a lever switched off)."""
    robust = read_scenario_data(formations.robust_file("_robust_rtk"))
    bw = robust["controller"]["observer_bandwidth"]
    common = ["--runs", "1", "--followers", "2", "--shapes", "line", "--paths", "circle", "wide", "--duration", "2",
              "--condition", "plant_error", "--workers", "1"]
    for extra in ([], ["--base-leader"]):
        out = tmp_path / f"f{len(extra)}"
        assert formations.main(common + extra + ["--out", str(out)]) == 0
        for name in ("circle_line2", "wide_line2"):
            c = load_scenario(out / "scenarios" / f"{name}.yaml").controller
            assert list(c["observer_bandwidth"]) == [bw[0], formations.FORMATION_SWAY["observer_bandwidth"], bw[2]]
            assert list(c["estimator_accel_noise"]) == [0.02, formations.FORMATION_SWAY["estimator_accel_noise"], 0.02]
        assert json.loads((out / "formations.json").read_text())["sway"]["observer_bandwidth"][1] == 0.03
    out = tmp_path / "w"
    assert formations.main(common + ["--with", f"observer_bandwidth={list(bw)}", "--out", str(out)]) == 0
    assert list(load_scenario(out / "scenarios" / "wide_line2.yaml").controller["observer_bandwidth"]) == bw


def test_the_heading_bias_floor_is_the_farthest_slot_times_the_bias_quantiles(tmp_path):
    """A slot L_max from the leader turns with the leader's heading bias b ~ N(0, bias_std^2):
    |b| L_max at the median (0.6745 bias_std) and 90th percentile (1.6449 bias_std) of the
    draws; zero with the exact state (condition plant_error, whatever sensors the file has)."""
    import math
    common = ["--runs", "1", "--followers", "2", "--shapes", "line", "--paths", "wide", "--duration", "2",
              "--workers", "1"]
    bias = 0.1 * math.pi / 180.0                                 # the rtk preset's heading bias_std
    out = tmp_path / "r"
    assert formations.main(common + ["--condition", "rtk", "--out", str(out)]) == 0
    row = json.loads((out / "formations.json").read_text())["table"][0]
    assert row["bias_floor_median_m"] == pytest.approx(0.6745 * 5.0 * bias)     # slots (0, +-5 m)
    assert row["bias_floor_p90_m"] == pytest.approx(1.6449 * 5.0 * bias)
    out = tmp_path / "p"
    assert formations.main(common + ["--condition", "plant_error", "--out", str(out)]) == 0
    row = json.loads((out / "formations.json").read_text())["table"][0]
    assert row["bias_floor_median_m"] == row["bias_floor_p90_m"] == 0.0


@pytest.mark.parametrize("args, expect", [(["--runs", "0"], "--runs must be in 1..100000"),
                                          (["--followers", "0"], "--followers must be in 1..500"),
                                          (["--duration", "-1", "--followers", "1", "--paths", "circle"], "duration"),
                                          (["--with", "nonsense=1"], "controller.nonsense: unknown key")])
def test_bad_input_is_one_line(tmp_path, capsys, args, expect):
    assert formations.main(args + ["--out", str(tmp_path / "f"), "--workers", "1"]) == 2
    err = capsys.readouterr().err
    assert expect in err and err.count("\n") == 1, err


def test_slot_speeds_and_the_surge_limit_say_which_formations_are_feasible(tmp_path, circle_path):
    """Case 1: the slot inside the circle (radius 15 m) needs 0.75 m/s, the one outside (25 m)
    1.25 m/s, at 0.05 rad/s; 30 N gives (-12 + sqrt(12^2 + 4 * 2.5 * 30)) / 5 = 1.814 m/s.  A
    formation whose outer slots need more is reported, not run."""
    case1 = load_scenario(circle_path)
    assert formations.slot_speeds(case1) == pytest.approx([0.75, 1.25], abs=1e-3)
    assert formations.top_speed(case1, case1.followers[0]) == pytest.approx(1.8142, abs=1e-4)
    out = tmp_path / "f"
    assert formations.main(["--runs", "1", "--followers", "20", "--shapes", "line", "--paths", "circle",
                            "--duration", "4", "--workers", "1", "--out", str(out)]) == 0
    row = json.loads((out / "formations.json").read_text())["table"][0]
    assert not row["feasible"] and row["slot_speed_max_mps"] > row["top_speed_mps"] and "converged" not in row


def test_the_drawn_headroom_is_each_runs_top_speed_on_its_drawn_damping_less_the_slot_speed(circle_path):
    """Without plant error every seed's headroom is the nominal top speed (1.814 m/s) less the
    fastest slot's 1.25 m/s; with it, a seed's headroom follows the damping that seed draws
    for its followers (world.plant_parts), here computed again by hand from d11 and d11_abs."""
    import dataclasses
    import math
    from usv_sim.core.world import plant_parts
    case1 = load_scenario(circle_path)
    need = formations.slot_speeds(case1)
    exact = dataclasses.replace(case1, plant_error={"mass": 0.0, "damping": 0.0})
    assert formations.drawn_headroom(exact, [0, 1], need) == pytest.approx([1.8142 - 1.25] * 2, abs=1e-3)
    drawn = dataclasses.replace(case1, plant_error={"mass": 0.2, "damping": 0.2})
    headroom = formations.drawn_headroom(drawn, [0, 1, 2], need)
    assert len(set(headroom)) == 3
    for seed, h in zip([0, 1, 2], headroom):
        params = plant_parts(dataclasses.replace(drawn, seed=seed)).params[1:]
        top = [(-p.d11 + math.sqrt(p.d11 ** 2 + 4 * p.d11_abs * 30.0)) / (2 * p.d11_abs) for p in params]
        assert h == pytest.approx(min(t - n for t, n in zip(top, need)))
