"""scripts/run_scenario.sh as a user runs it: one process per node, parity, clean exit."""
import json
import os
import re
import struct
import subprocess
import time
from pathlib import Path

import pytest

from test_ros_graph import assert_same_metrics
from usv_formation.bag.reader import read_bag
from tools.perf.bench import fifo_unavailable
from usv_formation.core.runner import run_headless
from usv_formation.scenario import load_scenario


def _run(repo, *args, timeout=300, env=None):
    """run_scenario.sh ARGS; `env`: variables to add to this process's environment."""
    return subprocess.run([str(repo / "scripts" / "run_scenario.sh"), *map(str, args)], cwd=repo,
                          capture_output=True, text=True, timeout=timeout, env=dict(os.environ, **(env or {})))


def _no_orphans():
    ps = subprocess.run(["ps", "-eo", "args"], capture_output=True, text=True).stdout
    return [line for line in ps.splitlines() if "lib/usv_" in line and "--ros-args" in line]


def test_multiprocess_run_equals_headless(repo, tmp_path, line_path):
    p = tmp_path / "short.yaml"
    p.write_text(f"base: {line_path}\nduration: 6.0\n")
    r = _run(repo, p, "--no-lvtd", "--out", tmp_path / "out", env={"USV_PROGRESS_PERIOD": "0.1"})
    assert r.returncode == 0, r.stderr[-3000:]
    ros = json.loads((tmp_path / "out" / "metrics.json").read_text())
    assert_same_metrics(ros, run_headless(load_scenario(p), lvtd=False).metrics)
    assert "follower_2" in r.stdout                    # the summary table
    assert "real-time factor" in r.stderr and "done:" in r.stderr     # progress every 0.1 s, then the end
    assert ", transport shm (auto: 5 processes), " in r.stderr        # the simulator, 3 controllers, the recorder
    assert "Killed" not in r.stderr and "run_scenario.sh: line" not in r.stderr   # no word from bash on its jobs
    for node in ("simulator", "leader", "follower_1", "follower_2", "recorder"):
        assert (tmp_path / "out" / "logs" / f"{node}.log").exists()
    assert not _no_orphans()
    # the run was recorded; the bag's analysis gives the live numbers
    bag = tmp_path / "out" / "straight_triangle_nolvtd.mcap"
    a = subprocess.run([str(repo / "scripts" / "analyze.sh"), str(bag), "--out", str(tmp_path / "an")],
                       capture_output=True, text=True, timeout=300)
    assert a.returncode == 0, a.stderr[-2000:]
    assert_same_metrics(json.loads((tmp_path / "an" / "metrics.json").read_text()), ros, tol=0.0)
    for fig in ("trajectories", "states", "disturbance_observer", "commands"):
        assert (tmp_path / "an" / f"{fig}.png").stat().st_size > 10_000
    # bag_info.sh: what the bag holds, and the run that made it; no channel the run never used
    info = subprocess.run([str(repo / "scripts" / "bag_info.sh"), str(bag)], capture_output=True, text=True, timeout=120)
    assert info.returncode == 0, info.stderr[-2000:]
    assert f"made by:     scripts/run_scenario.sh {p} --no-lvtd --out {tmp_path / 'out'}" in info.stdout
    assert "duration:    5.99 s of simulation time of 6 s planned" in info.stdout
    assert re.search(r"^  /follower_2/cmd_wrench +600  geometry_msgs/msg/WrenchStamped$", info.stdout, re.M), info.stdout
    assert "/fleet/" not in info.stdout and "/parameter_events" not in info.stdout


