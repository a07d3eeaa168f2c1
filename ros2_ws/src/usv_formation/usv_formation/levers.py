"""`scripts/levers.sh [--runs N] [--condition C] [--robust SUFFIX] [--cases ...] [--with KEY=VALUE] [--out DIR]`:
what each lever of the robust configuration does (docs/robust.md's table).

For each robust scenario (scenarios/<case>_robust.yaml, or `--robust _robust_rtk`: the ones
tuned on RTK sensing) it scores the configuration as
shipped and, one row per lever, the same with that lever set back to the paper's value:
  * without noise, one run: the slowest vessel's formation settling time, the largest steady
    formation RMS, the yaw moment's total variation over the paper configuration's;
  * N Monte Carlo runs (montecarlo.sh's draws: ±20 % plant error, ±1 m / ±0.1 rad spread,
    random disturbance phases; seeds 0 .. N-1) in `--condition` (montecarlo.CONDITIONS:
    plant_error, the default, with the exact state; rtk or standalone: those sensors and the
    EKF; moving_base: standalone receivers, the followers' on a moving-base RTK to the
    leader's; sea: rtk in a moderate sea): the converged share, the steady formation RMS
    median and 90th percentile, and the 90th and 99th percentiles of the settling time
    (`--band`: of another band than the scenario's; `--shipped-only`: no lever rows;
    `--with KEY=VALUE`: one more row, controller.KEY set to VALUE).
With standalone receivers (standalone, moving_base) a second table splits the formation:
the followers alone (the formation's shape: converged share, the share of runs in which
every follower is within the band from 60 s on, steady RMS median and p90, settling p99)
and the leader (its path error's steady RMS median), beside the sensors' own error, from
one run in the condition (the file's seed): the leader's path error there, and its GNSS
fixes' and its estimate's steady RMS error.
Prints the tables as Markdown and writes DIR/levers.json.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np
import yaml

from .cli import caller_path, out_folder
from .core.runner import run_headless
from .montecarlo import CONDITIONS, merged, run_seeds
from .scenario import ScenarioError, parse_scenario, read_scenario_data
from .sensing import sensed_errors

CASES = ("circle_parallel", "straight_triangle")
ROBUST_SUFFIXES = ("_robust", "_robust_rtk", "_robust_mb")   # scenarios/<case><suffix>.yaml: exact state, RTK, moving base
STANDALONE = ("standalone", "moving_base")      # the conditions with the split table
HOLD_AFTER_S = 60.0                             # the standalone target: within the band after 60 s


LEVER_NAMES = {"sway_estimate_in_vdot": "the observer's sway estimate in v'_f", "anti_windup": "anti-windup",
               "lvtd_rr": "the LVTD's rate", "estimator": "the estimator",
               "leader_yaw_accel_feedforward": "the leader's yaw-acceleration feed-forward",
               "leader_heading_filter_s": "the formation frame from a filtered leader heading",
               "leader_heading_filter_form": "the complementary form of the heading filter",
               "leader_accel_filter_s": "the leader's acceleration through a filter",
               "leader_velocity_filter_s": "the leader's velocity through a complementary filter",
               "observer_bandwidth": "the observer's bandwidths",
               "estimator_disturbance_rate": "the EKF's slow sway disturbance",
               "estimator_accel_noise": "the EKF's acceleration noise",
               "leader_position_integral": "the leader's integral of its path error",
               "position_integral_form": "the reference form of the leader's integral",
               "forward_only": "the forward-only surge reference",
               "soft_start_s": "the soft start of the position gains",
               "leader_approach_gain": "the leader's approach with stiffer gains",
               "leader_approach_s": "the leader's approach with stiffer gains"}


# a --with key that sets a gain: its words, and the roles of the vessels whose gain it sets
GAIN_SCOPES = {"gains.": ("every vessel's", ("leader", "follower")), "leader.gains.": ("the leader's", ("leader",)),
               "followers.gains.": ("every follower's", ("follower",))}

# a --with row's words for a key whose LEVER_NAMES words name one of its values (a --with
# row sets a value of its own, which may be the default, the value those words are not)
WITH_NAMES = {"leader_heading_filter_form": "the heading filter in another form",
              "position_integral_form": "the leader's integral in another form",
              "estimator_disturbance_rate": "the EKF's disturbance rates"}


def lever_name(key: str, tried: bool = False) -> str:
    """A row's words for a controller key, or for a gain key (GAIN_SCOPES, --with); `tried`: the
    words of a --with row, which sets the key to a value of its own."""
    for prefix, (whose, _) in GAIN_SCOPES.items():
        if key.startswith(prefix):
            return f"{whose} gain {key[len(prefix):]}"
    return (tried and WITH_NAMES.get(key)) or LEVER_NAMES.get(key, key)


# options measured on top of the robust configuration and not kept (docs/robust.md says why)
TRIED = {"sway_estimate_in_vdot": True, "leader_accel_filter_s": 2.0, "leader_velocity_filter_s": 2.0}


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
    out = {f"{lever_name(k)} ({k})": controller(k) for k in robust.get("controller", {})
           if k in paper_ctrl and k != "estimator" and not same(robust["controller"][k], paper_ctrl[k])}
    out["the tuned gains (back to the paper's Table 2/4)"] = gains
    return {k: f for k, f in out.items() if _differs(robust, paper, f)}


def _differs(robust: dict, paper: dict, back) -> bool:
    d = json.loads(json.dumps(robust))
    back(d)
    return json.dumps(d) != json.dumps(robust)


def with_controller(data: dict, key: str, value) -> dict:
    """A copy of scenario data with controller.`key` set to `value` (a --with option), or,
    for a gain key (GAIN_SCOPES: `gains.NAME`, `leader.gains.NAME`, `followers.gains.NAME`),
    the gain NAME of those vessels."""
    d = json.loads(json.dumps(data))
    for prefix, (_, roles) in GAIN_SCOPES.items():
        if key.startswith(prefix):
            for v in d["vessels"]:
                if v.get("role") in roles:
                    v.setdefault("gains", {})[key[len(prefix):]] = value
            return d
    d.setdefault("controller", {})[key] = value
    return d


def parse_with(texts: list[str], files: list[Path]) -> list | None:
    """--with KEY=VALUE arguments -> [(key, value)], each checked on each scenario file; a bad
    one prints its error and gives None, before any run."""
    tried = []
    for text in texts:
        key, sep, value = text.partition("=")
        key = key.strip()
        if not sep or not key:
            print(f"error: --with must be KEY=VALUE (a controller key, or gains.NAME, leader.gains.NAME, "
                  f"followers.gains.NAME), got {text!r}", file=sys.stderr)
            return None
        try:
            tried.append((key, yaml.safe_load(value)))
        except yaml.YAMLError as e:
            print(f"error: --with {key}: the value is not YAML ({e.problem})", file=sys.stderr)
            return None
    for f in files:
        data = read_scenario_data(f)
        for key, value in tried:
            try:
                parse_scenario(with_controller(data, key, value), f"--with {key}")
            except ScenarioError as e:
                print(f"error: {e}", file=sys.stderr)
                return None
    return tried


def without_sensors(data: dict) -> dict:
    """Scenario data with the exact state: no sensors, no estimator."""
    out = dict(data, sensors="ideal")
    out["controller"] = {**data.get("controller", {}), "estimator": "none"}
    return out


def no_noise_run(data: dict, source: str) -> dict:
    """The table's single run, without noise whatever sensors the file has: the slowest
    vessel's formation settling time (None: one never settled), the largest steady formation
    RMS and the sum of the vessels' yaw-moment total variations."""
    vs = run_headless(parse_scenario(without_sensors(data), source)).metrics["vessels"].values()
    settle = [v["formation_settling_time_s"] for v in vs]
    return {"settle_max_s": None if None in settle else max(settle),
            "rms_max_m": max(v["formation_steady_rms_error_m"] for v in vs),
            "tau_r_tv": sum(v["tau_r_total_variation"] for v in vs)}


