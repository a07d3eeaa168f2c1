"""scripts/simulate.sh as a user runs it: outputs, schema, exit codes, messages without tracebacks."""
import json
import subprocess

import pytest

KEYS = {"settling_time_s", "steady_rms_error_m", "steady_max_error_m", "final_error_m",
        "max_abs_tau_u", "max_abs_tau_r", "tau_r_total_variation", "role"}


def _run(repo, *args):
    return subprocess.run([str(repo / "scripts" / "simulate.sh"), *map(str, args)], cwd=repo,
                          capture_output=True, text=True, timeout=300)


def test_simulate_writes_metrics_and_timeseries(repo, tmp_path):
    src = (repo / "scenarios" / "straight_triangle.yaml").read_text().replace("duration: 200.0", "duration: 20.0")
    scen = tmp_path / "short.yaml"
    scen.write_text(src)
    r = _run(repo, scen, "--no-lvtd", "--out", tmp_path / "out")
    assert r.returncode == 0, r.stderr
    m = json.loads((tmp_path / "out" / "metrics.json").read_text())
    assert m["scenario"] == "straight_triangle" and m["lvtd"] is False
    assert m["duration_s"] == 20.0 and m["control_period_s"] == 0.01 and m["band_m"] == 0.2
    assert set(m["vessels"]) == {"leader", "follower_1", "follower_2"}
    for v in m["vessels"].values():
        assert set(v) == KEYS
    assert m["formation"]["settling_time_s"] == max(v["settling_time_s"] for v in m["vessels"].values())
    header = (tmp_path / "out" / "timeseries.csv").read_text().splitlines()[0].split(",")
    assert header[0] == "t" and "follower_2.d_hat_r" in header and "leader.x_d" in header
    assert len((tmp_path / "out" / "timeseries.csv").read_text().splitlines()) == 2001
    assert "follower_1" in r.stdout and "settle" in r.stdout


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