@pytest.mark.parametrize("args, env, expect", [
    (["--frobnicate"], {}, "unknown option"),
    ([], {}, "no scenario file"),
    (["scenarios/straight_triangle.yaml", "--split-bag", "ten"], {}, "--split-bag must be a positive number, got 'ten'"),
    (["scenarios/straight_triangle.yaml", "--split-bag"], {}, "[--split-bag S]"),   # the usage text
    (["--help"], {}, "USV_TRANSPORT"),                                          # the usage names the knobs
    (["scenarios/straight_triangle.yaml"], {"USV_RECORDER_NICE": "20"}, "USV_RECORDER_NICE must be idle or an integer in 0..19, got '20'"),
    (["scenarios/straight_triangle.yaml"], {"USV_RECORDER_NICE": "-1"}, "USV_RECORDER_NICE must be idle or an integer in 0..19, got '-1'"),
    (["scenarios/straight_triangle.yaml"], {"USV_RT_PRIORITY": "0"}, "USV_RT_PRIORITY must be an integer in 1..99, got '0'"),
    (["scenarios/straight_triangle.yaml"], {"USV_RT_PRIORITY": "100"}, "USV_RT_PRIORITY must be an integer in 1..99, got '100'"),
    (["scenarios/straight_triangle.yaml"], {"USV_RT_PRIORITY": "high"}, "USV_RT_PRIORITY must be an integer in 1..99, got 'high'"),
    (["scenarios/straight_triangle.yaml"], {"USV_PROGRESS_PERIOD": "soon"}, "USV_PROGRESS_PERIOD must be a positive number, got 'soon'"),
    (["scenarios/straight_triangle.yaml"], {"USV_PROGRESS_PERIOD": "3601"}, "USV_PROGRESS_PERIOD must be at most 3600 s, got '3601'"),
    (["scenarios/straight_triangle.yaml"], {"USV_EXECUTOR": "multi"}, "USV_EXECUTOR must be events or single, got 'multi'"),
    (["scenarios/straight_triangle.yaml"], {"USV_TRANSPOT": "udp"}, "USV_TRANSPOT: not a variable of the launcher"),
])
def test_bad_arguments(repo, args, env, expect):
    r = _run(repo, *args, env=env)
    assert r.returncode == 2 and expect in r.stderr, r.stderr


@pytest.mark.parametrize("args, expect", [
    (["--record-topics", "["], "error: --record-topics '[' is not a regular expression"),
    (["--record-topics", "/clock"], "error: --record-topics '/clock' matches none of the per-step topics"),
    (["--record-topics", ".*", "--no-record"], "error: --record-topics is for a recorded run"),
    (["--record-topics", ".*", "--in-process"], "error: --record-topics is for a recorded run"),
])
def test_bad_record_topics_start_nothing(repo, tmp_path, args, expect):
    r = _run(repo, "scenarios/straight_triangle.yaml", "--out", tmp_path / "o", *args)
    assert r.returncode == 2 and r.stderr.strip().splitlines()[-1].startswith(expect), r.stderr
    assert not any((tmp_path / "o").rglob("*.log")) and not _no_orphans()


@pytest.mark.parametrize("transport", ["shm", "udp"])
def test_a_run_over_udp_equals_headless_and_uses_no_shared_memory(repo, tmp_path, line_path, transport):
    """USV_TRANSPORT=udp: the same numbers as the headless run, the bag whole, and no Fast DDS
    shared-memory file for the run's domain (ports 7400 + 250 d ... + 249) while it runs;
    the default (shm) run beside it shows that the watch sees them.  Files that were there
    before the run (a killed process's leftovers: Fast DDS does not remove them) are not its."""
    p = tmp_path / "short.yaml"
    p.write_text(f"base: {line_path}\nduration: 3.0\n")
    out = tmp_path / "out"
    dds_files = lambda: {f.name for f in Path("/dev/shm").iterdir()  # noqa: E731
                         if f.name.startswith(("fastrtps_port", "fast_datasharing"))}
    before = dds_files()
    run = subprocess.Popen([str(repo / "scripts" / "run_scenario.sh"), str(p), "--no-lvtd", "--out", str(out)],
                           cwd=repo, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                           env=dict(os.environ, USV_TRANSPORT=transport))
    seen = set()
    while run.poll() is None:                  # the files live as long as the run's participants
        seen |= dds_files() - before
        time.sleep(0.05)
    stdout, stderr = run.communicate()
    assert run.returncode == 0, stderr[-3000:]
    domain = int(re.search(rf"domain (\d+), transport {transport}", stderr).group(1))
    assert_same_metrics(json.loads((out / "metrics.json").read_text()),
                        run_headless(load_scenario(p), lvtd=False).metrics)
    assert read_bag(out / "straight_triangle_nolvtd.mcap").complete
    ours = {n for n in seen if n.startswith("fast_datasharing")
            or 0 <= int(re.match(r"fastrtps_port(\d+)", n).group(1)) - (7400 + 250 * domain) < 250}
    assert bool(ours) == (transport == "shm"), sorted(ours)[:5]


@pytest.mark.parametrize("followers, env, expect", [
    (2, {"USV_TRANSPORT": "tcp"}, "error: USV_TRANSPORT must be auto, shm or udp, got 'tcp'"),
    (118, {"USV_TRANSPORT": "udp"}, "error: USV_TRANSPORT=udp: 121 processes, more than the 120 its discovery reaches"),
    (118, {}, "error: 121 processes: more than the 120 that UDP discovery reaches"),      # auto
])
def test_bad_transport_starts_nothing(repo, tmp_path, followers, env, expect):
    from tools.perf.bench import followers_scenario
    scen = followers_scenario(repo, followers, 1.0, tmp_path)
    r = _run(repo, scen, "--out", tmp_path / "o", env=env)
    assert r.returncode == 2 and r.stderr.strip().splitlines()[-1].startswith(expect), r.stderr
    assert not any((tmp_path / "o").rglob("*.log")) and not _no_orphans()


