"""`simulate SCENARIO.yaml [--no-lvtd] [--out DIR] [--html] [--errors-at T ...] [--effort-until T]
[--reference-error]`:
the headless runner's command line.

Writes DIR/metrics.json and DIR/timeseries.csv and prints the summary table; with --html
also DIR/report.html (report.py: metrics, zoomable figures, the scenario, the command); with
--errors-at, each vessel's formation error (the metrics' own: a follower's distance to its
slot on the leader's true pose, the leader's to its reference point) at those times; with
--effort-until, each vessel's total variation of tau_u and tau_r from the start to that time;
with --reference-error, where each follower's steady formation error comes from (reference_table).
Exit codes: 0 done, 2 bad input (scenario file or arguments), 3 the run diverged.
"""
from __future__ import annotations

import argparse
import sys
import time

import numpy as np

from usv_sim.core.plant import DivergenceError
from usv_formation.scenario import ScenarioError, load_scenario

from usv_sim.core.metrics import formation_errors, formation_slots, summary_table, window_samples, write_metrics
from .cli import out_folder
from .core.runner import SERIES, run_headless, write_timeseries_csv


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="simulate", description="Run a formation scenario headless (no ROS).")
    ap.add_argument("scenario", help="scenario YAML file")
    lv = ap.add_mutually_exclusive_group()
    lv.add_argument("--no-lvtd", dest="lvtd", action="store_false", default=None,
                    help="run without the LVTD (v'' by backward difference)")
    lv.add_argument("--lvtd", dest="lvtd", action="store_true", help="force the LVTD on")
    ap.add_argument("--out", default=None, help="output folder (default: runs/<scenario>[_nolvtd]_headless)")
    ap.add_argument("--quiet", action="store_true", help="print only the summary table")
    ap.add_argument("--html", action="store_true", help="also write DIR/report.html (self-contained)")
    ap.add_argument("--errors-at", type=float, nargs="+", metavar="T", default=(),
                    help="also print every vessel's formation error [m] at these times [s]")
    ap.add_argument("--effort-until", type=float, metavar="T", default=None,
                    help="also print every vessel's total variation of tau_u and tau_r from 0 to T [s]")
    ap.add_argument("--reference-error", action="store_true",
                    help="also print each follower's steady error split: the slot it steers to (from the leader's "
                         "state as it has it) against its true slot, and its distance to the slot it steers to")
    args = ap.parse_args(argv)
    try:
        scenario = load_scenario(args.scenario)
    except ScenarioError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    last = (scenario.steps - 1) * scenario.control_period
    outside = [t for t in args.errors_at if not 0.0 <= t <= last]
    if outside:
        print(f"error: --errors-at: {outside[0]:g} s is outside the run of {args.scenario} (0 to {last:g} s)",
              file=sys.stderr)
        return 2
    if args.effort_until is not None and not 0.0 < args.effort_until <= last:
        print(f"error: --effort-until: {args.effort_until:g} s is outside the run of {args.scenario} "
              f"(above 0, up to {last:g} s)", file=sys.stderr)
        return 2
    lvtd = scenario.lvtd if args.lvtd is None else args.lvtd
    out = out_folder(args.out or f"runs/{scenario.name}{'' if lvtd else '_nolvtd'}_headless")
    if out is None:
        return 2
    t0 = time.perf_counter()
    try:
        result = run_headless(scenario, lvtd)
    except DivergenceError as exc:
        print(f"error: {args.scenario}: {exc}", file=sys.stderr)
        return 3
    except ScenarioError as exc:          # a law that cannot run as set up (nmpc.py's real-time check)
        print(f"error: {exc}", file=sys.stderr)
        return 2
    wall = time.perf_counter() - t0
    write_metrics(result.metrics, out / "metrics.json")
    write_timeseries_csv(result, out / "timeseries.csv")
    print(summary_table(result.metrics))
    if args.errors_at:
        print(errors_table(result, args.errors_at))
    if args.effort_until is not None:
        print(effort_table(result, args.effort_until))
    if args.reference_error:
        print(reference_table(result))
    if args.html:
        from pathlib import Path
        from .report import command_line, run_report, traces_of_result
        command = command_line("simulate.sh", argv)
        page = run_report(out / "report.html", f"{scenario.name}: headless run (LVTD {'on' if lvtd else 'off'})",
                          traces_of_result(result), result.metrics, Path(args.scenario).read_text(), command)
        print(f"wrote {page}")
    if not args.quiet:
        print(f"\n{scenario.duration:g} s simulated in {wall:.2f} s wall "
              f"({scenario.duration / wall:.0f}x real time); wrote {out}/metrics.json, {out}/timeseries.csv")
    return 0


