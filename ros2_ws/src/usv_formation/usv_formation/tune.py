"""`scripts/tune.sh SCENARIO.yaml --trials N [--runs M] [--objective NAME] [--space SPACE.yaml]
[--out DIR] [--storage URL] [--cluster ADDRESS] [--final-runs K] [--seed S] [--workers W]
[--condition C] [--effort-of FILE]`: search the controller's gains and options.

Each trial sets the parameters of the search space (a YAML file: a dotted path into the
scenario file and its range, DEFAULT_SPACE without one) and scores the scenario on M
Monte Carlo runs (one headless run per seed, with the C kernels; montecarlo.py's draws: ±20 % plant error, ±1 m / ±0.1 rad initial
spread, random disturbance phases, the scenario's sensors).  Every trial runs the same
seeds, TUNE_SEED0, TUNE_SEED0 + 1, ... (common random numbers: trials differ only by their
parameters).  A new study's first trial is the file as given (the space's parameters the
file sets, inside their ranges; file_values), so the best is never worse than the file
on the tuning seeds.  The best trial is then scored again on K fresh runs, seeds S, S + 1, ...
(montecarlo.sh's, default 0), disjoint from the tuning seeds, so the numbers it reports
are not tuned to their own seeds.

The search is Optuna's (TPE sampler, median pruner).  Why Optuna: it takes mixed spaces
(ranges, log ranges, choices such as an option on or off), prunes a trial on its first
batches, and keeps the study in storage that several processes and machines share (its
journal file, or any SQL database): a tuning run stopped by Ctrl-C or a crash resumes
from it with every finished trial kept.  CMA-ES (`cma`) searches continuous spaces only
and keeps no study.

Writes DIR/study.journal (the study, unless --storage), DIR/best.yaml (the scenario with
the best parameters), DIR/study.png (every trial's score and the best so far),
DIR/summary.json, and DIR/final/ (montecarlo.sh's output on the best: histograms, runs).
"""
from __future__ import annotations

import argparse
import hashlib
import json
import logging
import math
import os
import signal
import sys
import threading
from pathlib import Path

import numpy as np
import yaml

from .cli import caller_path, out_folder
from .cluster import ClusterError
from .levers import split_summary
from .montecarlo import CONDITIONS, _with_overrides, merged, run_seeds, single_job
from .scenario import ScenarioError, parse_scenario, read_scenario_data

TUNE_SEED0 = 1_000_000          # the tuning seeds; montecarlo.sh's start at 0
STAGES = 4                      # a trial's batch in this many parts, each a pruning step
DEFAULT_SPACE = {               # a dotted path into the scenario file: every vessel's "gains.k1"
    "gains.k1": {"low": 1.0, "high": 10.0},
    "gains.k2": {"low": 1.0, "high": 10.0},
    "gains.lambda2": {"low": 5.0, "high": 60.0, "log": True},
    "gains.eta1": {"low": 0.02, "high": 0.5, "log": True},
    "gains.eta2": {"low": 0.02, "high": 0.5, "log": True},
    "controller.lvtd_rr": {"low": 5.0, "high": 60.0, "log": True},
    "controller.anti_windup": {"choices": [False, True]},
    "controller.sway_estimate_in_vdot": {"choices": [False, True]},
}


def _log(low, high):
    return {"low": low, "high": high, "log": True}


# the default space of each baseline law (laws.py), over its `controller.<law>` gains
LAW_SPACES = {
    "pid_los": {f"controller.pid_los.{k}": r for k, r in {
        "U_a": _log(0.3, 3.0), "delta": _log(0.5, 10.0), "kff_u": {"low": 0.0, "high": 20.0},
        "kp_u": _log(5.0, 200.0), "ki_u": _log(0.5, 100.0), "kp_psi": _log(2.0, 200.0),
        "ki_psi": _log(0.05, 50.0), "kd_psi": _log(0.5, 50.0)}.items()},
    "backstepping": {f"controller.backstepping.{k}": r for k, r in {
        "k_p": _log(0.2, 5.0), "C": _log(0.5, 50.0), "k_u": _log(0.3, 10.0), "k_psi": _log(0.3, 10.0),
        "k_r": _log(0.5, 20.0), "T_f": _log(0.02, 1.0)}.items()},
    "nmpc": {f"controller.nmpc.{k}": r for k, r in {
        "q_vel": _log(0.01, 5.0), "q_r": _log(0.01, 10.0), "r_rate": _log(1e-3, 1.0),
        "r_effort": _log(1e-4, 0.1)}.items()},
}


