"""Recording to rosbag2-compatible MCAP, reading back, analysis, replay, damaged files."""
import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from rosutil import private_domain
from test_ros_graph import assert_same_metrics
from usv_formation.analyze import load_run, metrics_of
from usv_formation.bag.definitions import DELIMITER, dependencies, full_definition, msg_text, stamp_reader
from usv_formation.bag.reader import BagError, bag_pieces, read_bag
from usv_formation.bag.topics import DIAGNOSTICS, expected_topics, selected_topics
from usv_formation.bag.writer import BagWriter
from usv_formation.core.runner import SERIES, run_headless
from usv_formation.inprocess import run_graph
from usv_formation.nodes.follower_node import FollowerNode
from usv_formation.nodes.recorder_node import RecorderNode, StepProgress
from usv_transport.cdr import stamp_ns
from usv_formation.scenario import load_scenario
from usv_transport.node import NodeSetupError
from usv_transport.messages import TRUTH_FIELDS
import rclpy
from rclpy.context import Context
from rclpy.parameter import Parameter

REPO = Path(__file__).resolve().parents[1]


def _slow_definition(type_name, seen=None):
    """Obvious reference: the .msg text, then each not-yet-seen dependency, recursively."""
    seen = set() if seen is None else seen
    text = msg_text(type_name)
    for dep in dependencies(type_name):
        if dep not in seen:
            seen.add(dep)
            text += "\n" + "=" * 80 + "\n" + f"MSG: {dep}\n" + _slow_definition(dep, seen)
    return text


@pytest.mark.parametrize("type_name", ["nav_msgs/msg/Odometry", "geometry_msgs/msg/WrenchStamped",
                                       "trajectory_msgs/msg/MultiDOFJointTrajectory", "std_msgs/msg/Float64MultiArray"])
def test_schema_text_holds_every_nested_type_once(type_name):
    text = full_definition(type_name)
    assert text == _slow_definition(type_name)
    names = [line[5:] for line in text.splitlines() if line.startswith("MSG: ")]
    assert len(names) == len(set(names))
    assert DELIMITER.strip() == "=" * 80
    if type_name == "nav_msgs/msg/Odometry":
        assert set(names) == {"std_msgs/msg/Header", "builtin_interfaces/msg/Time",
                              "geometry_msgs/msg/PoseWithCovariance", "geometry_msgs/msg/Pose",
                              "geometry_msgs/msg/Point", "geometry_msgs/msg/Quaternion",
                              "geometry_msgs/msg/TwistWithCovariance", "geometry_msgs/msg/Twist",
                              "geometry_msgs/msg/Vector3"}


def _record(tmp, line_path, duration=1.5, followers=None, sim_params=None, **recorder_params):
    """A run of case 2 (1.5 s), all nodes and the recorder in one process."""
    scen = tmp / "short.yaml"
    scen.write_text(f"base: {line_path}\nduration: {duration}\nnoise: {{position: 0.01, sway: 0.002}}\n")
    bag = tmp / "run.mcap"
    recorders = []

    def recorder(ctx):
        params = {"scenario": str(scen), "path": str(bag), "chunk_size": 4096, **recorder_params}
        r = RecorderNode(context=ctx, parameter_overrides=[Parameter(k, value=v) for k, v in params.items()])
        recorders.append(r)
        return [r]

    with private_domain() as domain:
        code = run_graph(scen, domain, tmp / "metrics.json", followers=followers,
                         sim_params={"wait_for_recorder": True, **(sim_params or {})}, extra_nodes=recorder)
    assert code == 0
    # the recorder finalizes itself once it holds every step; in-process it shares the executor
    assert recorders[0].done_future.done() or recorders[0].finish() is None
    return scen, bag, json.loads((tmp / "metrics.json").read_text())


def _ticks(progress, t0, t1, dt=0.05):
    """Tick a StepProgress every dt from t0 to t1; the last (progress, left, back)."""
    out = None
    for i in range(int(round((t1 - t0) / dt)) + 1):
        out = progress.tick(t0 + i * dt)
    return out


