"""`scripts/run_scenario.sh SCENARIO.yaml [options]`: a scenario through the ROS 2 graph.

Starts one process per node (the simulator, the leader, one per follower, the recorder),
with localhost-only discovery and a ROS_DOMAIN_ID of its own; shows the simulator's
progress; stops every process on exit and on Ctrl-C; writes OUT/metrics.json and prints
the summary.  Every process it starts also ends when this one does, even by SIGKILL: each
asks Linux for a SIGTERM when its parent dies (usv_transport.parent), and a reaper that
outlives a killed launcher SIGKILLs, 5 s later, what SIGTERM did not end.

Exit codes: 0 done; 1 a node failed (died early, or in lock-step a vessel missed steps:
a degraded run); 2 bad input; 3 the simulation diverged; 130 interrupted.

The research knobs (benchmarks, tools/perf) are environment variables, read here:
TUNING lists them.  The user's options are in USAGE.
"""
from __future__ import annotations

import fcntl
import json
import os
import re
import shlex
import signal
import subprocess
import sys
import tempfile
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

USAGE = """\
usage: scripts/run_scenario.sh SCENARIO.yaml [--no-lvtd | --lvtd] [--out DIR] [--realtime [RATE]]
                               [--step-timeout S] [--startup-timeout S] [--in-process]
                               [--group-followers | --fleet | --fleet-leader] [--no-record]
                               [--split-bag S] [--record-topics REGEX] [--netns]
                               [--view [--view-host H] [--view-port P]]
  --no-lvtd, --lvtd      run without (with) the LVTD, whatever the scenario says
  --out DIR              output folder (default runs/<scenario>[_nolvtd]_ros)
  --realtime [RATE]      step on the wall clock at RATE x real time (default 1) instead of lock-step
  --step-timeout S       lock-step: wall seconds to wait for a vessel before zero thrust (default 2)
  --startup-timeout S    wall seconds to wait for every controller at the start (default 30)
  --in-process           every node in one process, on one executor (not recorded)
  --group-followers      every follower node in one process
  --fleet                one fleet node steers every follower, one message each way per step
  --fleet-leader         as --fleet, and the fleet node steers the leader too
  --no-record            do not record the run to OUT/<scenario>.mcap
  --split-bag S          split the bag into files of S simulated seconds
  --record-topics REGEX  record only the topics whose whole name matches REGEX
  --netns                each node on a host of its own: network namespaces joined by a bridge, UDP
                         discovery over their subnet (root; the recorder shares the simulator's host)
  --view                 serve the run live to Foxglove (a viewer node; its address is printed)
  --view-host H          the viewer's bind address (default 127.0.0.1: this machine only)
  --view-port P          the viewer's port (default 8765; 0: any free port)
Research knobs (environment variables): """

# name -> (default, what it sets); each is checked by _tuning() before anything starts
TUNING = {
    "USV_EXECUTOR": ("events", "every node's executor: events or single"),
    "USV_TRANSPORT": ("auto", "auto (shared memory up to 20 processes, UDP above), shm or udp"),
    "USV_RECORDER_NICE": ("10", "the recorder's priority: idle (SCHED_IDLE) or a nice value 0..19"),
    "USV_CPUS": ("", "run the nodes (not the recorder) on these CPUs only, e.g. 0 or 0-1"),
    "USV_RT_PRIORITY": ("", "run the nodes (not the recorder) under SCHED_FIFO at this priority, 1..99"),
    "USV_PROGRESS_PERIOD": ("5", "wall seconds between the simulator's progress lines (0: none)"),
}
SHM_MAX_PROCESSES = 20      # auto: more than this many processes go over UDP (docs/reliability.md)
UDP_MAX_PROCESSES = 120     # the participant ids scripts/fastdds_udp.xml's discovery reaches
REAP_AFTER_S = 5.0


class UsageError(Exception):
    """Bad input: one line (and the usage, if `usage`), exit 2."""

    def __init__(self, message: str, usage: bool = False):
        super().__init__(message)
        self.usage = usage


