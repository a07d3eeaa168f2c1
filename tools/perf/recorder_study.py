"""`recorder_study [--rounds N] [--duration S] [--low-latency] [--rt-priority N] [--json FILE]`:
what recording costs, by the set of topics recorded. `recorder_study --report FILE`
prints the report of a JSON file written before, without running anything.

Runs case 2 (cut to S sim seconds) through scripts/run_scenario.sh, one process per
node, in each of the ways of SETS, ROUNDS times, interleaved (the order turns by one
each round, so that each way takes each place in a round in turn):
  none         not recorded (--no-record)
  all          every topic (the default)
  lockstep     every topic but the diagnostics that only the recorder reads
               (bag.topics.DIAGNOSTICS: the simulator's truth, control_terms,
               leader_pose), which their publishers then do not send
  diagnostics  those diagnostics alone
Prints each way's median real-time factor and its overhead against `none`'s median,
100 (none - way) / none, and per step the machine's context switches (/proc/stat
`ctxt`) and rescheduling interrupts (/proc/interrupts `RES`: one CPU waking another),
whole runs start-up included, so compare them between ways, not with a step's
messages. From the medians it also works out the wall time a recorded message adds to
a step on average, (1/RTF_way - 1/RTF_none) * control period / messages per step, and
the wall time per step that a 10 % recording overhead allows. (An average: the
cost of a message need not add up linearly, see docs/performance.md.) Single runs scatter by
±15-30 % (docs/performance.md): read the medians, and run more rounds for smaller
differences.
"""
from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path

from usv_formation.bag.topics import DIAGNOSTICS, selected_topics
from tools.perf.bench import Attempts, short_scenario, median, multiprocess_rtf
from usv_formation.cli import caller_path, writable_file
from usv_formation.scenario import load_scenario

# way -> --record-topics (None: not recorded, "": every topic)
SETS = {"none": None, "all": "", "lockstep": f"(?!(?:{DIAGNOSTICS})$).*", "diagnostics": DIAGNOSTICS}
CASE = "straight_triangle"
TARGET_PCT = 10.0      # the target bound on recorder_overhead_pct


def kernel_counters() -> dict[str, int]:
    """The machine's context switches and rescheduling interrupts so far ({} off Linux)."""
    out = {}
    try:
        with open("/proc/stat") as f:
            out.update({"ctxt": int(line.split()[1]) for line in f if line.startswith("ctxt ")})
        with open("/proc/interrupts") as f:
            for line in f:
                parts = line.split()
                if parts and parts[0] == "RES:":
                    out["res"] = sum(int(x) for x in parts[1:] if x.isdigit())
    except OSError:
        pass
    return out


def per_step_counts(s) -> dict[str, int]:
    """How many messages a step of scenario `s` brings the recorder, for each way."""
    return {way: 0 if regex is None else len(selected_topics(s, regex)[1]) for way, regex in SETS.items()}


def message_costs(median_rtf: dict, messages: dict, control_period: float) -> dict:
    """What a recorded message costs on average, from the median real-time factors of the ways.

    A step of the unrecorded graph takes control_period / RTF_none of wall time; recording
    `messages[w]` messages per step makes it control_period / RTF_w. Overhead <= TARGET_PCT
    means RTF_w >= (1 - TARGET_PCT/100) RTF_none, so it allows a step
    control_period / RTF_none * (1 / (1 - TARGET_PCT/100) - 1) more wall time."""
    base = median_rtf.get("none")
    if not base:
        return {}
    step = control_period / base
    budget = step * (1.0 / (1.0 - TARGET_PCT / 100.0) - 1.0)
    per_msg = {w: (control_period / median_rtf[w] - step) / n for w, n in messages.items()
               if n and median_rtf.get(w)}
    return {"unrecorded_step_us": 1e6 * step, "budget_us_per_step": 1e6 * budget,
            "added_us_per_message": {w: 1e6 * c for w, c in per_msg.items()}}


def study(repo: Path, rounds: int, duration: float, tmp: Path, attempts: Attempts, **how) -> dict:
    short = short_scenario(repo, CASE, duration, tmp)
    ways = list(SETS)
    runs: dict[str, list] = {w: [] for w in ways}
    counters: dict[str, list] = {w: [] for w in ways}     # per run: {"ctxt": per step, "res": per step}
    scenario = load_scenario(short)
    steps = round(duration / scenario.control_period)
    for r in range(rounds):
        for w in ways[r % len(ways):] + ways[:r % len(ways)]:
            print(f"  round {r + 1}/{rounds}: {w} ...", file=sys.stderr, flush=True)
            regex = SETS[w]
            before, failed = kernel_counters(), len(attempts.failures)
            runs[w].append(attempts(f"{w}_{r}", multiprocess_rtf, repo, short, tmp, record=regex is not None,
                                    record_topics=regex or "", tag=f"_{w}{r}", **how))
            after = kernel_counters() if len(attempts.failures) == failed else {}   # one clean attempt only
            counters[w].append({k: (after[k] - before[k]) / steps for k in before if k in after})
    med = {w: median(v) for w, v in runs.items()}
    base = med["none"]
    per_step = {w: {k: median([c.get(k) for c in cs]) for k in ("ctxt", "res")} for w, cs in counters.items()}
    messages = per_step_counts(scenario)
    return {"case": CASE, "duration_s": duration, "rounds": rounds, "how": how,
            "control_period_s": scenario.control_period,
            "per_step_messages": messages, "runs": runs, "median_rtf": med,
            "message_costs": message_costs(med, messages, scenario.control_period),
            "kernel_per_step": per_step, "kernel_per_step_runs": counters,
            "overhead_pct": {w: None if base is None or med[w] is None else 100.0 * (base - med[w]) / base
                             for w in ways if w != "none"},
            "failed_attempts": attempts.failures, "failed_keys": attempts.lost}