def test_recorder_progress_is_its_slowest_topic_and_skips_a_stuck_one():
    """The simulator's hold waits for the per-step topic the recorder is furthest behind on;
    one that brings nothing for stuck_after_s (its controller is gone) stops holding it,
    and time the recorder itself was stopped does not count."""
    ms = 1_000_000
    p = StepProgress(["a", "b"], stuck_after_s=2.0, behind_ns=15 * ms, now=0.0)
    p.took("a", 100 * ms, 0.1)
    p.took("b", 50 * ms, 0.1)
    assert p.tick(0.1) == (50 * ms, [], [])        # the slowest, not the newest
    p.took("a", 900 * ms, 1.0)
    assert _ticks(p, 0.15, 2.0) == (50 * ms, [], [])
    # the recorder stopped for 3 s: b's silence while it was stopped is not held against it
    assert p.tick(5.0) == (50 * ms, [], [])
    p.took("a", 1000 * ms, 5.0)
    assert p.tick(5.05) == (50 * ms, [], [])       # 1.95 s of running time without b
    # 2 s of the recorder's running time without b: b no longer holds the simulator
    assert p.tick(5.2) == (1000 * ms, ["b"], [])
    assert _ticks(p, 5.25, 6.55) == (1000 * ms, [], []) and p.stuck == {"b"}
    p.took("b", 1000 * ms, 6.6)
    assert p.tick(6.6) == (1000 * ms, [], ["b"])
    # a topic one step behind the front (the truth of step k while step k+1 is out) is not
    # behind: it is not left out however long the step takes
    p.took("a", 1010 * ms, 6.7)
    assert _ticks(p, 6.7, 10.0) == (1000 * ms, [], [])


@pytest.mark.timeout(120)
def test_a_controller_gone_silent_does_not_hold_a_recorded_run(tmp_path, line_path, monkeypatch):
    """follower_2 stops answering at step 50: the simulator marks it degraded and goes on,
    and the recorder stops holding the simulator for its topics (else it would wait for
    them for ever)."""
    answer = FollowerNode.answer

    def silent_from_50(node, k, *args, **kwargs):
        if node.vessel.name != "follower_2" or k < 50:
            answer(node, k, *args, **kwargs)
    monkeypatch.setattr(FollowerNode, "answer", silent_from_50)
    scen, bag_path, m = _record(tmp_path, line_path, duration=3.0,
                                sim_params={"step_timeout_s": 0.2, "recorder_max_lag_steps": 20},
                                stuck_after_s=0.3, drain_timeout_s=0.5)
    assert m["degraded"] == ["follower_2"] and m["missed_steps"]["follower_1"] == 0
    assert json.loads((tmp_path / "run_info.json").read_text())["recorder_wait_s"] > 0.0   # it did hold
    bag = read_bag(bag_path)
    assert bag.complete
    assert bag.count("/follower_2/cmd_wrench") == 50
    for topic in ("/follower_1/cmd_wrench", "/follower_2/odom", "/simulator/truth"):
        assert bag.count(topic) == 300, topic


@pytest.mark.timeout(120)
def test_messages_the_executor_is_not_told_of_are_taken_from_the_reader(tmp_path, line_path, monkeypatch):
    """From step 50 the executor hears nothing more of /follower_1/control_terms (its
    subscription is taken off the node's list, as if every new-message event were lost),
    while its messages still reach the reader: the recorder takes them from the reader,
    says so, and the bag is whole.  Without that the topic would hold 51 steps."""
    topic, on_message, seen = "/follower_1/control_terms", RecorderNode._on_message, {}

    def deaf_from_50(node, t, data):
        on_message(node, t, data)
        if t == topic and "node" not in seen and stamp_ns(data) >= 500_000_000:
            seen["node"] = node
            node._subscriptions.remove(node.subs[t])     # the executor forgets it; rcl keeps it
            node._wake_executor()
    monkeypatch.setattr(RecorderNode, "_on_message", deaf_from_50)
    scen, bag_path, m = _record(tmp_path, line_path, duration=3.0)
    assert "node" in seen
    assert seen["node"].unannounced.get(topic, 0) > 0
    assert topic not in seen["node"].events_back        # told apart from events that are only late
    bag = read_bag(bag_path)
    assert bag.complete
    _, per_step = expected_topics(load_scenario(scen))
    assert {t: bag.count(t) for t in per_step if bag.count(t) != 300} == {}


@pytest.fixture(scope="module")
def recorded(tmp_path_factory, line_path):
    return _record(tmp_path_factory.mktemp("rec"), line_path)


@pytest.fixture(scope="module")
def recorded_split(tmp_path_factory, line_path):
    """The same run, its bag split every 0.5 s of sim time."""
    return _record(tmp_path_factory.mktemp("split"), line_path, max_bag_duration_s=0.5)


def test_analyze_with_an_out_folder_that_cannot_be_made_says_so(recorded, tmp_path, capsys):
    from usv_formation.analyze import main
    (tmp_path / "file").write_text("")
    bad = tmp_path / "file" / "an"
    assert main([str(recorded[1]), "--out", str(bad), "--no-figures"]) == 2
    assert capsys.readouterr().err == f"error: --out {bad}: cannot create folder (Not a directory)\n"


