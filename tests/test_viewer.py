"""The live viewer (run_scenario.sh --view, view.sh): what a Foxglove client receives, and
that the run is the same with or without it, a client gone or the viewer killed."""
import json
import math
import os
import re
import signal
import socket
import subprocess
import threading
import time
from pathlib import Path

import pytest

from tools.perf.foxglove_client import Client
from test_ros_graph import assert_same_metrics
from usv_formation.bag.reader import read_bag
from usv_formation.core.runner import run_headless
from usv_formation.scenario import load_scenario
from usv_formation.viewer import Decimator, ViewError, check_address, exposure_note, served

URL = re.compile(r"\[view\] Foxglove: open (ws://\S+)")


class LiveRun:
    """run_scenario.sh ARGS --view --view-port 0 in the background; its stderr kept, and the
    viewer's address once it is printed."""

    def __init__(self, repo: Path, *args):
        self.p = subprocess.Popen([str(repo / "scripts" / "run_scenario.sh"), *map(str, args), "--view",
                                   "--view-port", "0"], cwd=repo, stdout=subprocess.PIPE,
                                  stderr=subprocess.PIPE, text=True, env=dict(os.environ, USV_PROGRESS_PERIOD="0.2"))
        self.err: list[str] = []
        self.url_ready = threading.Event()
        self.url = ""
        self.out = ""
        self.reader = threading.Thread(target=self._read, daemon=True)
        self.reader.start()

    def _read(self) -> None:
        for line in self.p.stderr:
            self.err.append(line)
            m = URL.search(line)
            if m and not self.url:
                self.url = m.group(1)
                self.url_ready.set()

    def wait_url(self, timeout: float = 60) -> str:
        assert self.url_ready.wait(timeout), "".join(self.err)[-3000:]
        return self.url

    def wait_progress(self, timeout: float = 60) -> None:
        """Until the simulator reports its first progress line (it is stepping)."""
        deadline = time.monotonic() + timeout
        while not any("real-time factor" in line for line in self.err):
            assert time.monotonic() < deadline and self.p.poll() is None, "".join(self.err)[-3000:]
            time.sleep(0.05)

    def finish(self, timeout: float = 300) -> int:
        """The exit code, once the run ended and all its stderr is read (by the reader alone)."""
        self.out = self.p.stdout.read()
        self.p.wait(timeout=timeout)
        self.reader.join(timeout=30)
        return self.p.returncode

    def stderr(self) -> str:
        return "".join(self.err)


def _short(tmp_path: Path, base: Path, duration: float) -> Path:
    p = tmp_path / "short.yaml"
    p.write_text(f"base: {base}\nduration: {duration}\n")
    return p


@pytest.fixture(scope="module")
def live(repo, tmp_path_factory, line_path):
    """One lock-step run with --view, a client subscribed to everything from the start to the end."""
    tmp = tmp_path_factory.mktemp("live")
    scenario = _short(tmp, line_path, 40.0)
    run = LiveRun(repo, scenario, "--out", tmp / "out", "--no-lvtd")
    client = Client(run.wait_url())
    rc = run.finish()
    client.close()
    return dict(rc=rc, run=run, client=client, scenario=scenario, out=tmp / "out",
                bag=read_bag(tmp / "out" / "straight_triangle_nolvtd.mcap"))


