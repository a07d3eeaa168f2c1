"""`montecarlo SCENARIO.yaml --runs N [--seed S] [--no-lvtd] [--plant-error F] [--spread M]
[--no-random-phases] [--workers W | --cluster ADDRESS] [--out DIR] [--html]`: robustness over many runs.

Run i uses seed S + i; what each seed draws: plant masses and damping scaled by
1 + U(-F, F) (default F = 0.2), every initial position moved by U(-M, M) m
(default 1 m) and heading by U(-0.1, 0.1) rad, random disturbance phases, and the
scenario's sensor noise.  Runs are vectorised (core/batch.py) and split over
`workers` processes (default: the number of cores), or with --cluster over the workers of a
Dask scheduler, in chunks of CLUSTER_CHUNK runs (cluster.py); the numbers are the same.
Writes DIR/summary.json, DIR/runs.csv (one line per run), histograms of settling
time and steady error (PNG), and DIR/worst/seed_<s>.yaml for the 5 worst runs:
`scripts/simulate.sh DIR/worst/seed_<s>.yaml` replays one alone.  With --html, also
DIR/report.html: the summary, zoomable histograms, the scenario and the command (report.py).  A run converges
when every vessel's steady RMS error is below the settling band and finite.
Replays agree with the batch to rounding for converging runs; a diverging run is
chaotic, so numpy's and libm's last-bit differences grow and its replay diverges
too, with other numbers.
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import os
import sys
import time
from pathlib import Path

import numpy as np
import yaml

from usv_formation.scenario import ScenarioError, load_scenario, parse_scenario, read_scenario_data

from .cli import out_folder
from .cluster import ClusterError, run_chunks
from .core.batch import run_batch


RULE = "every vessel's steady RMS error finite and below the {band:g} m band"
CLUSTER_CHUNK = 25        # runs per task on a cluster


def _overrides(args) -> dict:
    return {"plant_error": {"mass": args.plant_error, "damping": args.plant_error},
            "initial_spread": {"position": args.spread, "heading": 0.1 if args.spread > 0 else 0.0},
            "disturbance": {"random_phases": args.random_phases}}


def _with_overrides(path, overrides: dict) -> dict:
    """The scenario file's data with the Monte Carlo settings merged over it."""
    return merged(read_scenario_data(path), overrides)


def merged(data: dict, overrides: dict) -> dict:
    """A copy of scenario data with the Monte Carlo settings merged over it."""
    data = dict(data)
    for k, v in overrides.items():
        old = data.get(k)      # a preset's name (sensors: rtk) gives way to a mapping
        data[k] = {**(old if isinstance(old, dict) else {}), **v} if isinstance(v, dict) else v
    return data


# montecarlo.sh's draws with its default options (the tuner's and levers.sh's runs)
DEFAULT_DRAWS = _overrides(argparse.Namespace(plant_error=0.2, spread=1.0, random_phases=True))

# What a run draws and senses, by name (compare.sh's conditions, levers.sh's and tune.sh's
# --condition): montecarlo.sh's draws, with or without the plant error, and with the sensors
# and the EKF (standalone receivers also with the followers on a moving-base RTK), or the rtk
# sensors in a moderate sea.
_RTK = {"sensors": "rtk", "controller": {"estimator": "ekf"}}
# the moderate sea of scenarios/*_sea.yaml: a 1-knot current, Beaufort 5 wind and sea state 4
# waves, scaled to the model's size (Froude, 1:70; docs/sensing.md)
SEA = {"environment": {"current": {"speed": 0.06, "direction": 0.7853981633974483},
                       "wind": {"speed": 1.2, "direction": 1.5707963267948966, "gust_std": 0.25,
                                "gust_time_constant": 5.0},
                       "waves": {"significant_height": 0.03, "peak_period": 1.0, "direction": 1.0471975511965976}}}