def test_every_step_is_in_the_bag(recorded):
    scen, bag_path, _ = recorded
    bag = read_bag(bag_path)
    assert bag.complete and not bag.problems
    assert bag.profile == "ros2"
    _, per_step = expected_topics(load_scenario(scen))
    for topic in per_step:
        assert bag.count(topic) == 150, topic
    assert bag.count("/clock") == 15          # every 10 steps
    for topic, meta in bag.channel_metadata.items():
        assert "offered_qos_profiles" in meta
    md = bag.rosbag2_metadata["rosbag2_bagfile_information"]
    assert md["version"] == 9 and md["storage_identifier"] == "mcap" and md["ros_distro"] == "jazzy"
    assert md["message_count"] == sum(bag.count(t) for t in bag.topics)
    assert {t["topic_metadata"]["name"] for t in md["topics_with_message_count"]} == set(bag.topics)


def test_topic_sets_of_a_scenario():
    """bag.topics: the 15 per-step topics of a paper case, 5 of them diagnostics that only
    the recorder reads; a regex keeps the names it matches in full."""
    s = load_scenario(REPO / "scenarios" / "straight_triangle.yaml")
    topics, per_step = expected_topics(s)
    assert len(per_step) == 15 and set(selected_topics(s, "")[0]) == set(topics)
    _, diag = selected_topics(s, DIAGNOSTICS)
    assert diag == {"/simulator/truth", "/leader/leader_pose", "/leader/control_terms", "/follower_1/control_terms",
                    "/follower_2/control_terms"}
    assert selected_topics(s, "/leader/odom")[1] == {"/leader/odom"}
    with pytest.raises(ValueError, match=r"'/leader/odo' matches none of the per-step topics of scenario "
                                         r"'straight_triangle' \(/follower_1/cmd_wrench, "):
        selected_topics(s, "/leader/odo")                   # in full: a prefix is not a match
    with pytest.raises(ValueError, match=r"'\(' is not a regular expression \(missing \), unterminated"):
        selected_topics(s, "(")


def test_a_recorder_given_a_regex_records_those_topics_alone(tmp_path, line_path):
    """topics_regex: the bag holds the topics it names, every step of them, and the
    diagnostics it leaves out are not even sent (their publishers see no reader)."""
    scen, bag_path, m = _record(tmp_path, line_path, topics_regex=f"(?!(?:{DIAGNOSTICS})$).*")
    bag = read_bag(bag_path)
    assert bag.complete and not bag.problems
    _, per_step = expected_topics(load_scenario(scen))
    kept = {t for t in per_step if t in bag.topics}
    assert len(kept) == 10 and not kept & {"/simulator/truth", "/leader/leader_pose", "/follower_1/control_terms"}
    for topic in kept:
        assert bag.count(topic) == 150, topic
    assert m["vessels"]["follower_1"]["final_error_m"] > 0      # the run itself is whole


@pytest.mark.parametrize("regex, expect", [("[", "'[' is not a regular expression"),
                                           ("/clock", "'/clock' matches none of the per-step topics")])
def test_a_recorder_given_a_bad_regex_says_so(tmp_path, line_path, regex, expect):
    scen = tmp_path / "short.yaml"
    scen.write_text(f"base: {line_path}\n")
    with private_domain() as domain:
        ctx = Context()
        rclpy.init(context=ctx, domain_id=domain)
        try:
            with pytest.raises(NodeSetupError, match=r"recorder: parameter 'topics_regex': " + re.escape(expect)):
                RecorderNode(context=ctx, parameter_overrides=[
                    Parameter("scenario", value=str(scen)), Parameter("path", value=str(tmp_path / "x.mcap")),
                    Parameter("topics_regex", value=regex)])
        finally:
            rclpy.shutdown(context=ctx)
    assert not (tmp_path / "x.mcap").exists()


