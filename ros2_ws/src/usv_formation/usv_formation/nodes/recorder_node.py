"""The recorder node: every topic of a run into a rosbag2-compatible MCAP file.

With `max_bag_duration_s` > 0 the bag is split, as rosbag2's `--max-bag-duration`
does: `<stem>_0.mcap`, `<stem>_1.mcap`, ... each at most that long in simulation
time and each complete on its own (see bag.writer).  Long recordings need it for
flat memory: a writer holds the open file's chunk index until it closes that file.

It subscribes to the serialized messages (no deserialization) of every topic the
scenario's graph uses, plus any other topic it discovers, or with `topics_regex` only
those whose whole name the regular expression matches (as `ros2 bag record -e`, but
re.fullmatch; bag.topics), and writes them with
bag.writer.BagWriter.  log_time is simulation time: the stamp in the message's
header, read from its CDR bytes (a MarkerArray's: its first marker's), or for unstamped
types the newest stamp seen.

Lock-step protocol with the simulator, so that nothing is lost:
  * once every expected topic's subscription is matched to its publisher, and
    still is MATCH_SETTLE_S later, it publishes `/recorder/ready` (latched); the
    simulator waits for it.  The wait is for the other side: a subscription sees
    its publisher matched before that publisher has matched it, and a publisher
    sends only to the subscriptions it has matched;
  * every 0.05 s it publishes `/recorder/progress` (UInt64, ns of sim time): how far
    it has written every per-step topic, the oldest of their newest stamps
    (StepProgress).  The simulator holds its next step while the recorder is more
    than `recorder_max_lag_steps` behind, so a recorder starved of CPU (a loaded
    machine, `nice`) falls behind at most that far on any topic, well inside the
    publishers' 1000-sample history: it is never overrun.  A topic that is behind
    and has brought nothing for `stuck_after_s` of the recorder's running time (a
    killed follower's commands) no longer holds the run, and is logged;
  * a per-step topic that is behind the others and has brought nothing for POLL_AFTER_S
    is taken from its reader directly, every tick: a message the executor was never
    told about is recorded, and the recorder says so once (`unannounced`).  If the
    topic's events come back afterwards they were late (seen under SCHED_IDLE after a
    freeze), else lost; the recorder tells which when it finalizes.  A lost event is one
    of the two causes we could not tell apart when a topic's tail went missing
    (docs/reliability.md); the other, delivery stopping inside Fast DDS, leaves the
    reader empty, and the stuck warning then says that;
  * a repeat of the previous message on a topic (the simulator's retry) is dropped,
    so per-step topics hold exactly one message per step;
  * when `/simulator/done` (latched, the step count) arrives it waits until every
    per-step topic holds that many messages (at most `drain_timeout_s`), finalizes
    the file and exits 0.
SIGINT/SIGTERM: keeps taking messages for up to 0.5 s, then finalizes (within 2 s).
"""
from __future__ import annotations

import os
import signal
import sys
import time

import rclpy
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from rclpy.task import Future
from std_msgs.msg import Bool, UInt64

from usv_formation.scenario import ScenarioError, load_scenario
from usv_transport.node import (DeclaredParameters, NodeSetupError, bounded_shutdown, make_executor, pop_executor_arg,
                                  sched_policy, spin_until_done)
from usv_transport.parent import exit_with_parent
from usv_transport.qos import LATCHED, PUBLISH_QOS

from ..bag.definitions import normalize, stamp_reader
from ..bag.reader import message_class
from ..bag.topics import FLEET, selected_topics, topic_filter
from ..bag.writer import BagWriter

MATCH_SETTLE_S = 1.0
POLL_AFTER_S = 0.25   # a per-step topic silent this long while behind is taken from its reader

