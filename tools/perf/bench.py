"""`bench [--quick] [--json FILE]`: speed of every runner, measured in this one run.

Prints real-time factors (simulated seconds per wall second) as a table:
  headless_rtf                 the pure core, both paper cases (3 USVs, 100 Hz), with its C
                               kernels (headless_python_rtf_*: the Python reference, USV_NATIVE=0);
                               the median of HEADLESS_RUNS runs each
  lockstep_inprocess_rtf       the ROS graph, all nodes in one process (EventsExecutor)
  lockstep_multiprocess_rtf    the ROS graph, one process per node (scripts/run_scenario.sh), recorded
                               (lockstep_multiprocess_unrecorded_events_rtf_*: each case once more,
                               not recorded)
  sensed_*                     with `sensors: rtk` and the EKF in every controller (docs/sensing.md):
                               sensed_headless_rtf_* and sensed_lockstep_multiprocess_rtf_* (recorded),
                               and sensed_rtf_ratio_*, that real-time factor over the paper mode's: the
                               median ratio of SENSED_PAIRS pairs of runs, paper then sensed (each run's
                               value in sensed_pairs_*_runs_*); `--only sensed` measures these alone
  viewer_rtf_ratio_*           the recorded multi-process run with --view and a Foxglove client
                               subscribed to everything, over the same run without: the median ratio
                               of VIEWER_PAIRS pairs (viewer_pairs_*_runs_*); `--only viewer`
  montecarlo_vessel_s_per_s_*  Monte Carlo throughput, simulated vessel-seconds per wall second, in
                               one process and on a local Dask cluster of 2 workers, and
                               tune_trials_per_hour, the tuner's pace (`--only cluster`, cluster_rows)
  law_control_us_*             each control law's wall time per vessel and step (headless, case 1 with
                               the law's shipped gains, one process: one core), and the MPC's solve
                               times, nmpc_solve_ms_median/p99/max, over its period: nmpc_solve_p99_over_period
                               below 1 holds real time (`--only laws`, law_rows)
  lockstep_ceiling_rtf         the same graph's messages with empty callbacks (chain_probe.py):
                               the most any lock-step multi-process run can reach here
                               (lockstep_ceiling_typed_rtf: with message objects, rclpy's default,
                               instead of the serialized messages the nodes send)
  recorder_overhead_pct        real-time factor lost by recording (multi-process, case 2; the
                               median of PAIRS alternating recorded and unrecorded runs)
  followers_N_rtf              N followers abreast on case 2's line, multi-process over shared
                               memory (--transport shm), with the peak resident memory per
                               process (followers_N_rss_mb)
  followers_N_udp_rtf          the same over UDP instead of shared memory (--transport udp), with
                               its memory (followers_N_udp_rss_mb)
  followers_N_grouped_rtf      the same with all followers in one process (--group-followers),
                               with its memory (followers_N_grouped_rss_mb)
  followers_N_fleet_rtf        the same with one fleet node steering every follower (--fleet),
                               with its memory (followers_N_fleet_rss_mb)
  followers_50_fleet_recorded_rtf  50 followers through the fleet node, recorded
  lockstep_multiprocess_fleet_rtf  case 2, not recorded, through a fleet node
  lockstep_fleet_leader_rtf    both paper cases, not recorded, two processes: the simulator and
                               one fleet node that steers the leader too (--fleet-leader)
  *_pinned_rtf                 lockstep_multiprocess_unrecorded and lockstep_fleet_leader with
                               every node on CPU 0 (run_scenario.sh --cpus 0), both cases
  *_lowlat_rtf                 with idle CPUs polling instead of halting (run_scenario.sh
                               --low-latency; needs root, else skipped): lockstep_multiprocess
                               (recorded), lockstep_multiprocess_unrecorded, lockstep_grouped (the
                               followers in one process, not recorded), lockstep_fleet_leader and
                               lockstep_ceiling; recorder_overhead_lowlat_pct as
                               recorder_overhead_pct, with --low-latency
  *_rt_rtf                     the same five with --low-latency and the nodes under SCHED_FIFO
                               (--rt-priority 10; needs root, else skipped), and
                               recorder_overhead_rt_pct
  duration_costs               how cost grows with duration, case 2, for each of DURATIONS: the
                               headless run's wall ms per simulated second, and the multi-process
                               run's real-time factor and whole wall time (start-up included),
                               recorded and not
  montecarlo_1000_runs_s       wall seconds for 1000 Monte Carlo runs of case 2 (all cores)
  bench_wall_s                 wall seconds the whole bench took, set-up of scripts/bench.sh aside
Headline keys are the slower of the two paper cases; per-case keys follow.
Numbers vary with the machine and its load: compare ratios from one run.

A run that fails, is stopped after RUN_TIMEOUT_S, or is degraded (a vessel missed steps:
the simulator went on without a node hung inside Fast DDS, docs/reliability.md), is run
once more (RETRIES); if that fails too, its key is null
(printed "failed") and the bench goes on. Every failed attempt is listed under
`failed_attempts` with its error. Exit 0 if every measurement has a value, else 1.
"""
from __future__ import annotations

import argparse
import contextlib
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from tools.perf import cpu_latency
from usv_sim.core import native
from usv_sim.core.metrics import most_missed
from usv_formation.scenario import load_scenario

from tools.perf import chain_probe
from usv_formation.cli import writable_file
from usv_formation.core.runner import run_headless
from usv_formation.inprocess import run_graph

CASES = ("circle_parallel", "straight_triangle")
PAIRS = 3            # recorded/unrecorded pairs behind recorder_overhead_pct
SENSED_PAIRS = 5     # paper/sensed pairs behind sensed_rtf_ratio_*
VIEWER_PAIRS = 5     # without/with --view pairs behind viewer_rtf_ratio_*
RT_PRIORITY = 10     # SCHED_FIFO priority of the *_rt_rtf runs
# settings that need root, measured where they can be had: key infix -> (multiprocess_rtf
# keywords, the run_scenario.sh flags, what they do)
TIERS = {"lowlat": (dict(low_latency=True), "cpu_dma_latency 0", "idle CPUs polling"),
         "rt": (dict(low_latency=True, rt_priority=RT_PRIORITY), f"cpu_dma_latency 0, USV_RT_PRIORITY={RT_PRIORITY}",
                "idle CPUs polling and the nodes under SCHED_FIFO")}