def score(data: dict, source: str, runs: int, condition: str, workers: int, band: float | None = None) -> dict:
    if band is not None:
        data = dict(data, band_m=band)
    s = parse_scenario(data, source)
    row = no_noise_run(data, source)
    results, _ = run_seeds(merged(data, CONDITIONS[condition]), source, list(range(runs)), None, workers)
    row.update({f"mc_{k}": v for k, v in mc_summary(results, s.band_m).items()})
    if condition in STANDALONE:
        row.update(split_summary(results, s.band_m))
        r = run_headless(parse_scenario(merged(data, CONDITIONS[condition]), source))
        row["leader_gnss_rms_m"], row["leader_estimate_rms_m"] = sensed_errors(r, 0)
        row["leader_run_rms_m"] = _vessels(r.metrics)[0]["formation_steady_rms_error_m"]
    return row


def _vessels(metrics: dict) -> list[dict]:
    """A run's per-vessel metrics in the scenario's order: the leader first."""
    return list(metrics["vessels"].values())


def split_summary(results: list[dict], band: float) -> dict:
    """The followers alone (mc_summary's converged share, RMS median and p90, settling p99
    of the worst follower of each run) and the leader's steady path RMS median."""
    def worst(r, key):
        vals = [v[key] for v in _vessels(r)[1:]]
        return None if None in vals else max(vals)
    shape = [{"formation": {"steady_rms_error_m": worst(r, "formation_steady_rms_error_m"),
                            "settling_time_s": worst(r, "formation_settling_time_s")}} for r in results]
    f = mc_summary(shape, band)
    held = [(sh["formation"]["settling_time_s"] is not None and sh["formation"]["settling_time_s"] <= HOLD_AFTER_S
             and sh["formation"]["steady_rms_error_m"] < band) for sh in shape]
    lead = np.array([_vessels(r)[0]["formation_steady_rms_error_m"] for r in results], float)
    lead = np.where(np.isfinite(lead), lead, np.inf)
    return {"followers_converged": f["converged"], "followers_held_after_60s": float(np.mean(held)),
            "followers_rms_median_m": f["rms_median_m"],
            "followers_rms_p90_m": f["rms_p90_m"], "followers_settle_p99_s": f["settle_p99_s"],
            "leader_rms_median_m": float(np.percentile(lead, 50, method="higher"))}