def _positive(option: str, value: str) -> float:
    if not re.fullmatch(r"[0-9]*\.?[0-9]+", value):
        raise UsageError(f"{option} must be a positive number, got '{value}'")
    return float(value)


@dataclass
class Options:
    scenario: str = ""
    lvtd: bool | None = None
    out: str = ""
    realtime: bool = False
    rate: float = 1.0
    step_timeout: float = 2.0
    startup_timeout: float = 30.0
    in_process: bool = False
    group: bool = False
    fleet: bool = False
    fleet_leader: bool = False
    record: bool = True
    split: float = 0.0
    record_topics: str = ""
    netns: bool = False
    view: bool = False
    view_host: str = "127.0.0.1"
    view_port: int = 8765
    command: str = ""             # the command line as given, for the bag's run info


def parse_args(argv: list[str]) -> Options:
    o, args = Options(), list(argv)
    flags = {"--no-lvtd": ("lvtd", False), "--lvtd": ("lvtd", True), "--in-process": ("in_process", True),
             "--group-followers": ("group", True), "--fleet": ("fleet", True), "--no-record": ("record", False),
             "--netns": ("netns", True), "--view": ("view", True)}
    valued = {"--out": "out", "--step-timeout": "step_timeout", "--startup-timeout": "startup_timeout",
              "--split-bag": "split", "--record-topics": "record_topics"}
    while args:
        a = args.pop(0)
        if a in ("-h", "--help"):
            raise UsageError("", usage=True)
        if a in flags:
            setattr(o, *flags[a])
        elif a == "--fleet-leader":
            o.fleet = o.fleet_leader = True
        elif a == "--realtime":
            o.realtime = True
            if args and re.fullmatch(r"[0-9]*\.?[0-9]+", args[0]):
                o.rate = float(args.pop(0))
        elif a in ("--view-host", "--view-port"):
            if not args:
                raise UsageError(f"{a} needs a value", usage=True)
            v = args.pop(0)
            if a == "--view-host":
                o.view_host = v
            elif re.fullmatch(r"[0-9]+", v) and int(v) <= 65535:
                o.view_port = int(v)
            else:
                raise UsageError(f"--view-port must be a whole number in 0..65535 (0: any free port), got '{v}'")
        elif a in valued:
            if not args:
                raise UsageError(f"{a} needs a value", usage=True)
            v = args.pop(0)
            setattr(o, valued[a], v if a in ("--out", "--record-topics") else _positive(a, v))
        elif a.startswith("-"):
            raise UsageError(f"unknown option '{a}'", usage=True)
        elif o.scenario:
            raise UsageError("more than one scenario given", usage=True)
        else:
            o.scenario = a
    if not o.scenario:
        raise UsageError("no scenario file given", usage=True)
    o.command = shlex.join(["scripts/run_scenario.sh", *argv])
    if o.fleet and o.group:
        raise UsageError("--fleet and --group-followers: choose one")
    if o.record_topics and (not o.record or o.in_process):
        raise UsageError("--record-topics is for a recorded run (not with --no-record or --in-process)")
    if o.in_process and o.realtime:
        raise UsageError("--in-process runs lock-step only")
    if (o.view_host != "127.0.0.1" or o.view_port != 8765) and not o.view:
        raise UsageError("--view-host and --view-port are for --view")
    if o.view and o.in_process:
        raise UsageError("--view serves a run of processes: not with --in-process")
    if o.view and o.netns:
        raise UsageError("--view with --netns: the viewer would listen inside a network namespace; "
                         "run scripts/view.sh on the simulator's host instead")
    if o.in_process and o.netns:
        raise UsageError("--netns puts each process on a host of its own: not with --in-process")
    return o


@dataclass
class Tuning:
    executor: str = "events"
    transport: str = "auto"
    recorder_prio: list[str] = field(default_factory=lambda: ["nice", "-n", "10"])
    node_wrap: list[str] = field(default_factory=list)
    progress: float = 5.0