# the runs of each tier, both cases (not recorded unless said); {} is the tier's infix
TIER_VARIANTS = {"lockstep_multiprocess_{}_rtf": dict(record=True), "lockstep_multiprocess_unrecorded_{}_rtf": {},
                 "lockstep_grouped_{}_rtf": dict(group=True), "lockstep_fleet_leader_{}_rtf": dict(fleet="leader")}
FOLLOWERS = (2, 5, 10, 20, 50)
# how the followers run: (key infix, label, run_scenario.sh flags)
# (followers_N_rtf pins shared memory, which run_scenario.sh's auto transport takes up to 20
# processes, so that the key means the same for every N and in older JSON files)
WAYS = (("", "one process each", {"transport": "shm"}), ("_udp", "one process each, over UDP", {"transport": "udp"}),
        ("_grouped", "in one process", {"group": True}), ("_fleet", "one fleet node", {"fleet": True}))


def short_scenario(repo: Path, case: str, duration: float, tmp: Path, sensed: bool = False) -> Path:
    """A scenario file in `tmp`: the paper case `case` (scenarios/<case>.yaml) cut to `duration` s
    (`sensed`: with RTK sensors and the EKF)."""
    p = tmp / f"{case}_{duration:g}{'_sensed' if sensed else ''}.yaml"
    extra = "sensors: rtk\ncontroller: {estimator: ekf}\n" if sensed else ""
    p.write_text(f"base: {repo / 'scenarios' / (case + '.yaml')}\nduration: {duration}\n{extra}")
    return p


HEADLESS_RUNS = 5     # timed headless runs per case: their median is the result


def headless_rtf(scenario_path: Path, kernels: str = "auto") -> float:
    """Real-time factor of a headless run, the median of HEADLESS_RUNS; kernels 'off' runs
    the Python reference."""
    s = load_scenario(scenario_path)
    with native.forced(kernels):
        # untimed first: a paper case takes about a quarter of a second, and a cold first
        # run (libraries, caches) read 167x in one bench run; one timed run read 143x in
        # another, against 255x for the same case in the run before (docs/performance.md)
        run_headless(s, steps=min(s.steps, 500))
        rtfs = []
        for _ in range(HEADLESS_RUNS):
            t0 = time.perf_counter()
            run_headless(s)
            rtfs.append(s.duration / (time.perf_counter() - t0))
        return median(rtfs)


