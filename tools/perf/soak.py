"""`soak [--sim-seconds S] [--split-bag S] [--out DIR]`: a long lock-step run, its memory and its bag.

Runs scripts/run_scenario.sh on case 1 stretched to S seconds of simulated time
(recorded; the bag split every --split-bag sim seconds, default 900, 0 for one
file), samples the resident memory (RSS) of every node process every second for
the first minute and every 10 s after (a short run on a fast host ends within 10 s),
then streams the bag once, piece after piece, to check that every piece is
complete, that every per-step topic has one message per step in all and that log
times never go backwards, within or across pieces.  Prints
per process the RSS 20 s after start-up (or at its last sample, if sooner), at the end of a warm-up (the first tenth
of the run, at most 10 min of wall time), at the end, and the growth per simulated
hour after the warm-up (lock-step runs at a steady rate, so wall time maps to
simulated time through the run's real-time factor).
"""
from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
import tracemalloc
from pathlib import Path

from mcap.reader import make_reader

from usv_formation.bag.reader import bag_pieces
from usv_formation.cli import out_folder


def rss_kb(pid: int) -> int | None:
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    except OSError:
        return None
    return None


def chunk_index_memory(bag: Path) -> tuple[int, int]:
    """(chunks, bytes of Python memory their ChunkIndex records take), as mcap's Writer holds them."""
    tracemalloc.start()
    with open(bag, "rb") as f:
        summary = make_reader(f).get_summary()
    held = tracemalloc.get_traced_memory()[0]
    tracemalloc.stop()
    return len(summary.chunk_indexes), held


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
    ap.add_argument("--split-bag", type=float, default=900.0,
                    help="split the bag every this many sim seconds (0: one file)")
    ap.add_argument("--out", default=None, help="output folder (default: runs/soak in the repository)")
    ap.add_argument("--repo", default=".")
    args = ap.parse_args(argv)
    repo = Path(args.repo).resolve()
    out = out_folder(args.out or repo / "runs" / "soak")
    if out is None:
        return 2
    scen = out / "soak.yaml"
    scen.write_text(f"base: {repo / 'scenarios' / 'circle_parallel.yaml'}\nname: soak\nduration: {args.sim_seconds}\n")
    # the run's output goes to a file: a pipe nobody reads fills up in an hour and stalls the run
    run_log = open(out / "run.log", "w")
    run = subprocess.Popen([str(repo / "scripts" / "run_scenario.sh"), str(scen), "--out", str(out / "run"),
                            "--split-bag", f"{args.split_bag:g}"],
                           stdout=run_log, stderr=subprocess.STDOUT, text=True)
    samples: dict[str, list[tuple[float, int]]] = {}
    t0 = time.monotonic()
    with open(out / "rss.csv", "w") as csv:        # written as it goes: survives a failed run
        csv.write("wall_s,process,rss_kb\n")
        while run.poll() is None:
            time.sleep(1.0 if time.monotonic() - t0 < 60.0 else 10.0)
            for name, pid in node_pids(scen).items():
                kb = rss_kb(pid)
                if kb:
                    samples.setdefault(name, []).append((time.monotonic() - t0, kb))
                    csv.write(f"{time.monotonic() - t0:.1f},{name},{kb}\n")
            csv.flush()
    run_log.close()
    if run.returncode != 0:
        print((out / "run.log").read_text()[-3000:])
        print(f"error: the run failed ({run.returncode})", file=sys.stderr)
        return 1
    info = json.loads((out / "run" / "run_info.json").read_text())
    steps = info["steps"]
    pieces = bag_pieces(out / "run" / "soak.mcap")
    counts: dict[str, int] = {}
    last: dict[str, int] = {}
    backwards = 0
    unfinished = []
    index_bytes = []                       # per piece: what its writer held as chunk index
    chunks = 0
    files = []                             # per piece: name, first and last log time [s], messages
    for piece in pieces:
        first, last_t, n_msgs = None, None, 0
        with open(piece, "rb") as f:
            reader = make_reader(f)
            for _, channel, message in reader.iter_messages(log_time_order=False):
                first = message.log_time if first is None else min(first, message.log_time)
                last_t = message.log_time if last_t is None else max(last_t, message.log_time)
                n_msgs += 1
                counts[channel.topic] = counts.get(channel.topic, 0) + 1
                if message.log_time < last.get(channel.topic, -1):
                    backwards += 1
                last[channel.topic] = message.log_time
        files.append({"file": piece.name, "first_log_time_s": None if first is None else first / 1e9,
                      "last_log_time_s": None if last_t is None else last_t / 1e9, "messages": n_msgs})
        try:
            n, held = chunk_index_memory(piece)
        except Exception as exc:            # no summary: the piece was not finalized
            unfinished.append(f"{piece.name}: {type(exc).__name__}: {exc}")
            continue
        chunks += n
        index_bytes.append(held)
    per_step = {t: c for t, c in counts.items() if t.endswith(("/odom", "/truth", "/cmd_wrench", "/desired_pose",
                                                                "/formation_state"))}
    short = {t: c for t, c in per_step.items() if c != steps}
    size = sum(p.stat().st_size for p in pieces)
    ok = bool(pieces) and not short and backwards == 0 and not unfinished
    report = {"sim_seconds": info["sim_time_s"], "wall_seconds": info["wall_time_s"],
              "real_time_factor": info["real_time_factor"], "steps": steps, "split_bag_s": args.split_bag,
              "bag_files": len(pieces), "bag_files_unfinished": unfinished, "bag_file_spans": files,
              "bag_bytes": size, "bag_messages": sum(counts.values()),
              "per_step_topics_complete": not short, "topics_short": short,
              "log_time_went_backwards": backwards, "rss_kb": {}}
    print(f"{info['sim_time_s']:g} s simulated in {info['wall_time_s']:.0f} s wall "
          f"({info['real_time_factor']:.1f}x); bag {size / 1e6:.0f} MB in {len(pieces)} file(s), "
          f"{sum(counts.values())} messages; per-step topics complete: {not short}; "
          f"log time backwards: {backwards}; files without a summary: {len(unfinished)}")
    report["bag_chunks"] = chunks
    report["chunk_index_mb_largest_file"] = round(max(index_bytes, default=0) / 2**20, 2)
    report["chunk_index_mb_all_files"] = round(sum(index_bytes) / 2**20, 2)
    print(f"bag chunks: {chunks}; their index in memory (what an MCAP writer keeps until it writes a file's "
          f"summary): {max(index_bytes, default=0) / 2**20:.1f} MB for the largest file, "
          f"{sum(index_bytes) / 2**20:.1f} MB for all, {sum(index_bytes) / max(chunks, 1):.0f} bytes per chunk")
    print(f"{'process':<12}{'RSS 20 s [MB]':>15}{'after warm-up':>15}{'end [MB]':>10}"
          f"{'growth after warm-up [MB per sim hour]':>40}")
    for name, s in sorted(samples.items()):
        first = next((x for x in s if x[0] >= 20.0), s[-1])     # 20 s after start-up
        warm_wall = min(s[-1][0] / 10.0, 600.0)
        warm = next(x for x in s if x[0] >= warm_wall)
        end = s[-1]
        sim_hours_after = (end[0] - warm[0]) * info["real_time_factor"] / 3600.0
        growth = (end[1] - warm[1]) / 1024 / max(sim_hours_after, 1e-9)
        report["rss_kb"][name] = {"start": first[1], "after_warm_up": warm[1], "warm_up_wall_s": round(warm[0], 1),
                                  "end": end[1], "samples": len(s),
                                  "growth_mb_per_sim_hour_after_warm_up": round(growth, 3)}
        print(f"{name:<12}{first[1] / 1024:>15.1f}{warm[1] / 1024:>15.1f}{end[1] / 1024:>10.1f}{growth:>40.2f}")
    (out / "soak.json").write_text(json.dumps(report, indent=2) + "\n")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