def mc_summary(results: list[dict], band: float) -> dict:
    """Monte Carlo runs' metrics -> the converged share (every vessel's steady formation RMS
    below `band`), the steady RMS median and p90, the settling time's p90 and p99 (inf: more
    runs than that share never settled, or diverged)."""
    rms = np.array([r["formation"]["steady_rms_error_m"] for r in results], float)
    rms = np.where(np.isfinite(rms), rms, np.inf)             # a diverged run: infinitely far
    st = np.array([r["formation"]["settling_time_s"] if r["formation"]["settling_time_s"] is not None else np.inf
                   for r in results], float)
    ok = np.isfinite(rms) & (rms < band)
    pct = lambda a, q: float(np.percentile(a, q, method="higher"))       # noqa: E731  (inf stays inf)
    return {"converged": float(ok.mean()), "rms_median_m": pct(rms, 50), "rms_p90_m": pct(rms, 90),
            "settle_p90_s": pct(np.where(ok, st, np.inf), 90), "settle_p99_s": pct(np.where(ok, st, np.inf), 99)}


def fmt(v, spec, infinite="never"):
    """A table cell: `v` formatted, or `infinite` for None and inf."""
    return infinite if v is None or v == float("inf") else format(v, spec)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="levers", description=__doc__.split("\n")[0])
    ap.add_argument("--runs", type=int, default=100)
    ap.add_argument("--condition", choices=[c for c in CONDITIONS if c != "ideal"], default="plant_error")
    ap.add_argument("--cases", nargs="+", default=list(CASES), choices=CASES)
    ap.add_argument("--band", type=float, default=None, help="the band [m] of converged and settled (default: the "
                    "scenario's, 0.2)")
    ap.add_argument("--robust", choices=ROBUST_SUFFIXES, default="_robust",
                    help="the robust files: scenarios/<case>_robust.yaml (tuned on the exact state, the default) or "
                         "<case>_robust_rtk.yaml (tuned on RTK sensing) or <case>_robust_mb.yaml (standalone "
                         "receivers on a moving-base RTK)")
    ap.add_argument("--shipped-only", action="store_true", help="only the robust file as shipped and the paper's")
    ap.add_argument("--with", dest="tried", action="append", default=[], metavar="KEY=VALUE",
                    help="one more row: the robust file with controller.KEY set to VALUE (YAML, e.g. "
                         "'observer_bandwidth=[10, 0.047, 10]'), or with a gain NAME for a KEY "
                         "gains.NAME (every vessel's, e.g. gains.eta1=0.3), leader.gains.NAME or "
                         "followers.gains.NAME, tried, not kept; repeatable")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", default="runs/levers")
    args = ap.parse_args(argv)
    if not 1 <= args.runs <= 100_000:
        print(f"error: --runs must be in 1..100000, got {args.runs}", file=sys.stderr)
        return 2
    if args.band is not None and not 0.01 <= args.band <= 100.0:
        print(f"error: --band must be in [0.01, 100] m, got {args.band:g}", file=sys.stderr)
        return 2
    root = Path(__file__).resolve().parents[4] / "scenarios"
    tried = parse_with(args.tried, [root / f"{case}{args.robust}.yaml" for case in args.cases])
    if tried is None:
        return 2
    out = out_folder(caller_path(args.out))
    if out is None:
        return 2
    table, lines = {}, []
    head = ("| case | configuration | settles by [s] | steady RMS [m] | TV(tau_r) / paper's | "
            f"MC converged | MC RMS median [m] | MC RMS p90 [m] | MC settle p90 [s] | MC settle p99 [s] |")
    lines += [head, "|" + "---|" * 10]
    for case in args.cases:
        paper = read_scenario_data(root / f"{case}.yaml")
        robust = read_scenario_data(root / f"{case}{args.robust}.yaml")
        base_tv = score(paper, case, 1, "plant_error", 1)["tau_r_tv"]
        rows = {"robust, as shipped": robust}
        for name, back in ({} if args.shipped_only else levers(robust, paper)).items():
            d = json.loads(json.dumps(robust))
            back(d)
            rows[f"without {name}"] = d
        off = [(k, v) for k, v in ({} if args.shipped_only else TRIED).items()
               if not robust.get("controller", {}).get(k)]                # options the file leaves off
        for key, value in off + tried:
            rows[f"with {lever_name(key, tried=True)} ({key}: {json.dumps(value)}), tried, not kept"] = \
                with_controller(robust, key, value)
        rows["the paper's configuration"] = paper
        for label, data in rows.items():
            r = score(data, f"{case}: {label}", args.runs, args.condition, args.workers, args.band)
            r["tv_over_paper"] = r["tau_r_tv"] / base_tv
            table.setdefault(case, {})[label] = r
            lines.append(f"| {case} | {label} | {fmt(r['settle_max_s'], '.1f')} | {r['rms_max_m']:.4f} | "
                         f"{r['tv_over_paper']:.2f} | {r['mc_converged'] * 100:.1f} % | {fmt(r['mc_rms_median_m'], '.4f', 'diverged')} | "
                         f"{fmt(r['mc_rms_p90_m'], '.4f', 'diverged')} | {fmt(r['mc_settle_p90_s'], '.1f')} | "
                         f"{fmt(r['mc_settle_p99_s'], '.1f')} |")
            print(lines[-1], flush=True)
    if args.condition in STANDALONE:
        split = ["", "| case | configuration | followers converged | followers within the band after 60 s | "
                 "followers RMS median [m] | followers RMS p90 [m] | followers settle p99 [s] | "
                 "leader's path RMS median [m] | one run: leader's path RMS [m] | its GNSS error RMS [m] | "
                 "its estimate error RMS [m] |", "|" + "---|" * 11]
        for case, rows in table.items():
            for label, r in rows.items():
                split.append(f"| {case} | {label} | {r['followers_converged'] * 100:.1f} % | "
                             f"{r['followers_held_after_60s'] * 100:.1f} % | "
                             f"{fmt(r['followers_rms_median_m'], '.4f', 'diverged')} | "
                             f"{fmt(r['followers_rms_p90_m'], '.4f', 'diverged')} | "
                             f"{fmt(r['followers_settle_p99_s'], '.1f')} | "
                             f"{fmt(r['leader_rms_median_m'], '.4f', 'diverged')} | {r['leader_run_rms_m']:.4f} | "
                             f"{r['leader_gnss_rms_m']:.4f} | "
                             f"{r['leader_estimate_rms_m']:.4f} |")
        print("\n".join(split), flush=True)
    finite = lambda v: None if isinstance(v, float) and not np.isfinite(v) else v    # noqa: E731  (JSON: null)
    table = {c: {label: {k: finite(v) for k, v in r.items()} for label, r in rows.items()} for c, rows in table.items()}
    (out / "levers.json").write_text(json.dumps({"runs": args.runs, "condition": args.condition, "band_m": args.band, "robust": args.robust, "table": table},
                                                indent=2) + "\n")
    print("\n".join([f"\n{args.runs} Monte Carlo runs per row, condition {args.condition}; wrote {out}/levers.json"]))
    return 0


if __name__ == "__main__":
    sys.exit(main())