def test_a_client_gets_the_runs_topics_as_recorded(live):
    assert live["rc"] == 0, live["run"].stderr()[-3000:]
    client, bag = live["client"], live["bag"]
    assert client.server_info["op"] == "serverInfo"
    assert client.server_info["capabilities"] == []         # read only: no client publishing, no services
    vessels = ("leader", "follower_1", "follower_2")
    want = {"/scene", "/simulator/truth"} | {f"/{v}/{t}" for v in vessels for t in ("control_terms", "cmd_wrench")}
    topics = client.topics()
    assert set(topics) == want, sorted(topics)
    assert topics["/scene"]["schemaName"] == "visualization_msgs/msg/MarkerArray"
    assert topics["/simulator/truth"]["schemaName"] == "sensor_msgs/msg/JointState"
    got = client.received()
    assert client.error is None, repr(client.error)
    recorded = {topic: dict(msgs) for topic, msgs in bag.messages.items()}
    by_topic: dict[str, list[int]] = {}
    for topic, t, payload in got:
        # the very bytes the bag holds at that log time (the simulation time of the stamp)
        assert recorded[topic][t] == payload, (topic, t)
        by_topic.setdefault(topic, []).append(t)
    for topic in want:
        stamps = by_topic.get(topic, [])
        # the newest, 20 times a wall second: a few a second over the ~7 wall seconds of the 40 s run
        assert len(stamps) > 50, (topic, {k: len(v) for k, v in by_topic.items()}, client.status, len(got))
        assert len({s // 100_000_000 for s in stamps}) == len(stamps), topic      # at most one per 0.1 s


def test_the_advertised_schemas_decode_the_values_of_the_run(live):
    client = live["client"]
    got = client.received()
    names = [v.name for v in load_scenario(live["scenario"]).vessels]
    t, payload = next((t, p) for topic, t, p in got if topic == "/simulator/truth" and t >= 20_000_000_000)
    truth = client.decode("/simulator/truth", payload)
    assert truth.header.stamp.sec * 10**9 + truth.header.stamp.nanosec == t
    # the truth of the headless run at that step (ROS and headless agree to the bit)
    h = run_headless(load_scenario(live["scenario"]), lvtd=False)
    k = round(t / 1e7)
    values = dict(zip(truth.name, truth.position))
    for i, v in enumerate(names):
        assert values[f"{v}/x"] == pytest.approx(h.series[k, i, 0], abs=1e-9)
        assert values[f"{v}/psi"] == pytest.approx(h.series[k, i, 2], abs=1e-9)
    t, payload = next((t, p) for topic, t, p in got if topic == "/scene" and t >= 20_000_000_000)
    scene = client.decode("/scene", payload)
    hulls = {m.ns: m for m in scene.markers if m.ns.endswith("/hull")}
    k = round(t / 1e7)
    for i, v in enumerate(names):
        bow = hulls[f"{v}/hull"].points[0]           # the outline starts at the bow
        dx, dy = bow.x - h.series[k, i, 0], bow.y - h.series[k, i, 1]
        assert math.hypot(dx, dy) > 0.1
        assert math.remainder(math.atan2(dy, dx) - h.series[k, i, 2], 2 * math.pi) == pytest.approx(0.0, abs=1e-6)
    cmd = client.decode("/follower_1/cmd_wrench", next(p for topic, _, p in got if topic == "/follower_1/cmd_wrench"))
    assert abs(cmd.wrench.force.x) <= 40.0 + 1e-9            # the paper's force limit


def test_a_client_that_leaves_mid_run_changes_nothing(repo, tmp_path, line_path):
    scenario = _short(tmp_path, line_path, 60.0)
    run = LiveRun(repo, scenario, "--out", tmp_path / "out", "--no-lvtd", "--no-record")
    client = Client(run.wait_url())
    run.wait_progress()
    deadline = time.monotonic() + 30
    while not client.received() and time.monotonic() < deadline:
        time.sleep(0.02)
    client.close()
    assert run.p.poll() is None, "the run ended before the client left"   # gone while the run goes on
    assert run.finish() == 0, run.stderr()[-3000:]
    assert client.received(), "the client got nothing before it left"
    ros = json.loads((tmp_path / "out" / "metrics.json").read_text())
    assert_same_metrics(ros, run_headless(load_scenario(scenario), lvtd=False).metrics)


def test_the_viewer_alone_serves_a_replayed_bag(repo, live):
    """view.sh next to replay.sh on a domain of their own: the bag's scene, as recorded."""
    from rosutil import private_domain
    bag = live["out"] / "straight_triangle_nolvtd.mcap"
    with private_domain() as domain:
        env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
        view = subprocess.Popen([str(repo / "scripts" / "view.sh"), "--port", "0", "--scenario", str(live["scenario"])],
                                cwd=repo, env=env,
                                stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        try:
            url = ""
            for line in view.stdout:
                m = URL.search(line)
                if m:
                    url = m.group(1)
                    break
            assert url, "view.sh printed no address"
            client = Client(url)
            r = subprocess.run([str(repo / "scripts" / "replay.sh"), str(bag), "--rate", "20", "--wait-for", "1",
                                "--topic", "/scene"], cwd=repo, env=env, capture_output=True, text=True, timeout=120)
            assert r.returncode == 0, r.stderr[-2000:]
            time.sleep(0.5)
            client.close()
        finally:
            view.send_signal(signal.SIGINT)
            view.wait(timeout=20)
    got = [(t, p) for topic, t, p in client.received() if topic == "/scene"]
    recorded = dict(live["bag"].messages["/scene"])
    assert len(got) > 20                             # 20 a wall second, over the replay's 2 s
    assert all(recorded[t] == p for t, p in got)


def _child(parent: int, word: str) -> int:
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
            cmd = (stat.parent / "cmdline").read_bytes().replace(b"\0", b" ").decode()
        except OSError:
            continue
        if int(fields[1]) == parent and word in cmd:
            return int(stat.parent.name)
    raise AssertionError(f"no child of {parent} runs {word}")


def test_a_viewer_killed_mid_run_changes_nothing(repo, tmp_path, line_path):
    scenario = _short(tmp_path, line_path, 60.0)
    run = LiveRun(repo, scenario, "--out", tmp_path / "out", "--no-lvtd")
    Client(run.wait_url())                           # a client, left connected
    run.wait_progress()
    os.kill(_child(run.p.pid, "lib/usv_formation/viewer"), signal.SIGKILL)
    assert run.p.poll() is None, "the run ended before the viewer was killed"
    assert run.finish() == 0, run.stderr()[-3000:]
    assert "the viewer stopped during the run (exit -9" in run.stderr()
    ros = json.loads((tmp_path / "out" / "metrics.json").read_text())
    assert_same_metrics(ros, run_headless(load_scenario(scenario), lvtd=False).metrics)
    assert read_bag(tmp_path / "out" / "straight_triangle_nolvtd.mcap").problems == []


@pytest.mark.unit
def test_the_decimator_keeps_one_message_per_period():
    d = Decimator(100)
    kept = [t for t in range(0, 1000, 10) if d.keep("/a", t)]
    assert kept == list(range(0, 1000, 100))
    assert d.keep("/b", 5) and not d.keep("/b", 50) and d.keep("/b", 100)   # each topic on its own
    assert d.keep("/a", 0)                             # a stamp that goes back: a replay started again


@pytest.mark.unit
def test_the_served_topics():
    assert served("/scene") and served("/simulator/truth") and served("/follower_1/control_terms")
    assert served("/leader/cmd_wrench")
    assert not served("/leader/odom") and not served("/clock") and not served("/a/b/cmd_wrench")


@pytest.mark.unit
def test_bad_addresses_are_one_line():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        port = s.getsockname()[1]
        with pytest.raises(ViewError, match=f"port {port} on 127.0.0.1: in use"):
            check_address("127.0.0.1", port)
    with pytest.raises(ViewError, match="bind address '10.254.254.254': cannot listen there"):
        check_address("10.254.254.254", 0)
    with pytest.raises(ViewError, match="bind address 'no such host': not an address"):
        check_address("no such host", 0)
    with pytest.raises(ViewError, match="port 70000: must be in 0..65535"):
        check_address("127.0.0.1", 70000)
    assert exposure_note("127.0.0.1") == "" and exposure_note("localhost") == ""
    assert "not only on this machine" in exposure_note("0.0.0.0")


@pytest.mark.parametrize("args, expect", [
    (["--view-port", "x"], "--view-port must be a whole number in 0..65535 (0: any free port), got 'x'"),
    (["--view-port", "70000"], "--view-port must be a whole number in 0..65535"),
    (["--view-host", "0.0.0.0"], "--view-host and --view-port are for --view"),
    (["--view", "--in-process"], "--view serves a run of processes: not with --in-process"),
    (["--view", "--view-host", "10.254.254.254"], "error: --view: bind address '10.254.254.254': cannot listen there"),
])
def test_bad_view_options(repo, line_path, args, expect):
    r = subprocess.run([str(repo / "scripts" / "run_scenario.sh"), str(line_path), *args], cwd=repo,
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and expect in r.stderr, r.stderr
    assert "Traceback" not in r.stderr and "[run] scenario" not in r.stderr     # before any node started


def test_a_port_in_use_is_one_line(repo, line_path):
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        port = s.getsockname()[1]
        r = subprocess.run([str(repo / "scripts" / "run_scenario.sh"), str(line_path), "--view", "--view-port",
                            str(port)], cwd=repo, capture_output=True, text=True, timeout=120)
        v = subprocess.run([str(repo / "scripts" / "view.sh"), "--port", str(port)], cwd=repo,
                           capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and f"error: --view: port {port} on 127.0.0.1: in use" in r.stderr, r.stderr
    assert v.returncode == 2 and f"error: viewer: port {port} on 127.0.0.1: in use" in v.stderr, v.stderr
    assert len(v.stderr.strip().splitlines()) == 1, v.stderr


def _panels(content: dict) -> list[dict]:
    if content.get("type") == "panel":
        return [content]
    return [p for item in content.get("items", []) for p in _panels(item["content"])]


@pytest.mark.unit
@pytest.mark.parametrize("name", ["circle_parallel", "straight_triangle"])
def test_the_shipped_layouts_are_what_layout_sh_writes(repo, name):
    from usv_formation.layout import layout_json
    shipped = repo / "docs" / "foxglove" / f"{name}.json"
    assert shipped.read_text() == layout_json(load_scenario(repo / "scenarios" / f"{name}.yaml")), \
        f"{shipped} is stale: scripts/layout.sh scenarios/{name}.yaml --out {shipped.relative_to(repo)}"


def test_the_layout_reads_what_the_bag_and_the_viewer_both_have(live):
    """Every plotted value is on a topic both serve, at an index whose JointState name is the
    one its label gives."""
    from usv_formation.layout import layout_json
    layout = json.loads(layout_json(load_scenario(live["scenario"])))
    panels = _panels(layout["content"])
    kinds = sorted(p["panelType"] for p in panels)
    assert kinds == ["Plot"] * 6 + ["Table", "ThreeDee"]
    bag, served_topics = live["bag"], live["client"].topics()
    three_d = next(p for p in panels if p["panelType"] == "ThreeDee")
    assert list(three_d["config"]["topics"]) == ["/scene"] and three_d["config"]["followTf"] == "map"
    table = next(p for p in panels if p["panelType"] == "Table")
    assert table["config"]["topicPath"] in served_topics
    checked = 0
    for plot in (p for p in panels if p["panelType"] == "Plot"):
        for s in plot["config"]["paths"]:
            topic, field = s["value"].split(".", 1)
            assert topic in served_topics and bag.messages.get(topic), s["value"]
            msg = bag.decoded(topic)[-1][1]
            m = re.fullmatch(r"position\[(\d+)\]", field)
            if m:
                vessel, quantity = s["label"].split(" ")
                name = msg.name[int(m.group(1))]
                assert name == (f"{vessel}/{quantity}" if topic == "/simulator/truth" else quantity), (s, name)
            else:
                assert field in ("wrench.force.x", "wrench.torque.z"), field
            checked += 1
    assert checked == 3 * 2 + 3 + 3 + 3 * 3 * 2
