"""`run_scenario.sh --netns`: every node on a host of its own (network namespaces joined by a
bridge), and every namespace gone afterwards, whatever way the run ends."""
import json
import os
import signal
import subprocess
import time

import pytest

from rosutil import private_domain
from test_ros_graph import assert_same_metrics
from usv_formation.core.runner import run_headless
from usv_formation.netns import unavailable
from usv_formation.scenario import load_scenario

pytestmark = pytest.mark.skipif(bool(unavailable()), reason=unavailable() or "")


def _ours(tag: int) -> list[str]:
    """The namespaces and links of tag `tag` that exist now."""
    ns = subprocess.run(["ip", "netns", "list"], capture_output=True, text=True).stdout.split()
    links = subprocess.run(["ip", "-o", "link", "show"], capture_output=True, text=True).stdout
    return [n for n in ns if n.startswith(f"usv{tag}_")] + [w for w in links.split() if w.startswith(f"usv{tag}h")
                                                              or w.rstrip(":") == f"usvb{tag}"]


def _launch(repo, scen, out, domain, *args, wait=True):
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain))
    cmd = [str(repo / "scripts" / "run_scenario.sh"), str(scen), "--netns", "--out", str(out), *args]
    if wait:
        return subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=300)
    return subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)


def test_a_run_across_hosts_equals_the_headless_run_and_leaves_nothing(repo, tmp_path, line_path):
    """Simulator (with the recorder), leader and each follower in namespaces of their own,
    talking UDP over the bridge's subnet only: the lock-step run is the headless run, bit for
    bit, the bag's analysis too, and no namespace or link is left."""
    p = tmp_path / "short.yaml"
    p.write_text(f"base: {line_path}\nduration: 3.0\n")
    with private_domain() as domain:
        r = _launch(repo, p, tmp_path / "out", domain)
        left = _ours(domain)
    assert r.returncode == 0, r.stderr[-3000:]
    assert f"transport udp between 4 network namespaces on 10.200.{domain}.0/24" in r.stderr
    ros = json.loads((tmp_path / "out" / "metrics.json").read_text())
    assert_same_metrics(ros, run_headless(load_scenario(p)).metrics, tol=0.0)
    profile = (tmp_path / "out" / "logs" / "fastdds_hosts.xml").read_text()
    assert profile.count("<udpv4><address>10.200.") == 4 and "<useBuiltinTransports>false" in profile
    a = subprocess.run([str(repo / "scripts" / "analyze.sh"), str(tmp_path / "out" / "straight_triangle.mcap"),
                        "--out", str(tmp_path / "an"), "--no-figures"], capture_output=True, text=True, timeout=300)
    assert a.returncode == 0, a.stderr[-2000:]
    assert_same_metrics(json.loads((tmp_path / "an" / "metrics.json").read_text()), ros, tol=0.0)
    assert left == []


def test_a_namespace_that_cannot_be_made_is_one_line_and_leaves_nothing_of_ours(repo, tmp_path, line_path):
    p = tmp_path / "short.yaml"
    p.write_text(f"base: {line_path}\nduration: 1.0\n")
    with private_domain() as domain:
        taken = f"usv{domain}_follower_1"
        subprocess.run(["ip", "netns", "add", taken], check=True)
        try:
            r = _launch(repo, p, tmp_path / "out", domain)
            left = _ours(domain)
        finally:
            subprocess.run(["ip", "netns", "del", taken])
    assert r.returncode == 2, r.stderr
    assert r.stderr.startswith(f"error: --netns: making the namespace {taken}: ip netns add {taken}: "), r.stderr
    assert "(nothing left behind)" in r.stderr and len(r.stderr.strip().splitlines()) == 1
    assert left == [taken]                       # the one that was there before, not ours


@pytest.mark.parametrize("how", ["SIGINT", "SIGKILL"])
def test_a_stopped_or_killed_launcher_leaves_no_namespace(repo, tmp_path, line_path, how):
    """Ctrl-C: the launcher removes them as it stops; SIGKILL of the launcher: its reaper
    does, after the processes are gone."""
    p = tmp_path / "long.yaml"
    p.write_text(f"base: {line_path}\nduration: 200.0\n")
    with private_domain() as domain:
        run = _launch(repo, p, tmp_path / "out", domain, "--no-record", wait=False)
        log = tmp_path / "out" / "logs" / "simulator.log"
        end = time.monotonic() + 60
        while time.monotonic() < end and not (log.exists() and "lock-step" in log.read_text()):
            time.sleep(0.2)
        assert _ours(domain), "no namespaces while running"
        if how == "SIGINT":
            os.killpg(run.pid, signal.SIGINT)
        else:
            run.kill()                           # the launcher alone (bash execs it), not its children
        run.wait(timeout=60)
        end = time.monotonic() + 20
        while time.monotonic() < end and _ours(domain):
            time.sleep(0.25)
        left = _ours(domain)
    assert left == []


def test_in_real_time_the_link_runs_in_a_relay_between_the_hosts(repo, tmp_path, line_path):
    """--realtime with a scenario link: a relay on a host of its own passes the leader's
    state to each follower after the model's delay, drops what the model loses, and cuts
    it during the outage; the followers hold zero thrust while their state is stale and
    follow again when it comes back."""
    p = tmp_path / "rt.yaml"
    p.write_text(f"base: {line_path}\nduration: 6.0\nlink: {{delay: 0.1, loss: 0.1, outages: [[2.0, 2.0]], "
                 f"timeout: 0.5}}\n")
    with private_domain() as domain:
        r = _launch(repo, p, tmp_path / "out", domain, "--realtime", "2", "--no-record")
        left = _ours(domain)
    assert r.returncode == 0, r.stderr[-3000:]
    assert "between 5 network namespaces" in r.stderr         # simulator, leader, relay, two followers
    logs = tmp_path / "out" / "logs"
    assert "relaying /leader/formation_state to 2 followers: delay 0.1 s" in (logs / "link_relay.log").read_text()
    for f in ("follower_1", "follower_2"):
        text = (logs / f"{f}.log").read_text()
        stale = text.find("leader state stale")
        assert stale > 0 and text.find("leader state fresh: following", stale) > stale, text[-2000:]
    assert left == []