def test_auto_transport_takes_udp_above_twenty_processes(repo, tmp_path):
    """The default transport: 19 followers one process each, recorded, is 22 processes, so
    UDP (the 3-vessel runs above, 5 processes, take shared memory); the run equals the
    headless one and its bag is whole."""
    from tools.perf.bench import followers_scenario
    scen = followers_scenario(repo, 19, 0.5, tmp_path)
    out = tmp_path / "out"
    r = _run(repo, scen, "--out", out, timeout=600)
    assert r.returncode == 0, r.stderr[-3000:]
    assert ", transport udp (auto: 22 processes), " in r.stderr
    assert_same_metrics(json.loads((out / "metrics.json").read_text()), run_headless(load_scenario(scen)).metrics)
    assert read_bag(next(out.glob("*.mcap"))).complete
    assert not _no_orphans()


def test_bad_scenario_starts_nothing(repo, tmp_path):
    p = tmp_path / "bad.yaml"
    p.write_text("name: x\nduration: -1\n")
    r = _run(repo, p, "--out", tmp_path / "o")
    assert r.returncode == 2
    assert r.stderr.strip().splitlines()[-1].startswith(f"error: {p}: duration: must be > 0")
    assert "Traceback" not in r.stderr
    assert not _no_orphans()


def test_twenty_follower_v_in_one_process_converges_and_is_recorded(repo, tmp_path):
    """Issue 6: a 20-follower V on the (wide) circle runs, converges and is recorded."""
    p = tmp_path / "v20.yaml"
    p.write_text(f"base: {repo / 'scenarios' / 'wide_circle_v20.yaml'}\nduration: 50.0\n")
    r = _run(repo, p, "--group-followers", "--out", tmp_path / "out", timeout=1200)
    assert r.returncode == 0, r.stderr[-3000:]
    ros = json.loads((tmp_path / "out" / "metrics.json").read_text())
    assert_same_metrics(ros, run_headless(load_scenario(p)).metrics)
    followers = {k: v for k, v in ros["vessels"].items() if k != "leader"}
    assert len(followers) == 20 and max(v["settling_time_s"] for v in followers.values()) < 50.0
    logs = tmp_path / "out" / "logs"
    assert (logs / "followers.log").exists() and not (logs / "follower_1.log").exists()
    assert not _no_orphans()
    bag = tmp_path / "out" / "wide_circle_v20.mcap"
    a = subprocess.run([str(repo / "scripts" / "analyze.sh"), str(bag), "--out", str(tmp_path / "an"), "--no-figures"],
                       capture_output=True, text=True, timeout=600)
    assert a.returncode == 0, a.stderr[-2000:]
    assert_same_metrics(json.loads((tmp_path / "an" / "metrics.json").read_text()), ros, tol=0.0)


