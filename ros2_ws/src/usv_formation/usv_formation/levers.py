"""`scripts/levers.sh [--runs N] [--sensors ideal|rtk] [--cases ...] [--out DIR]`: what each
lever of the robust configuration does (docs/robust.md's table).

For each robust scenario (scenarios/<case>_robust.yaml) it scores the configuration as
shipped and, one row per lever, the same with that lever set back to the paper's value:
  * without noise, one run: the slowest vessel's formation settling time, the largest steady
    formation RMS, the yaw moment's total variation over the paper configuration's;
  * N Monte Carlo runs (montecarlo.sh's draws: ±20 % plant error, ±1 m / ±0.1 rad spread,
    random disturbance phases; seeds 0 .. N-1), with `--sensors` (rtk: RTK sensors and the
    EKF): the converged share, the steady formation RMS median and 90th percentile, and the
    90th percentile of the settling time.
Prints the table as Markdown and writes DIR/levers.json.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from .cli import caller_path, out_folder
from .core.runner import run_headless
from .montecarlo import DEFAULT_DRAWS, merged, run_seeds
from .scenario import parse_scenario, read_scenario_data

CASES = ("circle_parallel", "straight_triangle")


LEVER_NAMES = {"sway_estimate_in_vdot": "the observer's sway estimate in v'_f", "anti_windup": "anti-windup",
               "lvtd_rr": "a faster LVTD", "estimator": "the estimator",
               "leader_yaw_accel_feedforward": "the leader's yaw-acceleration feed-forward",
               "leader_heading_filter_s": "the formation frame from a filtered leader heading"}


# options measured on top of the robust configuration and not kept (docs/robust.md says why)
TRIED = {"sway_estimate_in_vdot": True, "leader_heading_filter_s": 2.0}


def levers(robust: dict, paper: dict) -> dict:
    """lever -> a function that sets it back to the paper's value in a scenario's data: one
    per `controller` key the robust file sets otherwise, and the gains."""
    paper_ctrl = parse_scenario(paper, "the paper's scenario").controller       # (its defaults filled in)

    def controller(key):
        def back(d):
            d["controller"][key] = paper_ctrl[key]
        return back

    def gains(d):
        for v, pv in zip(d["vessels"], paper["vessels"]):
            v["gains"] = dict(pv["gains"])
    same = lambda a, b: json.dumps(a) == json.dumps(b)      # noqa: E731  (a list and a tuple alike)
    out = {f"{LEVER_NAMES.get(k, k)} ({k})": controller(k) for k in robust.get("controller", {})
           if k in paper_ctrl and not same(robust["controller"][k], paper_ctrl[k])}
    out["the tuned gains (back to the paper's Table 2/4)"] = gains
    return {k: f for k, f in out.items() if _differs(robust, paper, f)}


def _differs(robust: dict, paper: dict, back) -> bool:
    d = json.loads(json.dumps(robust))
    back(d)
    return json.dumps(d) != json.dumps(robust)


def score(data: dict, source: str, runs: int, sensors: str, workers: int) -> dict:
    s = parse_scenario(data, source)
    m = run_headless(s).metrics
    vs = m["vessels"].values()
    settle = [v["formation_settling_time_s"] for v in vs]
    row = {"settle_max_s": None if None in settle else max(settle),
           "rms_max_m": max(v["formation_steady_rms_error_m"] for v in vs),
           "tau_r_tv": sum(v["tau_r_total_variation"] for v in vs)}
    mc = merged(data, DEFAULT_DRAWS)
    if sensors != "ideal":
        mc["sensors"] = sensors
        mc["controller"] = {**mc.get("controller", {}), "estimator": "ekf"}
    results, _ = run_seeds(mc, source, list(range(runs)), None, workers)
    rms = np.array([r["formation"]["steady_rms_error_m"] for r in results], float)
    rms = np.where(np.isfinite(rms), rms, np.inf)             # a diverged run: infinitely far
    st = np.array([r["formation"]["settling_time_s"] if r["formation"]["settling_time_s"] is not None else np.inf
                   for r in results], float)
    ok = np.isfinite(rms) & (rms < s.band_m)
    row.update(mc_converged=float(ok.mean()), mc_rms_median_m=float(np.percentile(rms, 50, method="higher")),
               mc_rms_p90_m=float(np.percentile(rms, 90, method="higher")),
               mc_settle_p90_s=float(np.percentile(np.where(ok, st, np.inf), 90, method="higher")))   # inf: never
    return row


def _fmt(v, spec, infinite="never"):
    return infinite if v is None or v == float("inf") else format(v, spec)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="levers", description=__doc__.split("\n")[0])
    ap.add_argument("--runs", type=int, default=100)
    ap.add_argument("--sensors", choices=("ideal", "rtk"), default="ideal")
    ap.add_argument("--cases", nargs="+", default=list(CASES), choices=CASES)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", default="runs/levers")
    args = ap.parse_args(argv)
    if not 1 <= args.runs <= 100_000:
        print(f"error: --runs must be in 1..100000, got {args.runs}", file=sys.stderr)
        return 2
    out = out_folder(caller_path(args.out))
    if out is None:
        return 2
    root = Path(__file__).resolve().parents[4] / "scenarios"
    table, lines = {}, []
    head = ("| case | configuration | settles by [s] | steady RMS [m] | TV(tau_r) / paper's | "
            f"MC converged | MC RMS median [m] | MC RMS p90 [m] | MC settle p90 [s] |")
    lines += [head, "|" + "---|" * 9]
    for case in args.cases:
        paper = read_scenario_data(root / f"{case}.yaml")
        robust = read_scenario_data(root / f"{case}_robust.yaml")
        base_tv = score(paper, case, 1, "ideal", 1)["tau_r_tv"]
        rows = {"robust, as shipped": robust}
        for name, back in levers(robust, paper).items():
            d = json.loads(json.dumps(robust))
            back(d)
            rows[f"without {name}"] = d
        for key, value in TRIED.items():
            if robust.get("controller", {}).get(key) != value:
                d = json.loads(json.dumps(robust))
                d["controller"][key] = value
                rows[f"with {LEVER_NAMES.get(key, key)} ({key}: {json.dumps(value)}), tried, not kept"] = d
        rows["the paper's configuration"] = paper
        for label, data in rows.items():
            r = score(data, f"{case}: {label}", args.runs, args.sensors, args.workers)
            r["tv_over_paper"] = r["tau_r_tv"] / base_tv
            table.setdefault(case, {})[label] = r
            lines.append(f"| {case} | {label} | {_fmt(r['settle_max_s'], '.1f')} | {r['rms_max_m']:.4f} | "
                         f"{r['tv_over_paper']:.2f} | {r['mc_converged'] * 100:.1f} % | {_fmt(r['mc_rms_median_m'], '.4f', 'diverged')} | "
                         f"{_fmt(r['mc_rms_p90_m'], '.4f', 'diverged')} | {_fmt(r['mc_settle_p90_s'], '.1f')} |")
            print(lines[-1], flush=True)
    finite = lambda v: None if isinstance(v, float) and not np.isfinite(v) else v    # noqa: E731  (JSON: null)
    table = {c: {label: {k: finite(v) for k, v in r.items()} for label, r in rows.items()} for c, rows in table.items()}
    (out / "levers.json").write_text(json.dumps({"runs": args.runs, "sensors": args.sensors, "table": table},
                                                indent=2) + "\n")
    print("\n".join([f"\n{args.runs} Monte Carlo runs per row, sensors {args.sensors}; wrote {out}/levers.json"]))
    return 0


if __name__ == "__main__":
    sys.exit(main())
