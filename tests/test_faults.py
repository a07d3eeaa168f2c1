"""Faults in multi-process runs, through scripts/run_scenario.sh as a user runs it."""
import json
import os
import re
import signal
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest

from rosutil import private_domain
from usv_formation.analyze import load_run
from usv_formation.bag.reader import read_bag
from usv_formation.bag.topics import expected_topics
from usv_formation.scenario import load_scenario

REPO = Path(__file__).resolve().parents[1]
FOLLOWER = REPO / "ros2_ws" / "install" / "usv_formation" / "lib" / "usv_formation" / "follower"


def _pids(pattern: str) -> list[int]:
    r = subprocess.run(["pgrep", "-f", pattern], capture_output=True, text=True)
    return [int(p) for p in r.stdout.split()]


def _start_run(scen, out, domain, *args, env=None):
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), **(env or {}))
    return subprocess.Popen([str(REPO / "scripts" / "run_scenario.sh"), str(scen), "--out", str(out), *args],
                            env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)


def _wait_for(pattern, timeout=30.0):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if _pids(pattern):
            return
        time.sleep(0.1)
    raise TimeoutError(pattern)


def _wait_log(path: Path, text: str, timeout=60.0, after: int = 0):
    """Wait until `text` appears in the log past byte offset `after`."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if path.exists() and text in path.read_text()[after:]:
            return
        time.sleep(0.1)
    raise TimeoutError(f"'{text}' not in {path}")


@pytest.fixture
def scenario(tmp_path, line_path):
    def make(duration, **extra):
        p = tmp_path / f"fault_{duration:g}.yaml"
        p.write_text(f"base: {line_path}\nduration: {duration}\n" + "".join(f"{k}: {v}\n" for k, v in extra.items()))
        return p
    return make


@pytest.mark.parametrize("kill_after", ["2", "0.1"], ids=["after_2_s", "after_0.1_s"])
def test_killed_follower_degrades_then_rejoins(tmp_path, scenario, kill_after):
    """Killed at the first progress line: after 2 s of stepping, and within its first
    second (0.1 s), then restarted: it rejoins either way."""
    scen = scenario(120.0)
    out = tmp_path / "out"
    with private_domain() as domain:
        # over UDP: the replacement below starts while the simulator is stopped, and Fast DDS's
        # shared-memory transport can self-deadlock creating a node whose peer's port is not
        # served (its issue #6485, docs/reliability.md): both replacements of a killed follower
        # once hung so, with empty logs, in a fresh-clone run; the transport is not under test
        run = _start_run(scen, out, domain, "--step-timeout", "2.0",
                         env={"USV_PROGRESS_PERIOD": kill_after, "USV_TRANSPORT": "udp"})
        try:
            _wait_log(out / "logs" / "simulator.log", "real-time factor")
            victim = _pids(f"__ns:=/follower_2 -p scenario:={scen}")
            simulator = _pids(f"lib/usv_sim/simulator .*scenario:={scen}")
            assert len(victim) == 1 and len(simulator) == 1
            os.kill(victim[0], signal.SIGKILL)
            _wait_log(out / "logs" / "simulator.log", "marked degraded")
            # Hold the simulator while the replacement starts, so that the run cannot end
            # before it is up: the race is the machine's load, not what is under test.
            os.kill(simulator[0], signal.SIGSTOP)
            env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="SYSTEM_DEFAULT",
                       FASTRTPS_DEFAULT_PROFILES_FILE=str(REPO / "scripts" / "fastdds_udp.xml"))
            restart_log = out / "logs" / "follower_2.restarted.log"
            try:
                # A replacement started right after the SIGKILL has, once in many runs, failed to
                # create its node in rcl and then hung in Fast DDS's shutdown (docs/reliability.md):
                # that is start-up, not what is under test, so a second one is started then.
                for attempt in range(2):
                    with restart_log.open("a") as log:
                        restarted = subprocess.Popen([str(FOLLOWER), "--executor", "events", "--ros-args",
                                                      "-r", "__ns:=/follower_2", "-p", f"scenario:={scen}",
                                                      "-p", "use_sim_time:=true"], env=env,
                                                     stdout=log, stderr=subprocess.STDOUT)
                    try:
                        _wait_log(restart_log, "follower 'follower_2'", timeout=30.0)
                        break
                    except TimeoutError:
                        restarted.kill()
                        restarted.wait(timeout=10)
                        if attempt == 1:
                            raise
            finally:
                os.kill(simulator[0], signal.SIGCONT)
            stdout, stderr = run.communicate(timeout=240)
        finally:
            os.killpg(run.pid, signal.SIGINT) if run.poll() is None else None
            restarted.terminate() if "restarted" in dir() else None
        restarted.wait(timeout=10)
    assert run.returncode == 1, stderr[-2000:]                # a node failed ...
    assert "follower_2" in stderr and "stopped before the end" in stderr
    m = json.loads((out / "metrics.json").read_text())        # ... and the run still finished and reported
    missed = m["missed_steps"]
    # The others keep going. Under load a peer's SIGKILL can hold up another node's answer
    # past the step timeout once (seen in CI: the leader, 1 step at the kill); they rejoin.
    assert missed["leader"] <= 5 and missed["follower_1"] <= 5
    assert 0 < missed["follower_2"] < 12000
    assert "follower_2" in m["degraded"]
    assert m["vessels"]["leader"]["final_error_m"] < 0.2 and m["vessels"]["follower_1"]["final_error_m"] < 0.2
    assert "rejoined: follower_2" in (out / "logs" / "simulator.log").read_text()
    assert read_bag(out / "straight_triangle.mcap").complete


def test_ctrl_c_stops_everything_and_finalizes_the_bag(tmp_path, scenario):
    scen = scenario(200.0)
    out = tmp_path / "out"
    with private_domain() as domain:
        run = _start_run(scen, out, domain)
        _wait_log(out / "logs" / "simulator.log", "real-time factor")
        os.killpg(run.pid, signal.SIGINT)             # what Ctrl-C in a terminal does
        t0 = time.monotonic()
        _, stderr = run.communicate(timeout=30)
        elapsed = time.monotonic() - t0
    assert run.returncode == 130, stderr[-2000:]
    assert elapsed < 10
    assert not _pids(f"scenario:={scen}")
    bag = read_bag(out / "straight_triangle.mcap")
    assert bag.complete, bag.problems
    assert bag.count("/leader/odom") > 0
    # a quiet stop: no node prints a traceback, and the run says what the bag holds
    for log in (out / "logs").glob("*.log"):
        text = log.read_text()
        assert "Traceback" not in text and "[FATAL]" not in text and "Failed to publish" not in text, (log, text)
    assert re.search(r"\[run\] kept the partial bag .*straight_triangle\.mcap: [\d.]+ s of the 200 s run", stderr)
    a = subprocess.run([str(REPO / "scripts" / "analyze.sh"), str(out / "straight_triangle.mcap"), "--no-figures",
                        "--out", str(tmp_path / "an")], capture_output=True, text=True, timeout=120)
    assert a.returncode == 4 and "the run stopped early" in a.stderr, a.stderr


@pytest.mark.parametrize("priority", [{}, {"USV_RECORDER_NICE": "idle"}], ids=["nice10", "sched_idle"])
def test_stopped_recorder_holds_the_simulator(tmp_path, scenario, priority):
    """A stopped recorder (SIGSTOP: as starved as a process gets) makes the simulator wait
    for it: 5 s stopped at a few times real time is more steps than the publishers'
    1000-sample history. Nothing is lost, not even the messages in flight at the freeze
    (they were, with Fast DDS's 3 s heartbeat: docs/reliability.md), at the default nice 10
    or under SCHED_IDLE (which once lost a topic's tail here: docs/reliability.md)."""
    scen = scenario(40.0)
    out = tmp_path / "out"
    sim_log = out / "logs" / "simulator.log"
    with private_domain() as domain:
        # a progress line each second: on an idle machine the 40 s run can end in 3.4 s, before
        # the default first line at 5 s (a fresh-clone CI waited for it in vain)
        run = _start_run(scen, out, domain, env={**priority, "USV_PROGRESS_PERIOD": "1"})
        try:
            _wait_log(sim_log, "real-time factor")                     # stepping
            recorder = _pids(f"lib/usv_formation/recorder .*scenario:={scen}")
            assert len(recorder) == 1
            os.kill(recorder[0], signal.SIGSTOP)
            try:
                _wait_log(sim_log, "waiting for the recorder")
                # 5 s, for a hold of at least 3 s: a slow recorder (SCHED_IDLE) may have made the
                # simulator wait before the stop, so the line above can be older than the stop,
                # and the hold that matters begins only once the simulator is 300 steps ahead
                time.sleep(5.0)
            finally:
                os.kill(recorder[0], signal.SIGCONT)
            _, stderr = run.communicate(timeout=240)
        finally:
            os.killpg(run.pid, signal.SIGINT) if run.poll() is None else None
    assert run.returncode == 0, stderr[-2000:]
    info = json.loads((out / "run_info.json").read_text())
    assert info["recorder_wait_s"] >= 3.0
    assert not any(json.loads((out / "metrics.json").read_text())["missed_steps"].values())
    bag = read_bag(out / "straight_triangle.mcap")
    assert bag.complete, bag.problems
    _, per_step = expected_topics(load_scenario(scen))
    # the hold keeps the recorder within 300 steps (without it, a whole stretch of steps
    # past the history would be missing on every topic), and the 0.1 s heartbeat repairs
    # what the freeze dropped: every step once on every per-step topic
    dt_ns = 10_000_000
    wrong = {}                  # every topic that is not one message per step, with what it holds
    for topic in sorted(per_step):
        steps = [(t + dt_ns // 2) // dt_ns for t, _ in bag.messages[topic]]
        if steps != list(range(4000)):
            wrong[topic] = (len(steps), sorted(set(range(4000)) - set(steps))[:5])
    # a loss of this kind has been seen (docs/reliability.md): keep what the nodes said about it
    assert not wrong, (wrong, (out / "logs" / "recorder.log").read_text()[-3000:])


def test_a_silent_follower_fails_a_lock_step_run(tmp_path, scenario):
    """A follower alive but silent (SIGSTOP; as a node hung inside Fast DDS) is stepped
    without, zero thrust, until the end: the run finishes and reports, and exits 1."""
    scen = scenario(20.0)
    out = tmp_path / "out"
    with private_domain() as domain:
        run = _start_run(scen, out, domain, "--step-timeout", "0.5", "--startup-timeout", "3", "--no-record")
        try:
            # stopped as soon as it runs: before its first answer, or soon after (the run
            # cannot end before the start-up or the step timeout has passed for it)
            pattern = f"__ns:=/follower_2 -p scenario:={scen}"
            _wait_for(pattern)
            [victim] = _pids(pattern)
            os.kill(victim, signal.SIGSTOP)
            stdout, stderr = run.communicate(timeout=240)
        finally:
            os.killpg(run.pid, signal.SIGINT) if run.poll() is None else None
    assert run.returncode == 1, stderr[-2000:]
    [line] = [x for x in stderr.splitlines() if x.startswith("[run] error: degraded: ")]
    assert "vessel(s) missed steps, zero thrust given meanwhile (follower_2 " in line    # the most missed first
    assert "follower_2" in stdout                             # the summary table still printed
    m = json.loads((out / "metrics.json").read_text())
    # under load a peer may miss a step at the stop (as at a kill, above); follower_2 misses the rest
    assert "follower_2" in m["degraded"] and m["missed_steps"]["follower_2"] > 1000
    assert not _pids(f"__ns:=/follower_2 -p scenario:={scen}")     # the stopped one was killed at the end


def test_realtime_stalled_leader_makes_followers_hold_then_recover(tmp_path, scenario):
    scen = scenario(40.0)
    out = tmp_path / "out"
    with private_domain() as domain:
        run = _start_run(scen, out, domain, "--realtime", "2", "--no-record")
        try:
            _wait_log(out / "logs" / "simulator.log", "real-time factor", timeout=60)
            leader = _pids(f"__ns:=/leader -p scenario:={scen}")
            assert len(leader) == 1
            log = out / "logs" / "follower_1.log"
            _wait_log(log, "leader state fresh: following", timeout=30)
            mark = len(log.read_text())
            os.kill(leader[0], signal.SIGSTOP)
            t_stop = time.monotonic()
            _wait_log(log, "leader state stale", timeout=10, after=mark)
            noticed = time.monotonic() - t_stop
            os.kill(leader[0], signal.SIGCONT)
            _wait_log(log, "leader state fresh: following", timeout=10, after=mark)
            _, stderr = run.communicate(timeout=120)
        finally:
            if run.poll() is None:
                os.killpg(run.pid, signal.SIGINT)
    assert run.returncode == 0, stderr[-2000:]
    assert noticed < 3.0                                  # leader_timeout_s = 1 s, plus log latency
    m = json.loads((out / "metrics.json").read_text())
    assert m["missed_steps"]["leader"] > 0               # its commands aged out while it was stopped


def test_realtime_lost_commands_give_zero_thrust_and_bounded_drift(tmp_path, scenario):
    scen = scenario(30.0)
    out = tmp_path / "out"
    with private_domain() as domain:
        run = _start_run(scen, out, domain, "--realtime", "2")
        try:
            _wait_log(out / "logs" / "simulator.log", "real-time factor", timeout=60)
            victim = _pids(f"__ns:=/follower_1 -p scenario:={scen}")
            os.kill(victim[0], signal.SIGKILL)
            _, stderr = run.communicate(timeout=120)
        finally:
            if run.poll() is None:
                os.killpg(run.pid, signal.SIGINT)
    assert run.returncode == 1                            # follower_1 stopped before the end
    m = json.loads((out / "metrics.json").read_text())
    assert m["missed_steps"]["follower_1"] > 0
    run_ = load_run(out / "straight_triangle.mcap")
    i = run_.names.index("follower_1")
    tail = run_.tau[-50:, i]                              # the last half second: nothing is steering it
    assert np.all(tail == 0.0)
    xy = run_.state[:, i, :2]
    # unpowered under 1 N mean surge disturbance it drifts slowly: stays within 10 m of its last pose
    k = len(xy) - len(tail) - 200
    assert np.hypot(*(xy[-1] - xy[k])) < 10.0