def report(res: dict) -> str:
    lines = [f"recording by topic set: {res['case']}, {res['duration_s']:g} s per run, {res['rounds']} rounds"
             + (f", {res['how']}" if res["how"] else ""),
             f"{'way':<13}{'messages per step':>18}{'median RTF':>12}{'overhead':>10}{'us/message':>12}"
             f"{'ctxt/step':>11}{'RES/step':>10}   runs"]
    fmt = lambda x, spec: "n/a" if x is None else f"{x:{spec}}"  # noqa: E731
    costs = res.get("message_costs", {})
    for w in SETS:
        m, o = res["median_rtf"][w], res["overhead_pct"].get(w)
        k = res.get("kernel_per_step", {}).get(w, {})           # an older file has no counters
        us = costs.get("added_us_per_message", {}).get(w)
        runs = ", ".join("failed" if x is None else f"{x:.2f}" for x in res["runs"][w])
        lines.append(f"{w:<13}{res['per_step_messages'][w]:>18}{'failed' if m is None else f'{m:.2f}x':>12}"
                     f"{'' if w == 'none' else ('failed' if o is None else f'{o:.0f} %'):>10}"
                     f"{'' if w == 'none' else fmt(us, '.1f'):>12}"
                     f"{fmt(k.get('ctxt'), '.1f'):>11}{fmt(k.get('res'), '.2f'):>10}   {runs}")
    if costs:
        n_all = res["per_step_messages"]["all"]
        lines.append(f"a step unrecorded: {costs['unrecorded_step_us']:.0f} us of wall time; {TARGET_PCT:g} % overhead "
                     f"allows {costs['budget_us_per_step']:.0f} us more per step, "
                     f"{costs['budget_us_per_step'] / n_all:.1f} us per message for the {n_all} of 'all'")
    if res["failed_keys"]:
        lines.append(f"failed every attempt, no value: {', '.join(res['failed_keys'])}")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="recorder_study", description=__doc__.split("\n")[0])
    ap.add_argument("--rounds", type=int, default=5, help="runs of each way (default 5)")
    ap.add_argument("--duration", type=float, default=40.0, help="sim seconds per run (default 40)")
    ap.add_argument("--low-latency", action="store_true", help="run_scenario.sh --low-latency (root)")
    ap.add_argument("--rt-priority", type=int, default=0, help="run_scenario.sh --rt-priority N (root)")
    ap.add_argument("--json", default=None, help="also write the results to this JSON file")
    ap.add_argument("--report", default=None, metavar="FILE",
                    help="print the report of a JSON file written before (runs nothing)")
    ap.add_argument("--repo", default=".", help="repository root")
    args = ap.parse_args(argv)
    if args.report:
        return print_saved(caller_path(args.report), Path(args.repo).resolve())
    json_path = writable_file(args.json) if args.json else None
    if args.json and json_path is None:
        return 2
    if args.rounds < 1:
        ap.error(f"--rounds must be >= 1, got {args.rounds}")
    if not 0 < args.duration <= 3600:
        ap.error(f"--duration must be in (0, 3600] sim seconds, got {args.duration:g}")
    if not 0 <= args.rt_priority <= 99:
        ap.error(f"--rt-priority must be in 1..99 (0: off), got {args.rt_priority}")
    how = {k: v for k, v in (("low_latency", args.low_latency), ("rt_priority", args.rt_priority)) if v}
    with tempfile.TemporaryDirectory(prefix="usv_recorder_study_") as d:
        res = study(Path(args.repo).resolve(), args.rounds, args.duration, Path(d), Attempts(), **how)
    print(report(res))
    if json_path:
        json_path.write_text(json.dumps(res, indent=2) + "\n")
    return 1 if res["failed_keys"] else 0


def print_saved(path: Path, repo: Path) -> int:
    """Print the report of a saved study; the message costs are worked out anew (a file
    from before they were saved lacks them) with the case's control period."""
    try:
        res = json.loads(path.read_text())
        if not isinstance(res, dict):
            raise ValueError("not a JSON object")
        period = res.get("control_period_s") or load_scenario(repo / "scenarios" / f"{res['case']}.yaml").control_period
        res["message_costs"] = message_costs(res["median_rtf"], res["per_step_messages"], period)
        text = report(res)
    except (OSError, ValueError, KeyError, TypeError, AttributeError) as exc:
        kind = f"no key {exc}" if isinstance(exc, KeyError) else str(exc)
        print(f"error: --report {path}: not a recorder_study JSON file ({kind})", file=sys.stderr)
        return 2
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
