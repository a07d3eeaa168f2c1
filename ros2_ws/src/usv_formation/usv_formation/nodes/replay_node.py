"""`replay BAG.mcap [--rate R]`: republish a bag onto its topics with /clock, like `ros2 bag play`.

Messages go out serialized, as recorded (no decoding), in log-time order, paced on
the wall clock at `rate` x the recorded (simulation) time; /clock follows the log
time.  Topics are published with the QoS recorded in the bag (reliability,
durability, depth).  Exits 0 at the end of the bag.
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
        self.i = 0
        self.t0_log = self.queue[0][0] if self.queue else 0
        self.t0_wall = time.monotonic() + 0.5       # give subscribers a moment to connect
        self.done_future = Future()
        self.exit_code = 0
        self.create_timer(0.002, self._tick, clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.get_logger().info(f"playing {len(self.queue)} messages on {len(self.pubs)} topics at x{self.rate:g}")

    def _tick(self) -> None:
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
