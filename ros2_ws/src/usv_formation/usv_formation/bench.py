"""`bench [--quick] [--json FILE]`: speed of every runner, measured in this one run.

Prints real-time factors (simulated seconds per wall second) as a table:
  headless_rtf                 the pure core, both paper cases (3 USVs, 100 Hz)
  lockstep_inprocess_rtf       the ROS graph, all nodes in one process (EventsExecutor)
  lockstep_multiprocess_rtf    the ROS graph, one process per node (scripts/run_scenario.sh)
Headline keys are the slower of the two paper cases; per-case keys follow.
Numbers vary with the machine and its load: compare ratios from one run.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from usv_sim.core.scenario import load_scenario

from .core.runner import run_headless
from .inprocess import run_graph

CASES = ("circle_parallel", "straight_triangle")


def _short(repo: Path, case: str, duration: float, tmp: Path) -> Path:
    p = tmp / f"{case}_{duration:g}.yaml"
    p.write_text(f"base: {repo / 'scenarios' / (case + '.yaml')}\nduration: {duration}\n")
    return p


def headless_rtf(scenario_path: Path) -> float:
    s = load_scenario(scenario_path)
    t0 = time.perf_counter()
    run_headless(s)
    return s.duration / (time.perf_counter() - t0)


def inprocess_rtf(scenario_path: Path, tmp: Path, domain: int, executor="events") -> float:
    out = tmp / f"inproc_{scenario_path.stem}_{executor}"
    out.mkdir(exist_ok=True)
    code = run_graph(scenario_path, domain, out / "metrics.json", executor=executor)
    if code != 0:
        raise RuntimeError(f"in-process run of {scenario_path} failed with {code}")
    return json.loads((out / "run_info.json").read_text())["real_time_factor"]


def multiprocess_rtf(repo: Path, scenario_path: Path, tmp: Path, executor="events") -> float:
    out = tmp / f"mp_{scenario_path.stem}_{executor}"
    r = subprocess.run([str(repo / "scripts" / "run_scenario.sh"), str(scenario_path), "--out", str(out),
                        "--executor", executor], capture_output=True, text=True, timeout=3600)
    if r.returncode != 0:
        raise RuntimeError(f"run_scenario.sh {scenario_path} failed ({r.returncode}):\n{r.stderr[-2000:]}")
    return json.loads((out / "run_info.json").read_text())["real_time_factor"]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="bench", description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="shorter runs (20 s of sim time instead of 60 s)")
    ap.add_argument("--json", default=None, help="also write the results to this JSON file")
    ap.add_argument("--repo", default=".", help="repository root")
    args = ap.parse_args(argv)
    repo = Path(args.repo).resolve()
    duration = 20.0 if args.quick else 60.0
    domain = int(os.environ.get("ROS_DOMAIN_ID", "0"))
    res: dict[str, float] = {}
    with tempfile.TemporaryDirectory(prefix="usv_bench_") as d:
        tmp = Path(d)
        for case in CASES:
            short = _short(repo, case, duration, tmp)
            print(f"  {case}: headless ...", file=sys.stderr, flush=True)
            res[f"headless_rtf_{case}"] = headless_rtf(short)
            for ex in ("events", "single"):
                print(f"  {case}: in-process ({ex}) ...", file=sys.stderr, flush=True)
                res[f"lockstep_inprocess_{ex}_rtf_{case}"] = inprocess_rtf(short, tmp, domain, ex)
                print(f"  {case}: multi-process ({ex}) ...", file=sys.stderr, flush=True)
                res[f"lockstep_multiprocess_{ex}_rtf_{case}"] = multiprocess_rtf(repo, short, tmp, ex)
    res["headless_rtf"] = min(res[f"headless_rtf_{c}"] for c in CASES)
    res["lockstep_inprocess_rtf"] = min(res[f"lockstep_inprocess_events_rtf_{c}"] for c in CASES)
    res["lockstep_multiprocess_rtf"] = min(res[f"lockstep_multiprocess_events_rtf_{c}"] for c in CASES)
    print(f"\nreal-time factors ({duration:g} s of simulated time per run, 100 Hz control, 3 USVs, "
          f"{os.cpu_count()} cores)")
    print(f"{'runner':<46}{'circle_parallel':>17}{'straight_triangle':>19}")
    rows = [("headless core", "headless_rtf_{}"),
            ("ROS lock-step, in-process, EventsExecutor", "lockstep_inprocess_events_rtf_{}"),
            ("ROS lock-step, in-process, SingleThreaded", "lockstep_inprocess_single_rtf_{}"),
            ("ROS lock-step, multi-process, EventsExecutor", "lockstep_multiprocess_events_rtf_{}"),
            ("ROS lock-step, multi-process, SingleThreaded", "lockstep_multiprocess_single_rtf_{}")]
    for label, key in rows:
        print(f"{label:<46}" + "".join(f"{res[key.format(c)]:>16.1f}x" + (" " if i == 0 else "")
                                       for i, c in enumerate(CASES)))
    print(f"\nheadline: headless_rtf {res['headless_rtf']:.1f}, lockstep_inprocess_rtf "
          f"{res['lockstep_inprocess_rtf']:.1f}, lockstep_multiprocess_rtf {res['lockstep_multiprocess_rtf']:.1f}")
    if args.json:
        Path(args.json).write_text(json.dumps(res, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
