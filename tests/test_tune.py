"""scripts/tune.sh (usv_formation/tune.py): a study that resumes, refuses another scenario's
study file, scores the best on seeds it was not tuned on, and one-line errors."""
import json
import os
import signal
import subprocess
import threading

import pytest
import yaml

from usv_formation import tune
from usv_formation.scenario import load_scenario

SPACE = "gains.k1: {low: 2.0, high: 6.0}\ncontroller.anti_windup: {choices: [false, true]}\n"


@pytest.fixture()
def short(tmp_path, line_path):
    p = tmp_path / "short.yaml"
    p.write_text(f"base: {line_path}\nduration: 6.0\n")
    (tmp_path / "space.yaml").write_text(SPACE)
    return p


def _tune(short, out, *extra):
    return tune.main([str(short), "--trials", "3", "--runs", "4", "--final-runs", "2", "--space",
                      str(short.parent / "space.yaml"), "--out", str(out), *extra])


def _trials(out):
    import optuna
    from optuna.storages import JournalStorage
    from optuna.storages.journal import JournalFileBackend
    study = optuna.load_study(study_name="tune_straight_triangle",
                              storage=JournalStorage(JournalFileBackend(str(out / "study.journal"))))
    return study.trials


def test_a_study_writes_the_best_and_resumes(short, tmp_path):
    out = tmp_path / "t"
    assert _tune(short, out) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["complete"] + summary["pruned"] == 3
    # the final score's seeds are not the tuning seeds
    lo, hi = summary["final_seeds"]
    assert hi < tune.TUNE_SEED0 <= summary["tuning_seeds"][0]
    best = load_scenario(out / "best.yaml")                    # a scenario the parser takes
    assert best.name == "straight_triangle_tuned"
    assert all(v.gains["k1"] == pytest.approx(summary["best_params"]["gains.k1"]) for v in best.vessels)
    assert best.controller["anti_windup"] == summary["best_params"]["controller.anti_windup"]
    assert best.plant_error == load_scenario(short).plant_error       # the file, not the batch's draws
    assert (out / "study.png").stat().st_size > 5000 and (out / "final" / "summary.json").exists()
    first = [(t.number, t.params, t.value) for t in _trials(out)]
    # the same command with more trials goes on: the first three are kept as they were
    assert tune.main([str(short), "--trials", "4", "--runs", "4", "--final-runs", "2", "--space",
                      str(short.parent / "space.yaml"), "--out", str(out)]) == 0
    trials = _trials(out)
    assert len(trials) == 4 and [(t.number, t.params, t.value) for t in trials[:3]] == first