@pytest.mark.parametrize("exe", ["followers", "fleet"])
@pytest.mark.parametrize("extra, expect", [
    (["--vessels", "follower_1,nobody"], "--vessels nobody: not a follower"),
    (["--vessels", "leader"], "--vessels leader: not a follower"),
])
def test_followers_group_refuses_unknown_vessels(repo, line_path, exe, extra, expect):
    path = repo / "ros2_ws" / "install" / "usv_formation" / "lib" / "usv_formation" / exe
    r = subprocess.run([str(path), *extra, "--ros-args", "-p", f"scenario:={line_path}"],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and f"{exe}: {expect}" in r.stderr and "Traceback" not in r.stderr


@pytest.mark.parametrize("exe", ["followers", "fleet"])
def test_followers_group_needs_a_scenario(repo, exe):
    path = repo / "ros2_ws" / "install" / "usv_formation" / "lib" / "usv_formation" / exe
    r = subprocess.run([str(path)], capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and f"{exe}: parameter 'scenario' is required" in r.stderr


def test_fleet_run_through_the_script_equals_headless(repo, tmp_path):
    """Ten followers abreast, steered by one fleet node: the headless numbers, bit for bit."""
    from usv_formation.generate import generate
    import yaml
    data = generate(repo / "scenarios" / "straight_triangle.yaml", 10, "line", 3.0)
    data["duration"] = 4.0
    p = tmp_path / "line10.yaml"
    p.write_text(yaml.safe_dump(data, sort_keys=False))
    r = _run(repo, p, "--fleet", "--no-record", "--out", tmp_path / "out")
    assert r.returncode == 0, r.stderr[-3000:]
    ros = json.loads((tmp_path / "out" / "metrics.json").read_text())
    assert all(v == 0 for v in ros["missed_steps"].values())
    assert_same_metrics(ros, run_headless(load_scenario(p)).metrics, tol=0.0)
    logs = tmp_path / "out" / "logs"
    assert (logs / "fleet.log").exists() and not (logs / "follower_1.log").exists()
    assert "steered by a fleet node: follower_1" in (logs / "simulator.log").read_text()
    assert not _no_orphans()


def test_fleet_leader_run_is_two_processes_and_equals_headless(repo, tmp_path, line_path):
    p = tmp_path / "short.yaml"
    p.write_text(f"base: {line_path}\nduration: 4.0\n")
    r = _run(repo, p, "--fleet-leader", "--no-record", "--out", tmp_path / "out")
    assert r.returncode == 0, r.stderr[-3000:]
    ros = json.loads((tmp_path / "out" / "metrics.json").read_text())
    assert all(v == 0 for v in ros["missed_steps"].values())
    assert_same_metrics(ros, run_headless(load_scenario(p)).metrics, tol=0.0)
    assert sorted(f.name for f in (tmp_path / "out" / "logs").iterdir()) == ["fleet.log", "simulator.log"]
    assert not _no_orphans()


def test_cpus_pins_every_node(repo, tmp_path, line_path):
    p = tmp_path / "short.yaml"
    p.write_text(f"base: {line_path}\nduration: 2.0\n")
    r = _run(repo, p, "--no-record", "--out", tmp_path / "out", env={"USV_CPUS": "0"})
    assert r.returncode == 0, r.stderr[-3000:]
    info = json.loads((tmp_path / "out" / "run_info.json").read_text())
    assert all(v == 0 for v in info["missed_steps"].values())
    for node in ("leader", "follower_1", "follower_2"):
        assert "CPUs [0]" in (tmp_path / "out" / "logs" / f"{node}.log").read_text(), node
    assert_same_metrics(json.loads((tmp_path / "out" / "metrics.json").read_text()),
                        run_headless(load_scenario(p)).metrics, tol=0.0)


@pytest.mark.parametrize("cpus, expect", [("x", "USV_CPUS must be a CPU list"), ("0,", "USV_CPUS must be a CPU list"),
                                          ("4096", "USV_CPUS=4096: not CPUs this machine lets us use")])
def test_cpus_refuses_what_is_not_a_cpu_list(repo, cpus, expect):
    r = _run(repo, "scenarios/straight_triangle.yaml", env={"USV_CPUS": cpus})
    assert r.returncode == 2 and expect in r.stderr


@pytest.mark.parametrize("env, expect", [({}, "(SCHED_OTHER, nice 10)"), ({"USV_RECORDER_NICE": "7"}, "(SCHED_OTHER, nice 7)"),
                                         ({"USV_RECORDER_NICE": "idle"}, "(SCHED_IDLE, nice 0)")])
def test_recorder_runs_at_the_priority_asked(repo, tmp_path, line_path, env, expect):
    p = tmp_path / "short.yaml"
    p.write_text(f"base: {line_path}\nduration: 1.0\n")
    r = _run(repo, p, "--out", tmp_path / "out", env=env)
    assert r.returncode == 0, r.stderr[-3000:]
    assert expect in (tmp_path / "out" / "logs" / "recorder.log").read_text()
    assert read_bag(tmp_path / "out" / "straight_triangle.mcap").complete


@pytest.mark.skipif(bool(fifo_unavailable(10)), reason="SCHED_FIFO needs root or CAP_SYS_NICE")
def test_rt_priority_runs_the_nodes_under_sched_fifo(repo, tmp_path, line_path):
    """USV_RT_PRIORITY=10: the nodes run under SCHED_FIFO 10, the recorder stays at nice 10, and
    the numbers are the headless run's."""
    p = tmp_path / "short.yaml"
    p.write_text(f"base: {line_path}\nduration: 2.0\n")
    r = _run(repo, p, "--out", tmp_path / "out", env={"USV_RT_PRIORITY": "10"})
    assert r.returncode == 0, r.stderr[-3000:]
    info = json.loads((tmp_path / "out" / "run_info.json").read_text())
    assert all(v == 0 for v in info["missed_steps"].values())
    assert "(SCHED_OTHER, nice 10)" in (tmp_path / "out" / "logs" / "recorder.log").read_text()
    for node in ("leader", "follower_1", "follower_2"):
        assert "SCHED_FIFO 10" in (tmp_path / "out" / "logs" / f"{node}.log").read_text(), node
    assert_same_metrics(json.loads((tmp_path / "out" / "metrics.json").read_text()),
                        run_headless(load_scenario(p)).metrics, tol=0.0)
    assert read_bag(tmp_path / "out" / "straight_triangle.mcap").complete
    assert not _no_orphans()


def test_rt_priority_says_when_sched_fifo_is_refused(repo, tmp_path):
    """A chrt that refuses (as for a user without CAP_SYS_NICE): one line, nothing started."""
    fake = tmp_path / "bin"
    fake.mkdir()
    (fake / "chrt").write_text("#!/bin/sh\necho 'chrt: failed to set pid 0 policy: Operation not permitted' >&2\nexit 1\n")
    (fake / "chrt").chmod(0o755)
    r = _run(repo, "scenarios/straight_triangle.yaml", "--out", tmp_path / "out", timeout=120,
             env={"PATH": f"{fake}:{os.environ['PATH']}", "USV_RT_PRIORITY": "10"})
    assert r.returncode == 2 and "USV_RT_PRIORITY=10: SCHED_FIFO refused (needs root or CAP_SYS_NICE)" in r.stderr, r.stderr
    assert not _no_orphans() and not (tmp_path / "out" / "metrics.json").exists()


def test_a_recorder_that_does_not_exit_does_not_hang_the_run(repo, tmp_path, line_path):
    """The recorder's process finalizes the bag, then lingers and ignores SIGINT (as one
    hung in Fast DDS's shutdown did once in a full test run): run_scenario.sh kills it
    5 s after asking it to stop, says so, and exits with the run's status."""
    fake = tmp_path / "bin"
    fake.mkdir()
    # `nice -n 10 recorder ...` is how the recorder starts: run it, then hang ignoring SIGINT
    linger = f"usv-lingering-recorder-{os.getpid()}"     # its name in ps
    (fake / "nice").write_text(f"#!/bin/bash\nshift 2\n\"$@\"\ntrap '' INT TERM\nexec -a {linger} sleep 600\n")
    (fake / "nice").chmod(0o755)
    p = tmp_path / "short.yaml"
    p.write_text(f"base: {line_path}\nduration: 3.0\n")
    r = _run(repo, p, "--out", tmp_path / "out", timeout=120, env={"PATH": f"{fake}:{os.environ['PATH']}"})
    assert r.returncode == 0, r.stderr[-2000:]
    assert "the recorder had not exited 5 s after SIGINT: killed it" in r.stderr
    assert read_bag(tmp_path / "out" / "straight_triangle.mcap").complete
    ps = subprocess.run(["ps", "-eo", "args"], capture_output=True, text=True).stdout
    assert not _no_orphans() and linger not in ps


def _alive(pid: int) -> bool:
    """True while `pid` runs (a zombie waiting for its reaper counts as ended)."""
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()[0] != "Z"
    except FileNotFoundError:
        return False


def _kill_script_mid_run(repo, args, env, log, started, after_kill=lambda: None):
    """Start run_scenario.sh ARGS, wait until `log` holds `started`, SIGKILL the script and
    call after_kill().  Returns its child processes, and those of them still running 30 s
    later (each then killed, so that nothing is left behind whatever the outcome)."""
    script = subprocess.Popen([str(repo / "scripts" / "run_scenario.sh"), *map(str, args)], cwd=repo,
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=dict(os.environ, **env))
    try:
        deadline = time.monotonic() + 120
        while not (log.exists() and started in log.read_text()):
            assert time.monotonic() < deadline and script.poll() is None, "the run did not start"
            time.sleep(0.2)
        time.sleep(1.0)
        children = [int(c) for c in subprocess.run(["pgrep", "-P", str(script.pid)], capture_output=True,
                                                   text=True).stdout.split()]
    finally:
        script.kill()
        script.wait()
    after_kill()
    deadline = time.monotonic() + 30
    while any(_alive(c) for c in children) and time.monotonic() < deadline:
        time.sleep(0.2)
    left = [open(f"/proc/{c}/cmdline").read().replace("\0", " ")[:120] for c in children if _alive(c)]
    for c in children:
        if _alive(c):
            os.kill(c, 9)
    return children, left


def test_nodes_end_when_the_script_is_killed(repo, tmp_path, line_path):
    """A SIGKILL of run_scenario.sh itself (a test's or the bench's timeout) gives its trap no
    chance: every process it started asked Linux to end it with the script (PR_SET_PDEATHSIG)
    and ends within seconds, the recorder with a whole bag."""
    p = tmp_path / "long.yaml"
    p.write_text(f"base: {line_path}\nduration: 600.0\n")
    out = tmp_path / "out"
    children, left = _kill_script_mid_run(repo, [p, "--out", out], {},
                                          out / "logs" / "recorder.log", "ready")   # every node up, stepping
    assert len(children) >= 6          # the reaper, recorder, leader, 2 followers, simulator
    assert not left, f"still running after their script was killed: {left}"
    assert read_bag(out / "straight_triangle.mcap").complete


def test_a_process_that_ignores_sigterm_is_killed_after_its_script(repo, tmp_path, line_path):
    """A process that SIGTERM does not end (as one hung inside Fast DDS's shared-memory
    transport, docs/reliability.md) outlives a killed script's SIGTERM: the script's reaper
    SIGKILLs it 5 s after the script is gone.  A fake `nice` stands in for the recorder."""
    fake = tmp_path / "bin"
    fake.mkdir()
    hung = f"usv-hung-recorder-{os.getpid()}"
    (fake / "nice").write_text(f"#!/bin/bash\ntrap '' INT TERM\nexec -a {hung} sleep 600\n")
    (fake / "nice").chmod(0o755)
    p = tmp_path / "long.yaml"
    p.write_text(f"base: {line_path}\nduration: 600.0\n")
    out = tmp_path / "out"
    tmp = Path(os.environ.get("TMPDIR", "/tmp"))
    pidfiles = set(tmp.glob("usv_run_pids.*"))
    ps = lambda: subprocess.run(["ps", "-eo", "args"], capture_output=True, text=True).stdout  # noqa: E731

    def still_there():                 # SIGTERM ignored: the hung process outlives it
        time.sleep(2.0)
        assert hung in ps()
    _, left = _kill_script_mid_run(repo, [p, "--out", out], {"PATH": f"{fake}:{os.environ['PATH']}"},
                                   out / "logs" / "simulator.log", "waiting for", after_kill=still_there)
    assert not left and hung not in ps()
    assert set(tmp.glob("usv_run_pids.*")) <= pidfiles        # the reaper went through its list and ended


def _take_domains(repo, tmp_path, n=1, hold=()):
    """The launcher's domain choice in n processes in a row, while this test holds the ids
    in `hold`: each process's (stdout: the id it took, stderr, return code)."""
    import fcntl
    import sys
    lockdir = tmp_path / "usv_formation_domains"
    lockdir.mkdir(exist_ok=True)
    held = [open(lockdir / f"{i}.lock", "w") for i in hold]
    for f in held:
        fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
    take = ("import sys\nfrom usv_formation.launcher import take_free_domain\n"
            "try:\n    print(take_free_domain()[0])\n"
            "except RuntimeError as exc:\n    sys.exit(f'error: {exc}')\n")
    try:
        runs = [subprocess.run([sys.executable, "-c", take], env=dict(os.environ, TMPDIR=str(tmp_path)),
                               capture_output=True, text=True, timeout=30) for _ in range(n)]
    finally:
        for f in held:
            f.close()
    return [(r.stdout.strip(), r.stderr.strip(), r.returncode) for r in runs]


def test_runs_take_domain_ids_in_turn(repo, tmp_path):
    """A run without ROS_DOMAIN_ID: each takes the first free id of 1..100
    after the one the run before took, so consecutive runs do not share a domain."""
    ids = lambda *a, **k: [out for out, _, _ in _take_domains(repo, tmp_path, *a, **k)]  # noqa: E731
    assert ids(3) == ["1", "2", "3"]
    assert ids(1, hold=(4, 5)) == ["6"]                   # held by other runs: skipped
    (tmp_path / "usv_formation_domains" / "last").write_text("99\n")
    assert ids(3) == ["100", "1", "2"]                    # wraps after 100
    for junk in ("08", "abc", "101", ""):
        (tmp_path / "usv_formation_domains" / "last").write_text(junk)
        assert ids(1) == ["1"], junk
    [(out, err, rc)] = _take_domains(repo, tmp_path, 1, hold=range(1, 101))
    assert rc == 1 and out == "" and err.startswith("error: no free ROS_DOMAIN_ID in 1..100")


@pytest.mark.parametrize("bench_sigint", ["default", "ignored"])
def test_bench_stops_a_stuck_run_instead_of_waiting_for_ever(tmp_path, bench_sigint):
    """bench.py's runs have a wall-time bound: a run_scenario.sh that never ends (nodes
    stuck in Fast DDS, docs/reliability.md) is interrupted and named in the error; also
    when the bench itself has SIGINT ignored (started with `nohup ... &`), which its
    children would inherit (a bash script cannot trap a signal ignored at its start)."""
    import signal
    from tools.perf.bench import multiprocess_rtf
    fake = tmp_path / "repo" / "scripts"
    fake.mkdir(parents=True)
    (fake / "run_scenario.sh").write_text("#!/bin/bash\ntrap 'echo interrupted; kill $!; exit 130' INT\nsleep 600 & wait\n")
    (fake / "run_scenario.sh").chmod(0o755)
    t0 = time.monotonic()
    before = signal.signal(signal.SIGINT, signal.SIG_IGN if bench_sigint == "ignored" else signal.default_int_handler)
    try:
        with pytest.raises(RuntimeError, match=r"still running after 2 s: stopped"):
            multiprocess_rtf(tmp_path / "repo", tmp_path / "case.yaml", tmp_path, timeout_s=2.0)
    finally:
        signal.signal(signal.SIGINT, before)
    assert time.monotonic() - t0 < 30                         # the SIGINT stopped it, not the kill 30 s later
    assert "interrupted" in (tmp_path / "mp_case_events" / "run.log").read_text()


FLAKY_RUN = """#!/bin/bash
# a run_scenario.sh that fails the first N times it is called, then reports 5x
while [ $# -gt 0 ]; do [ "$1" = --out ] && out="$2"; shift; done
calls=$(( $(cat "$out.calls" 2>/dev/null || echo 0) + 1 )); echo $calls > "$out.calls"
[ $calls -gt {fails} ] || {{ echo "a log line"; echo "[run] error: node failed (call $calls)"; echo "after"; exit 1; }}
echo '{{"real_time_factor": 5.0}}' > "$out/run_info.json"
"""


@pytest.mark.parametrize("fails, value, lost", [(0, 5.0, []), (1, 5.0, []), (2, None, ["k"])])
def test_bench_runs_a_failed_measurement_once_more_then_goes_on(tmp_path, fails, value, lost):
    """bench.py: a run that fails is run again (RETRIES); one that fails every time gives
    None, its key in `lost` and every attempt's error, instead of ending the bench."""
    from tools.perf.bench import RETRIES, Attempts, multiprocess_rtf
    assert RETRIES == 1
    fake = tmp_path / "repo" / "scripts"
    fake.mkdir(parents=True)
    (fake / "run_scenario.sh").write_text(FLAKY_RUN.format(fails=fails))
    (fake / "run_scenario.sh").chmod(0o755)
    attempts = Attempts()
    assert attempts("k", multiprocess_rtf, tmp_path / "repo", tmp_path / "case.yaml", tmp_path) == value
    assert attempts.lost == lost
    assert [(f["key"], f["attempt"]) for f in attempts.failures] == [("k", i + 1) for i in range(min(fails, 2))]
    # the script's own error line leads the message (bench prints that first line as it goes)
    assert all(f["error"].splitlines()[0].startswith(f"run_scenario.sh {tmp_path / 'case.yaml'} failed (1): "
                                                     f"node failed (call {f['attempt']}); logs in ")
               for f in attempts.failures)


def test_bench_does_not_take_a_degraded_run_for_a_measurement(tmp_path):
    """A run the simulator finished without some vessels (nodes hung at start-up, zero
    thrust for them) exits 0, but its real-time factor is not the graph's: a failure."""
    from tools.perf.bench import Attempts, multiprocess_rtf
    fake = tmp_path / "repo" / "scripts"
    fake.mkdir(parents=True)
    (fake / "run_scenario.sh").write_text(
        "#!/bin/bash\nwhile [ $# -gt 0 ]; do [ \"$1\" = --out ] && out=\"$2\"; shift; done\n"
        "echo '{\"real_time_factor\": 5.0}' > \"$out/run_info.json\"\n"
        "echo '{\"missed_steps\": {\"leader\": 1, \"follower_1\": 0, \"follower_4\": 600}}' > \"$out/metrics.json\"\n")
    (fake / "run_scenario.sh").chmod(0o755)
    attempts = Attempts()
    assert attempts("k", multiprocess_rtf, tmp_path / "repo", tmp_path / "case.yaml", tmp_path) is None
    assert len(attempts.failures) == 2
    assert "degraded, 2 vessels missed steps (follower_4 600, leader 1)" in attempts.failures[0]["error"]


def test_bench_report_prints_failed_measurements_and_names_them():
    """A bench whose every run failed still prints its whole table, 'failed' in each cell."""
    from collections import defaultdict
    from tools.perf.bench import report
    res = defaultdict(lambda: None, montecarlo_run_duration_s=200.0, failed_keys=["followers_50_rtf"],
                      failed_attempts=[{"key": "followers_50_rtf", "attempt": 1, "error": "stuck"},
                                       {"key": "followers_50_rtf", "attempt": 2, "error": "stuck"},
                                       {"key": "followers_2_rtf", "attempt": 1, "error": "stuck"}])
    text = report(res, 60.0)
    assert "headless core, C kernels" in text and "recorder_overhead_pct failed" in text
    assert "failed every attempt, no value: followers_50_rtf" in text
    assert "failed, then measured on the next attempt: followers_2_rtf" in text


def test_fleet_and_grouped_followers_are_one_or_the_other(repo):
    r = _run(repo, "scenarios/straight_triangle.yaml", "--fleet", "--no-record", "--group-followers")
    assert r.returncode == 2 and "--fleet and --group-followers: choose one" in r.stderr


def test_cpu_latency_held_asks_for_zero_and_says_why_it_cannot(tmp_path, monkeypatch):
    """bench.py's chain probe holds the bound in-process: cpu_latency.held()."""
    from tools.perf import cpu_latency
    dev = tmp_path / "cpu_dma_latency"
    dev.write_bytes(struct.pack("<i", 2_000_000_000))
    monkeypatch.setenv("USV_CPU_LATENCY_DEVICE", str(dev))
    assert cpu_latency.current_us() == 2_000_000_000
    with cpu_latency.held():
        assert cpu_latency.current_us() == 0
    monkeypatch.setenv("USV_CPU_LATENCY_DEVICE", str(tmp_path / "missing"))
    assert cpu_latency.current_us() is None
    with pytest.raises(cpu_latency.Unavailable, match="cannot hold .*missing: No such file or directory"):
        with cpu_latency.held():
            pass


def test_repeat_test_counts_passes_and_failures(repo, tmp_path):
    ok = "tests/test_blocks.py::test_observer_stable_for_any_bandwidth"
    r = subprocess.run([str(repo / "tools" / "perf" / "repeat_test.sh"), "-n", "2", ok], cwd=repo,
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "run 2 of 2: passed" in r.stdout and f"2 of 2 runs passed: {ok}" in r.stdout
    bad = tmp_path / "test_always_fails.py"
    bad.write_text("def test_fails():\n    assert False\n")
    r = subprocess.run([str(repo / "tools" / "perf" / "repeat_test.sh"), "-n", "2", str(bad)], cwd=repo,
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 1 and "0 of 2 runs passed" in r.stdout and "run 1 of 2: FAILED" in r.stdout
    log = r.stdout.split("FAILED (")[1].split(")")[0]
    assert "assert False" in open(log).read()
    r = subprocess.run([str(repo / "tools" / "perf" / "repeat_test.sh"), "-n", "0", ok], cwd=repo,
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and "-n must be a whole number >= 1, got '0'" in r.stderr


def test_a_simulator_started_alone_says_what_it_waits_for(repo, line_path):
    """A node started by hand with no peers: a line every 5 s naming the vessels without a
    controller, then the start without them (zero thrust) after startup_timeout_s."""
    from rosutil import private_domain
    sim = repo / "ros2_ws" / "install" / "usv_sim" / "lib" / "usv_sim" / "simulator"
    with private_domain() as domain:
        r = subprocess.run([str(sim), "--ros-args", "-p", f"scenario:={line_path}", "-p", "startup_timeout_s:=6",
                            "-p", "steps:=5"], env=dict(os.environ, ROS_DOMAIN_ID=str(domain)),
                           capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr[-2000:]
    assert "waiting for the controllers of leader, follower_1, follower_2" in r.stderr
    assert "starting without controller(s) for leader, follower_1, follower_2" in r.stderr


def test_a_recorded_real_time_run_ends_quietly(repo, tmp_path, line_path):
    """In real time a last message in flight is normal: the recorder finalizes once the
    topics go quiet after the end, with no warning about missing messages."""
    p = tmp_path / "short.yaml"
    p.write_text(f"base: {line_path}\nduration: 2.0\n")
    r = _run(repo, p, "--realtime", "2", "--out", tmp_path / "out")
    assert r.returncode == 0, r.stderr[-3000:]
    log = (tmp_path / "out" / "logs" / "recorder.log").read_text()
    assert "wrote" in log and "fewer than" not in log, log
    assert read_bag(tmp_path / "out" / "straight_triangle.mcap").complete