def test_independent_decoder_reads_what_was_sent(recorded):
    """mcap-ros2-support decodes from our schema text; values equal the headless run's, bit for bit."""
    scen, bag_path, _ = recorded
    headless = run_headless(load_scenario(scen))
    names = [v.name for v in headless.scenario.vessels]
    rows = []
    with open(bag_path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        assert reader.get_header().profile == "ros2"
        for schema, channel, message, decoded in reader.iter_decoded_messages():
            assert schema.encoding == "ros2msg" and channel.message_encoding == "cdr"
            if channel.topic == "/simulator/truth":
                assert list(decoded.name) == [f"{nm}/{f}" for nm in names for f in TRUTH_FIELDS]
                assert message.log_time == decoded.header.stamp.sec * 10**9 + decoded.header.stamp.nanosec
                rows.append(np.reshape(decoded.position, (len(names), len(TRUTH_FIELDS))))
    got = np.array(rows)                                      # (K, n, fields)
    assert len(got) == len(headless.series)
    for col, field in enumerate(TRUTH_FIELDS):       # true state, true disturbance, applied wrench
        assert np.array_equal(got[:, :, col], headless.series[:, :, SERIES.index(field)]), field


def test_analyze_reads_the_headless_series(recorded):
    """load_run: true state, applied wrench, true disturbance (/simulator/truth) and the observer's
    estimate (control_terms) are the headless run's, bit for bit."""
    scen, bag_path, _ = recorded
    headless = run_headless(load_scenario(scen))
    run = load_run(bag_path)
    col = {f: SERIES.index(f) for f in SERIES}
    assert np.array_equal(run.state[:, :, [0, 1, 3, 4, 5]], headless.series[:, :, [col[f] for f in "xyuvr"]])
    assert np.array_equal(run.tau, headless.series[:, :, [col["tau_u"], col["tau_r"]]])
    assert np.array_equal(run.d_true, headless.series[:, :, [col["d_u"], col["d_v"], col["d_r"]]])
    assert np.array_equal(run.d_hat, headless.series[:, :, [col["d_hat_u"], col["d_hat_v"], col["d_hat_r"]]])
    # the states figure's desired u, v: the virtual velocities of eq. (18), every step of every vessel
    assert run.virtual.shape == run.d_hat.shape[:2] + (2,) and np.isfinite(run.virtual).all()


def test_analyze_gives_the_live_metrics(recorded):
    scen, bag_path, live = recorded
    assert_same_metrics(metrics_of(load_run(bag_path)), live, tol=0.0)


def test_split_bag_pieces_are_complete_files_that_join_to_the_whole(recorded, recorded_split):
    _, whole_path, _ = recorded
    scen, base, live = recorded_split
    assert not base.exists()
    pieces = bag_pieces(base)
    assert [p.name for p in pieces] == ["run_0.mcap", "run_1.mcap", "run_2.mcap"]   # [0, .5), [.5, 1), [1, 1.5)
    _, per_step = expected_topics(load_scenario(scen))
    for i, piece in enumerate(pieces):
        with open(piece, "rb") as f:              # each piece stands alone: summary, schemas, run info
            summary = make_reader(f).get_summary()
        assert summary is not None and summary.statistics.message_count > 0
        part = read_bag(piece)
        assert part.complete and "usv_formation" in part.metadata
        md = part.rosbag2_metadata["rosbag2_bagfile_information"]
        assert md["relative_file_paths"] == [piece.name]
        assert md["message_count"] == sum(part.count(t) for t in part.topics)
        times = [t for topic in per_step for t, _ in part.messages[topic]]
        assert i * 500_000_000 <= min(times) and max(times) < (i + 1) * 500_000_000
    joined, whole = read_bag(base), read_bag(whole_path)
    assert joined.complete and not joined.problems
    for topic in per_step:                         # the same messages, in the same order, as one file
        assert joined.messages[topic] == whole.messages[topic], topic
    assert_same_metrics(metrics_of(load_run(base)), live, tol=0.0)


def test_split_writer_starts_each_file_afresh(tmp_path):
    """Every piece lists only its own chunks: the writer holds one file's index at a time."""
    w = BagWriter(tmp_path / "b.mcap", chunk_size=1024, max_duration_ns=10**9)
    w.add_topic("/x", "std_msgs/msg/Float64MultiArray")
    w.add_run_info({"scenario": "t"})
    for k in range(3000):                          # 3 s at 1 kHz, 200 bytes each
        w.write("/x", bytes(200), k * 1_000_000)
    w.close()
    assert w.files == [tmp_path / f"b_{i}.mcap" for i in range(3)] and w.topics["/x"].count == 3000
    for piece in w.files:
        with open(piece, "rb") as f:
            summary = make_reader(f).get_summary()
        assert summary.statistics.message_count == 1000
        assert len(summary.chunk_indexes) == summary.statistics.chunk_count < 300


def test_truncated_bag_is_read_up_to_the_last_chunk(recorded, tmp_path):
    _, bag_path, _ = recorded
    data = bag_path.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: len(data) // 2])
    bag = read_bag(cut)
    assert not bag.complete and any("ends or breaks" in p for p in bag.problems)
    full = read_bag(bag_path)
    n_cut = sum(bag.count(t) for t in bag.topics)
    assert 0 < n_cut < sum(full.count(t) for t in full.topics)
    r = subprocess.run([str(REPO / "scripts" / "analyze.sh"), str(cut), "--out", str(tmp_path / "a"), "--no-figures"],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 4, r.stderr
    assert "warning:" in r.stderr and "Traceback" not in r.stderr
    m = json.loads((tmp_path / "a" / "metrics.json").read_text())
    assert 0 < m["duration_s"] < 1.5


def test_damaged_chunk_is_skipped_and_reported(recorded, tmp_path):
    _, bag_path, _ = recorded
    data = bytearray(bag_path.read_bytes())
    full = read_bag(bag_path)
    # zero bytes in the middle of the third chunk's compressed records
    with open(bag_path, "rb") as f:
        chunks = sorted(make_reader(f).get_summary().chunk_indexes, key=lambda c: c.chunk_start_offset)
    c = chunks[2]
    mid = c.chunk_start_offset + c.chunk_length // 2
    data[mid:mid + 16] = bytes(16)
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(bytes(data))
    bag = read_bag(bad)
    assert not bag.complete and bag.problems
    n = sum(bag.count(t) for t in bag.topics)
    assert 0 < n < sum(full.count(t) for t in full.topics)


@pytest.mark.parametrize("content", [b"", b"not an mcap file at all", b"\x89MCAP0\r\n" + b"\x00" * 5])
def test_not_a_bag(tmp_path, content):
    p = tmp_path / "x.mcap"
    p.write_bytes(content)
    if content.startswith(b"\x89MCAP0"):
        assert read_bag(p).problems
    else:
        with pytest.raises(BagError, match="not an MCAP file"):
            read_bag(p)
    r = subprocess.run([str(REPO / "scripts" / "analyze.sh"), str(p)], capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and r.stderr.startswith("error: ") and "Traceback" not in r.stderr


def _recorder_process(tmp_path, scen, bag, domain):
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    exe = REPO / "ros2_ws" / "install" / "usv_formation" / "lib" / "usv_formation" / "recorder"
    return subprocess.Popen([str(exe), "--ros-args", "-p", f"scenario:={scen}", "-p", f"path:={bag}",
                             "-p", "chunk_size:=2048"], env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT)


def _feed(domain, seconds):
    """Publish odometry on /leader/odom for a while (a stand-in for the simulator)."""
    code = f"""
import time, rclpy
from rclpy.context import Context
from nav_msgs.msg import Odometry
from usv_transport.qos import STEP_QOS
ctx = Context(); rclpy.init(context=ctx, domain_id={domain})
n = rclpy.create_node("feeder", context=ctx)
pub = n.create_publisher(Odometry, "/leader/odom", STEP_QOS)
t0 = time.time()
while pub.get_subscription_count() < 1:
    if time.time() - t0 > 30: raise SystemExit("feeder: the recorder never subscribed")
    time.sleep(0.05)
time.sleep(0.3)
m = Odometry(); k = 0
t1 = time.time()                 # the feed's seconds count from the match (a loaded machine starts late)
while time.time() - t1 < {seconds}:
    m.header.stamp.nanosec = (k % 100) * 10_000_000; m.header.stamp.sec = k // 100
    m.pose.pose.position.x = float(k); pub.publish(m); k += 1; time.sleep(0.002)
print(k)
"""
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60,
                       env=dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST"))
    assert r.returncode == 0, r.stderr[-2000:]
    sent = int(r.stdout.strip().splitlines()[-1])
    assert sent > 100, sent              # at 2 ms a message, a feed of a second or more
    return sent


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_signal_finalizes_a_complete_file_within_2_s(tmp_path, line_path, sig):
    bag = tmp_path / "sig.mcap"
    with private_domain() as domain:
        proc = _recorder_process(tmp_path, line_path, bag, domain)
        try:
            sent = _feed(domain, 2.0)
            t0 = time.monotonic()
            proc.send_signal(sig)
            proc.wait(timeout=5)
            elapsed = time.monotonic() - t0
        finally:
            proc.kill()
    assert proc.returncode == 0
    assert elapsed < 2.0
    b = read_bag(bag)
    assert b.complete and not b.problems
    assert b.count("/leader/odom") == sent


def test_sigkill_loses_at_most_the_last_chunk(tmp_path, line_path):
    bag = tmp_path / "kill.mcap"
    with private_domain() as domain:
        proc = _recorder_process(tmp_path, line_path, bag, domain)
        try:
            sent = _feed(domain, 2.0)
            time.sleep(0.3)
            proc.kill()
            proc.wait(timeout=5)
        finally:
            proc.kill()
    b = read_bag(bag)
    assert not b.complete and b.problems
    got = b.count("/leader/odom")
    # only the chunk being filled (2 KiB: a few odometry messages) may be lost; the rest is there, in order
    assert sent - 10 <= got <= sent
    xs = [float(i) for i in range(got)]
    assert [m.pose.pose.position.x for _, m in b.decoded("/leader/odom")] == xs


def test_replay_republishes_every_message_with_clock(recorded):
    """replay_node plays the bag onto its topics (fast): a subscriber gets every message and /clock."""
    import rclpy
    from nav_msgs.msg import Odometry
    from rclpy.context import Context
    from rosgraph_msgs.msg import Clock
    from usv_formation.nodes.replay_node import ReplayNode
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
    from rclpy.task import Future
    from usv_transport.node import make_executor, spin_until_done

    _, bag_path, _ = recorded
    got, clock = [], []
    with private_domain() as domain:
        ctx = Context()
        rclpy.init(context=ctx, domain_id=domain)
        try:
            listener = rclpy.create_node("listener", context=ctx)
            # a deep queue: the listener shares the player's thread, so it takes bursts
            deep = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000, reliability=ReliabilityPolicy.RELIABLE)
            listener.create_subscription(Odometry, "/follower_1/odom", lambda m: got.append(m.header.stamp.nanosec), deep)
            listener.create_subscription(Clock, "/clock", lambda m: clock.append(m.clock), 100)
            player = ReplayNode(context=ctx, parameter_overrides=[Parameter("bag", value=str(bag_path)),
                                                                  Parameter("rate", value=20.0)])
            ex = make_executor("events", ctx)
            ex.add_node(listener)
            ex.add_node(player)
            spin_until_done(ex, player.done_future, context=ctx)
            t_end = time.monotonic() + 2.0          # take what is still queued for the listener
            pending = Future()
            while time.monotonic() < t_end and len(got) < 150:
                ex.spin_until_future_complete(pending, timeout_sec=0.1)
        finally:
            rclpy.try_shutdown(context=ctx)
    assert len(got) == 150
    assert clock and clock[-1].sec * 10**9 + clock[-1].nanosec == 1_490_000_000   # the last step's time
    assert all(a.sec * 10**9 + a.nanosec <= b.sec * 10**9 + b.nanosec for a, b in zip(clock, clock[1:]))


def test_replay_waits_for_its_subscriber_and_has_help(repo, recorded):
    """scripts/replay.sh --wait-for 1 --topic T: a subscriber in another process gets every
    message of T (without the wait, the first ones go out before discovery matched it);
    --help lists the options and exits 0."""
    import rclpy
    from nav_msgs.msg import Odometry
    from rclpy.context import Context
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
    from rclpy.task import Future

    h = subprocess.run([str(repo / "scripts" / "replay.sh"), "--help"], capture_output=True, text=True, timeout=60)
    assert h.returncode == 0 and "--wait-for N" in h.stderr and "--delay S" in h.stderr, h.stderr
    _, bag_path, _ = recorded
    got = []
    with private_domain() as domain:
        ctx = Context()
        rclpy.init(context=ctx, domain_id=domain)
        try:
            listener = rclpy.create_node("listener", context=ctx)
            deep = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000, reliability=ReliabilityPolicy.RELIABLE)
            listener.create_subscription(Odometry, "/follower_1/odom", lambda m: got.append(m), deep)
            player = subprocess.Popen([str(repo / "scripts" / "replay.sh"), str(bag_path), "--rate", "20", "--delay", "0",
                                       "--wait-for", "1", "--topic", "/follower_1/odom"],
                                      env=dict(os.environ, ROS_DOMAIN_ID=str(domain)), stdout=subprocess.PIPE,
                                      stderr=subprocess.STDOUT, text=True)
            from usv_transport.node import make_executor
            ex = make_executor("single", ctx)
            ex.add_node(listener)
            pending = Future()
            deadline = time.monotonic() + 60
            while player.poll() is None and time.monotonic() < deadline:
                ex.spin_until_future_complete(pending, timeout_sec=0.1)
            end = time.monotonic() + 2.0
            while len(got) < 150 and time.monotonic() < end:
                ex.spin_until_future_complete(pending, timeout_sec=0.1)
            out = player.communicate(timeout=30)[0]
        finally:
            rclpy.try_shutdown(context=ctx)
    assert player.returncode == 0, out
    assert "once 1 subscriber(s) match /follower_1/odom" in out
    assert len(got) == 150


def _record_sensed(tmp_path, circle_path, duration: float, preset: str):
    """Case 1 with `preset` sensors and the EKF, recorded, every node in one process."""
    scen = tmp_path / "sensed.yaml"
    scen.write_text(f"base: {circle_path}\nduration: {duration}\nsensors: {preset}\ncontroller: {{estimator: ekf}}\n")
    bag = tmp_path / "run.mcap"

    def recorder(ctx):
        return [RecorderNode(context=ctx, parameter_overrides=[Parameter("scenario", value=str(scen)),
                                                               Parameter("path", value=str(bag))])]
    with private_domain() as domain:
        assert run_graph(scen, domain, tmp_path / "metrics.json", sim_params={"wait_for_recorder": True},
                         extra_nodes=recorder) == 0
    return scen, bag


def test_a_sensed_run_records_its_samples_and_estimates_as_the_headless_run_has_them(tmp_path, circle_path):
    """sensors: standalone with the EKF: the bag holds every fix (NavSatFix at the scenario's
    datum, stamped when measured) and the filtered odometry with covariance at its 10 Hz; decoded
    independently they are the headless run's samples and estimates, and analyze gives the live
    metrics."""
    from usv_transport.frames import geodetic_to_enu
    scen, bag = _record_sensed(tmp_path, circle_path, 2.0, "standalone")
    s = load_scenario(scen)
    headless = run_headless(s)
    names = [v.name for v in s.vessels]
    fixes, filtered = {}, {}
    with open(bag, "rb") as f:
        for _, channel, message, m in make_reader(f, decoder_factories=[DecoderFactory()]).iter_decoded_messages():
            vessel, _, topic = channel.topic[1:].partition("/")
            stamp = m.header.stamp.sec * 10**9 + m.header.stamp.nanosec if hasattr(m, "header") else None
            k = None if stamp is None else round(stamp / (s.control_period * 1e9))
            if topic == "gnss/fix" and m.status.status == 0:
                fixes[(vessel, k)] = geodetic_to_enu(m.latitude, m.longitude, s.sensors.datum)
                assert m.position_covariance[0] == s.sensors.gnss.noise_std ** 2
            elif topic == "odom/filtered":
                q = m.pose.pose.orientation
                filtered[(vessel, k)] = (m.pose.pose.position.x, m.pose.pose.position.y, 2 * np.arctan2(q.z, q.w),
                                         m.twist.twist.linear.x, m.twist.twist.linear.y, m.twist.twist.angular.z)
                assert m.pose.covariance[0] > 0 and m.twist.covariance[35] > 0
    want = headless.sensing["gnss"]
    got = np.full_like(want, np.nan)
    for (vessel, k), xy in fixes.items():
        got[k, names.index(vessel)] = xy
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-9)       # (the fix as sent, before its lat/lon trip)
    every = round(0.1 / s.control_period)                        # controller_node.FILTERED_RATE
    assert sorted({k for _, k in filtered}) == list(range(0, s.steps, every))
    est = np.array([[filtered[(nm, k)] for nm in names] for k in range(0, s.steps, every)])
    ref = headless.sensing["estimate"][::every].copy()
    ref[..., 2] = np.arctan2(np.sin(ref[..., 2]), np.cos(ref[..., 2]))
    np.testing.assert_allclose(est, ref, rtol=0, atol=1e-12)
    assert_same_metrics(metrics_of(load_run(bag)), json.loads((tmp_path / "metrics.json").read_text()), tol=0.0)