def read_tuning(env: dict) -> Tuning:
    """The research knobs from the environment, each checked (UsageError names the variable)."""
    unknown = [k for k in env if k.startswith("USV_") and k.isupper() and k not in TUNING and k not in _OTHER_ENV]
    if unknown:
        raise UsageError(f"{unknown[0]}: not a variable of the launcher (known: {', '.join(TUNING)})")
    get = {k: env.get(k, d) for k, (d, _) in TUNING.items()}
    t = Tuning(executor=get["USV_EXECUTOR"], transport=get["USV_TRANSPORT"])
    if t.executor not in ("events", "single"):
        raise UsageError(f"USV_EXECUTOR must be events or single, got '{t.executor}'")
    if t.transport not in ("auto", "shm", "udp"):
        raise UsageError(f"USV_TRANSPORT must be auto, shm or udp, got '{t.transport}'")
    nice = get["USV_RECORDER_NICE"]
    if nice == "idle":
        t.recorder_prio = ["chrt", "-i", "0"]
    elif re.fullmatch(r"[0-9]+", nice) and int(nice) <= 19:
        t.recorder_prio = ["nice", "-n", nice]
    else:
        raise UsageError(f"USV_RECORDER_NICE must be idle or an integer in 0..19, got '{nice}'")
    cpus = get["USV_CPUS"]
    if cpus:
        if not re.fullmatch(r"[0-9]+(-[0-9]+)?(,[0-9]+(-[0-9]+)?)*", cpus):
            raise UsageError(f"USV_CPUS must be a CPU list such as 0 or 0,1 or 0-1, got '{cpus}'")
        if subprocess.run(["taskset", "-c", cpus, "true"], capture_output=True).returncode != 0:
            raise UsageError(f"USV_CPUS={cpus}: not CPUs this machine lets us use ({os.cpu_count()} online)")
        t.node_wrap += ["taskset", "-c", cpus]
    prio = get["USV_RT_PRIORITY"]
    if prio:
        if not (re.fullmatch(r"[0-9]+", prio) and 1 <= int(prio) <= 99):
            raise UsageError(f"USV_RT_PRIORITY must be an integer in 1..99, got '{prio}'")
        if subprocess.run(["chrt", "-f", prio, "true"], capture_output=True).returncode != 0:
            raise UsageError(f"USV_RT_PRIORITY={prio}: SCHED_FIFO refused (needs root or CAP_SYS_NICE)")
        t.node_wrap += ["chrt", "-f", prio]
    t.progress = _positive("USV_PROGRESS_PERIOD", get["USV_PROGRESS_PERIOD"])
    if t.progress > 3600:
        raise UsageError(f"USV_PROGRESS_PERIOD must be at most 3600 s, got '{get['USV_PROGRESS_PERIOD']}'")
    return t


# variables of ours that are not launcher knobs (set by the scripts, or read by other tools)
_OTHER_ENV = {"USV_PARENT_PID", "USV_CALLER_DIR", "USV_ROOT", "USV_NATIVE", "USV_NATIVE_CACHE", "USV_PYTHON",
              "USV_BENCH_DOMAIN", "USV_CPU_LATENCY_DEVICE"}


# --- domain ids ------------------------------------------------------------------
def take_free_domain() -> tuple[int, object]:
    """take_domain in the temporary folder's usv_formation_domains (as every run does)."""
    return take_domain(Path(tempfile.gettempdir()) / "usv_formation_domains")


def take_domain(lockdir: Path) -> tuple[int, object]:
    """A ROS_DOMAIN_ID of 1..100 no other run holds, and the open lock file that holds it.

    Runs take turns: the first free id after the one the run before took (`last`), so
    that a run does not open the shared-memory files a killed run just left.  Tests use
    101..200 (tests/rosutil.py)."""
    lockdir.mkdir(parents=True, exist_ok=True)
    try:
        text = (lockdir / "last").read_text().strip()
    except OSError:
        text = ""
    last = int(text) if re.fullmatch(r"[1-9][0-9]{0,2}", text) and int(text) <= 100 else 0
    for j in range(100):
        domain = (last + j) % 100 + 1
        f = open(lockdir / f"{domain}.lock", "w")
        try:
            fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            f.close()
            continue
        (lockdir / "last").write_text(f"{domain}\n")
        return domain, f
    raise RuntimeError(f"no free ROS_DOMAIN_ID in 1..100 (each held by a run: locks in {lockdir})")