_NO_PLANT_ERROR = {"plant_error": {"mass": 0.0, "damping": 0.0}}
# the exact state, whatever sensors the file has (a file tuned on RTK sensing too)
_EXACT = {"sensors": "ideal", "controller": {"estimator": "none"}}
CONDITIONS = {
    "ideal": {**DEFAULT_DRAWS, **_NO_PLANT_ERROR, **_EXACT},  # exact state; random phases and starts
    "plant_error": {**DEFAULT_DRAWS, **_EXACT},               # and +-20 % masses and damping
    "rtk": {**DEFAULT_DRAWS, **_RTK},                         # RTK GNSS, heading, gyro, EKF
    "standalone": {**DEFAULT_DRAWS, "sensors": "standalone", "controller": {"estimator": "ekf"}},
    # standalone receivers, the followers' on a moving-base RTK to the leader's
    "moving_base": {**DEFAULT_DRAWS, "sensors": {"preset": "standalone", "gnss": {"moving_base": True}},
                    "controller": {"estimator": "ekf"}},
    "sea": {**DEFAULT_DRAWS, **_RTK, **SEA},                  # rtk in current, wind and waves
}


def batch_job(job) -> list[dict]:
    """One task: (scenario data, its source's name, seeds, lvtd) -> run_batch's metrics.  It
    takes the data, not a file name: a cluster's workers need not see our files."""
    data, source, seeds, lvtd = job
    return run_batch(parse_scenario(data, source), seeds, lvtd, astern=True)


def single_job(job) -> list[dict]:
    """batch_job's results from one headless run per seed (the C kernels): faster than the
    numpy batch for a few runs, the same metrics to floating-point rounding."""
    from .core.runner import run_headless
    data, source, seeds, lvtd = job
    scenario = parse_scenario(data, source)
    out = []
    for s in seeds:
        m = run_headless(dataclasses.replace(scenario, seed=int(s)), lvtd).metrics
        out.append(dict(m, seed=int(s)))
    return out


