"""scripts/compare.sh (usv_formation/compare.py): a small comparison end to end, and its refusals."""
import json

import pytest

from usv_formation import compare

LAW_ROWS = ["dssmc", "pid_los", "backstepping", "nmpc", "paper"]


def test_a_small_comparison_end_to_end_with_tuning(tmp_path):
    """Every law tuned with the same budget (1 trial of 1 run here), then scored on the same
    seeds: one table row per law, the runs, the figures, the gains' files named."""
    out = tmp_path / "cmp"
    assert compare.main(["--scenarios", "straight_triangle", "--conditions", "ideal,rtk", "--runs", "2",
                         "--trials", "1", "--tune-runs", "1", "--duration", "6", "--workers", "2",
                         "--out", str(out)]) == 0
    report = json.loads((out / "comparison.json").read_text())
    results = report["results"]["straight_triangle"]
    assert list(results) == ["ideal", "rtk"] and all(list(r) == LAW_ROWS for r in results.values())
    for cond, laws in results.items():
        for law, r in laws.items():
            s = r["summary"]
            assert s["runs"] == 2 and 0.0 <= s["converged_share"] <= 1.0
            assert [row["seed"] for row in r["rows"]] == [0, 1]
            assert s["iae_m_s_median"] > 0 and s["energy_tau_u_median"] > 0 and s["control_us_median"] > 0
    gains = report["gains"]["straight_triangle"]
    assert set(gains) == set(LAW_ROWS) - {"paper"}
    for law in ("pid_los", "backstepping", "nmpc", "dssmc"):
        assert (out / "tuning" / f"straight_triangle_{law}" / "best.yaml").exists()
    # every law saw the same seeds: the same plants and starts (the first error is the same)
    first = {law: r["rows"][0]["iae_m_s"] for law, r in results["ideal"].items()}
    assert len(set(first.values())) == len(first)          # ... and the laws differ
    table = (out / "table.md").read_text()
    for law in LAW_ROWS:
        assert f"| {law} |" in table
    assert "scripts/compare.sh" in table
    assert len((out / "runs.csv").read_text().splitlines()) == 1 + 2 * len(LAW_ROWS) * 2
    assert (out / "error_straight_triangle.png").stat().st_size > 0 and (out / "box_straight_triangle.png").exists()


def test_the_shipped_gains_run_without_tuning(tmp_path):
    out = tmp_path / "cmp"
    assert compare.main(["--scenarios", "circle_parallel", "--laws", "pid_los,paper", "--conditions", "ideal",
                         "--runs", "1", "--duration", "3", "--workers", "1", "--out", str(out)]) == 0
    report = json.loads((out / "comparison.json").read_text())
    assert report["gains"]["circle_parallel"]["pid_los"].endswith("scenarios/circle_parallel_pid_los.yaml")


@pytest.mark.parametrize("args, says", [
    (["--laws", "lqr"], "--laws 'lqr': unknown lqr"),
    (["--conditions", "storm"], "--conditions 'storm': unknown storm"),
    (["--scenarios", "nowhere"], "--scenarios: nowhere: no such scenario"),
    (["--duration", "500"], "--duration 500: must be in (0, 200]"),
    (["--runs", "0"], "--runs and --tune-runs must be in 1..100000"),
])
def test_bad_options_are_one_line(tmp_path, capsys, args, says):
    assert compare.main(["--scenarios", "straight_triangle", "--out", str(tmp_path / "o")] + args) == 2
    err = capsys.readouterr().err.strip()
    assert says in err and "\n" not in err


def test_the_mpc_runs_as_a_node_per_vessel_through_run_scenario(repo, tmp_path, circle_path):
    """scripts/run_scenario.sh with `controller.law: nmpc`: one process per node, each solving
    its own MPC, recorded; the lock-step run equals the headless one."""
    import dataclasses
    import subprocess

    import yaml
    from test_ros_graph import assert_same_metrics
    from usv_formation.core.laws import NmpcGains
    from usv_formation.core.runner import run_headless
    from usv_formation.scenario import load_scenario
    p = tmp_path / "mpc.yaml"
    p.write_text(f"base: {circle_path}\nduration: 2.0\n" + yaml.safe_dump(
        {"controller": {"law": "nmpc", "nmpc": dataclasses.asdict(NmpcGains())}}))
    r = subprocess.run([str(repo / "scripts" / "run_scenario.sh"), str(p), "--out", str(tmp_path / "out")],
                       cwd=repo, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr[-3000:]
    headless = run_headless(load_scenario(p)).metrics
    for v in headless["vessels"].values():
        assert v.pop("controller")["solver_failures"] >= 0       # the graph's metrics.json does not carry them
    assert_same_metrics(json.loads((tmp_path / "out" / "metrics.json").read_text()), headless, tol=0.0)


def test_a_larger_formation_takes_case_1s_common_gains_on_every_vessel(repo):
    from usv_formation.scenario import parse_scenario, read_scenario_data
    v5 = read_scenario_data(repo / "scenarios" / "wide_circle_v5.yaml")
    robust = read_scenario_data(repo / "scenarios" / "circle_parallel_robust.yaml")
    out = compare.with_overlay(v5, compare.overlay_of(robust), "circle_parallel_robust.yaml")
    leader, follower = robust["vessels"][0]["gains"], robust["vessels"][1]["gains"]
    for v, own in zip(out["vessels"], v5["vessels"]):
        tuned = leader if v["role"] == "leader" else follower          # by role: the leader has its own
        assert v["gains"]["k1"] == tuned["k1"] and v["gains"]["lambda2"] == tuned["lambda2"]    # alike in the role
        if v["name"] not in ("leader", "follower_1", "follower_2"):
            assert v["gains"]["eps2"] == own["gains"]["eps2"]       # differs across the file's followers: kept
    assert out["controller"]["leader_yaw_accel_feedforward"] is False       # the scenario's own option stays
    parse_scenario(out, "v5 with case 1's robust gains")