# --- the processes ----------------------------------------------------------------
@dataclass
class Process:
    name: str
    argv: list[str]
    popen: subprocess.Popen | None = None
    tee: object = None              # the thread copying the simulator's output


def plan(o: Options, t: Tuning, scenario, root: Path, out: Path, bag: Path | None) -> list[Process]:
    """The processes of the run, the simulator last (it starts stepping once the others match)."""
    lib = root / "ros2_ws" / "install"
    exe = lambda pkg, name: [str(lib / pkg / "lib" / pkg / name), "--executor", t.executor]  # noqa: E731
    lvtd = [] if o.lvtd is None else ["-p", f"lvtd:={str(o.lvtd).lower()}"]
    common = ["-p", f"scenario:={o.scenario}", *lvtd, "-p", f"lockstep:={str(not o.realtime).lower()}",
              "-p", "use_sim_time:=true"]
    procs = []
    fleet = "all" if o.fleet_leader else "followers" if o.fleet else "''"     # (a YAML empty string)
    if bag is not None:
        # a YAML single-quoted string, whatever the regex holds
        topics = ["-p", "topics_regex:='" + o.record_topics.replace("'", "''") + "'"] if o.record_topics else []
        procs.append(Process("recorder", t.recorder_prio + exe("usv_formation", "recorder") + [
            "--ros-args", "-p", f"scenario:={o.scenario}", "-p", f"path:={bag}",
            "-p", f"max_bag_duration_s:={o.split}", "-p", f"lockstep:={str(not o.realtime).lower()}",
            "-p", f"fleet:={fleet}",
            "-p", "command:='" + o.command.replace("'", "''") + "'", *topics, *lvtd]))
    if not o.fleet_leader:
        procs.append(Process(scenario.leader.name, t.node_wrap + exe("usv_formation", "leader") + [
            "--ros-args", "-r", f"__ns:=/{scenario.leader.name}", *common]))
    if o.fleet:
        procs.append(Process("fleet", t.node_wrap + exe("usv_formation", "fleet")
                             + (["--with-leader"] if o.fleet_leader else []) + ["--ros-args", *common]))
    elif o.group:
        procs.append(Process("followers", t.node_wrap + exe("usv_formation", "followers") + ["--ros-args", *common]))
    else:
        relay = relayed(o, scenario)
        if relay:
            procs.append(Process("link_relay", t.node_wrap + exe("usv_formation", "link_relay") + [
                "--ros-args", "-p", f"scenario:={o.scenario}", "-p", f"rate:={o.rate}"]))
        for v in scenario.followers:
            procs.append(Process(v.name, t.node_wrap + exe("usv_formation", "follower") + [
                "--ros-args", "-r", f"__ns:=/{v.name}", *common]
                + (["-p", "leader_state_topic:=leader_state", "-p", f"leader_timeout_s:={scenario.link['timeout'] / o.rate}"]
                   if relay else [])))
    if o.view:      # an observer only, at the recorder's priority: it never holds the run
        procs.append(Process("viewer", t.recorder_prio + exe("usv_formation", "viewer") + [
            "--ros-args", "-p", "host:='" + o.view_host.replace("'", "''") + "'", "-p", f"port:={o.view_port}",
            "-p", f"scenario:={o.scenario}", "-p", f"fleet:={fleet}"]))
    procs.append(Process("simulator", t.node_wrap + exe("usv_sim", "simulator") + [
        "--ros-args", "-p", f"scenario:={o.scenario}", *lvtd, "-p", f"metrics_path:={out / 'metrics.json'}",
        "-p", f"realtime:={str(o.realtime).lower()}", "-p", f"rate:={o.rate}",
        "-p", f"step_timeout_s:={o.step_timeout}", "-p", f"startup_timeout_s:={o.startup_timeout}",
        "-p", f"progress_period_s:={t.progress}", "-p", f"wait_for_recorder:={str(bag is not None).lower()}"]))
    return procs


