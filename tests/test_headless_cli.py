"""The command-line tools as a user runs them: outputs, schema, exit codes, messages without tracebacks."""
import json
import subprocess
from pathlib import Path

import numpy as np
import pytest

ERRORS = {"settled", "settling_time_s", "steady_rms_error_m", "steady_max_error_m", "final_error_m"}
KEYS = ERRORS | {f"formation_{k}" for k in ERRORS} | {"max_abs_tau_u", "max_abs_tau_r", "tau_r_total_variation", "role"}


def _short_case_2(repo, tmp_path):
    """scenarios/straight_triangle.yaml cut to 20 s, written to tmp_path/short.yaml."""
    scen = tmp_path / "short.yaml"
    scen.write_text((repo / "scenarios" / "straight_triangle.yaml").read_text().replace("duration: 200.0", "duration: 20.0"))
    return scen


def _run(repo, *args):
    return subprocess.run([str(repo / "scripts" / "simulate.sh"), *map(str, args)], cwd=repo,
                          capture_output=True, text=True, timeout=300)


def test_simulate_writes_metrics_and_timeseries(repo, tmp_path):
    scen = _short_case_2(repo, tmp_path)
    r = _run(repo, scen, "--no-lvtd", "--out", tmp_path / "out")
    assert r.returncode == 0, r.stderr
    m = json.loads((tmp_path / "out" / "metrics.json").read_text())
    assert m["scenario"] == "straight_triangle" and m["lvtd"] is False
    assert m["duration_s"] == 20.0 and m["control_period_s"] == 0.01 and m["band_m"] == 0.2
    assert m["steady_window_s"] == 10.0                 # a 20 s run: its second half, not the last 50 s
    assert set(m["vessels"]) == {"leader", "follower_1", "follower_2"}
    for v in m["vessels"].values():
        assert set(v) == KEYS
    assert m["formation"]["settled"] == all(v["formation_settled"] for v in m["vessels"].values())
    if m["formation"]["settled"]:
        assert m["formation"]["settling_time_s"] == max(v["formation_settling_time_s"] for v in m["vessels"].values())
    header = (tmp_path / "out" / "timeseries.csv").read_text().splitlines()[0].split(",")
    assert header[0] == "t" and "follower_2.d_hat_r" in header and "leader.x_d" in header
    assert len((tmp_path / "out" / "timeseries.csv").read_text().splitlines()) == 2001
    assert "follower_1" in r.stdout and "settle" in r.stdout


def test_errors_at_prints_the_metrics_formation_error_at_those_times(repo, tmp_path):
    """--errors-at: each vessel's formation error at the given times, the same numbers as the
    true states in timeseries.csv give through eq. (6)'s slots; a time outside the run is one
    line, exit 2, before the run."""
    scen = _short_case_2(repo, tmp_path)
    r = _run(repo, scen, "--out", tmp_path / "out", "--errors-at", 2, 12.5)
    assert r.returncode == 0, r.stderr
    rows = [line.split("|")[1:-1] for line in r.stdout.splitlines() if line.startswith(("| 2 |", "| 12.5 |"))]
    assert len(rows) == 2 and all(len(row) == 4 for row in rows)
    ts = np.genfromtxt(tmp_path / "out" / "timeseries.csv", delimiter=",", names=True)
    for row in rows:
        k = int(round(float(row[0]) / 0.01))
        x, y, psi = (ts[f"leader{c}"][k] for c in ("x", "y", "psi"))
        for name, (L, theta), got in (("follower_1", (5.0, 5 * np.pi / 12), row[2]),
                                      ("follower_2", (5.0, -5 * np.pi / 12), row[3])):
            lx, ly = -L * np.cos(theta), L * np.sin(theta)          # the slot (L_x, L_y), eq. (6)
            slot = (x + lx * np.cos(psi) - ly * np.sin(psi), y + lx * np.sin(psi) + ly * np.cos(psi))
            assert abs(np.hypot(ts[f"{name}x"][k] - slot[0], ts[f"{name}y"][k] - slot[1]) - float(got)) < 1e-3
        lead = np.hypot(x - ts["leaderx_d"][k], y - ts["leadery_d"][k])
        assert abs(lead - float(row[1])) < 1e-3
    r = _run(repo, scen, "--out", tmp_path / "o2", "--errors-at", 30)
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert r.stderr.strip() == f"error: --errors-at: 30 s is outside the run of {scen} (0 to 19.99 s)"
    assert not (tmp_path / "o2" / "metrics.json").exists()


