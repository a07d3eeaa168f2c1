"""`replay BAG.mcap [--rate R]`: republish a bag onto its topics with /clock, like `ros2 bag play`.

Messages go out serialized, as recorded (no decoding), in log-time order, paced on
the wall clock at `rate` x the recorded (simulation) time; /clock follows the log
time.  Topics are published with the QoS recorded in the bag (reliability,
durability, depth).  Playback starts `delay_s` after start-up, and not before
`wait_for_subscribers` subscriptions match `wait_for_topic` (so that a subscriber
started first loses nothing; `ros2 bag play --delay`, `--wait-for-all-acked`).
Exits 0 at the end of the bag.
"""
from __future__ import annotations

import heapq
import sys
import time

import yaml
from builtin_interfaces.msg import Time
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.task import Future
from rosgraph_msgs.msg import Clock as ClockMsg

from usv_transport.node import DeclaredParameters, NodeSetupError, run_node

from ..bag.reader import BagError, message_class, read_bag


def qos_from_metadata(meta: dict) -> QoSProfile:
    try:
        p = (yaml.safe_load(meta.get("offered_qos_profiles", "")) or [{}])[0]
    except yaml.YAMLError:
        p = {}
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=int(p.get("depth", 10) or 10),
                      reliability=ReliabilityPolicy.BEST_EFFORT if p.get("reliability") == "best_effort"
                      else ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL if p.get("durability") == "transient_local"
                      else DurabilityPolicy.VOLATILE)


class ReplayNode(Node):
    def __init__(self, **kwargs):
        super().__init__("replay", **kwargs)
        p = DeclaredParameters(self)
        path = p.declare("bag", "", "the .mcap file to play (required)")
        self.rate = p.declare("rate", 1.0, "playback speed relative to the recorded time", 0.001, 10000.0)
        self.publish_clock = p.declare("clock", True, "publish /clock from the log time")
        self.delay = p.declare("delay_s", 0.5, "wall seconds to wait before playing", 0.0, 3600.0)
        self.wait_topic = p.declare("wait_for_topic", "", "play once this topic has `wait_for_subscribers` "
                                    "matched subscriptions ('' = any recorded topic)")
        self.wait_n = p.declare("wait_for_subscribers", 0, "subscriptions to wait for (0 = do not wait)", 0, 10000)
        p.check_overrides()
        if not path:
            raise NodeSetupError("replay: parameter 'bag' is required")
        try:
            bag = read_bag(path)
        except BagError as exc:
            raise NodeSetupError(str(exc)) from None
        for problem in bag.problems:
            self.get_logger().warning(f"{path}: {problem}")
        skip = {"/clock"} if self.publish_clock else set()
        self.pubs = {}
        streams = []
        for topic, type_name in bag.topics.items():
            if topic in skip or not bag.messages.get(topic):
                continue
            self.pubs[topic] = self.create_publisher(message_class(type_name), topic,
                                                     qos_from_metadata(bag.channel_metadata.get(topic, {})))
            streams.append([(t, topic, d) for t, d in bag.messages[topic]])
        self.queue = list(heapq.merge(*streams, key=lambda e: e[0]))
        self.clock_pub = self.create_publisher(ClockMsg, "/clock", 10) if self.publish_clock else None
        if self.wait_n and self.wait_topic and self.wait_topic not in self.pubs:
            raise NodeSetupError(f"replay: wait_for_topic '{self.wait_topic}' is not a topic of {path} "
                                 f"(topics: {', '.join(sorted(self.pubs))})")
        self.i = 0
        self.t0_log = self.queue[0][0] if self.queue else 0
        self.t0_wall = None                         # set when playback starts
        self.start_at = time.monotonic() + self.delay
        self.done_future = Future()
        self.exit_code = 0
        self.create_timer(0.002, self._tick, clock=Clock(clock_type=ClockType.STEADY_TIME))
        wait = (f", once {self.wait_n} subscriber(s) match {self.wait_topic or 'a recorded topic'}"
                if self.wait_n else "")
        self.get_logger().info(f"playing {len(self.queue)} messages on {len(self.pubs)} topics at x{self.rate:g} "
                               f"in {self.delay:g} s{wait}")

    def _matched(self) -> bool:
        if not self.wait_n:
            return True
        pubs = [self.pubs[self.wait_topic]] if self.wait_topic else list(self.pubs.values())
        return any(pub.get_subscription_count() >= self.wait_n for pub in pubs)

    def _tick(self) -> None:
        if self.t0_wall is None:
            if time.monotonic() < self.start_at or not self._matched():
                return
            self.t0_wall = time.monotonic()
            self.get_logger().info("playing")
        now_log = self.t0_log + (time.monotonic() - self.t0_wall) * self.rate * 1e9
        last = None
        while self.i < len(self.queue) and self.queue[self.i][0] <= now_log:
            t, topic, data = self.queue[self.i]
            self.pubs[topic].publish(data)
            last = t
            self.i += 1
        if last is not None and self.clock_pub is not None:
            self.clock_pub.publish(ClockMsg(clock=Time(sec=last // 1_000_000_000, nanosec=last % 1_000_000_000)))
        if self.i >= len(self.queue) and not self.done_future.done():
            self.get_logger().info(f"done: {self.i} messages")
            self.done_future.set_result(0)


def main(args=None) -> int:
    return run_node(ReplayNode, args)


if __name__ == "__main__":
    sys.exit(main())