class StepProgress:
    """How far the recorder has written the per-step topics, for the simulator's hold.

    The progress is the oldest of the per-step topics' newest stamps: the newest over
    all of them would let one topic that falls behind (its messages late, or repaired
    by a heartbeat) be overrun while the others keep the progress fresh.  A topic that
    is behind and has brought nothing for `stuck_after_s` (its vessel's controller is
    gone) is left out until it brings something, so that it cannot hold the run for
    ever.  Time the recorder itself did not run (SIGSTOP, a starved CPU: a `tick` more
    than STALL_S late) does not count towards `stuck_after_s`.
    """

    STALL_S = 0.5

    def __init__(self, topics, stuck_after_s: float, behind_ns: int, now: float):
        """behind_ns: how far behind the front a topic is behind (more than a step: the
        simulator's truth of step k trails the odometry of step k+1 by design)."""
        self.stuck_after, self.behind_ns = stuck_after_s, behind_ns
        self.newest = dict.fromkeys(topics, 0)          # topic -> newest stamp written [ns]
        self.heard = dict.fromkeys(topics, now)         # topic -> wall time of its newest message
        self.stuck: set[str] = set()
        self._last_tick = now

    def took(self, topic: str, stamp_ns: int, now: float) -> None:
        if stamp_ns > self.newest[topic]:
            self.newest[topic] = stamp_ns
        self.heard[topic] = now

    def silent(self, now: float, after_s: float) -> set[str]:
        """The topics behind the front that have brought nothing for after_s."""
        front = max(self.newest.values())
        return {t for t, s in self.newest.items() if s < front - self.behind_ns and now - self.heard[t] > after_s}

    def tick(self, now: float) -> tuple[int, list[str], list[str]]:
        """(progress [ns], topics newly left out, topics back in)."""
        gap, self._last_tick = now - self._last_tick, now
        if gap > self.STALL_S:
            for t in self.heard:
                self.heard[t] += gap
        stuck = self.silent(now, self.stuck_after)
        left, back = sorted(stuck - self.stuck), sorted(self.stuck - stuck)
        self.stuck = stuck
        return min(s for t, s in self.newest.items() if t not in stuck), left, back


