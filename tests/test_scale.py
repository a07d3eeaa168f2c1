"""Many followers and many runs: the generator, the vectorised batch runner, Monte Carlo."""
import dataclasses
import json
import math
import subprocess

import pytest

from rosutil import private_domain
from tools.perf import chain_probe
from usv_formation.core.batch import run_batch
from usv_formation.core.runner import run_headless
from usv_formation.generate import generate, slot
from usv_formation.scenario import load_scenario, parse_scenario


@pytest.mark.parametrize("shape", ["v", "line", "column"])
def test_generated_formations_load_and_keep_vessels_apart(tmp_path, line_path, shape):
    data = generate(line_path, 20, shape, 3.0)
    s = parse_scenario(data, "generated")
    assert len(s.followers) == 20 and len({v.name for v in s.vessels}) == 21
    slots = [(0.0, 0.0)] + [v.offset for v in s.followers]
    d = min(math.dist(a, b) for i, a in enumerate(slots) for b in slots[i + 1:])
    assert d >= 3.0 - 1e-9
    assert slot("v", 1, 3.0) == (-3.0, 3.0) and slot("v", 2, 3.0) == (-3.0, -3.0)


def test_generate_sets_duration_and_name(tmp_path, capsys, line_path):
    from usv_formation.generate import main
    out = tmp_path / "g.yaml"
    assert main(["--followers", "3", "--base", str(line_path), "--duration", "40", "--name", "three",
                 "--out", str(out)]) == 0
    s = load_scenario(out)
    assert (s.duration, s.name, len(s.followers)) == (40.0, "three", 3)
    assert main(["--followers", "3", "--base", str(line_path), "--duration", "-1"]) == 2
    assert "duration: must be > 0" in capsys.readouterr().err


def test_line_abreast_of_five_converges(tmp_path, line_path):
    """Measured: 5 followers abreast, 3 m apart, on case 2's line settle in 18.2 s, steady RMS 0.8 cm."""
    s = parse_scenario(generate(line_path, 5, "line", 3.0), "generated")
    m = run_headless(s).metrics
    assert m["formation"]["settling_time_s"] < 20.0
    assert m["formation"]["steady_rms_error_m"] < 0.01


def test_batch_equals_single_runs(line_path):
    s = dataclasses.replace(load_scenario(line_path), duration=8.0, plant_error={"mass": 0.2, "damping": 0.2},
                            random_phases=True, initial_spread={"position": 1.0, "heading": 0.1})
    s = dataclasses.replace(s, noise=dataclasses.replace(s.noise, position=0.01, sway=0.005))
    batch = run_batch(s, [3, 4, 5])
    for seed, m in zip([3, 4, 5], batch):
        single = run_headless(dataclasses.replace(s, seed=seed)).metrics
        assert m["seed"] == seed
        for name, v in single["vessels"].items():
            assert m["vessels"][name]["settled"] == v["settled"], (seed, name)
            for key in ("settling_time_s", "steady_rms_error_m", "max_abs_tau_r", "tau_r_total_variation"):
                want = v[key] if v[key] is None else pytest.approx(v[key], rel=1e-9, abs=1e-9)
                assert m["vessels"][name][key] == want, (seed, name, key)


def test_seeds_draw_different_plants(line_path):
    s = dataclasses.replace(load_scenario(line_path), duration=3.0, plant_error={"mass": 0.2, "damping": 0.2})
    a, b = run_batch(s, [1, 2])
    assert a["vessels"]["leader"]["tau_r_total_variation"] != b["vessels"]["leader"]["tau_r_total_variation"]