def default_space(law: str) -> dict:
    """The space searched without --space: DEFAULT_SPACE for the DSSMC, LAW_SPACES' for a baseline."""
    return DEFAULT_SPACE if law == "dssmc" else LAW_SPACES[law]


def _score_parts(metrics: list[dict], band: float, duration: float) -> dict:
    rms = np.array([m["formation"]["steady_rms_error_m"] for m in metrics], float)
    settle = np.array([m["formation"]["settling_time_s"] if m["formation"]["settling_time_s"] is not None
                       else duration for m in metrics], float)
    ok = np.isfinite(rms) & (rms < band)
    tv = np.array([sum(v["tau_r_total_variation"] for v in m["vessels"].values()) for m in metrics], float)
    split = split_summary(metrics, band)
    rms_far = np.where(np.isfinite(rms), rms, 1e3)          # a diverged run: 1 km off
    return {"converged_share": float(ok.mean()),
            "rms_median_m": float(np.median(rms_far)),
            "rms_p90_m": float(np.percentile(rms_far, 90)),
            "settling_p90_s": float(np.percentile(np.where(ok, settle, duration), 90)),
            "tau_r_tv_median": float(np.median(np.where(np.isfinite(tv), tv, 1e9))),
            "followers_held_share": split["followers_held_after_60s"],
            "followers_rms_p90_m": min(split["followers_rms_p90_m"], 1e3), "band_m": band}


# objective -> score of _score_parts' numbers (lower is better); each term is 1 at the
# robust targets of docs/robust.md (10 cm p90 steady RMS, 30 s p90 settling), and every
# run that does not converge costs 10 / M
def _robust(p: dict) -> float:
    return 10 * (1 - p["converged_share"]) + p["rms_p90_m"] / 0.10 + p["settling_p90_s"] / 30.0


def _rtk_targets(p: dict) -> float:
    """robust, and the steady RMS median over the rtk target's 5 cm: every figure of the rtk
    targets of docs/robust.md (converged share, median, p90, settling p90) in one score."""
    return _robust(p) + p["rms_median_m"] / 0.05


def _effort(p: dict) -> float:
    """robust, and the yaw moment's total variation (median over the runs) over the reference's
    on the same seeds (--effort-of, default the file itself): 1 at the reference's effort, and
    each 1 % above it costs 0.1 more (as much as one run in a hundred not converging)."""
    ratio = p["tau_r_tv_median"] / p["tau_r_tv_ref"]
    return _robust(p) + ratio + 10 * max(0.0, ratio - 1)


def _followers(p: dict) -> float:
    """The standalone target, on the followers alone (levers.split_summary; the leader's path
    error is its receiver's): every run in which a follower is not within the band from 60 s
    on costs 10 / M, plus the followers' steady RMS p90 over the band."""
    return 10 * (1 - p["followers_held_share"]) + p["followers_rms_p90_m"] / p["band_m"]


OBJECTIVES = {
    "robust": _robust,
    "rms": lambda p: 10 * (1 - p["converged_share"]) + p["rms_p90_m"] / 0.10,
    "settling": lambda p: 10 * (1 - p["converged_share"]) + p["settling_p90_s"] / 30.0,
    "targets": _rtk_targets,
    "effort": _effort,
    "followers": _followers,
}


class TuneError(Exception):
    """Bad input: one line, exit 2."""


def read_space(path: str | None, law: str = "dssmc") -> dict:
    """The search space: {dotted path: {low, high[, log]} or {choices: [...]}}, checked;
    without a file, the default space of the scenario's law."""
    if path is None:
        return default_space(law)
    try:
        data = yaml.safe_load(Path(path).read_text())
    except (OSError, yaml.YAMLError) as exc:
        raise TuneError(f"--space {path}: {getattr(exc, 'strerror', None) or exc}") from None
    if not isinstance(data, dict) or not data:
        raise TuneError(f"{path}: a mapping of dotted scenario paths to ranges, e.g. 'gains.k1: {{low: 1, high: 10}}'")
    for name, r in data.items():
        where = f"{path}: {name}"
        if not isinstance(r, dict) or not (set(r) <= {"low", "high", "log"} and {"low", "high"} <= set(r)
                                           or set(r) == {"choices"}):
            raise TuneError(f"{where}: give {{low, high}} (and log: true) or {{choices: [...]}}")
        if "choices" in r:
            if not isinstance(r["choices"], list) or not r["choices"]:
                raise TuneError(f"{where}: choices must be a non-empty list")
            continue
        lo, hi = r["low"], r["high"]
        if not all(isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x) for x in (lo, hi)):
            raise TuneError(f"{where}: low and high must be numbers, got {lo!r} and {hi!r}")
        if lo > hi:
            raise TuneError(f"{where}: low {lo:g} is above high {hi:g}")
        if r.get("log") and lo <= 0:
            raise TuneError(f"{where}: a log range needs low > 0, got {lo:g}")
    return data