def run_seeds(data: dict, source: str, seeds: list[int], lvtd, workers: int, cluster: str | None = None,
              job=None):
    """(every seed's metrics in seed order, the number of workers): the scenario `data` over
    `workers` interleaved chunks on this machine, or chunks of CLUSTER_CHUNK on the cluster;
    `job`: batch_job (default) or single_job."""
    if cluster:
        from .cluster import cluster_workers
        n = cluster_workers(cluster)
        chunks = [seeds[i:i + CLUSTER_CHUNK] for i in range(0, len(seeds), CLUSTER_CHUNK)]
    else:
        n = max(1, min(workers, len(seeds)))
        chunks = [seeds[i::n] for i in range(n)]
    parts = run_chunks(job or batch_job, [(data, source, c, lvtd) for c in chunks], n, cluster)
    return sorted((m for p in parts for m in p), key=lambda m: m["seed"]), n


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="montecarlo", description=__doc__.split("\n")[0])
    ap.add_argument("scenario")
    ap.add_argument("--runs", type=int, required=True)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--no-lvtd", dest="lvtd", action="store_false", default=None)
    ap.add_argument("--plant-error", type=float, default=DEFAULT_DRAWS["plant_error"]["mass"],
                    help="relative, uniform +- on masses and damping")
    ap.add_argument("--spread", type=float, default=DEFAULT_DRAWS["initial_spread"]["position"],
                    help="initial position spread [m]")
    ap.add_argument("--no-random-phases", dest="random_phases", action="store_false", default=True)
    ap.add_argument("--workers", type=int, default=None, help="processes on this machine (default: one per core)")
    ap.add_argument("--cluster", default=None, metavar="ADDRESS",
                    help="run on the Dask scheduler at ADDRESS (tcp://host:8786) instead of this machine's cores")
    ap.add_argument("--out", default=None)
    ap.add_argument("--html", action="store_true", help="also write DIR/report.html (self-contained)")
    args = ap.parse_args(argv)
    if args.cluster and args.workers is not None:
        print("error: --workers and --cluster: choose one (a cluster has its own workers)", file=sys.stderr)
        return 2
    args.workers = args.workers or os.cpu_count() or 1
    if not 1 <= args.runs <= 1_000_000:
        print(f"error: --runs must be in 1..1000000, got {args.runs}", file=sys.stderr)
        return 2
    if not 0.0 <= args.plant_error <= 0.9 or not 0.0 <= args.spread <= 1e3:
        print("error: --plant-error must be in [0, 0.9] and --spread in [0, 1000]", file=sys.stderr)
        return 2
    path = Path(args.scenario)
    overrides = _overrides(args)
    try:
        base = load_scenario(path)
        data = _with_overrides(path, overrides)
        scenario = parse_scenario(data, str(path))
    except ScenarioError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    lvtd = scenario.lvtd if args.lvtd is None else args.lvtd
    out = out_folder(args.out or f"runs/montecarlo_{base.name}{'' if lvtd else '_nolvtd'}")
    if out is None:
        return 2
    if args.cluster:
        from .cluster import cluster_workers
        try:
            cluster_workers(args.cluster)          # it answers, before anything is printed or run
        except ClusterError as exc:
            print(f"error: {exc}", file=sys.stderr)
            return 2
    phases = "random disturbance phases" if args.random_phases else "the scenario's disturbance phases"
    heading = 0.1 if args.spread > 0 else 0.0
    print(f"each run: plant masses and damping x (1 + U(-{args.plant_error:g}, {args.plant_error:g})), initial "
          f"positions + U(-{args.spread:g}, {args.spread:g}) m and headings + U(-{heading:g}, {heading:g}) rad, "
          f"{phases}, the scenario's sensor noise", file=sys.stderr)
    seeds = [args.seed + i for i in range(args.runs)]
    t0 = time.perf_counter()
    try:
        results, workers = run_seeds(data, str(path), seeds, lvtd, args.workers, args.cluster)
    except ClusterError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    wall = time.perf_counter() - t0
    band = scenario.band_m
    rms = np.array([m["formation"]["steady_rms_error_m"] for m in results], float)
    settle = np.array([m["formation"]["settling_time_s"] for m in results], float)     # None (never): NaN
    converged = np.isfinite(rms) & (rms < band)
    settled = converged & np.isfinite(settle)
    order = np.argsort(np.where(np.isfinite(rms), rms, np.inf))[::-1]
    worst = [results[i]["seed"] for i in order[:5]]
    (out / "worst").mkdir(exist_ok=True)
    for s in worst:
        w = dict(data, seed=int(s), name=f"{base.name}_seed{s}", lvtd=lvtd)
        (out / "worst" / f"seed_{s}.yaml").write_text(
            f"# Monte Carlo run with seed {s} (replay: scripts/simulate.sh this file)\n" + yaml.safe_dump(w, sort_keys=False))
    with open(out / "runs.csv", "w") as f:
        f.write("seed,converged,formation_settling_time_s,formation_steady_rms_error_m\n")
        for m, c in zip(results, converged):
            st = m["formation"]["settling_time_s"]
            f.write(f"{m['seed']},{int(c)},{'never' if st is None else format(st, '.4f')},"
                    f"{m['formation']['steady_rms_error_m']:.6f}\n")
    pct = lambda a, q: float(np.percentile(a, q)) if len(a) else None  # noqa: E731
    summary = {"scenario": base.name, "lvtd": lvtd, "runs": args.runs, "seed": args.seed,
               "plant_error": args.plant_error, "initial_spread_m": args.spread,
               "random_phases": args.random_phases, "noise": dataclasses.asdict(scenario.noise),
               "converged_share": float(converged.mean()), "band_m": band, "convergence_rule": RULE.format(band=band),
               "steady_window_s": results[0]["steady_window_s"],
               "settling_time_s": {"median": pct(settle[settled], 50), "p90": pct(settle[settled], 90),
                                   "max": float(settle[settled].max()) if settled.any() else None},
               "steady_rms_error_m": {"median": pct(rms, 50), "p90": pct(rms, 90), "max": float(np.nanmax(rms))},
               "astern": astern_summary(results),
               "worst_seeds": worst, "wall_time_s": wall, "workers": workers, "cluster": args.cluster}
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    _histograms(out, settle[settled], rms, base.name, lvtd, band)
    if args.html:
        _html(out, summary, settle[settled], rms, data, argv)
    median = summary["settling_time_s"]["median"]
    where = f"the cluster at {args.cluster} ({workers} worker(s))" if args.cluster else f"{workers} process(es)"
    print(f"{args.runs} runs of {base.name} (LVTD {'on' if lvtd else 'off'}) in {wall:.1f} s on {where}: "
          f"{converged.mean() * 100:.1f} % converged; settling median "
          f"{'n/a (no run converged)' if median is None else f'{median:.2f} s'}, "
          f"steady RMS median {summary['steady_rms_error_m']['median']:.4f} m, p90 "
          f"{summary['steady_rms_error_m']['p90']:.4f} m; worst seeds {worst}; wrote {out}")
    print(f"converged: {summary['convergence_rule']} (steady window: the last {summary['steady_window_s']:g} s)")
    print(f"astern: {summary['astern']['runs']} run(s) with a vessel sailing astern (u < 0) through most of "
          f"the steady window ({astern_by_vessel(summary['astern'])})")
    return 0


