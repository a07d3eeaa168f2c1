"""`simulate SCENARIO.yaml [--no-lvtd] [--out DIR] [--html]`: the headless runner's command line.

Writes DIR/metrics.json and DIR/timeseries.csv and prints the summary table; with --html
also DIR/report.html (report.py: metrics, zoomable figures, the scenario, the command).
Exit codes: 0 done, 2 bad input (scenario file or arguments), 3 the run diverged.
"""
from __future__ import annotations

import argparse
import sys
import time

from usv_sim.core.plant import DivergenceError
from usv_formation.scenario import ScenarioError, load_scenario

from usv_sim.core.metrics import summary_table, write_metrics
from .cli import out_folder
from .core.runner import run_headless, write_timeseries_csv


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
    args = ap.parse_args(argv)
    try:
        scenario = load_scenario(args.scenario)
    except ScenarioError as exc:
        print(f"error: {exc}", file=sys.stderr)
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


if __name__ == "__main__":
    sys.exit(main())