def _targets(out: dict, name: str) -> tuple[list, list[str]]:
    """(the mappings a dotted path starts from, the keys left): "gains.X" every vessel's
    gains, "vessels.NAME.rest" one vessel, any other path the file's top level."""
    keys = name.split(".")
    if keys[0] == "gains":
        return [v.setdefault("gains", {}) for v in out["vessels"]], keys[1:]
    if keys[0] == "vessels":
        match = [v for v in out["vessels"] if v.get("name") == keys[1]]
        if not match:
            raise TuneError(f"{name}: no vessel named '{keys[1]}' in the scenario")
        return [match[0]], keys[2:]
    return [out], keys


def apply(data: dict, params: dict) -> dict:
    """A copy of the scenario data with the parameters set: "gains.X" sets every vessel's
    gain X, "vessels.NAME.rest" one vessel's, any other path the nested key; a number in
    the path is an element of a list the file gives ("controller.observer_bandwidth.1")."""
    out = json.loads(json.dumps(data))
    for name, value in params.items():
        targets, keys = _targets(out, name)
        for t in targets:
            for k in keys[:-1]:
                t = t[int(k)] if isinstance(t, list) else t.setdefault(k, {})
            if isinstance(t, list):
                if not keys[-1].isdigit() or int(keys[-1]) >= len(t):
                    raise TuneError(f"{name}: '{keys[-1]}' is not an element of the file's list of {len(t)}")
                t[int(keys[-1])] = value
            elif keys[-1].isdigit():
                raise TuneError(f"{name}: the space sets an element of a list the scenario file does not give")
            else:
                t[keys[-1]] = value
    return out


def file_values(data: dict, space: dict) -> dict:
    """The space's parameters as the scenario file sets them, where it does and the value is
    inside the space (the study's first trial, so the tuning starts from the file).  For
    "gains.X", the value of the first vessel that no "vessels.NAME.gains.X" of the space
    sets on its own."""
    data = json.loads(json.dumps(data))          # (_targets may add an empty gains mapping)
    out = {}
    for name, r in space.items():
        try:
            targets, keys = _targets(data, name)
        except TuneError:
            continue
        if name.startswith("gains."):
            own = {n.split(".")[1] for n in space if n.startswith("vessels.") and n.endswith(f".{name}")}
            targets = [v["gains"] for v in data["vessels"] if v.get("name") not in own] or targets
        value = targets[0]
        for k in keys:
            if isinstance(value, list) and k.isdigit() and int(k) < len(value):
                value = value[int(k)]
            elif isinstance(value, dict) and k in value:
                value = value[k]
            else:
                value = None
                break
        inside = value in r["choices"] if "choices" in r else (
            isinstance(value, (int, float)) and not isinstance(value, bool) and r["low"] <= value <= r["high"])
        if value is not None and inside:
            out[name] = value
    return out


def _check_space(data: dict, space: dict, source: str) -> None:
    """Every corner of the space is a scenario the parser takes (else the field and bound)."""
    for pick in ("low", "high"):
        params = {n: (r["choices"][0] if "choices" in r else r[pick]) for n, r in space.items()}
        try:
            parse_scenario(apply(data, params), f"{source} with the space's {pick} values")
        except ScenarioError as exc:
            raise TuneError(str(exc)) from None


def _suggest(trial, space: dict) -> dict:
    out = {}
    for name, r in space.items():
        if "choices" in r:
            out[name] = trial.suggest_categorical(name, r["choices"])
        elif all(isinstance(r[k], int) for k in ("low", "high")) and not r.get("log"):
            out[name] = trial.suggest_int(name, r["low"], r["high"])
        else:
            out[name] = trial.suggest_float(name, float(r["low"]), float(r["high"]), log=bool(r.get("log")))
    return out