def relayed(o: Options, scenario) -> bool:
    """Real time over a modelled link (the scenario's `link`): a relay delays and drops the
    leader's state on the wall clock (nodes/link_relay.py)."""
    return o.realtime and not (o.fleet or o.group) and link_modelled(scenario)


def link_modelled(scenario) -> bool:
    """The scenario's `link` delays or drops the leader's state."""
    from .core.link import LinkSpec
    return LinkSpec(**scenario.link).any()


def processes_of(o: Options, scenario, bag: bool) -> int:
    """How many DDS participants the run has (one per process)."""
    if o.in_process:
        return 1
    n = 1 if (o.group or o.fleet) else len(scenario.followers)
    return n + (0 if o.fleet_leader else 1) + (1 if bag else 0) + 1 + relayed(o, scenario) + o.view


def choose_transport(asked: str, n_proc: int) -> tuple[str, str]:
    """(shm | udp, why) for a run of n_proc processes; UsageError above UDP's reach."""
    transport, why = asked, ""
    if asked == "auto":
        # shared memory is a little faster for a few processes; with many it has hung at
        # start-up (docs/reliability.md), and UDP is as fast from about 10 followers on
        transport, why = ("udp" if n_proc > SHM_MAX_PROCESSES else "shm"), f" (auto: {n_proc} processes)"
    if transport == "udp" and n_proc > UDP_MAX_PROCESSES:
        if why:
            raise UsageError(f"{n_proc} processes: more than the {UDP_MAX_PROCESSES} that UDP discovery reaches "
                             "(scripts/fastdds_udp.xml), and shared memory hangs with many (docs/reliability.md): "
                             "use --group-followers or --fleet, or set USV_TRANSPORT=shm")
        raise UsageError(f"USV_TRANSPORT=udp: {n_proc} processes, more than the {UDP_MAX_PROCESSES} its discovery "
                         "reaches (scripts/fastdds_udp.xml): use --group-followers or --fleet")
    return transport, why


def _alive(p: subprocess.Popen) -> bool:
    return p.poll() is None


def stop_within(seconds: float, procs: list[subprocess.Popen]) -> bool:
    """SIGINT each, then SIGKILL what still runs after `seconds`; False if any had to be killed."""
    for p in procs:
        if _alive(p):
            p.send_signal(signal.SIGINT)
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline and any(_alive(p) for p in procs):
        time.sleep(0.05)
    left = [p for p in procs if _alive(p)]
    for p in left:
        p.kill()
    for p in procs:
        try:
            p.wait(timeout=5)
        except subprocess.TimeoutExpired:
            pass
    return not left


def reap(parent: int, pidfile: str, hosts_state: str = "") -> int:
    """The reaper: once `parent` is gone, wait REAP_AFTER_S, then SIGKILL every PID in `pidfile`
    (and remove the network namespaces `hosts_state` lists, --netns)."""
    for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
        signal.signal(sig, signal.SIG_IGN)
    while True:
        try:
            os.kill(parent, 0)
        except ProcessLookupError:
            break
        time.sleep(1.0)
    time.sleep(REAP_AFTER_S)
    try:
        pids = [int(x) for x in Path(pidfile).read_text().split()]
    except (OSError, ValueError):
        pids = []
    for pid in pids:
        try:
            os.kill(pid, signal.SIGKILL)
        except OSError:
            pass
    Path(pidfile).unlink(missing_ok=True)
    if hosts_state:
        from .netns import remove_listed
        time.sleep(0.5)                 # (the killed processes leave their namespaces)
        remove_listed(Path(hosts_state))
    return 0