def median(xs: list[float | None]) -> float | None:
    """The median of the values that are not None (failed runs); None if there are none."""
    xs = sorted(x for x in xs if x is not None)
    if not xs:
        return None
    return xs[len(xs) // 2] if len(xs) % 2 else 0.5 * (xs[len(xs) // 2 - 1] + xs[len(xs) // 2])


def inprocess_rtf(scenario_path: Path, tmp: Path, domain: int, executor="events") -> float:
    out = tmp / f"inproc_{scenario_path.stem}_{executor}"
    out.mkdir(exist_ok=True)
    code = run_graph(scenario_path, domain, out / "metrics.json", executor=executor)
    if code != 0:
        raise RuntimeError(f"in-process run of {scenario_path} failed with {code}")
    return json.loads((out / "run_info.json").read_text())["real_time_factor"]


RUN_TIMEOUT_S = 900.0   # one run_scenario.sh run longer than this is stuck (the slowest takes about 4 minutes)
RETRIES = 1             # a measurement that fails is run this many times more before it counts as failed


class Attempts:
    """Runs one measurement, again if it fails, and keeps every failure.

    A failure is a RuntimeError from a runner: a node that exited early, a degraded run (a
    vessel missed steps), or a run stopped after RUN_TIMEOUT_S. The start-up hang in Fast DDS's shared-memory transport
    (docs/reliability.md) is rare and independent from run to run, so a second attempt
    usually gives the number; a bench of half an hour should not lose all of it to one
    run. A measurement that fails every time is None."""

    def __init__(self):
        self.failures: list[dict] = []      # {"key", "attempt", "error"} for every failed attempt
        self.lost: list[str] = []           # keys with no value

    def __call__(self, key: str, fn, *args, **kwargs):
        for attempt in range(1, RETRIES + 2):
            try:
                return fn(*args, **kwargs)
            except RuntimeError as exc:
                self.failures.append({"key": key, "attempt": attempt, "error": str(exc)[-2000:]})
                again = "running it again" if attempt <= RETRIES else "no value"
                first = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
                print(f"  {key}: attempt {attempt} failed ({first}): {again}", file=sys.stderr, flush=True)
        self.lost.append(key)
        return None


def sigint_default() -> None:
    """In a child before exec: SIGINT back to its default. A bench started in the background
    by a non-interactive shell (`nohup scripts/bench.sh &`) inherits SIGINT ignored, and a
    bash script that starts with SIGINT ignored cannot trap it: run_scenario.sh would then
    not stop on the SIGINT that ends a stuck run, and be killed 30 s later instead."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def multiprocess_rtf(repo: Path, scenario_path: Path, tmp: Path, executor="events", record=True,
                     rss: dict | None = None, tag="", group=False, fleet: bool | str = False,
                     cpus: str = "", low_latency: bool = False, rt_priority: int = 0,
                     timeout_s: float | None = None, record_topics: str = "", transport: str = "",
                     view: bool = False) -> float:
    """Real-time factor of one run_scenario.sh run (fleet: True for --fleet, "leader" for --fleet-leader;
    record_topics: --record-topics; executor, cpus, rt_priority, transport: the launcher's
    USV_* knobs; low_latency: idle CPUs kept polling while the run lasts, cpu_latency.held());
    with `rss`, fills it with the peak RSS [MB] of each
    node process (sampled every 0.5 s from the simulator's start, the last process started);
    `view`: with --view, and a Foxglove client subscribed to every channel from the start."""
    with cpu_latency.held() if low_latency else contextlib.nullcontext():
        return _multiprocess_rtf(repo, scenario_path, tmp, executor, record, rss, tag, group, fleet, cpus,
                                 rt_priority, timeout_s, record_topics, transport, view)


def _multiprocess_rtf(repo, scenario_path, tmp, executor, record, rss, tag, group, fleet, cpus, rt_priority,
                      timeout_s, record_topics, transport, view) -> float:
    from tools.perf.soak import node_pids, rss_kb
    out = tmp / f"mp_{scenario_path.stem}_{executor}{tag}"
    cmd = [str(repo / "scripts" / "run_scenario.sh"), str(scenario_path), "--out", str(out), "--startup-timeout", "300"]
    cmd += [] if record else ["--no-record"]
    cmd += ["--group-followers"] if group else []
    cmd += {False: [], True: ["--fleet"], "leader": ["--fleet-leader"]}[fleet]
    cmd += ["--record-topics", record_topics] if record_topics else []
    cmd += ["--view", "--view-port", "0"] if view else []
    env = dict(os.environ, USV_EXECUTOR=executor)
    env.update({k: str(v) for k, v in (("USV_CPUS", cpus), ("USV_RT_PRIORITY", rt_priority),
                                       ("USV_TRANSPORT", transport)) if v})
    out.mkdir(parents=True, exist_ok=True)
    log = open(out / "run.log", "w")          # a file, not a pipe: nobody reads while it runs
    proc = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, text=True, preexec_fn=sigint_default, env=env)
    samples: dict[str, list[int]] = {}
    limit_s = RUN_TIMEOUT_S if timeout_s is None else timeout_s
    deadline = time.monotonic() + limit_s
    client = None
    while proc.poll() is None:
        if view and client is None:            # connect as soon as the viewer says where
            client = _view_client(out / "run.log")
            if client is None:
                time.sleep(0.05)
                continue
        if time.monotonic() > deadline:       # stuck (docs/reliability.md): stop it as Ctrl-C would
            proc.send_signal(signal.SIGINT)
            try:
                proc.wait(timeout=30)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
            log.close()
            raise RuntimeError(f"run_scenario.sh {scenario_path} still running after {limit_s:g} s: "
                               f"stopped; logs in {out}")
        time.sleep(0.5)
        if rss is not None and (out / "logs" / "simulator.log").exists():
            for name, pid in node_pids(scenario_path).items():
                kb = rss_kb(pid)
                if kb:
                    samples.setdefault(name, []).append(kb)
    log.close()
    if client is not None:
        client.close()
    if proc.returncode == 0 and view and not (client and client.received()):
        raise RuntimeError(f"run_scenario.sh {scenario_path} --view: the bench's Foxglove client received nothing; "
                           f"logs in {out}")
    if proc.returncode != 0:
        err = (out / "run.log").read_text()
        why = [x for x in err.splitlines() if x.startswith("[run] error:")]     # the script's own word, if any
        raise RuntimeError(f"run_scenario.sh {scenario_path} failed ({proc.returncode})"
                           f"{': ' + why[-1][len('[run] error: '):][:300] if why else ''}; logs in {out}:\n{err[-2000:]}")
    if rss is not None:
        rss.update({k: max(v) / 1024 for k, v in samples.items()})
    metrics = out / "metrics.json"
    worst = most_missed(json.loads(metrics.read_text())) if metrics.exists() else []
    if worst:
        # a vessel the simulator stepped without (zero thrust): seen with nodes hung at start-up
        # in Fast DDS (docs/reliability.md); the graph that ran was not the one asked for.
        # run_scenario.sh exits 1 for it in lock-step since; this holds whatever the script does
        raise RuntimeError(f"run_scenario.sh {scenario_path}: degraded, {len(worst)} vessels missed steps ("
                           + ", ".join(f"{k} {n}" for k, n in worst[:5]) + (", ..." if len(worst) > 5 else "")
                           + f"): not a measurement of the whole graph; logs in {out}")
    return json.loads((out / "run_info.json").read_text())["real_time_factor"]


def _view_client(log: Path):
    """A Foxglove client on the viewer whose address the run's log prints, or None before it does."""
    import re
    from tools.perf.foxglove_client import Client
    m = re.search(r"\[view\] Foxglove: open (ws://\S+)", log.read_text())
    return Client(m.group(1)) if m else None


def viewer_rows(attempts: Attempts, repo: Path, case: str, duration: float, tmp: Path) -> dict:
    """viewer_rtf_ratio_<case>: VIEWER_PAIRS pairs of recorded multi-process runs of the paper
    case, without then with --view (and a client subscribed to everything): the median of
    the pairs' ratios."""
    paper = short_scenario(repo, case, duration, tmp)
    print(f"  {case}: {VIEWER_PAIRS} pairs of recorded multi-process runs (without, with --view and a client) ...",
          file=sys.stderr, flush=True)
    runs: dict[str, list] = {"plain": [], "view": []}
    for i in range(VIEWER_PAIRS):
        for label in ("plain", "view"):
            runs[label].append(attempts(f"viewer_pairs_{label}{i}_{case}", multiprocess_rtf, repo, paper, tmp,
                                        tag=f"_vpair_{label}{i}", view=label == "view"))
    ratios = [v / p if v and p else None for p, v in zip(runs["plain"], runs["view"])]
    return {f"viewer_pairs_plain_runs_{case}": runs["plain"], f"viewer_pairs_view_runs_{case}": runs["view"],
            f"viewer_rtf_ratio_{case}": median(ratios)}


CLUSTER_RUNS = 100     # Monte Carlo runs behind montecarlo_vessel_s_per_s_*
TUNE_TRIALS = 4        # trials behind tune_trials_per_hour (TUNE_RUNS runs each)
TUNE_RUNS = 8


def cluster_rows(repo: Path, duration: float, tmp: Path) -> dict:
    """Monte Carlo throughput (simulated vessel-seconds per wall second) of CLUSTER_RUNS runs
    of case 2, in one process and on a local Dask cluster of 2 worker processes that this
    starts, and the tuner's trials per hour (TUNE_TRIALS trials of TUNE_RUNS runs, one process)."""
    from distributed import LocalCluster
    from usv_formation import montecarlo, tune
    case = short_scenario(repo, "straight_triangle", duration, tmp)
    vessel_s = CLUSTER_RUNS * len(load_scenario(case).vessels) * duration
    print(f"  Monte Carlo, {CLUSTER_RUNS} runs of {duration:g} s: one process, then a local cluster of 2 workers; "
          f"the tuner, {TUNE_TRIALS} trials ...", file=sys.stderr, flush=True)

    def timed(*argv) -> float:
        t0 = time.monotonic()
        with contextlib.redirect_stdout(sys.stderr):
            rc = montecarlo.main([str(case), "--runs", str(CLUSTER_RUNS), *argv])
        if rc != 0:
            raise RuntimeError(f"montecarlo {' '.join(argv)} exited {rc}")
        return vessel_s / (time.monotonic() - t0)

    res = {"montecarlo_vessel_s_per_s_one_process": timed("--workers", "1", "--out", str(tmp / "mc1"))}
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None,
                      host="127.0.0.1") as cluster:
        res["montecarlo_vessel_s_per_s_local_cluster"] = timed("--cluster", cluster.scheduler_address,
                                                               "--out", str(tmp / "mc2"))
    t0 = time.monotonic()
    rc = tune.main([str(case), "--trials", str(TUNE_TRIALS), "--runs", str(TUNE_RUNS), "--final-runs", "1",
                    "--out", str(tmp / "tune")])
    wall = time.monotonic() - t0
    res["tune_trials_per_hour"] = 3600.0 * TUNE_TRIALS / wall if rc == 0 else None
    return res


def law_rows(repo: Path, duration: float) -> dict:
    """Each law's controller wall time per vessel and step on case 1 cut to `duration`, and
    the MPC's solve times against its period (one process, so one core)."""
    import dataclasses as dc
    res = {}
    for law in ("dssmc", "pid_los", "backstepping", "nmpc"):
        name = "circle_parallel" if law == "dssmc" else f"circle_parallel_{law}"
        sc = load_scenario(repo / "scenarios" / f"{name}.yaml")
        print(f"  {law}: case 1, {duration:g} s headless ...", file=sys.stderr, flush=True)
        r = run_headless(dc.replace(sc, duration=duration))
        res[f"law_control_us_{law}"] = 1e6 * r.control_wall_s / (len(r.t) * len(sc.vessels))
        if law == "nmpc":
            ms = np.array(r.solve_s) * 1e3
            period = 1e3 * sc.controller["nmpc"]["period"]
            res.update(nmpc_solve_ms_median=float(np.median(ms)), nmpc_solve_ms_p99=float(np.percentile(ms, 99)),
                       nmpc_solve_ms_max=float(ms.max()), nmpc_period_ms=period,
                       nmpc_horizon=sc.controller["nmpc"]["horizon"],
                       nmpc_solve_p99_over_period=float(np.percentile(ms, 99)) / period)
    res["law_control_ratio_nmpc_over_dssmc"] = res["law_control_us_nmpc"] / res["law_control_us_dssmc"]
    return res


def laws_report(res: dict) -> str:
    lines = ["control law     us per vessel and step (case 1, headless, one core)"]
    lines += [f"{law:15s} {res[f'law_control_us_{law}']:.1f}" for law in ("dssmc", "pid_los", "backstepping", "nmpc")]
    lines.append(f"nmpc: horizon {res['nmpc_horizon']} steps of {res['nmpc_period_ms']:g} ms; solve median "
                 f"{res['nmpc_solve_ms_median']:.1f} ms, p99 {res['nmpc_solve_ms_p99']:.1f} ms, max "
                 f"{res['nmpc_solve_ms_max']:.1f} ms; p99 over the period {res['nmpc_solve_p99_over_period']:.2f}; "
                 f"nmpc over dssmc per step {res['law_control_ratio_nmpc_over_dssmc']:.0f}x")
    return "\n".join(lines)


def overhead_pairs(attempts: Attempts, repo: Path, scenario_path: Path, tmp: Path, tag: str = "", **how) -> dict:
    """PAIRS alternating recorded and unrecorded runs: their RTFs, medians (of the runs
    that did not fail) and the overhead [%]."""
    recs, norecs = [], []
    for i in range(PAIRS):
        for runs, record, label in ((recs, True, "rec"), (norecs, False, "norec")):
            runs.append(attempts(f"recorder_overhead{tag and '_' + tag}_{label}{i}", multiprocess_rtf, repo,
                                 scenario_path, tmp, record=record, tag=f"_{tag}{label}{i}", **how))
    rec, norec = median(recs), median(norecs)
    return {"recorded_runs": recs, "unrecorded_runs": norecs, "recorded": rec, "unrecorded": norec,
            "overhead_pct": None if rec is None or norec is None else 100.0 * (norec - rec) / norec}


def sensed_rows(attempts: Attempts, repo: Path, case: str, duration: float, tmp: Path) -> dict:
    """The sensed_* keys of one case: the headless real-time factor with RTK sensors and the
    EKF, and SENSED_PAIRS pairs of recorded multi-process runs, the paper mode then the sensed
    one: the sensed runs' median, and the median of the pairs' ratios (a pair's two runs
    follow each other, so a host that drifts over minutes moves both)."""
    paper, sensed = short_scenario(repo, case, duration, tmp), short_scenario(repo, case, duration, tmp, sensed=True)
    print(f"  {case}: RTK sensors and the EKF, headless, and {SENSED_PAIRS} pairs of recorded multi-process runs "
          "(paper mode, sensed) ...", file=sys.stderr, flush=True)
    res = {f"sensed_headless_rtf_{case}": headless_rtf(sensed, "on")}
    runs: dict[str, list] = {"paper": [], "sensed": []}
    for i in range(SENSED_PAIRS):
        for label, path in (("paper", paper), ("sensed", sensed)):
            runs[label].append(attempts(f"sensed_pairs_{label}{i}_{case}", multiprocess_rtf, repo, path, tmp,
                                        tag=f"_pair_{label}{i}"))
    ratios = [m / p if m and p else None for p, m in zip(runs["paper"], runs["sensed"])]
    res.update({f"sensed_pairs_paper_runs_{case}": runs["paper"], f"sensed_pairs_sensed_runs_{case}": runs["sensed"],
                f"sensed_lockstep_multiprocess_rtf_{case}": median(runs["sensed"]),
                f"sensed_rtf_ratio_{case}": median(ratios)})
    return res


def host_facts() -> dict:
    """What the host was while the bench ran: CPUs, the idle-latency bound in force, scheduling."""
    return {"cpus": os.cpu_count(), "cpu_affinity": sorted(os.sched_getaffinity(0)),
            "cpu_dma_latency_us": cpu_latency.current_us(), "sched_policy": os.sched_getscheduler(0)}


def fifo_unavailable(priority: int) -> str:
    """"" if this process may start children under SCHED_FIFO at `priority`, else why not."""
    try:
        r = subprocess.run(["chrt", "-f", str(priority), "true"], capture_output=True, text=True)
    except FileNotFoundError:
        return "no chrt (util-linux)"
    return "" if r.returncode == 0 else f"SCHED_FIFO refused: {r.stderr.strip()}"


def followers_scenario(repo: Path, n: int, duration: float, tmp: Path) -> Path:
    import yaml
    from usv_formation.generate import generate
    data = generate(repo / "scenarios" / "straight_triangle.yaml", n, "line", 3.0)
    data["duration"] = duration
    p = tmp / f"followers_{n}.yaml"
    p.write_text(yaml.safe_dump(data, sort_keys=False))
    return p


def montecarlo_seconds(repo: Path, runs: int, duration: float, tmp: Path) -> float:
    p = short_scenario(repo, "straight_triangle", duration, tmp)
    r = subprocess.run([str(repo / "scripts" / "montecarlo.sh"), str(p), "--runs", str(runs),
                        "--out", str(tmp / "mc")], capture_output=True, text=True, timeout=7200)
    if r.returncode != 0:
        raise RuntimeError(f"montecarlo failed:\n{r.stderr[-2000:]}")
    return json.loads((tmp / "mc" / "summary.json").read_text())["wall_time_s"]


DURATIONS = (20.0, 60.0, 180.0)     # simulated seconds of the duration runs (--quick: DURATIONS_QUICK)
DURATIONS_QUICK = (5.0, 10.0, 20.0)


def duration_costs(repo: Path, tmp: Path, durations=DURATIONS, attempts: Attempts | None = None) -> dict:
    """How cost grows with a run's duration, case 2: per duration D [s], the headless run's
    wall milliseconds per simulated second (median of HEADLESS_RUNS), and for the
    multi-process run, recorded and not, its real-time factor while stepping and the
    script's whole wall time, start-up and shut-down included (`*_fixed_s`: the whole
    time less the stepping, D over the real-time factor). A run that fails every attempt
    gives None for its three values."""
    attempts = attempts or Attempts()

    def timed(**kw) -> tuple[float, float]:
        t0 = time.monotonic()
        rtf = multiprocess_rtf(repo, **kw)
        return rtf, time.monotonic() - t0

    out = {}
    for d in durations:
        short = short_scenario(repo, "straight_triangle", d, tmp)
        row = {"headless_ms_per_sim_s": 1000.0 / headless_rtf(short, "on")}
        for label, record in (("unrecorded", False), ("recorded", True)):
            got = attempts(f"duration_costs_{d:g}_{label}", timed, scenario_path=short, tmp=tmp, record=record,
                           tag=f"_d{d:g}{label}")
            rtf, wall = got if got else (None, None)
            row[f"{label}_rtf"], row[f"{label}_total_wall_s"] = rtf, wall
            row[f"{label}_fixed_s"] = None if got is None else wall - d / rtf   # start-up and shut-down
        out[f"{d:g}"] = row
    return out


def slowest(res: dict, key: str) -> float | None:
    """The headline: the slower of the two paper cases, None if either failed."""
    vals = [res.get(f"{key}_{c}") for c in CASES]
    return None if None in vals else min(vals)


def measure(repo: Path, duration: float, quick: bool, domain: int, attempts: Attempts) -> dict:
    res: dict = {}
    with tempfile.TemporaryDirectory(prefix="usv_bench_") as d:
        tmp = Path(d)
        for case in CASES:
            short = short_scenario(repo, case, duration, tmp)
            print(f"  {case}: headless ...", file=sys.stderr, flush=True)
            res[f"headless_rtf_{case}"] = headless_rtf(short, "on")
            res[f"headless_python_rtf_{case}"] = headless_rtf(short, "off")
            for ex in ("events", "single"):
                print(f"  {case}: in-process ({ex}) ...", file=sys.stderr, flush=True)
                key = f"lockstep_inprocess_{ex}_rtf_{case}"
                res[key] = attempts(key, inprocess_rtf, short, tmp, domain, ex)
                print(f"  {case}: multi-process ({ex}) ...", file=sys.stderr, flush=True)
                key = f"lockstep_multiprocess_{ex}_rtf_{case}"
                res[key] = attempts(key, multiprocess_rtf, repo, short, tmp, ex)
            key = f"lockstep_multiprocess_unrecorded_events_rtf_{case}"
            print(f"  {case}: multi-process (events), not recorded ...", file=sys.stderr, flush=True)
            res[key] = attempts(key, multiprocess_rtf, repo, short, tmp, record=False, tag="_norec")
            res.update(sensed_rows(attempts, repo, case, duration, tmp))
            res.update(viewer_rows(attempts, repo, case, duration, tmp))
        res.update(cluster_rows(repo, duration, tmp))
        print("  ceiling: the graph's messages with empty callbacks ...", file=sys.stderr, flush=True)
        os.environ["ROS_DOMAIN_ID"] = str(domain)
        why_not = {"lowlat": cpu_latency.unavailable()}          # "" where the tier can run
        why_not["rt"] = why_not["lowlat"] or fifo_unavailable(RT_PRIORITY)
        for tier, (_, flags, _) in TIERS.items():
            if why_not[tier]:
                print(f"  the {flags} variants are skipped: {why_not[tier]}", file=sys.stderr, flush=True)
        probes = [("lockstep_ceiling", False, {}), ("lockstep_ceiling_typed", True, {})]
        probes += [(f"lockstep_ceiling_{tier}", False, how) for tier, (how, _, _) in TIERS.items() if not why_not[tier]]
        res.update({f"lockstep_ceiling_{tier}_{m}": None for tier in TIERS if why_not[tier] for m in ("rtf", "ms_per_step")})
        for key, typed, how in probes:
            with cpu_latency.held() if how.get("low_latency") else contextlib.nullcontext():
                probe = chain_probe.run(followers=2, steps=int(duration / chain_probe.PERIOD_S), typed=typed,
                                        rt_priority=how.get("rt_priority", 0))
            res[f"{key}_rtf"], res[f"{key}_ms_per_step"] = probe["real_time_factor"], probe["ms_per_step"]
        del os.environ["ROS_DOMAIN_ID"]
        print(f"  recorder overhead ({PAIRS} pairs) ...", file=sys.stderr, flush=True)
        short = short_scenario(repo, "straight_triangle", duration, tmp)
        pairs = overhead_pairs(attempts, repo, short, tmp)
        res["lockstep_multiprocess_recorded_rtf"] = pairs["recorded"]
        res["lockstep_multiprocess_unrecorded_rtf"] = pairs["unrecorded"]
        res["lockstep_multiprocess_recorded_runs"] = pairs["recorded_runs"]
        res["lockstep_multiprocess_unrecorded_runs"] = pairs["unrecorded_runs"]
        res["recorder_overhead_pct"] = pairs["overhead_pct"]
        res["lockstep_multiprocess_fleet_rtf"] = attempts("lockstep_multiprocess_fleet_rtf", multiprocess_rtf, repo,
                                                          short, tmp, record=False, tag="_fleet", fleet=True)
        variants = {"lockstep_fleet_leader_rtf": dict(fleet="leader"),           # not recorded unless said
                    "lockstep_multiprocess_unrecorded_pinned_rtf": dict(cpus="0"),
                    "lockstep_fleet_leader_pinned_rtf": dict(fleet="leader", cpus="0")}
        for tier, (how, _, _) in TIERS.items():
            these = {key.format(tier): dict(extra, **how) for key, extra in TIER_VARIANTS.items()}
            if why_not[tier]:
                res.update(dict.fromkeys(these))
            else:
                variants.update(these)
        for case in CASES:
            flags = ["--fleet-leader", "USV_CPUS=0"] + [f for t, (_, f, _) in TIERS.items() if not why_not[t]]
            print(f"  {case}: " + ", ".join(flags) + " ...", file=sys.stderr, flush=True)
            short = short_scenario(repo, case, duration, tmp)
            for key, how in variants.items():
                res[f"{key}_{case}"] = attempts(f"{key}_{case}", multiprocess_rtf, repo, short, tmp, tag=f"_{key}",
                                                **{"record": False, **how})
        for key in variants:
            res[key] = slowest(res, key)
        for tier, (how, flags, _) in TIERS.items():
            res[f"recorder_overhead_{tier}_pct"] = None
            if why_not[tier]:
                continue
            print(f"  recorder overhead with {flags} ({PAIRS} pairs) ...", file=sys.stderr, flush=True)
            pairs = overhead_pairs(attempts, repo, short_scenario(repo, "straight_triangle", duration, tmp), tmp, tag=tier,
                                   **how)
            res[f"lockstep_multiprocess_{tier}_recorded_runs"] = pairs["recorded_runs"]
            res[f"lockstep_multiprocess_{tier}_unrecorded_runs"] = pairs["unrecorded_runs"]
            res[f"recorder_overhead_{tier}_pct"] = pairs["overhead_pct"]
        for n in FOLLOWERS:
            dur = {2: duration, 5: duration, 10: duration / 2, 20: duration / 4, 50: duration / 10}[n]
            scen = followers_scenario(repo, n, dur, tmp)
            for way, label, flags in WAYS:
                print(f"  {n} followers, {label} ({dur:g} s) ...", file=sys.stderr, flush=True)
                rss: dict = {}
                key = f"followers_{n}{way}_rtf"
                res[key] = attempts(key, multiprocess_rtf, repo, scen, tmp, record=False, rss=rss,
                                    tag=f"_f{n}{way}", **flags)
                per_follower = [v for k, v in rss.items() if k.startswith("follower_")]
                res[f"followers_{n}{way}_rss_mb"] = {
                    "simulator": rss.get("simulator"), "leader": rss.get("leader"),
                    "followers": rss.get("followers"), "fleet": rss.get("fleet"),
                    "follower_mean": sum(per_follower) / len(per_follower) if per_follower else None}
        print(f"  50 followers, one fleet node, recorded ({duration / 10:g} s) ...", file=sys.stderr, flush=True)
        res["followers_50_fleet_recorded_rtf"] = attempts(
            "followers_50_fleet_recorded_rtf", multiprocess_rtf, repo, followers_scenario(repo, 50, duration / 10, tmp),
            tmp, record=True, tag="_f50_fleet_rec", fleet=True)
        print("  cost with duration ...", file=sys.stderr, flush=True)
        res["duration_costs"] = duration_costs(repo, tmp, DURATIONS_QUICK if quick else DURATIONS, attempts)
        mc_dur = duration if quick else 200.0
        print(f"  Monte Carlo, 1000 runs of {mc_dur:g} s ...", file=sys.stderr, flush=True)
        res["montecarlo_1000_runs_s"] = attempts("montecarlo_1000_runs_s", montecarlo_seconds, repo, 1000, mc_dur, tmp)
        res["montecarlo_run_duration_s"] = mc_dur
    res["headless_rtf"] = slowest(res, "headless_rtf")
    res["lockstep_inprocess_rtf"] = slowest(res, "lockstep_inprocess_events_rtf")
    res["lockstep_multiprocess_rtf"] = slowest(res, "lockstep_multiprocess_events_rtf")
    res["lockstep_multiprocess_unrecorded_events_rtf"] = slowest(res, "lockstep_multiprocess_unrecorded_events_rtf")
    res["failed_attempts"] = attempts.failures
    res["failed_keys"] = attempts.lost
    return res


def num(v: float | None, spec: str = ".1f", unit: str = "x") -> str:
    """A measured value as text, 'failed' for a measurement that has none."""
    return "failed" if v is None else f"{v:{spec}}{unit}"


SENSED_ROWS = [("headless, RTK sensors and the EKF", "sensed_headless_rtf_{}"),
               (f"multi-process, recorded, RTK and EKF ({SENSED_PAIRS} runs)", "sensed_lockstep_multiprocess_rtf_{}"),
               ("  over the paper mode's (median of the pairs)", "sensed_rtf_ratio_{}")]


def case_row(label: str, key: str, cell) -> str:
    """One table row: label, then `cell(key of each case, spec)` (ratios with two decimals)."""
    spec = ".2f" if "ratio" in key else ".1f"
    return f"{label:<46}{cell(key.format(CASES[0]), spec):>17} {cell(key.format(CASES[1]), spec):>18}"


VIEWER_ROWS = [(f"--view and a client, over without (median of {VIEWER_PAIRS} pairs)", "viewer_rtf_ratio_{}")]


def only_report(res: dict, only: str) -> str:
    """`--only sensed|viewer`: its rows, and each run's real-time factor."""
    rows, a, b = {"sensed": (SENSED_ROWS, "paper", "sensed"), "viewer": (VIEWER_ROWS, "plain", "view")}[only]
    lines = [f"{'':<46}{'circle_parallel':>17}{'straight_triangle':>19}"]
    lines += [case_row(label, key, lambda k, spec: num(res[k], spec)) for label, key in rows]
    for case in CASES:
        lines.append(f"{case}: {a} " + ", ".join(num(v) for v in res[f"{only}_pairs_{a}_runs_{case}"])
                     + f"; {b} " + ", ".join(num(v) for v in res[f"{only}_pairs_{b}_runs_{case}"]))
    if res.get("failed_keys"):
        lines.append(f"failed every attempt, no value: {', '.join(res['failed_keys'])}")
    return "\n".join(lines)


def cluster_report(res: dict) -> str:
    """The Monte Carlo throughput and the tuner's pace."""
    one, two = res.get("montecarlo_vessel_s_per_s_one_process"), res.get("montecarlo_vessel_s_per_s_local_cluster")
    ratio = f" ({two / one:.2f} of one process)" if one and two else ""
    return (f"Monte Carlo, simulated vessel-seconds per wall second: one process {num(one, '.0f', '')}, "
            f"a local cluster of 2 workers {num(two, '.0f', '')}{ratio}\n"
            f"tuner: {num(res.get('tune_trials_per_hour'), '.0f', '')} trials per hour ({TUNE_RUNS} runs a trial, "
            "one process, the final scoring included)")


def report(res: dict, duration: float) -> str:
    """The bench's table and summary lines (res: measure()'s result, or its JSON)."""
    def cell(key: str, spec: str = ".1f", unit: str = "x") -> str:
        """num() of res[key]; "n/a" for a key that a JSON from before it lacks."""
        return num(res[key], spec, unit) if key in res else "n/a"

    lines = [f"real-time factors ({duration:g} s of simulated time per run, 100 Hz control, 3 USVs, "
             f"{os.cpu_count()} cores)",
             f"{'runner':<46}{'circle_parallel':>17}{'straight_triangle':>19}"]
    rows = [("headless core, C kernels", "headless_rtf_{}"),
            ("headless core, Python reference", "headless_python_rtf_{}"),
            ("ROS lock-step, in-process, EventsExecutor", "lockstep_inprocess_events_rtf_{}"),
            ("ROS lock-step, in-process, SingleThreaded", "lockstep_inprocess_single_rtf_{}"),
            ("ROS lock-step, multi-process, EventsExecutor", "lockstep_multiprocess_events_rtf_{}"),
            ("the same, not recorded", "lockstep_multiprocess_unrecorded_events_rtf_{}"),
            ("ROS lock-step, multi-process, SingleThreaded", "lockstep_multiprocess_single_rtf_{}")]
    rows += SENSED_ROWS + VIEWER_ROWS
    lines += [case_row(label, key, cell) for label, key in rows]
    lines += ["", f"headline: headless_rtf {num(res['headless_rtf'], unit='')}, lockstep_inprocess_rtf "
              f"{num(res['lockstep_inprocess_rtf'], unit='')}, lockstep_multiprocess_rtf "
              f"{num(res['lockstep_multiprocess_rtf'], unit='')} (not recorded "
              f"{cell('lockstep_multiprocess_unrecorded_events_rtf', unit='')})"]
    lines += ["", f"ceiling, the same graph's messages with empty callbacks: {num(res['lockstep_ceiling_rtf'])} "
              f"({num(res['lockstep_ceiling_ms_per_step'], '.2f', ' ms')} per step); with message objects "
              f"{num(res['lockstep_ceiling_typed_rtf'])} ({num(res['lockstep_ceiling_typed_ms_per_step'], '.2f', ' ms')}"
              " per step)"]
    lines += ["", f"recording (medians of {PAIRS} pairs): {num(res['lockstep_multiprocess_recorded_rtf'])} recorded, "
              f"{num(res['lockstep_multiprocess_unrecorded_rtf'])} not: recorder_overhead_pct "
              f"{num(res['recorder_overhead_pct'], '.0f', ' %')}; through a fleet node, not recorded, "
              f"{num(res['lockstep_multiprocess_fleet_rtf'])}"]
    per_case = lambda key: ", ".join(f"{c} {num(res[f'{key}_{c}'])}" for c in CASES)  # noqa: E731
    lines.append("two processes, the leader in the fleet node (--fleet-leader, not recorded): "
                 + per_case("lockstep_fleet_leader_rtf"))
    lines.append("every node on CPU 0 (USV_CPUS=0), not recorded: one process per node "
                 + per_case("lockstep_multiprocess_unrecorded_pinned_rtf") + "; two processes (--fleet-leader) "
                 + per_case("lockstep_fleet_leader_pinned_rtf"))
    for tier, (_, flags, what) in TIERS.items():
        label = f"{what} ({flags})"
        if res[f"lockstep_ceiling_{tier}_rtf"] is None:
            lines.append(f"{label}: skipped (needs root)")
            continue
        lines.append(f"{label}: one process per node, recorded "
                     + per_case(f"lockstep_multiprocess_{tier}_rtf") + "; not recorded "
                     + per_case(f"lockstep_multiprocess_unrecorded_{tier}_rtf")
                     + f" (recorder_overhead_{tier}_pct {num(res[f'recorder_overhead_{tier}_pct'], '.0f', ' %')}, "
                     f"medians of {PAIRS} pairs); followers in one process " + per_case(f"lockstep_grouped_{tier}_rtf")
                     + "; two processes (--fleet-leader) " + per_case(f"lockstep_fleet_leader_{tier}_rtf")
                     + f"; ceiling {num(res[f'lockstep_ceiling_{tier}_rtf'])} "
                     f"({num(res[f'lockstep_ceiling_{tier}_ms_per_step'], '.2f', ' ms')} per step)")
    lines += ["", f"{'':>10}{'one process per follower, shared memory':^48}{'over UDP':^9}{'all followers in one process':^33}"
              f"{'one fleet node':^26}",
              f"{'followers':>10}{'RTF':>9}{'RSS sim [MB]':>14}{'RSS leader':>12}{'RSS/follower':>13}{'RTF':>9}"
              f"{'RTF':>9}{'RSS sim':>9}{'RSS followers':>15}{'RTF':>9}{'RSS sim':>9}{'RSS fleet':>11}"]
    mb = lambda x: num(x, ".0f", "") if x is not None else "n/a"  # noqa: E731
    for n in FOLLOWERS:
        r, g, fl = (res[f"followers_{n}{way}_rss_mb"] or {} for way in ("", "_grouped", "_fleet"))
        lines.append(f"{n:>10}{num(res[f'followers_{n}_rtf'], '.2f'):>9}{mb(r.get('simulator')):>14}"
                     f"{mb(r.get('leader')):>12}{mb(r.get('follower_mean')):>13}"
                     f"{cell(f'followers_{n}_udp_rtf', '.2f'):>9}"
                     f"{num(res[f'followers_{n}_grouped_rtf'], '.2f'):>9}{mb(g.get('simulator')):>9}"
                     f"{mb(g.get('followers')):>15}{num(res[f'followers_{n}_fleet_rtf'], '.2f'):>9}"
                     f"{mb(fl.get('simulator')):>9}{mb(fl.get('fleet')):>11}")
    lines += [f"50 followers through one fleet node, recorded: {cell('followers_50_fleet_recorded_rtf', '.2f')}"]
    lines += ["", "cost with duration (case 2): simulated s; headless, wall ms per simulated s; multi-process "
              "real-time factor while stepping, the script's whole wall time, and of it start-up and shut-down",
              f"{'sim s':>8}{'headless':>11}{'not recorded':>30}{'recorded':>30}"]
    for d, row in (res["duration_costs"] or {}).items():
        lines.append(f"{d:>8}{num(row['headless_ms_per_sim_s'], '.2f', ' ms'):>11}" + "".join(
            f"{num(row[f'{m}_rtf'], '.2f'):>12} {num(row[f'{m}_total_wall_s'], '.1f', ' s'):>9} "
            f"{num(row[f'{m}_fixed_s'], '.1f', ' s'):>7}" for m in ("unrecorded", "recorded")))
    lines += ["", cluster_report(res)]
    lines += ["", f"montecarlo_1000_runs_s {num(res['montecarlo_1000_runs_s'], unit='')} "
              f"(1000 runs of {res['montecarlo_run_duration_s']:g} s, {os.cpu_count()} cores); "
              f"bench_wall_s {cell('bench_wall_s', '.0f', '')}"]
    failures, lost = res.get("failed_attempts") or [], res.get("failed_keys") or []
    if failures:
        again = sorted({f["key"] for f in failures} - set(lost))
        lines += ["", f"{len(failures)} failed attempts (failed_attempts in the JSON holds their errors)"]
        lines += [f"  failed, then measured on the next attempt: {', '.join(again)}"] if again else []
        lines += [f"  failed every attempt, no value: {', '.join(lost)}"] if lost else []
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="bench", description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="shorter runs (20 s of sim time instead of 60 s)")
    ap.add_argument("--json", default=None, help="also write the results to this JSON file")
    ap.add_argument("--repo", default=".", help="repository root")
    ap.add_argument("--only", choices=("sensed", "viewer", "cluster", "laws"), default=None,
                    help="only the sensed_*, the viewer_* (both paper cases), the Monte Carlo and tuner keys, "
                         "or the control laws' compute times")
    args = ap.parse_args(argv)
    json_path = writable_file(args.json) if args.json else None
    if args.json and json_path is None:
        return 2
    repo = Path(args.repo).resolve()
    duration = 20.0 if args.quick else 60.0
    domain = int(os.environ.get("USV_BENCH_DOMAIN", os.environ.get("ROS_DOMAIN_ID", "0")))
    t0 = time.monotonic()
    attempts = Attempts()
    if args.only == "cluster":
        with tempfile.TemporaryDirectory(prefix="usv_bench_") as d:
            res = cluster_rows(repo, duration, Path(d))
        res.update(failed_keys=[k for k, v in res.items() if v is None], failed_attempts=[])
    elif args.only == "laws":
        res = law_rows(repo, duration)
        res.update(failed_keys=[], failed_attempts=[])
    elif args.only:
        rows = {"sensed": sensed_rows, "viewer": viewer_rows}[args.only]
        with tempfile.TemporaryDirectory(prefix="usv_bench_") as d:
            res = {k: v for case in CASES for k, v in rows(attempts, repo, case, duration, Path(d)).items()}
        res.update(failed_keys=attempts.lost, failed_attempts=attempts.failures)
    else:
        res = measure(repo, duration, args.quick, domain, attempts)
    res["bench_wall_s"] = time.monotonic() - t0
    res["host"] = host_facts()
    text = cluster_report(res) if args.only == "cluster" else laws_report(res) if args.only == "laws" \
        else only_report(res, args.only) if args.only else report(res, duration)
    print("\n" + text)
    if json_path:
        json_path.write_text(json.dumps(res, indent=2) + "\n")
    return 1 if res["failed_keys"] else 0


if __name__ == "__main__":
    sys.exit(main())
