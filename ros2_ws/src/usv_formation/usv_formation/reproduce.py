"""`reproduce [--out DIR] [--sweeps]`: both paper cases, with and without LVTD, clean and
with sensor noise, through the headless core; writes DIR/<run>/metrics.json and
DIR/comparison.md (the tables in docs/reproduction.md), and prints it.  `--sweeps`
adds a control-period sweep, a sensor-noise sweep and the large-formation table of
docs/robustness.md (the 20-follower V of scenarios/wide_circle_v20.yaml).
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from pathlib import Path

from usv_formation.scenario import ScenarioError, load_scenario

from usv_sim.core.metrics import write_metrics
from .cli import caller_path, out_folder
from .core.runner import run_headless

CASES = [
    # (scenario file, paper's claim for the LVTD's benefit)
    ("circle_parallel", "settles 5-10 s sooner, ~15 cm less steady error"),
    ("straight_triangle", "settles 50-60 s sooner, ~15 cm less steady error"),
]
PAPER_SETTLING = "10-30 s"


def _settle(m, s):
    """Settling time, or 'never' (None: the error was outside the band at the last sample)."""
    return "never" if s is None else f"{s:.1f}"


def _last(settling_times):
    """The latest of several settling times; None if any never settled."""
    times = list(settling_times)
    return None if any(t is None for t in times) else max(times)


def _row(name, lvtd, m):
    vs = m["vessels"]
    followers = [v for v in vs.values() if v["role"] == "follower"]
    tv = sum(v["tau_r_total_variation"] for v in vs.values())
    return (f"| {name} | {'on' if lvtd else 'off'} | {_settle(m, vs['leader']['formation_settling_time_s'])} | "
            f"{_settle(m, _last(v['formation_settling_time_s'] for v in followers))} | "
            f"{_settle(m, m['formation']['settling_time_s'])} | "
            f"{m['formation']['steady_rms_error_m'] * 100:.1f} | {m['formation']['steady_max_error_m'] * 100:.1f} | "
            f"{tv:.0f} |")


def comparison(results: dict) -> str:
    lines = ["| scenario | LVTD | leader settle [s] | followers settle [s] | formation settle [s] | "
             "formation steady RMS [cm] | formation steady max [cm] | sum TV(tau_r) [N m] |",
             "|---|---|---|---|---|---|---|---|"]
    for (name, lvtd), m in results.items():
        lines.append(_row(name, lvtd, m))
    lines += ["", "LVTD benefit (off minus on), against the paper's claim:", "",
              "| scenario | settling sooner by [s] | steady RMS smaller by [cm] | paper claims |", "|---|---|---|---|"]
    for base, claim in CASES:
        for name in (base, f"{base}_noise", f"{base}_sway_ff"):
            if (name, True) in results:
                on, off = results[name, True]["formation"], results[name, False]["formation"]
                never_on = _settle(results[name, True], on["settling_time_s"]) == "never"
                never_off = _settle(results[name, False], off["settling_time_s"]) == "never"
                sooner = ("n/a (neither settles)" if never_on and never_off else
                          "n/a (only without LVTD it never settles)" if never_off else
                          "n/a (only with LVTD it never settles)" if never_on else
                          f"{off['settling_time_s'] - on['settling_time_s']:.1f}")
                lines.append(f"| {name} | {sooner} | "
                             f"{(off['steady_rms_error_m'] - on['steady_rms_error_m']) * 100:.1f} | "
                             f"{claim if name == base else '(beyond the paper)'} |")
    return "\n".join(lines) + "\n"


NOISE_FULL = {"position": 0.02, "heading": 0.005, "surge": 0.01, "sway": 0.01, "yaw_rate": 0.005}
NOISE_SCALES = (0.1, 0.25, 0.5, 1.0)
PERIODS = (0.01, 0.02, 0.05, 0.1)


def period_sweep(scenarios: dict) -> str:
    """Control period h, with rr = min(30, 0.9 / h) so that the LVTD keeps rr h < 1."""
    lines = ["| control period [s] | LVTD rr [1/s] | " + " | ".join(
        f"{n}: settle [s] / RMS [cm]" for n in scenarios) + " |", "|---" * (2 + len(scenarios)) + "|"]
    for h in PERIODS:
        rr = min(30.0, 0.9 / h)
        cells = []
        for s in scenarios.values():
            v = dataclasses.replace(s, control_period=h, controller={**s.controller, "lvtd_rr": rr})
            m = run_headless(v).metrics
            cells.append(f"{_settle(m, m['formation']['settling_time_s'])} / "
                         f"{m['formation']['steady_rms_error_m'] * 100:.1f}")
        lines.append(f"| {h:g} | {rr:g} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def noise_sweep(scenarios: dict) -> str:
    """Sensor noise scaled from NOISE_FULL; formation steady RMS with and without LVTD."""
    from usv_sim.core.plant import MeasurementNoise
    lines = ["| noise scale | position / heading / velocity std | " + " | ".join(
        f"{n}: RMS [cm] LVTD on / off" for n in scenarios) + " |", "|---" * (2 + len(scenarios)) + "|"]
    for k in NOISE_SCALES:
        noise = MeasurementNoise(**{key: val * k for key, val in NOISE_FULL.items()})
        cells = []
        for s in scenarios.values():
            v = dataclasses.replace(s, noise=noise, seed=1)
            on, off = (run_headless(v, lv).metrics["formation"]["steady_rms_error_m"] for lv in (True, False))
            cells.append(f"{on * 100:.1f} / {off * 100:.1f}")
        lines.append(f"| {k:g} | {noise.position:g} m / {noise.heading:g} rad / {noise.surge:g} m/s | "
                     + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def large_formation_table(folder: Path) -> str:
    """The 20-follower V with case 1's or case 2's follower gains, r_l' fed forward or not."""
    v20 = load_scenario(folder / "wide_circle_v20.yaml")
    case1 = load_scenario(folder / "circle_parallel.yaml").followers[0]

    def variant(gains_of_case1: bool, feedforward: bool, oscillations: bool = True):
        vessels = []
        for v in v20.vessels:
            if v.role == "follower" and gains_of_case1:
                v = dataclasses.replace(v, gains=case1.gains, limits=case1.limits)
            if not oscillations:
                d = v.disturbance
                v = dataclasses.replace(v, disturbance=dataclasses.replace(
                    d, surge=dataclasses.replace(d.surge, terms=()), yaw=dataclasses.replace(d.yaw, terms=())))
            vessels.append(v)
        return dataclasses.replace(v20, vessels=tuple(vessels),
                                   controller={**v20.controller, "leader_yaw_accel_feedforward": feedforward})

    rows = [("case 1's follower gains, r' fed forward", variant(True, True)),
            ("case 1's follower gains, r' not fed forward", variant(True, False)),
            ("case 2's follower gains, r' fed forward", variant(False, True)),
            ("case 2's follower gains, r' not fed forward (the scenario)", variant(False, False)),
            ("case 2's follower gains, r' fed forward, no oscillating surge/yaw disturbance",
             variant(False, True, oscillations=False))]
    def followers(m):
        return [v for v in m["vessels"].values() if v["role"] == "follower"]

    lines = ["| setting | worst follower steady RMS [m] | last follower settled [s] |", "|---|---|---|"]
    for label, sc in rows:
        m = run_headless(sc).metrics
        last = _last(v["formation_settling_time_s"] for v in followers(m))
        lines.append(f"| {label} | {max(v['formation_steady_rms_error_m'] for v in followers(m)):.3f} | {_settle(m, last)} |")
    lines += ["", "| paper case | worst follower steady RMS [cm]: r' fed forward (default) / not |", "|---|---|"]
    for base, _ in CASES:
        sc = load_scenario(folder / f"{base}.yaml")
        cells = []
        for ff in (True, False):
            m = run_headless(dataclasses.replace(sc, controller={**sc.controller,
                                                                 "leader_yaw_accel_feedforward": ff})).metrics
            cells.append(max(v["formation_steady_rms_error_m"] for v in followers(m)))
        lines.append(f"| {base} | {cells[0] * 100:.1f} / {cells[1] * 100:.1f} |")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="reproduce", description=__doc__.split("\n")[0])
    ap.add_argument("--out", default=None, help="output folder (default: runs/reproduction)")
    ap.add_argument("--scenarios", default="scenarios", help="folder with the scenario files")
    ap.add_argument("--sweeps", action="store_true", help="add the control-period and noise sweeps (slow)")
    ap.add_argument("--from-runs", default=None, metavar="DIR",
                    help="no simulation: tabulate DIR/<case>[_nolvtd]/metrics.json (scripts/reproduce_paper.sh)")
    args = ap.parse_args(argv)
    if args.from_runs:
        runs = caller_path(args.from_runs)
        results = {}
        for base, _ in CASES:
            for lvtd in (True, False):
                f = runs / f"{base}{'' if lvtd else '_nolvtd'}" / "metrics.json"
                if not f.is_file():
                    print(f"error: {f}: missing (run scripts/reproduce_paper.sh first)", file=sys.stderr)
                    return 2
                results[base, lvtd] = json.loads(f.read_text())
        table = comparison(results)
        (runs / "comparison.md").write_text(table)
        print(table)
        return 0
    out = out_folder(args.out or Path("runs/reproduction").resolve())
    if out is None:
        return 2
    results = {}
    for base, _ in CASES:
        for name in (base, f"{base}_noise", f"{base}_sway_ff"):
            try:
                scenario = load_scenario(Path(args.scenarios) / f"{name}.yaml")
            except ScenarioError as exc:
                print(f"error: {exc}", file=sys.stderr)
                return 2
            for lvtd in (True, False):
                result = run_headless(scenario, lvtd)
                run_dir = out / f"{name}{'' if lvtd else '_nolvtd'}"
                run_dir.mkdir(parents=True, exist_ok=True)
                write_metrics(result.metrics, run_dir / "metrics.json")
                results[name, lvtd] = result.metrics
                print(f"  {name:<26} lvtd={'on ' if lvtd else 'off'} formation settle "
                      f"{_settle(result.metrics, result.metrics['formation']['settling_time_s']):>6} s, steady RMS "
                      f"{result.metrics['formation']['steady_rms_error_m']:.4f} m", file=sys.stderr)
    table = comparison(results)
    if args.sweeps:
        bases = {b: load_scenario(Path(args.scenarios) / f"{b}.yaml") for b, _ in CASES}
        print("  sweeps ...", file=sys.stderr)
        table += "\nControl period sweep (LVTD on):\n\n" + period_sweep(bases)
        table += "\nSensor noise sweep (seed 1; scale 1 = " + ", ".join(
            f"{k} {v:g}" for k, v in NOISE_FULL.items()) + "):\n\n" + noise_sweep(bases)
        table += ("\nThe 20-follower V of wide_circle_v20.yaml (docs/robustness.md):\n\n"
                  + large_formation_table(Path(args.scenarios)))
    (out / "comparison.md").write_text(table)
    print(table)
    return 0


if __name__ == "__main__":
    sys.exit(main())