class Run:
    """The processes of one run: started, watched, stopped, reaped."""

    def __init__(self, out: Path, hosts=None):
        self.out, self.hosts = out, hosts
        self.procs: list[Process] = []
        fd, self.pidfile = tempfile.mkstemp(prefix="usv_run_pids.", dir=os.environ.get("TMPDIR"))
        os.close(fd)
        os.environ["USV_PARENT_PID"] = str(os.getpid())
        extra = [str(hosts.state)] if hosts is not None else []
        self.reaper = subprocess.Popen([sys.executable, "-m", "usv_formation.launcher", "--reap",
                                        str(os.getpid()), self.pidfile, *extra], stdin=subprocess.DEVNULL,
                                       stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)

    def start(self, proc: Process, tee: bool = False) -> None:
        log = open(self.out / "logs" / f"{proc.name}.log", "w")
        if tee:       # the simulator's lines go to its log and to our stderr
            proc.popen = subprocess.Popen(proc.argv, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                          stdin=subprocess.DEVNULL, text=True, bufsize=1)

            def copy():
                for line in proc.popen.stdout:
                    log.write(line)
                    log.flush()
                    sys.stderr.write(line)
                    sys.stderr.flush()
                log.close()
            proc.tee = threading.Thread(target=copy, daemon=True)
            proc.tee.start()
        else:
            proc.popen = subprocess.Popen(proc.argv, stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL)
            log.close()
        self.procs.append(proc)
        with open(self.pidfile, "a") as f:
            f.write(f"{proc.popen.pid}\n")

    def cleanup(self) -> None:
        """Stop every process (SIGINT, SIGKILL after 5 s), remove the hosts, stop the reaper; once."""
        if self.reaper.poll() is not None:
            return
        stop_within(5.0, [p.popen for p in self.procs])
        if self.hosts is not None:
            self.hosts.remove()
        self.reaper.kill()
        self.reaper.wait()
        Path(self.pidfile).unlink(missing_ok=True)


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if argv[:1] == ["--reap"]:
        return reap(int(argv[1]), argv[2], *argv[3:4])
    try:
        o = parse_args(argv)
        t = read_tuning(os.environ)
    except UsageError as exc:
        return _usage_error(exc)
    return launch(o, t)


def _usage_error(exc: UsageError) -> int:
    if str(exc):
        print(f"error: {exc}", file=sys.stderr)
    if exc.usage:
        print(USAGE + ", ".join(TUNING) + " (docs: README, 'Research knobs')", file=sys.stderr)
    return 2


