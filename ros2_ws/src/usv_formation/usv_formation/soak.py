"""`soak [--sim-seconds S] [--out DIR]`: a long lock-step run, its memory and its bag.

Runs scripts/run_scenario.sh on case 1 stretched to S seconds of simulated time
(recorded), samples the resident memory (RSS) of every node process every 10 s,
then streams the bag once to check that it is complete, that every per-step
topic has one message per step and that log times never go backwards.  Prints
per process the RSS at the first sample after start-up, at the end, and the
growth per simulated hour.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

from mcap.reader import make_reader


def rss_kb(pid: int) -> int | None:
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    except OSError:
        return None
    return None


def node_pids(scenario: Path) -> dict[str, int]:
    out = subprocess.run(["pgrep", "-af", f"scenario:={scenario}"], capture_output=True, text=True).stdout
    pids = {}
    for line in out.splitlines():
        pid, cmd = line.split(" ", 1)
        if "--ros-args" not in cmd:
            continue
        name = cmd.split()[1].rsplit("/", 1)[-1]
        if "__ns:=/" in cmd:
            name = cmd.split("__ns:=/")[1].split()[0]
        pids[name] = int(pid)
    return pids


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="soak", description=__doc__.split("\n")[0])
    ap.add_argument("--sim-seconds", type=float, default=7200.0)
    ap.add_argument("--out", default="runs/soak")
    ap.add_argument("--repo", default=".")
    args = ap.parse_args(argv)
    repo, out = Path(args.repo).resolve(), Path(args.out).resolve()
    out.mkdir(parents=True, exist_ok=True)
    scen = out / "soak.yaml"
    scen.write_text(f"base: {repo / 'scenarios' / 'circle_parallel.yaml'}\nname: soak\nduration: {args.sim_seconds}\n")
    run = subprocess.Popen([str(repo / "scripts" / "run_scenario.sh"), str(scen), "--out", str(out / "run")],
                           stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    samples: dict[str, list[tuple[float, int]]] = {}
    t0 = time.monotonic()
    with open(out / "rss.csv", "w") as csv:        # written as it goes: survives a failed run
        csv.write("wall_s,process,rss_kb\n")
        while run.poll() is None:
            time.sleep(10)
            for name, pid in node_pids(scen).items():
                kb = rss_kb(pid)
                if kb:
                    samples.setdefault(name, []).append((time.monotonic() - t0, kb))
                    csv.write(f"{time.monotonic() - t0:.1f},{name},{kb}\n")
            csv.flush()
    log = run.stdout.read()
    if run.returncode != 0:
        print(log[-3000:])
        print(f"error: the run failed ({run.returncode})", file=sys.stderr)
        return 1
    info = json.loads((out / "run" / "run_info.json").read_text())
    steps = info["steps"]
    bag = out / "run" / "soak.mcap"
    counts: dict[str, int] = {}
    last: dict[str, int] = {}
    backwards = 0
    with open(bag, "rb") as f:
        reader = make_reader(f)
        for _, channel, message in reader.iter_messages(log_time_order=False):
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
            if message.log_time < last.get(channel.topic, -1):
                backwards += 1
            last[channel.topic] = message.log_time
    per_step = {t: c for t, c in counts.items() if t.endswith(("/odom", "/ground_truth", "/cmd_wrench", "/desired_pose",
                                                                "/applied_wrench", "/formation_state"))}
    short = {t: c for t, c in per_step.items() if c != steps}
    report = {"sim_seconds": info["sim_time_s"], "wall_seconds": info["wall_time_s"],
              "real_time_factor": info["real_time_factor"], "steps": steps,
              "bag_bytes": bag.stat().st_size, "bag_messages": sum(counts.values()),
              "per_step_topics_complete": not short, "topics_short": short,
              "log_time_went_backwards": backwards, "rss_kb": {}}
    hours = info["sim_time_s"] / 3600.0
    print(f"{info['sim_time_s']:g} s simulated in {info['wall_time_s']:.0f} s wall "
          f"({info['real_time_factor']:.1f}x); bag {bag.stat().st_size / 1e6:.0f} MB, {sum(counts.values())} messages; "
          f"per-step topics complete: {not short}; log time backwards: {backwards}")
    print(f"{'process':<12}{'RSS start [MB]':>16}{'RSS end [MB]':>14}{'growth [MB per sim hour]':>26}")
    for name, s in sorted(samples.items()):
        first = s[min(2, len(s) - 1)][1]    # after start-up (20 s)
        end = s[-1][1]
        growth = (end - first) / 1024 / max(hours, 1e-9)
        report["rss_kb"][name] = {"start": first, "end": end, "samples": len(s)}
        print(f"{name:<12}{first / 1024:>16.1f}{end / 1024:>14.1f}{growth:>26.2f}")
    (out / "soak.json").write_text(json.dumps(report, indent=2) + "\n")
    return 0 if not short and backwards == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