def test_the_scene_is_logged_at_its_own_stamp_when_it_comes_after_a_newer_message():
    """A MarkerArray has no header: the recorder logs it at its first marker's stamp, not at
    the newest stamp seen (a /scene that a loaded machine delivered after the next step's
    truth was logged at that step's time); an empty array and an unstamped type, at the
    newest stamp seen."""
    from types import SimpleNamespace
    from rclpy.serialization import serialize_message
    from std_msgs.msg import Header, String
    from visualization_msgs.msg import Marker, MarkerArray

    def stamped(m, ns):
        m.header.stamp.sec, m.header.stamp.nanosec = divmod(ns, 1_000_000_000)
        return m

    header = Header()
    header.stamp.sec = 2
    scene = MarkerArray(markers=[stamped(Marker(), 1_900_000_000), stamped(Marker(), 1_950_000_000)])
    written = []
    rec = SimpleNamespace(_last={}, sim_now=0, per_step=set(), last_msg_wall=0.0,
                          _stamp_of={"/truth": stamp_reader("std_msgs/msg/Header"),
                                     "/scene": stamp_reader("visualization_msgs/msg/MarkerArray"),
                                     "/text": stamp_reader("std_msgs/msg/String")},
                          writer=SimpleNamespace(write=lambda topic, data, t: written.append((topic, t))))
    for topic, m in [("/truth", header), ("/scene", scene), ("/scene", MarkerArray()),
                     ("/text", String(data="a note"))]:
        RecorderNode._on_message(rec, topic, serialize_message(m))
    assert written == [("/truth", 2_000_000_000), ("/scene", 1_900_000_000), ("/scene", 2_000_000_000),
                       ("/text", 2_000_000_000)]