def test_effort_until_prints_the_commands_total_variation_from_the_start(repo, tmp_path):
    """--effort-until T: each vessel's sum of |delta tau_u| and |delta tau_r| over the periods
    from 0 to T, the same as timeseries.csv gives, and over the whole run the metrics' own
    tau_r_total_variation; a time outside the run is one line, exit 2, before the run."""
    scen = _short_case_2(repo, tmp_path)
    got = {}
    for until in (1.0, 19.99):
        r = _run(repo, scen, "--out", tmp_path / "out", "--effort-until", until)
        assert r.returncode == 0, r.stderr
        rows = [line.split("|")[1:-1] for line in r.stdout.splitlines()
                if line.startswith(("| leader |", "| follower_1 |", "| follower_2 |"))]
        got[until] = {name.strip(): (float(u), float(t)) for name, u, t in rows}
        assert list(got[until]) == ["leader", "follower_1", "follower_2"]
    ts = np.genfromtxt(tmp_path / "out" / "timeseries.csv", delimiter=",", names=True)
    metrics = json.loads((tmp_path / "out" / "metrics.json").read_text())["vessels"]
    for name, (tv_u, tv_r) in got[1.0].items():
        assert tv_u == pytest.approx(np.abs(np.diff(ts[f"{name}tau_u"][:101])).sum(), abs=0.06)
        assert tv_r == pytest.approx(np.abs(np.diff(ts[f"{name}tau_r"][:101])).sum(), abs=0.06)
        assert got[19.99][name][1] == pytest.approx(metrics[name]["tau_r_total_variation"], abs=0.06)
        assert got[19.99][name][1] > tv_r
    r = _run(repo, scen, "--out", tmp_path / "o2", "--effort-until", 0)
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert r.stderr.strip() == f"error: --effort-until: 0 s is outside the run of {scen} (above 0, up to 19.99 s)"
    assert not (tmp_path / "o2" / "metrics.json").exists()


@pytest.mark.parametrize("content, expect", [
    ("name: x\n", "duration: missing"),
    ("!!python/object/apply:os.system ['echo hi']\n", "never loaded"),
    ("", "empty"),
])
def test_bad_scenario_exits_2_with_one_clear_line(repo, tmp_path, content, expect):
    p = tmp_path / "bad.yaml"
    p.write_text(content)
    r = _run(repo, p, "--out", tmp_path / "o")
    assert r.returncode == 2
    assert "Traceback" not in r.stderr
    assert r.stderr.startswith(f"error: {p}: ") and expect in r.stderr
    assert not (tmp_path / "o" / "metrics.json").exists()


def test_missing_file_and_bad_args(repo, tmp_path):
    r = _run(repo, tmp_path / "none.yaml")
    assert r.returncode == 2 and "file not found" in r.stderr and "Traceback" not in r.stderr
    r = _run(repo, "--frobnicate")
    assert r.returncode == 2 and "usage" in r.stderr


@pytest.mark.parametrize("tool, args", [
    ("headless", ["scenarios/straight_triangle.yaml"]),
    ("inprocess", ["scenarios/straight_triangle.yaml"]),
    ("montecarlo", ["scenarios/straight_triangle.yaml", "--runs", "2"]),
    ("tools.perf.soak", []),
])
def test_an_out_folder_that_cannot_be_made_is_one_line(repo, tmp_path, capsys, monkeypatch, tool, args):
    """--out under a regular file: exit 2, one line naming the option, the path and why."""
    import importlib
    monkeypatch.chdir(repo)
    (tmp_path / "file").write_text("")
    bad = tmp_path / "file" / "out"
    assert importlib.import_module(tool if "." in tool else f"usv_formation.{tool}").main([*args, "--out", str(bad)]) == 2
    err = capsys.readouterr().err
    assert err == f"error: --out {bad}: cannot create folder (Not a directory)\n"


def test_paths_are_the_callers_and_checked_before_a_long_run(tmp_path, monkeypatch, capsys):
    """cli.py: a relative path is relative to USV_CALLER_DIR (the folder the user ran the
    script from) when it is set; a --json file is checked up front, so that a bench does
    not run for half an hour and then lose its results to a bad path."""
    from usv_formation.cli import caller_path, writable_file
    monkeypatch.delenv("USV_CALLER_DIR", raising=False)
    assert caller_path("a/b.json") == Path("a/b.json") and caller_path("/x/y") == Path("/x/y")
    monkeypatch.setenv("USV_CALLER_DIR", str(tmp_path))
    assert caller_path("a/b.json") == tmp_path / "a" / "b.json" and caller_path("/x/y") == Path("/x/y")
    assert writable_file("b.json") == tmp_path / "b.json"
    for bad, why in ((".", "is a folder"), ("nowhere/b.json", "its folder does not exist")):
        assert writable_file(bad) is None
        assert capsys.readouterr().err == f"error: --json {tmp_path / bad}: {why}\n"


@pytest.mark.parametrize("tool", ["tools.perf.bench", "tools.perf.recorder_study"])
def test_a_bad_json_path_stops_a_study_before_it_runs(tmp_path, monkeypatch, capsys, tool):
    import importlib
    mod = importlib.import_module(tool if "." in tool else f"usv_formation.{tool}")
    monkeypatch.setattr(mod, "measure" if tool.endswith("bench") else "study",
                        lambda *a, **k: pytest.fail("it ran"))
    assert mod.main(["--json", str(tmp_path / "no" / "r.json")]) == 2
    assert capsys.readouterr().err == f"error: --json {tmp_path / 'no' / 'r.json'}: its folder does not exist\n"