def launch(o: Options, t: Tuning) -> int:
    # imported here, not at the top: the reaper (`--reap`) starts this module, and it must
    # start at once, without the scenario code and numpy
    from .bag.topics import selected_topics
    from .cli import caller_path, out_folder
    from .scenario import ScenarioError, load_scenario

    root = Path(os.environ.get("USV_ROOT") or Path(__file__).resolve().parents[4])
    os.environ.pop("USV_PARENT_PID", None)        # set below, for the processes this run starts
    o.scenario = str(caller_path(o.scenario).resolve())
    try:
        scenario = load_scenario(o.scenario)
    except ScenarioError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    if o.realtime and (o.fleet or o.group) and link_modelled(scenario):
        print(f"error: --realtime with the link of {o.scenario}: its relay serves per-follower nodes (not --fleet "
              "or --group-followers)", file=sys.stderr)
        return 2
    if o.fleet and not scenario.sensors.ideal:
        print(f"error: --fleet: {o.scenario} has sensors: {scenario.sensors.preset}; the fleet interface carries "
              "exact states only (sensors: ideal): run without --fleet", file=sys.stderr)
        return 2
    if o.record_topics:
        try:
            selected_topics(scenario, o.record_topics, "all" if o.fleet_leader else "followers" if o.fleet else "")
        except ValueError as exc:
            print(f"error: --record-topics {exc}", file=sys.stderr)
            return 2
    if o.view:
        from .viewer import ViewError, check_address
        try:
            check_address(o.view_host, o.view_port)
        except ViewError as exc:
            print(f"error: --view: {exc}", file=sys.stderr)
            return 2
    lvtd = scenario.lvtd if o.lvtd is None else o.lvtd
    suffix = "" if lvtd else "_nolvtd"
    out = out_folder(o.out or root / "runs" / f"{scenario.name}{suffix}_ros")
    if out is None or out_folder(out / "logs") is None:
        return 2
    out = out.resolve()
    (out / "metrics.json").unlink(missing_ok=True)
    record = o.record and not o.in_process
    try:
        transport, why = choose_transport(t.transport, processes_of(o, scenario, record))
    except UsageError as exc:
        return _usage_error(exc)
    env = os.environ
    lock = None
    if not env.get("ROS_DOMAIN_ID"):
        try:
            domain, lock = take_free_domain()
        except RuntimeError as exc:
            print(f"error: {exc}", file=sys.stderr)
            return 1
        env["ROS_DOMAIN_ID"] = str(domain)
    env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    if transport == "udp":
        env["FASTRTPS_DEFAULT_PROFILES_FILE"] = str(root / "scripts" / "fastdds_udp.xml")
        env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "SYSTEM_DEFAULT"
    if o.in_process:
        print(f"[run] scenario {scenario.name} in one process, domain {env['ROS_DOMAIN_ID']}, "
              f"executor {t.executor}", file=sys.stderr)
        cmd = t.node_wrap + [sys.executable, "-m", "usv_formation.inprocess", o.scenario, "--out", str(out),
                             "--executor", t.executor] + ([] if lvtd else ["--no-lvtd"]) \
            + (["--fleet"] if o.fleet else []) + (["--fleet-leader"] if o.fleet_leader else [])
        if lock is not None:
            os.set_inheritable(lock.fileno(), True)      # the domain stays held by the run
        os.execvp(cmd[0], cmd)
    bag = None
    if record:
        bag = out / f"{scenario.name}{suffix}.mcap"
        for old in [bag, *out.glob(f"{bag.stem}_[0-9]*.mcap")]:
            old.unlink(missing_ok=True)
    mode = f"real time x{o.rate:g}" if o.realtime else "lock-step"
    procs = plan(o, t, scenario, root, out, bag)
    hosts = None
    if o.netns:
        hosts = _hosts(procs, int(env["ROS_DOMAIN_ID"]), out)
        if hosts is None:
            return 2
        transport, why = "udp", f" between {len(hosts.names)} network namespaces on 10.200.{hosts.tag}.0/24"
        env["FASTRTPS_DEFAULT_PROFILES_FILE"] = str(hosts.profile(out / "logs" / "fastdds_hosts.xml"))
        env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "SYSTEM_DEFAULT"
    print(f"[run] scenario {scenario.name}, domain {env['ROS_DOMAIN_ID']}, transport {transport}{why}, "
          f"executor {t.executor}, {mode}; logs in {out / 'logs'}", file=sys.stderr)
    return _supervise(o, procs, out, bag, hosts)


def _hosts(procs: list[Process], tag: int, out: Path):
    """--netns: a network namespace per process (the recorder on the simulator's), made, and
    each process's command run in its own; None after one line naming the step."""
    from .netns import Hosts, HostsError, unavailable
    why = unavailable()
    if why:
        print(f"error: --netns: {why}", file=sys.stderr)
        return None
    host_of = {p.name: "simulator" if p.name == "recorder" else p.name for p in procs}
    try:
        hosts = Hosts(tag, [p.name for p in procs if p.name != "recorder"], out / "logs" / "netns.made")
        hosts.create()
    except HostsError as exc:
        print(f"error: --netns: {exc} (nothing left behind)", file=sys.stderr)
        return None
    for p in procs:
        p.argv = hosts.wrap(host_of[p.name]) + p.argv
    return hosts


def _bag_holds(bag: Path, o: Options) -> str:
    """One line on what a stopped run's bag holds."""
    from .bag.info import bag_info
    from .bag.reader import BagError
    try:
        info = bag_info(bag)
    except BagError:
        return f"no bag was written ({bag})"
    planned = info.run.get("steps", 0) * info.run.get("control_period_s", 0.0)
    whole = "" if not info.problems else " (not finalized: analyze.sh reads what it can)"
    return (f"kept the partial bag {bag}: {info.duration_s:.1f} s of the {planned:g} s run{whole}; "
            "analyze.sh warns that it stopped early")


class Interrupted(Exception):
    """SIGINT or SIGTERM: stop every node (raised out of whatever the launcher waits in)."""