def test_the_bag_holds_the_scene_and_it_matches_the_truth(tmp_path, line_path):
    """/scene (MarkerArray in `map`, every 10th step): decoded with the MCAP libraries, each
    hull is centred on the vessel's true position and points along its true heading, each
    follower's slot is eq. (6) from the leader's true pose, the desired points are the
    desired_pose messages, the trail ends at the last trail step's true position."""
    from usv_sim.core.metrics import formation_slots
    from usv_sim.core.scene import TRAIL_EVERY_S
    scen, bag, _ = _record(tmp_path, line_path, duration=1.5)
    s = load_scenario(scen)
    names = [v.name for v in s.vessels]
    truth, desired, scenes = {}, {}, {}
    with open(bag, "rb") as f:
        for _, channel, message, m in make_reader(f, decoder_factories=[DecoderFactory()]).iter_decoded_messages():
            if channel.topic == "/simulator/truth":
                k = round((m.header.stamp.sec * 1e9 + m.header.stamp.nanosec) / (s.control_period * 1e9))
                truth[k] = np.array(m.position).reshape(len(names), -1)
            elif channel.topic.endswith("/desired_pose"):
                k = round((m.header.stamp.sec * 1e9 + m.header.stamp.nanosec) / (s.control_period * 1e9))
                desired[(channel.topic.split("/")[1], k)] = (m.pose.position.x, m.pose.position.y)
            elif channel.topic == "/scene":
                stamp = m.markers[0].header.stamp.sec * 1_000_000_000 + m.markers[0].header.stamp.nanosec
                assert message.log_time == stamp                # logged at its own stamp
                k = round(stamp / (s.control_period * 1e9))
                scenes[k] = {mk.ns: mk for mk in m.markers}
    assert sorted(scenes) == list(range(0, s.steps, 10))
    every = round(TRAIL_EVERY_S / s.control_period)
    for k, markers in scenes.items():
        x = truth[k]
        assert all(mk.header.frame_id == "map" for mk in markers.values())
        sx, sy = formation_slots(x[None], np.array(s.offsets))
        for i, nm in enumerate(names):
            hull = np.array([(p.x, p.y) for p in markers[f"{nm}/hull"].points])
            np.testing.assert_allclose(hull[1:].mean(axis=0), x[i, :2], atol=0.2)      # the outline's points
            bow = hull[0] - x[i, :2]
            assert abs(np.arctan2(bow[1], bow[0]) - np.arctan2(np.sin(x[i, 2]), np.cos(x[i, 2]))) < 1e-9
            d = markers[f"{nm}/desired"].pose.position
            np.testing.assert_allclose((d.x, d.y), desired[(nm, k)], atol=1e-12)
            last = markers[f"{nm}/trail"].points[-1]
            np.testing.assert_allclose((last.x, last.y), truth[k - k % every][i, :2], atol=1e-12)
            if i > 0:
                slot = markers[f"{nm}/slot"].pose.position
                np.testing.assert_allclose((slot.x, slot.y), (sx[0, i], sy[0, i]), atol=1e-12)