def astern_summary(results: list[dict]) -> dict:
    """How many runs (batch_job's, with `astern_share`) had a vessel astern (u < 0) through more
    than half of the steady window: the position-tracking law (eq. 18) also holds a slot
    sailing backwards, heading flipped."""
    astern = [{name: share > 0.5 for name, share in m["astern_share"].items()} for m in results]
    return {"runs": sum(any(a.values()) for a in astern),
            "by_vessel": {name: sum(a[name] for a in astern) for name in astern[0]}}


def astern_by_vessel(astern: dict) -> str:
    """astern_summary's count per vessel as text: "leader 0, follower_1 2, ..."."""
    return ", ".join(f"{name} {n}" for name, n in astern["by_vessel"].items())


def _html(out: Path, summary: dict, settle, rms, data: dict, argv) -> None:
    from .report import command_line, histogram, summary_list, write_report
    rows = {"runs": summary["runs"], "converged": f"{summary['converged_share'] * 100:.1f} %",
            "convergence rule": summary["convergence_rule"],
            **{f"settling time {q} [s]": summary["settling_time_s"][q] for q in ("median", "p90", "max")},
            **{f"steady RMS error {q} [m]": summary["steady_rms_error_m"][q] for q in ("median", "p90", "max")},
            "runs with a vessel astern (u < 0) through most of the steady window":
                f"{summary['astern']['runs']} ({astern_by_vessel(summary['astern'])})",
            "worst seeds": ", ".join(map(str, summary["worst_seeds"]))}
    figs = [histogram("Formation settling time (converged runs)", settle, "settling time [s]"),
            histogram(f"Formation steady RMS error (dashed: the {summary['band_m']:g} m band)", rms,
                      "steady RMS error [m]", summary["band_m"])]
    page = write_report(out / "report.html", f"Monte Carlo: {summary['scenario']}, {summary['runs']} runs "
                        f"(LVTD {'on' if summary['lvtd'] else 'off'})", [("Summary", summary_list(rows))], figs,
                        yaml.safe_dump(data, sort_keys=False), command_line("montecarlo.sh", argv))
    print(f"wrote {page}")


def _histograms(out: Path, settle, rms, name, lvtd, band) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    if len(settle):
        axes[0].hist(settle, bins=40)
    else:
        axes[0].text(0.5, 0.5, "no run converged:\nno settling time to show", ha="center", va="center",
                     transform=axes[0].transAxes)
    axes[0].set_xlabel("formation settling time [s]")
    axes[0].set_ylabel("runs [-]")
    finite = rms[np.isfinite(rms)]
    axes[1].hist(finite, bins=40)
    axes[1].axvline(band, color="r", ls="--", label=f"band {band:g} m")
    axes[1].set_xlabel("formation steady RMS error [m]")
    axes[1].set_ylabel("runs [-]")
    axes[1].legend()
    fig.suptitle(f"Monte Carlo: {name}, LVTD {'on' if lvtd else 'off'} ({len(rms)} runs; settling: converged runs)")
    fig.tight_layout()
    fig.savefig(out / "histograms.png", dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    sys.exit(main())