def _on_signal(signum, frame):
    for sig in (signal.SIGINT, signal.SIGTERM):      # one is enough: the stop must not be cut short
        signal.signal(sig, signal.SIG_IGN)
    raise Interrupted


def _supervise(o: Options, procs: list[Process], out: Path, bag: Path | None, hosts=None) -> int:
    from usv_sim.core.metrics import most_missed, summary_table
    run = Run(out, hosts)
    # also when started with SIGINT ignored (a background job of a non-interactive shell)
    signal.signal(signal.SIGINT, _on_signal)
    signal.signal(signal.SIGTERM, _on_signal)
    try:
        for p in procs:
            run.start(p, tee=p.name in ("simulator", "viewer"))
        sim = procs[-1]
        sim_rc = sim.popen.wait()
        sim.tee.join(timeout=5)
        rec = next((p for p in procs if p.name == "recorder"), None)
        if rec is not None:
            # the recorder finalizes by itself once it holds every step; give it 10 s, then
            # ask it to (SIGINT: it finalizes within 2 s), and 5 s later kill it
            try:
                rec.popen.wait(timeout=10)
            except subprocess.TimeoutExpired:
                if not stop_within(5.0, [rec.popen]):
                    print(f"[run] warning: the recorder had not exited 5 s after SIGINT: killed it (a bag it "
                          f"finalized is whole: see 'wrote' in {out}/logs/recorder.log)", file=sys.stderr)
            if rec.popen.returncode != 0:
                print(f"[run] warning: the recorder exited with {rec.popen.returncode} "
                      f"(see {out}/logs/recorder.log)", file=sys.stderr)
        # controllers must still be alive at the end; one that died early is a failure.  The
        # viewer only looks on: the run is the same without it
        view = next((p for p in procs if p.name == "viewer"), None)
        failed = [f"{p.name} (exit {p.popen.returncode}, see {out}/logs/{p.name}.log)"
                  for p in procs if p not in (sim, rec, view) and not _alive(p.popen)]
        if view is not None and not _alive(view.popen):
            print(f"[run] warning: the viewer stopped during the run (exit {view.popen.returncode}, see "
                  f"{out}/logs/viewer.log); the run went on without it", file=sys.stderr)
    except Interrupted:
        print("[run] interrupted: stopping every node", file=sys.stderr, flush=True)
        run.cleanup()
        if bag is not None:
            print(f"[run] {_bag_holds(bag, o)}", file=sys.stderr)
        return 130
    finally:
        signal.signal(signal.SIGINT, signal.SIG_DFL)
        signal.signal(signal.SIGTERM, signal.SIG_DFL)
        run.cleanup()
    if sim_rc != 0:
        print(f"[run] error: the simulator exited with {sim_rc} (see {out}/logs/simulator.log)", file=sys.stderr)
        for f in failed:
            print(f"[run] also stopped early: {f}", file=sys.stderr)
        return sim_rc
    if failed:
        for f in failed:
            print(f"[run] error: node stopped before the end: {f}", file=sys.stderr)
        return 1
    metrics = json.loads((out / "metrics.json").read_text())
    print(summary_table(metrics), flush=True)
    code = 0
    missed = most_missed(metrics)
    if missed:
        # in lock-step, a vessel that missed steps (a node alive but silent: zero thrust
        # meanwhile) makes the run not the one asked for; in real time it is part of the mode
        names = ", ".join(f"{v} {n}" for v, n in missed[:10]) + (", ..." if len(missed) > 10 else "")
        print(f"[run] {'warning' if o.realtime else 'error'}: degraded: {len(missed)} vessel(s) missed steps, "
              f"zero thrust given meanwhile ({names})", file=sys.stderr)
        code = 0 if o.realtime else 1
    where = f"{out}/metrics.json"
    if bag is not None:
        where += f" and {bag}" if not o.split else f" and {bag.parent / (bag.stem + '_*.mcap')} (a split bag; read as {bag})"
    print(f"[run] wrote {where}", file=sys.stderr)
    return code


if __name__ == "__main__":
    sys.exit(main())