def test_montecarlo_cli(repo, tmp_path, line_path):
    p = tmp_path / "short.yaml"
    p.write_text(f"base: {line_path}\nduration: 25.0\n")
    r = subprocess.run([str(repo / "scripts" / "montecarlo.sh"), str(p), "--runs", "6", "--seed", "100",
                        "--workers", "2", "--out", str(tmp_path / "mc")], capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr[-2000:]
    summary = json.loads((tmp_path / "mc" / "summary.json").read_text())
    assert summary["runs"] == 6 and 0.0 <= summary["converged_share"] <= 1.0
    assert len(summary["worst_seeds"]) == 5 and all(100 <= s < 106 for s in summary["worst_seeds"])
    rows = (tmp_path / "mc" / "runs.csv").read_text().splitlines()
    assert len(rows) == 7
    assert (tmp_path / "mc" / "histograms.png").stat().st_size > 5000
    # what each run draws and what "converged" means are on the terminal, and in the summary
    assert "each run: plant masses and damping x (1 + U(-0.2, 0.2)), initial positions + U(-1, 1) m" in r.stderr
    assert "converged: every vessel's steady RMS error finite and below the 0.2 m band" in r.stdout
    assert summary["convergence_rule"].startswith("every vessel's steady RMS") and summary["steady_window_s"] == 12.5
    median = summary["settling_time_s"]["median"]
    assert median is None or f"settling median {median:.2f} s," in r.stdout
    w = summary["worst_seeds"][0]
    replay = load_scenario(tmp_path / "mc" / "worst" / f"seed_{w}.yaml")
    assert replay.seed == w and replay.plant_error == {"mass": 0.2, "damping": 0.2} and replay.random_phases
    r = subprocess.run([str(repo / "scripts" / "montecarlo.sh"), str(p), "--runs", "0"], capture_output=True, text=True)
    assert r.returncode == 2 and "--runs must be" in r.stderr


def _v20(repo, duration, **controller):
    s = load_scenario(repo / "scenarios" / "wide_circle_v20.yaml")
    return dataclasses.replace(s, duration=duration, controller={**s.controller, **controller})


def test_twenty_follower_v_converges(repo):
    """Measured on scenarios/wide_circle_v20.yaml: every follower settles by 44 s, final error < 2 cm."""
    m = run_headless(_v20(repo, 60.0)).metrics["vessels"]
    followers = {k: v for k, v in m.items() if k != "leader"}
    assert len(followers) == 20
    assert max(v["settling_time_s"] for v in followers.values()) < 50.0
    assert max(v["final_error_m"] for v in followers.values()) < 0.05


def test_twenty_follower_v_fails_with_the_leader_yaw_acceleration_fed_forward(repo):
    """The same V with r_l' in eq. (6)'s second derivative: the far slots stay out of the band."""
    m = run_headless(_v20(repo, 60.0, leader_yaw_accel_feedforward=True)).metrics["vessels"]
    assert max(v["final_error_m"] for k, v in m.items() if k != "leader") > 0.2
    assert m["follower_1"]["final_error_m"] < m["follower_19"]["final_error_m"]


@pytest.mark.parametrize("typed", [False, True])
def test_chain_probe_steps_the_graph_messages_lock_step(monkeypatch, typed):
    """bench's ceiling: the paper graph's messages with empty callbacks, one process per node."""
    with private_domain() as domain:
        monkeypatch.setenv("ROS_DOMAIN_ID", str(domain))
        r = chain_probe.run(followers=2, steps=300, typed=typed, timeout=120)
    assert r["steps"] == 300 and r["wall_s"] > 0
    assert r["real_time_factor"] == pytest.approx(300 * 0.01 / r["wall_s"])


def test_bench_measures_cost_with_duration(repo, tmp_path):
    """bench's cost-with-duration rows: each duration headless and through run_scenario.sh,
    recorded and not; the script's whole wall time holds its stepping time and more."""
    from tools.perf.bench import duration_costs
    rows = duration_costs(repo, tmp_path, durations=(1.0, 2.0))
    assert list(rows) == ["1", "2"]
    for d, row in rows.items():
        assert row["headless_ms_per_sim_s"] > 0
        for mode in ("unrecorded", "recorded"):
            assert row[f"{mode}_total_wall_s"] > float(d) / row[f"{mode}_rtf"] > 0


def test_recorder_study_measures_every_topic_set(repo, tmp_path):
    """recorder_study: each way once, its messages per step, medians and overheads."""
    from tools.perf.bench import Attempts
    from tools.perf.recorder_study import SETS, report, study
    res = study(repo, 1, 1.0, tmp_path, Attempts())
    assert res["per_step_messages"] == {"none": 0, "all": 15, "lockstep": 10, "diagnostics": 5}
    assert all(len(res["runs"][w]) == 1 and res["median_rtf"][w] > 0 for w in SETS)
    base = res["median_rtf"]["none"]
    assert res["overhead_pct"]["all"] == pytest.approx(100 * (base - res["median_rtf"]["all"]) / base)
    assert not res["failed_keys"] and "lockstep" in report(res)
    assert all(res["kernel_per_step"][w]["ctxt"] > 0 for w in SETS)     # Linux: /proc/stat
    assert (tmp_path / "mp_straight_triangle_1_events_all0" / "straight_triangle.mcap").exists()
    assert not (tmp_path / "mp_straight_triangle_1_events_none0" / "straight_triangle.mcap").exists()
    assert set(res["message_costs"]["added_us_per_message"]) == {"all", "lockstep", "diagnostics"}
    # --report prints a saved study as the run did, running nothing
    saved = tmp_path / "study.json"
    saved.write_text(json.dumps(res))
    r = subprocess.run([str(repo / "tools" / "perf" / "recorder_study.sh"), "--report", str(saved)],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0 and r.stdout.strip() == report(res), r.stderr[-2000:]


def test_recorder_study_works_out_what_a_message_costs():
    """The wall time a recorded message adds to a step, on average, and the time a 10 %
    overhead allows: by hand, 10x unrecorded is 1000 us a step at 100 Hz; 8x with 15
    messages is 1250 us, 250/15 us each; 9x with 10 is 1111.1 us, 111.1/10 us each; the
    budget is 1000 (1/0.9 - 1) = 111.1 us. A failed way has no cost."""
    from tools.perf.recorder_study import message_costs
    c = message_costs({"none": 10.0, "all": 8.0, "lockstep": 9.0, "diagnostics": None},
                      {"none": 0, "all": 15, "lockstep": 10, "diagnostics": 5}, 0.01)
    assert c["unrecorded_step_us"] == pytest.approx(1000.0)
    assert c["budget_us_per_step"] == pytest.approx(1000.0 / 9)
    assert c["added_us_per_message"] == pytest.approx({"all": 250.0 / 15, "lockstep": 1000.0 / 90})
    assert message_costs({"none": None, "all": 8.0}, {"none": 0, "all": 15}, 0.01) == {}


@pytest.mark.parametrize("content, expect", [("not json", "Expecting value"), ("[1, 2]", "not a JSON object"),
                                             ('{"case": "straight_triangle"}', "no key 'median_rtf'")])
def test_recorder_study_report_of_a_bad_file_says_so(tmp_path, capsys, content, expect):
    from tools.perf.recorder_study import main
    p = tmp_path / "s.json"
    p.write_text(content)
    assert main(["--report", str(p)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"error: --report {p}: not a recorder_study JSON file (") and expect in err
    assert main(["--report", str(tmp_path / "missing.json")]) == 2
    assert "missing.json" in capsys.readouterr().err


@pytest.mark.parametrize("args, expect", [(["--rounds", "0"], "--rounds must be >= 1, got 0"),
                                          (["--duration", "-1"], "--duration must be in (0, 3600] sim seconds"),
                                          (["--rt-priority", "100"], "--rt-priority must be in 1..99 (0: off), got 100")])
def test_recorder_study_refuses_bad_arguments(args, expect, capsys):
    from tools.perf.recorder_study import main
    with pytest.raises(SystemExit) as e:
        main(args)
    assert e.value.code == 2 and expect in capsys.readouterr().err