class RecorderNode(Node):
    def __init__(self, **kwargs):
        super().__init__("recorder", **kwargs)
        p = DeclaredParameters(self)
        path = p.declare("scenario", "", "scenario YAML file (required)")
        out = p.declare("path", "", "output .mcap file (required)")
        chunk = p.declare("chunk_size", 768 * 1024, "MCAP chunk size [bytes] (rosbag2's default): a crash loses at most one chunk",
                          1024, 1 << 30)
        split = p.declare("max_bag_duration_s", 0.0, "split the bag into files of at most this much "
                          "simulation time each (0: one file)", 0.0, 1e9)
        self.drain_timeout = p.declare("drain_timeout_s", 5.0, "after /simulator/done, wait at most this "
                                       "long for the last messages (wall s)", 0.0, 600.0)
        command = p.declare("command", "", "the command that made the run (kept in the bag's run info)")
        self.lockstep = p.declare("lockstep", True, "the run is lock-step: every per-step topic ends with one "
                                  "message per step (false: real time, where the last may be in flight)")
        self.stuck_after = p.declare("stuck_after_s", 2.0, "a per-step topic that is behind and brings nothing "
                                     "for this long (wall s) no longer holds the simulator", 0.1, 3600.0)
        if not path or not out:
            raise NodeSetupError("recorder: parameters 'scenario' and 'path' are required")
        self.scenario = load_scenario(path)
        self.lvtd = p.declare("lvtd", self.scenario.lvtd, "label stored in the bag: did the controllers use the LVTD")
        regex = p.declare("topics_regex", "", "record only the topics whose whole name this regular expression "
                          "matches (empty: every topic); at least one per-step topic")
        fleet = p.declare("fleet", "", "the vessels a fleet node steers: '' (none), 'followers' or 'all' "
                          "(their topics are the fleet's: /fleet/odom, /fleet/cmd, /fleet/terms)")
        p.check_overrides()
        if fleet not in FLEET:
            raise NodeSetupError(f"recorder: parameter 'fleet' must be one of '', followers, all; got '{fleet}'")
        try:
            self.keep = topic_filter(regex)
            self.topics, self.per_step = selected_topics(self.scenario, regex, fleet)
        except ValueError as exc:
            raise NodeSetupError(f"recorder: parameter 'topics_regex': {exc}") from None
        self.writer = BagWriter(out, chunk_size=chunk, max_duration_ns=int(round(split * 1e9)))
        # what the analyzer needs to recompute metrics.json, and the scenario file itself
        s = self.scenario
        self.writer.add_run_info({"scenario": s.name, "lvtd": self.lvtd, "control_period_s": s.control_period,
                                  "band_m": s.band_m, "vessels": [[v.name, v.role] for v in s.vessels],
                                  "steps": s.steps, "command": command, "offsets": s.offsets,
                                  "datum": None if s.sensors.ideal else list(s.sensors.datum)},
                                 scenario_file=path)
        self.sim_now = 0
        self._last: dict[str, bytes] = {}
        self._stamp_of: dict = {}       # topic -> bag.definitions.stamp_reader(its type)
        self.subs = {}
        for topic, type_name in self.topics.items():
            self._subscribe(topic, type_name, PUBLISH_QOS)
        self.ready_pub = self.create_publisher(Bool, "/recorder/ready", LATCHED)
        self.progress_pub = self.create_publisher(UInt64, "/recorder/progress", 10)
        self.create_subscription(UInt64, "/simulator/done", self._on_done, LATCHED)
        self.ready = False
        self.matched_since: float | None = None
        self.done_steps: int | None = None
        self.done_wall = 0.0
        self.stop_wall: float | None = None
        self.last_msg_wall = time.monotonic()
        self.progress = StepProgress(sorted(self.per_step), self.stuck_after,
                                     int(1.5 * self.scenario.control_period * 1e9), time.monotonic())
        self.unannounced: dict[str, int] = {}   # topic -> messages taken by _poll_silent
        self.events_back: set[str] = set()      # topics of those whose events came again afterwards
        self.done_future = Future()
        self.exit_code = 0
        wall = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(0.05, self._tick, clock=wall)
        self.create_timer(1.0, self._discover, clock=wall)
        only = f" matching '{regex}'" if regex else ""
        self.get_logger().info(f"recording {len(self.topics)} topics{only} of '{self.scenario.name}' to {out} "
                               f"({sched_policy()}, nice {os.nice(0)})")

    def _subscribe(self, topic: str, type_name: str, qos) -> None:
        cls = message_class(normalize(type_name))
        self.writer.add_topic(topic, type_name, [{"depth": qos.depth,
                                                  "reliability": "reliable" if qos.reliability == ReliabilityPolicy.RELIABLE else "best_effort",
                                                  "durability": "transient_local" if qos.durability == DurabilityPolicy.TRANSIENT_LOCAL else "volatile"}])
        self._stamp_of[topic] = stamp_reader(type_name)
        self.subs[topic] = self.create_subscription(cls, topic, lambda data, t=topic: self._on_event(t, data),
                                                    qos, raw=True)

    def _discover(self) -> None:
        """Record topics nobody listed (rosout, parameter events, a user's own)."""
        for topic, types in self.get_topic_names_and_types():
            if (topic in self.subs or topic.startswith("/recorder/") or topic == "/simulator/done" or not types
                    or not self.keep(topic)):
                continue
            try:
                infos = self.get_publishers_info_by_topic(topic)
                latched = bool(infos) and all(i.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for i in infos)
                best_effort = any(i.qos_profile.reliability == ReliabilityPolicy.BEST_EFFORT for i in infos)
                qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100,
                                 reliability=ReliabilityPolicy.BEST_EFFORT if best_effort else ReliabilityPolicy.RELIABLE,
                                 durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)
                self._subscribe(topic, types[0], qos)
            except Exception as exc:  # a type we cannot import or define: skip it, say so once
                self.subs[topic] = None
                self.get_logger().warning(f"not recording {topic} ({types[0]}): {exc}")

    def _on_event(self, topic: str, data: bytes) -> None:
        """A message the executor was told of."""
        if topic in self.unannounced:
            self.events_back.add(topic)
        self._on_message(topic, data)

    def _on_message(self, topic: str, data: bytes) -> None:
        if data == self._last.get(topic):
            return                      # the simulator's retry: the same message again
        self._last[topic] = data
        now = time.monotonic()
        read = self._stamp_of[topic]
        t = read(data) if read is not None and len(data) >= 12 else -1
        if t >= 0:
            self.sim_now = max(self.sim_now, t)
            if topic in self.per_step:
                self.progress.took(topic, t, now)
        else:
            t = self.sim_now
        self.writer.write(topic, data, t)
        self.last_msg_wall = now

    def _poll_silent(self, now: float) -> None:
        """Take what waits in the reader of a per-step topic that is behind and silent.

        Every step brings a message on every per-step topic, so one that is behind the
        front and has brought nothing for POLL_AFTER_S is either late in DDS (nothing to
        take) or waiting in its reader without the executor having been told."""
        for topic in sorted(self.progress.silent(now, POLL_AFTER_S)):
            sub, n = self.subs[topic], 0
            with sub.handle:
                while (taken := sub.handle.take_message(sub.msg_type, sub.raw)) is not None:
                    self._on_message(topic, taken[0])
                    n += 1
            if n:
                if topic not in self.unannounced:
                    self.get_logger().info(
                        f"{topic}: took {n} messages straight from its reader, where they had waited "
                        f"{POLL_AFTER_S:g} s while the other topics went on (a new-message event late or lost)")
                self.unannounced[topic] = self.unannounced.get(topic, 0) + n
                self.events_back.discard(topic)

    def _on_done(self, m: UInt64) -> None:
        self.done_steps, self.done_wall = int(m.data), time.monotonic()

    def _tick(self) -> None:
        now = time.monotonic()
        progress, left, back = self.progress.tick(now)   # first: it discounts a stall of the recorder
        if self.ready:
            self._poll_silent(now)
            self.progress_pub.publish(UInt64(data=int(progress)))
            if left:
                matched = ", ".join(f"{t}: {self.subs[t].get_publisher_count()}" for t in left)
                self.get_logger().warning(f"nothing on {', '.join(left)} for {self.stuck_after:g} s, behind the "
                                          "others, and nothing waiting in its reader: the simulator is no longer "
                                          f"held for it (matched publishers: {matched})")
            if back:
                self.get_logger().info(f"{', '.join(back)}: messages again")
        if not self.ready:
            if not all(s.get_publisher_count() >= 1 for t, s in self.subs.items() if t in self.topics and s):
                self.matched_since = None
            elif self.matched_since is None:
                self.matched_since = now
            elif now - self.matched_since >= MATCH_SETTLE_S:
                self.ready = True
                self.ready_pub.publish(Bool(data=True))
                self.get_logger().info("all topics matched: ready")
        if self.done_steps is not None and not self.lockstep:
            # real time: no count to wait for; the last messages in flight, then done, quietly
            if now - self.last_msg_wall > 0.2 or now - self.done_wall > 1.0:
                self.finish()
        elif self.done_steps is not None:
            have = min(self.writer.topics[t].count for t in self.per_step)
            if have >= self.done_steps or now - self.done_wall > self.drain_timeout:
                if have < self.done_steps:
                    short = {t: self.writer.topics[t].count for t in self.per_step
                             if self.writer.topics[t].count < self.done_steps}
                    self.get_logger().warning(f"finalizing with fewer than {self.done_steps} messages on {short}")
                self.finish()
        if self.stop_wall is not None and (now - self.last_msg_wall > 0.2 or now - self.stop_wall > 0.5):
            self.finish()

    def request_stop(self, *_):
        if self.stop_wall is None:
            self.stop_wall = time.monotonic()

    def finish(self) -> None:
        if not self.done_future.done():
            self.writer.close()
            n = sum(t.count for t in self.writer.topics.values())
            files = self.writer.files
            where = files[0] if len(files) == 1 else f"{len(files)} files {files[0].name} ... {files[-1].name}"
            self.get_logger().info(f"wrote {n} messages on {len(self.writer.topics)} topics to {where}")
            for topic, count in sorted(self.unannounced.items()):
                if topic in self.events_back:
                    self.get_logger().info(f"{topic}: {count} messages taken from its reader; its events came "
                                           "back afterwards: they were late")
                else:
                    self.get_logger().warning(f"{topic}: {count} messages taken from its reader, and no event for it "
                                              "since: its new-message events were lost")
            self.done_future.set_result(True)


def main(argv=None) -> int:
    """Own signal handling: SIGINT/SIGTERM finalize the bag instead of dropping the context."""
    kind, argv = pop_executor_arg(sys.argv if argv is None else argv, default="events")
    exit_with_parent()          # its SIGTERM, if run_scenario.sh is killed, finalizes the bag
    rclpy.init(args=argv, signal_handler_options=SignalHandlerOptions.NO)
    node = None
    try:
        ex = make_executor(kind)
        node = RecorderNode()
        signal.signal(signal.SIGINT, node.request_stop)
        signal.signal(signal.SIGTERM, node.request_stop)
        ex.add_node(node)
        spin_until_done(ex, node.done_future)
        return node.exit_code
    except (NodeSetupError, ScenarioError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    finally:
        if node is not None:
            node.finish()               # the bag is whole before any wait below
        with bounded_shutdown():
            if node is not None:
                node.destroy_node()
            rclpy.try_shutdown()


if __name__ == "__main__":
    raise SystemExit(main())