def test_analyze_writes_the_html_report_of_a_bag(tmp_path, circle_path):
    """analyze --html: one page with the bag's metrics, its scenario file (the bag's
    attachment), the command that recorded it and this analysis's, drawn in Chromium."""
    from test_report import assert_drawn, render
    from usv_formation import analyze
    scen, bag = _record_sensed(tmp_path, circle_path, 1.0, "rtk")
    out = tmp_path / "analysis"
    assert analyze.main([str(bag), "--out", str(out), "--no-figures", "--html"]) == 0
    text = (out / "report.html").read_text()
    assert scen.read_text().strip() in text and "scripts/analyze.sh" in text
    assert json.loads((out / "metrics.json").read_text())["vessels"]["follower_1"]["steady_rms_error_m"] is not None
    dom, pixels = render(out / "report.html", "report_bag.png", tmp_path)
    assert_drawn(dom, pixels, figures=6, lines_at_least=6)


def test_analyze_draws_the_sensing_figure_from_a_sensed_bag(tmp_path, circle_path):
    """load_run reads odom/filtered and gnss/fix; the figures include sensing.png."""
    from usv_formation.analyze import figures
    scen, bag = _record_sensed(tmp_path, circle_path, 1.0, "rtk")
    run = load_run(bag)
    h = run_headless(load_scenario(scen))
    recorded = np.isfinite(run.estimate[:, 0, 0])
    assert np.array_equal(np.nonzero(recorded)[0], np.arange(0, len(recorded), 10))     # 10 Hz
    np.testing.assert_allclose(run.estimate[recorded, :, :2], h.sensing["estimate"][recorded, :, :2], rtol=0,
                               atol=1e-12)
    has = np.isfinite(h.sensing["gnss"][:, :, 0])
    assert has.sum() == 3 * 10 and np.array_equal(np.isfinite(run.fixes[:, :, 0]), has)
    paths = figures(run, tmp_path)
    assert tmp_path / "sensing.png" in paths