def test_a_study_file_of_another_tuning_is_refused(short, tmp_path, capsys, circle_path):
    out = tmp_path / "t"
    assert _tune(short, out, "--trials", "1") == 0
    capsys.readouterr()
    assert tune.main([str(short), "--trials", "2", "--runs", "5", "--space", str(short.parent / "space.yaml"),
                      "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "another scenario, space, objective or --runs" in err, err


@pytest.mark.parametrize("sig, workers", [(signal.SIGINT, "1"), (signal.SIGTERM, "1"), (signal.SIGINT, "2")])
def test_an_interrupted_study_resumes_with_nothing_lost(repo, short, tmp_path, sig, workers):
    """Ctrl-C (to the whole process group, as a terminal sends it: the pool's workers too)
    or a kill: exit 130, one line, no traceback from a worker."""
    out = tmp_path / "t"
    runs = "4" if workers == "1" else "8"             # 8: two seeds a stage, so the pool runs
    cmd = [str(repo / "scripts" / "tune.sh"), str(short), "--trials", "3", "--runs", runs, "--final-runs", "2",
           "--space", str(short.parent / "space.yaml"), "--out", str(out), "--workers", workers]
    p = subprocess.Popen(cmd, stderr=subprocess.PIPE, text=True, cwd=repo, start_new_session=True)
    for line in p.stderr:
        if line.startswith("[tune] trial 0:"):
            if sig == signal.SIGINT:
                os.killpg(p.pid, sig)                 # Ctrl-C, during trial 1
            else:
                p.send_signal(sig)                    # a kill of the tuner alone
            break
    rest = p.stderr.read()
    assert p.wait(timeout=120) == 130, rest
    assert "interrupted: every finished trial is kept" in rest and "Traceback" not in rest
    kept = [(t.number, t.params, t.value) for t in _trials(out) if t.value is not None]
    assert kept and kept[0][0] == 0
    r = subprocess.run(cmd, capture_output=True, text=True, cwd=repo, timeout=600)
    assert r.returncode == 0, r.stderr[-2000:]
    assert "holds 1 finished trial(s), 2 to go" in r.stderr or "holds 2 finished trial(s), 1 to go" in r.stderr
    trials = [(t.number, t.params, t.value) for t in _trials(out) if t.value is not None]
    assert trials[:len(kept)] == kept and len(trials) >= 3


def test_two_tuners_share_one_study(short, tmp_path):
    """Two processes on one journal file at once (as on two machines sharing a folder)."""
    out = tmp_path / "t"
    _tune(short, out, "--trials", "1")                   # the study exists, with its fingerprint
    done = []
    ths = [threading.Thread(target=lambda: done.append(subprocess.run(
        [os.environ.get("USV_PYTHON", "python"), "-m", "usv_formation.tune", str(short), "--trials", "3", "--runs", "4",
         "--final-runs", "2", "--space", str(short.parent / "space.yaml"), "--out", str(out)],
        capture_output=True, text=True, timeout=600).returncode)) for _ in range(2)]
    for t in ths:
        t.start()
    for t in ths:
        t.join()
    assert done == [0, 0]
    trials = _trials(out)
    numbers = [t.number for t in trials]
    assert numbers == list(range(len(trials))) and len(trials) >= 3
    assert all(t.state.name in ("COMPLETE", "PRUNED") for t in trials)


def test_a_condition_tunes_under_its_sensors_and_keeps_them_in_the_best(short, tmp_path):
    """--condition rtk: the trials run on RTK sensing through the EKF, and best.yaml (scored
    again in final/) holds those sensors; a study of another condition is another study."""
    out = tmp_path / "t"
    assert _tune(short, out, "--trials", "1", "--condition", "rtk") == 0
    best = load_scenario(out / "best.yaml")
    assert best.sensors.preset == "rtk" and best.controller["estimator"] == "ekf"
    assert load_scenario(short).sensors.preset == "ideal"
    assert tune.main([str(short), "--trials", "1", "--runs", "4", "--final-runs", "2", "--space",
                      str(short.parent / "space.yaml"), "--out", str(out)]) == 2      # same file, condition plant_error


@pytest.mark.parametrize("args, space, expect", [
    (["--objective", "fastest"], SPACE, "error: --objective 'fastest': not one of robust, rms, settling"),
    (["--condition", "storm"], SPACE, "error: --condition 'storm': not one of ideal, plant_error, rtk"),
    (["--trials", "0"], SPACE, "error: --trials must be at least 1, got 0"),
    ([], "gains.k1: {low: 6.0, high: 2.0}\n", "space.yaml: gains.k1: low 6 is above high 2"),
    ([], "gains.k1: {low: 0.0, high: 2.0, log: true}\n", "gains.k1: a log range needs low > 0"),
    ([], "gains.k1: [1, 2]\n", "gains.k1: give {low, high} (and log: true) or {choices: [...]}"),
    ([], "gains.k1: {low: -5.0, high: 2.0}\n", "k1"),               # the scenario's own bound on the gain
])
def test_bad_input_is_one_line(short, tmp_path, capsys, args, space, expect):
    (short.parent / "space.yaml").write_text(space)
    argv = [str(short), "--trials", "2", "--space", str(short.parent / "space.yaml"), "--out", str(tmp_path / "o")]
    assert tune.main(argv + args) == 2
    err = capsys.readouterr().err
    assert expect in err and err.count("\n") == 1, err
    assert not (tmp_path / "o" / "study.journal").exists()


def test_the_first_trial_is_the_file_as_given(short, tmp_path):
    """A new study starts from the scenario file's own values (those inside the space), and a
    number in a path is an element of a list the file gives."""
    data = yaml.safe_load(short.read_text())
    data["controller"] = {"observer_bandwidth": [10.0, 2.0, 10.0]}
    short.write_text(yaml.safe_dump(data))
    (short.parent / "space.yaml").write_text(
        "gains.k1: {low: 1.0, high: 7.0}\nvessels.leader.gains.k1: {low: 1.0, high: 9.0}\n"
        "controller.observer_bandwidth.1: {low: 0.1, high: 3.0, log: true}\n"
        "gains.lambda2: {low: 1.0, high: 2.0}\n")                       # the file's is outside: sampled
    out = tmp_path / "t"
    assert _tune(short, out, "--trials", "1") == 0
    scen = load_scenario(short)
    first = _trials(out)[0].params
    assert first["controller.observer_bandwidth.1"] == 2.0
    assert first["gains.k1"] == scen.vessels[1].gains["k1"] and first["vessels.leader.gains.k1"] == scen.vessels[0].gains["k1"]
    assert 1.0 <= first["gains.lambda2"] <= 2.0
    best = load_scenario(out / "best.yaml")
    assert best.controller["observer_bandwidth"][1] == 2.0 and best.controller["observer_bandwidth"][0] == 10.0
    assert tune.apply(data, {"controller.observer_bandwidth.2": 4.0})["controller"]["observer_bandwidth"] == [10.0, 2.0, 4.0]
    with pytest.raises(tune.TuneError, match="not an element of the file's list of 3"):
        tune.apply(data, {"controller.observer_bandwidth.3": 4.0})
    with pytest.raises(tune.TuneError, match="does not give"):
        tune.apply(data, {"controller.lvtd_rr.0": 4.0})


def test_the_effort_objective_counts_the_yaw_moment_against_a_reference(short, tmp_path, capsys):
    """--objective effort: the yaw moment's variation over the file's own (or --effort-of's),
    measured once per study; above the reference it costs ten times more."""
    out = tmp_path / "t"
    assert _tune(short, out, "--trials", "2", "--objective", "effort") == 0
    trials = _trials(out)
    for t in trials:
        p = t.user_attrs["parts"]
        ratio = p["tau_r_tv_median"] / p["tau_r_tv_ref"]
        assert p["tau_r_tv_ref"] > 0
        assert t.value == pytest.approx(tune.OBJECTIVES["robust"](p) + ratio + 10 * max(0.0, ratio - 1))
    assert len({t.user_attrs["parts"]["tau_r_tv_ref"] for t in trials}) == 1       # once per study
    calm = tmp_path / "calm.yaml"                                                # a reference with less to do
    calm.write_text(f"base: {short}\ndisturbance: {{surge: {{bias: 0.0}}, sway: {{bias: 0.0}}, yaw: {{bias: 0.0}}}}\n")
    out2 = tmp_path / "t2"
    assert _tune(short, out2, "--trials", "1", "--objective", "effort", "--effort-of", str(calm)) == 0
    ref2 = json.loads((out2 / "summary.json").read_text())["best_parts"]["tau_r_tv_ref"]
    assert ref2 != trials[0].user_attrs["parts"]["tau_r_tv_ref"]
    capsys.readouterr()
    assert _tune(short, out2, "--trials", "1", "--objective", "effort") == 2    # another reference: another study
    assert "another scenario, space, objective" in capsys.readouterr().err
    assert _tune(short, tmp_path / "t3", "--trials", "1", "--effort-of", str(calm)) == 2
    assert "--effort-of: only with --objective effort" in capsys.readouterr().err


@pytest.mark.unit
def test_the_targets_objective_adds_the_median_to_robust():
    """--objective targets: robust plus the steady RMS median over 5 cm (a diverged run counts
    as 1 km in the percentiles)."""
    def run(rms, settle):
        v = {"formation_steady_rms_error_m": rms, "formation_settling_time_s": settle, "tau_r_total_variation": 1.0}
        return {"formation": {"steady_rms_error_m": rms, "settling_time_s": settle},
                "vessels": {"leader": v, "follower_1": v}}
    metrics = [run(0.04, 20.0), run(0.06, 25.0), run(float("nan"), None)]
    p = tune._score_parts(metrics, 0.2, 200.0)
    assert p["rms_median_m"] == pytest.approx(0.06) and p["converged_share"] == pytest.approx(2 / 3)
    robust = 10 / 3 + p["rms_p90_m"] / 0.10 + p["settling_p90_s"] / 30.0
    assert tune.OBJECTIVES["robust"](p) == pytest.approx(robust)
    assert tune.OBJECTIVES["targets"](p) == pytest.approx(robust + 0.06 / 0.05)


def test_the_followers_objective_scores_the_formations_shape(short, tmp_path):
    """--objective followers (the standalone target): the followers alone, the leader left out."""
    out = tmp_path / "f"
    assert _tune(short, out, "--trials", "1", "--objective", "followers") == 0
    p = _trials(out)[0].user_attrs["parts"]
    assert 0.0 <= p["followers_held_share"] <= 1.0 and p["band_m"] == 0.2
    assert _trials(out)[0].value == pytest.approx(10 * (1 - p["followers_held_share"]) + p["followers_rms_p90_m"] / 0.2)