def test_the_sensed_speed_ratio_is_the_median_of_its_pairs(repo, tmp_path, monkeypatch):
    """bench.py's sensed_rtf_ratio_*: each pair is a paper-mode run then a sensed run; the key
    is the median of the pairs' ratios, a failed run's pair left out, and the table prints
    every run."""
    from tools.perf import bench
    monkeypatch.setattr(bench, "headless_rtf", lambda path, kernels: 30.0)
    rtfs = iter([6.0, 5.0, 4.0, 3.8, 6.0, None, 5.0, 4.5, 6.0, 4.8])     # paper, sensed, paper, ...
    seen = []
    res = bench.sensed_rows(lambda key, fn, repo_, path, tmp, **kw: seen.append(path.name) or next(rtfs), repo,
                            "circle_parallel", 2.0, tmp_path)
    assert seen == ["circle_parallel_2.yaml", "circle_parallel_2_sensed.yaml"] * bench.SENSED_PAIRS
    assert res["sensed_rtf_ratio_circle_parallel"] == pytest.approx(0.5 * (5 / 6 + 4.5 / 5))
    assert res["sensed_lockstep_multiprocess_rtf_circle_parallel"] == pytest.approx(4.65)
    both = {**res, **{k.replace("circle_parallel", "straight_triangle"): v for k, v in res.items()}}
    assert "sensed 5.0x, 3.8x, failed, 4.5x, 4.8x" in bench.only_report(both, "sensed")


def test_the_viewer_cost_is_the_median_of_its_pairs(repo, tmp_path):
    """bench.py's viewer_rtf_ratio_*: each pair is a run without --view then one with it."""
    from tools.perf import bench
    rtfs = iter([6.0, 5.7, 6.0, None, 5.0, 5.0, 6.0, 6.0, 4.0, 3.0])     # without, with, without, ...
    seen = []
    res = bench.viewer_rows(lambda key, fn, repo_, path, tmp, **kw: seen.append(kw["view"]) or next(rtfs), repo,
                            "circle_parallel", 2.0, tmp_path)
    assert seen == [False, True] * bench.VIEWER_PAIRS
    assert res["viewer_rtf_ratio_circle_parallel"] == pytest.approx(0.5 * (0.95 + 1.0))
    both = {**res, **{k.replace("circle_parallel", "straight_triangle"): v for k, v in res.items()}}
    assert "view 5.7x, failed, 5.0x, 6.0x, 3.0x" in bench.only_report(both, "viewer")


def test_a_script_reads_a_relative_path_from_where_it_was_run(repo, tmp_path):
    """recorder_study.sh changes to the repository root; --report FILE is still the
    caller's FILE."""
    from tools.perf.recorder_study import SETS
    res = {"case": "straight_triangle", "duration_s": 1.0, "rounds": 1, "how": {},
           "per_step_messages": {w: n for w, n in zip(SETS, (0, 15, 10, 5))},
           "runs": {w: [10.0] for w in SETS}, "median_rtf": {w: 10.0 for w in SETS},
           "overhead_pct": {w: 0.0 for w in SETS if w != "none"}, "failed_keys": []}
    (tmp_path / "mine.json").write_text(json.dumps(res))
    r = subprocess.run([str(repo / "tools" / "perf" / "recorder_study.sh"), "--report", "mine.json"], cwd=tmp_path,
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    assert r.stdout.startswith("recording by topic set: straight_triangle, 1 s per run, 1 rounds")


def test_reference_error_splits_each_followers_steady_error(repo, tmp_path):
    """--reference-error: each follower's steady formation RMS (the metrics' own) beside the
    RMS distance of the slot it steers to from its true slot and its tracking RMS.  On the
    exact state the slot it steers to is the true one (0, and tracking = formation); on RTK
    sensing through the EKF it is not, and the formation RMS stays within the two's sum."""
    from usv_formation.core.runner import run_headless
    from usv_formation.headless import reference_table
    from usv_formation.scenario import load_scenario
    exact = _short_case_2(repo, tmp_path)
    rtk = tmp_path / "rtk.yaml"
    rtk.write_text("base: short.yaml\nsensors: rtk\ncontroller: {estimator: ekf}\n")
    for path, sensed in ((exact, False), (rtk, True)):
        result = run_headless(load_scenario(path))
        rows = [line.split("|")[1:-1] for line in reference_table(result).splitlines() if line.startswith("| follower_")]
        assert [r[0].strip() for r in rows] == ["follower_1", "follower_2"]
        for name, form, ref, track in rows:
            ref_rms, ref_steady = map(float, ref.split("/"))
            form, track = float(form), float(track)
            assert form == pytest.approx(result.metrics["vessels"][name.strip()]["formation_steady_rms_error_m"],
                                         abs=1e-4)
            if sensed:
                assert ref_rms > 1e-3 and ref_steady <= ref_rms and form <= ref_rms + track + 1e-4
            else:
                assert ref_rms < 1e-9 and track == pytest.approx(form, abs=1e-4)
    r = _run(repo, exact, "--out", tmp_path / "out", "--quiet", "--reference-error")
    assert r.returncode == 0 and "its reference off the true slot" in r.stdout, r.stderr