def _fingerprint(data: dict, space: dict, objective: str, runs: int) -> str:
    text = json.dumps({"scenario": data, "space": space, "objective": objective, "runs": runs}, sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def open_study(storage_url: str, data: dict, space: dict, objective: str, runs: int, seed: int):
    """The study in `storage_url` (made if new); TuneError if it holds another tuning."""
    import optuna
    from optuna.storages import JournalStorage
    from optuna.storages.journal import JournalFileBackend
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    for h in logging.getLogger("optuna").handlers:
        if not any(isinstance(f, _QuietWhenStopping) for f in h.filters):
            h.addFilter(_QuietWhenStopping())
    if "://" in storage_url:
        storage = storage_url
    else:
        storage = JournalStorage(JournalFileBackend(storage_url))
    name = f"tune_{data.get('name', 'scenario')}"
    fp = _fingerprint(data, space, objective, runs)
    study = optuna.create_study(study_name=name, storage=storage, load_if_exists=True, direction="minimize",
                                sampler=optuna.samplers.TPESampler(seed=seed),
                                pruner=optuna.pruners.MedianPruner(n_startup_trials=5, n_warmup_steps=0))
    held = study.user_attrs.get("fingerprint")
    if held is None:
        study.set_user_attr("fingerprint", fp)
        study.set_user_attr("what", {"scenario": data.get("name"), "objective": objective, "runs": runs})
        start = file_values(data, space)
        if start:                        # trial 0: the file as it is (the rest of the space sampled)
            study.enqueue_trial(start)
    elif held != fp:
        raise TuneError(f"{storage_url}: its study '{name}' tuned {study.user_attrs.get('what')}, another scenario, "
                        "space, objective or --runs than this one: give another --out or --storage")
    return study


def _plot(study, path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import optuna
    done = [t for t in study.trials if t.state == optuna.trial.TrialState.COMPLETE]
    fig, ax = plt.subplots(figsize=(7, 4))
    if done:
        n, v = [t.number for t in done], [t.value for t in done]
        ax.plot(n, v, "o", ms=4, label="trial")
        ax.plot(n, np.minimum.accumulate(v), "-", label="best so far")
    pruned = [t.number for t in study.trials if t.state == optuna.trial.TrialState.PRUNED]
    for x in pruned:
        ax.axvline(x, color="0.85", lw=0.8, zorder=0)
    ax.set_xlabel("trial (grey: pruned)")
    ax.set_ylabel("score (lower is better)")
    ax.set_yscale("log")
    ax.legend()
    ax.set_title(f"{study.study_name}: {len(done)} complete, {len(pruned)} pruned")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


_PENDING = []        # an interrupt that came while Optuna wrote its storage, raised after it
_STOPPING = []       # set once we stop: Optuna's own report of the interrupted trial is dropped


def _interrupt(signum, frame):
    """Ctrl-C or SIGTERM: stop now, unless Optuna is writing the study (a journal line, its
    lock): then at the next of our checkpoints (_checkpoint), so the study stays whole."""
    f = frame
    while f is not None:
        if f"{os.sep}optuna{os.sep}storages{os.sep}" in f.f_code.co_filename:
            _PENDING.append(signum)
            return
        f = f.f_back
    _STOPPING.append(signum)
    raise KeyboardInterrupt


def _checkpoint() -> None:
    if _PENDING:
        _STOPPING.extend(_PENDING)
        _PENDING.clear()
        raise KeyboardInterrupt


class _QuietWhenStopping(logging.Filter):
    """Optuna logs an interrupted trial as failed, with its traceback; we say it in one line."""

    def filter(self, record: logging.LogRecord) -> bool:
        return not _STOPPING


def main(argv: list[str] | None = None) -> int:
    # Ctrl-C and SIGTERM end it alike, also when started with SIGINT ignored (a background job);
    # the caller's handlers come back at the end (tests call main in-process)
    old = {}
    _PENDING.clear()
    _STOPPING.clear()
    if threading.current_thread() is threading.main_thread():
        old = {sig: signal.signal(sig, _interrupt) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        return _main_checked(argv)
    finally:
        for sig, handler in old.items():
            signal.signal(sig, handler)


def _main_checked(argv: list[str] | None) -> int:
    try:
        return _main(sys.argv[1:] if argv is None else argv)
    except (TuneError, ClusterError, ScenarioError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("[tune] interrupted: every finished trial is kept in the study; the same command goes on from it",
              file=sys.stderr)
        return 130


def _main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(prog="tune", description=__doc__.split("\n")[0])
    ap.add_argument("scenario")
    ap.add_argument("--trials", type=int, required=True, help="trials the study should hold when done")
    ap.add_argument("--runs", type=int, default=20, help="Monte Carlo runs per trial (default 20)")
    ap.add_argument("--objective", default="robust", help=f"one of {', '.join(OBJECTIVES)} (default robust)")
    ap.add_argument("--space", default=None, help="the search space (YAML); default: usv_formation.tune.DEFAULT_SPACE, "
                    "or LAW_SPACES[law] for a baseline law")
    ap.add_argument("--out", default=None)
    ap.add_argument("--storage", default=None, help="the study's storage: a journal file or an SQL URL")
    ap.add_argument("--cluster", default=None, metavar="ADDRESS", help="run each trial's batch on this Dask scheduler")
    ap.add_argument("--final-runs", type=int, default=200, help="runs that score the best trial, seeds from --seed")
    ap.add_argument("--seed", type=int, default=0, help="first seed of the final scoring (and the sampler's seed)")
    ap.add_argument("--workers", type=int, default=None, help="processes on this machine for a trial's runs (default 1)")
    ap.add_argument("--condition", default="plant_error", help=f"what each run draws and senses: one of "
                    f"{', '.join(CONDITIONS)} (montecarlo.CONDITIONS; default plant_error)")
    ap.add_argument("--effort-of", default=None, metavar="FILE",
                    help="--objective effort: the scenario whose yaw-moment variation is 1 (default: SCENARIO)")
    args = ap.parse_args(argv)
    if args.effort_of is not None and args.objective != "effort":
        raise TuneError("--effort-of: only with --objective effort")
    if args.condition not in CONDITIONS:
        raise TuneError(f"--condition '{args.condition}': not one of {', '.join(CONDITIONS)}")
    if args.objective not in OBJECTIVES:
        raise TuneError(f"--objective '{args.objective}': not one of {', '.join(OBJECTIVES)}")
    if args.trials < 1:
        raise TuneError(f"--trials must be at least 1, got {args.trials}")
    if not 1 <= args.runs <= 100_000 or not 1 <= args.final_runs <= 1_000_000:
        raise TuneError("--runs must be in 1..100000 and --final-runs in 1..1000000")
    if not 0 <= args.seed < TUNE_SEED0 - args.final_runs:
        raise TuneError(f"--seed must be in 0..{TUNE_SEED0 - args.final_runs - 1}: the final seeds stay below the "
                        f"tuning seeds ({TUNE_SEED0} on)")
    if args.cluster and args.workers is not None:
        raise TuneError("--workers and --cluster: choose one (a cluster has its own workers)")
    path = caller_path(args.scenario)
    data = _with_overrides(path, CONDITIONS[args.condition])
    base = parse_scenario(data, str(path))
    space = read_space(str(caller_path(args.space)) if args.space else None, base.controller["law"])
    _check_space(data, space, str(path))
    out = out_folder(args.out or f"runs/tune_{base.name}")
    if out is None:
        return 2
    storage = args.storage or str(out / "study.journal")
    ref_path = caller_path(args.effort_of) if args.effort_of else path
    ref_data = _with_overrides(ref_path, CONDITIONS[args.condition]) if args.effort_of else data
    if args.effort_of:
        parse_scenario(ref_data, str(ref_path))                 # (a bad file: one line, exit 2)
    objective_key = args.objective if args.objective != "effort" else \
        f"effort of {hashlib.sha256(json.dumps(ref_data, sort_keys=True).encode()).hexdigest()[:16]}"
    study = open_study(storage, data, space, objective_key, args.runs, args.seed)
    score = OBJECTIVES[args.objective]
    workers = args.workers or 1
    seeds = [TUNE_SEED0 + i for i in range(args.runs)]
    stages = [seeds[i::STAGES] for i in range(min(STAGES, len(seeds)))]

    tv_ref = None
    if args.objective == "effort":        # the reference's effort on the tuning seeds, once per study
        tv_ref = study.user_attrs.get("tau_r_tv_ref")
        if tv_ref is None:
            got, _ = run_seeds(ref_data, str(ref_path), seeds, None, workers, args.cluster, job=single_job)
            tv_ref = max(_score_parts(got, base.band_m, base.duration)["tau_r_tv_median"], 1e-9)
            study.set_user_attr("tau_r_tv_ref", tv_ref)

    def objective(trial):
        import optuna
        params = _suggest(trial, space)
        scenario_data = apply(data, params)
        metrics: list[dict] = []
        value = None
        for step, part in enumerate(stages):
            _checkpoint()
            got, _ = run_seeds(scenario_data, str(path), part, None, workers, args.cluster, job=single_job)
            metrics += got
            parts = _score_parts(metrics, base.band_m, base.duration)
            if tv_ref is not None:
                parts["tau_r_tv_ref"] = tv_ref
            value = score(parts)
            trial.report(value, step)
            if step < len(stages) - 1 and trial.should_prune():
                raise optuna.TrialPruned()
        trial.set_user_attr("parts", parts)
        return value

    import optuna
    finished = lambda: sum(t.state in (optuna.trial.TrialState.COMPLETE, optuna.trial.TrialState.PRUNED)  # noqa: E731
                           for t in study.trials)
    left = args.trials - finished()
    print(f"[tune] {base.name}: objective {args.objective}, {len(space)} parameters, {args.runs} runs per trial "
          f"(seeds {seeds[0]}..{seeds[-1]}); the study in {storage} holds {finished()} finished trial(s), "
          f"{max(left, 0)} to go", file=sys.stderr, flush=True)
    if left > 0:
        study.optimize(objective, n_trials=left, catch=(), callbacks=[_progress])
    _checkpoint()
    _plot(study, out / "study.png")
    best = study.best_trial
    # the scenario file with the best parameters; a condition's sensors and estimator with it
    # (the final runs score it in the condition it was tuned in; montecarlo.sh draws the rest)
    sensed = {k: v for k, v in CONDITIONS[args.condition].items() if k in ("sensors", "controller", "environment")}
    best_data = dict(apply(merged(read_scenario_data(path), sensed), best.params), name=f"{base.name}_tuned")
    (out / "best.yaml").write_text(
        f"# tuned by scripts/tune.sh {' '.join(argv)} (trial {best.number}, score {best.value:.4g} on seeds "
        f"{seeds[0]}..{seeds[-1]});\n# scored again on seeds {args.seed}..{args.seed + args.final_runs - 1}: "
        "final/summary.json\n" + yaml.safe_dump(best_data, sort_keys=False))
    from .montecarlo import main as montecarlo_main
    final_args = [str(out / "best.yaml"), "--runs", str(args.final_runs), "--seed", str(args.seed),
                  "--out", str(out / "final")] + (["--cluster", args.cluster] if args.cluster else [])
    if montecarlo_main(final_args) != 0:
        return 1
    final = json.loads((out / "final" / "summary.json").read_text())
    summary = {"scenario": base.name, "objective": args.objective, "trials": len(study.trials),
               "complete": sum(t.state == optuna.trial.TrialState.COMPLETE for t in study.trials),
               "pruned": sum(t.state == optuna.trial.TrialState.PRUNED for t in study.trials),
               "tuning_seeds": [seeds[0], seeds[-1]], "best_trial": best.number, "best_score": best.value,
               "best_params": best.params, "best_parts": best.user_attrs.get("parts"),
               "final_seeds": [args.seed, args.seed + args.final_runs - 1],
               "final": {k: final[k] for k in ("converged_share", "settling_time_s", "steady_rms_error_m")}}
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    print(f"[tune] best: trial {best.number}, score {best.value:.4g}, {best.params}; on the final seeds "
          f"{final['converged_share'] * 100:.1f} % converged, steady RMS p90 {final['steady_rms_error_m']['p90']:.4f} m; "
          f"wrote {out}/best.yaml, study.png, summary.json, final/", file=sys.stderr)
    return 0


def _progress(study, trial) -> None:
    import optuna
    pruned = trial.state == optuna.trial.TrialState.PRUNED
    value = f"pruned at {trial.value:.4g}" if pruned and trial.value is not None else "pruned" if pruned \
        else f"{trial.value:.4g}"
    done = [t.value for t in study.trials if t.state == optuna.trial.TrialState.COMPLETE and t.value is not None]
    done += [trial.value] if trial.value is not None and not pruned else []   # (it may not be listed as complete yet)
    best = f"{min(done):.4g}" if done else "none yet"
    print(f"[tune] trial {trial.number}: {value} (best {best})", file=sys.stderr, flush=True)
    _checkpoint()


if __name__ == "__main__":
    sys.exit(main())