def _period(result, t: float) -> int:
    """The index of the control period nearest to time `t` [s] (the last one at most)."""
    return min(int(round(t / result.scenario.control_period)), len(result.t) - 1)


def errors_table(result, times) -> str:
    """A Markdown table: each vessel's formation error [m] at each of `times` (the control
    period nearest to it), as metrics.py's formation_errors measures it."""
    sc = result.scenario
    k = [_period(result, t) for t in times]
    xd = SERIES.index("x_d")
    err = formation_errors(result.series[k, :, :6], np.array(sc.offsets), result.series[k, 0, xd:xd + 2])
    names = [v.name for v in sc.vessels]
    lines = ["| t [s] | " + " | ".join(f"{n} [m]" for n in names) + " |", "|---" * (len(names) + 1) + "|"]
    lines += [f"| {result.t[i]:g} | " + " | ".join(f"{e:.3f}" for e in row) + " |" for i, row in zip(k, err)]
    return "\n".join(lines)


def effort_table(result, until: float) -> str:
    """A Markdown table: each vessel's total variation of its commands, sum |tau(k+1) - tau(k)|
    over the control periods from 0 to `until` (the period nearest to it), as metrics.py's
    tau_r_total_variation sums it over the whole run."""
    sc = result.scenario
    k = _period(result, until)
    cols = [SERIES.index("tau_u"), SERIES.index("tau_r")]
    tv = np.abs(np.diff(result.series[:k + 1, :, cols], axis=0)).sum(axis=0)
    lines = [f"| vessel | TV(tau_u) from 0 to {result.t[k]:g} s [N] | TV(tau_r) [N m] |", "|---|---|---|"]
    lines += [f"| {v.name} | {u:.1f} | {r:.1f} |" for v, (u, r) in zip(sc.vessels, tv)]
    return "\n".join(lines)


def reference_table(result) -> str:
    """A Markdown table over the metrics' steady window: each follower's formation error (to
    its slot by eq. (6) on the leader's true pose) beside its two parts.  The reference: the
    slot the follower steers to (eq. (6) on the leader's state as the follower has it: sensed,
    estimated, filtered, sent over a link), its distance from the true slot, RMS and the
    length of its mean (the part that stays, e.g. the leader's heading bias times L).  The
    tracking: the follower's distance to that reference.  However well it tracks, the first
    stays; the formation error is at most the sum of the two, and at least their difference."""
    sc, m = result.scenario, result.metrics
    win = result.series[-min(len(result.t), window_samples(m["steady_window_s"], m["control_period_s"])):]
    xd = SERIES.index("x_d")
    x, ref = win[:, :, 0:2], win[:, :, xd:xd + 2]                     # true position, the slot it steers to
    slot = np.stack(formation_slots(win[:, :, :6], np.array(sc.offsets)), axis=-1)

    def rms(d):
        return np.sqrt(np.mean((d * d).sum(axis=-1), axis=0))

    off, off_steady = rms(ref - slot), np.hypot(*(ref - slot).mean(axis=0).T)
    form, track = rms(x - slot), rms(x - ref)
    lines = ["| follower | formation RMS [m] | its reference off the true slot: RMS / of it steady [m] | "
             "tracking RMS [m] |", "|---|---|---|---|"]
    lines += [f"| {v.name} | {form[i]:.4f} | {off[i]:.4f} / {off_steady[i]:.4f} | {track[i]:.4f} |"
              for i, v in enumerate(sc.vessels) if v.role == "follower"]
    return f"steady window: the last {m['steady_window_s']:g} s\n" + "\n".join(lines)


if __name__ == "__main__":
    sys.exit(main())
