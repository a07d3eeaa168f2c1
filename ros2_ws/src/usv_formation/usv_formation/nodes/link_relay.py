"""The link relay: the scenario's leader-to-follower link on the wall clock (real time).

In lock-step and headless runs each follower applies the link model itself (core/link.py),
seeded, so runs are deterministic.  In real time the same model runs here, between the
leader and the followers, as a radio would: every `formation_state` the leader sends is
passed on to each follower's `leader_state` topic (`/<follower>/leader_state`, as
published, stamp and all) after the model's delay, scaled to the wall clock by the
simulation's `rate`, or not at all (lost, or sent during an outage).  Each follower's
draws are its own, from the same seeds the lock-step model uses.  The followers then run
with `-p leader_state_topic:=leader_state` and carry what they hold from its stamp to now.
"""
from __future__ import annotations

import heapq
import time

from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from trajectory_msgs.msg import MultiDOFJointTrajectory

from usv_sim.core.world import link_seeds
from usv_transport import messages as msg
from usv_transport.node import DeclaredParameters, NodeSetupError, run_node
from usv_transport.qos import PUBLISH_QOS, STEP_QOS

from ..core.link import LeaderLink, LinkSpec
from ..scenario import ScenarioError, load_scenario

TICK_S = 0.002


class LinkRelay(Node):
    def __init__(self, **kwargs):
        super().__init__("link_relay", **kwargs)
        p = DeclaredParameters(self)
        path = p.declare("scenario", "", "scenario YAML file (required)")
        self.rate = p.declare("rate", 1.0, "the simulation's real-time factor: delays are divided by it", 0.01, 1000.0)
        p.check_overrides()
        if not path:
            raise NodeSetupError("link_relay: parameter 'scenario' (a YAML file) is required")
        s = self.scenario = load_scenario(path)
        spec = LinkSpec(**s.link)
        seeds = link_seeds(s)
        names = [v.name for v in s.vessels]
        self.links = {v.name: LeaderLink(spec, s.control_period, seeds[names.index(v.name)]) for v in s.followers}
        self.pubs = {nm: self.create_publisher(MultiDOFJointTrajectory, f"/{nm}/leader_state", PUBLISH_QOS)
                     for nm in self.links}
        self.clock_ = msg.StepClock(s.control_period)
        self.queue: list[tuple[float, int, str, bytes]] = []     # (due wall time, order, follower, message)
        self.sent, self.forwarded, self.dropped, self._order = -1, dict.fromkeys(self.links, 0), \
            dict.fromkeys(self.links, 0), 0
        self.create_subscription(MultiDOFJointTrajectory, f"/{s.leader.name}/formation_state", self._on_state,
                                 STEP_QOS, raw=True)
        self.create_timer(TICK_S, self._tick, clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.get_logger().info(f"relaying /{s.leader.name}/formation_state to {len(self.links)} followers: delay "
                               f"{spec.delay:g} s, jitter {spec.jitter:g} s, loss {spec.loss:g}, "
                               f"{len(spec.outages)} outage(s), at {self.rate:g}x real time")

    def _on_state(self, data: bytes) -> None:
        try:
            stamp, _ = msg.formation_state_of(data)
        except ValueError as exc:
            self.get_logger().error(f"ignoring a malformed leader state: {exc}", throttle_duration_sec=1.0)
            return
        k = self.clock_.step_of_ns(stamp)
        if k <= self.sent:
            return                                   # a repeat: drawn for already
        now = time.monotonic()
        for nm, link in self.links.items():
            for j in range(self.sent + 1, k):
                link.delay_of(j)                     # steps the leader skipped still draw, as in lock-step
            d = link.delay_of(k)
            if d is None:
                self.dropped[nm] += 1
            else:
                self._order += 1
                heapq.heappush(self.queue, (now + d * self.scenario.control_period / self.rate, self._order, nm, data))
        self.sent = k

    def _tick(self) -> None:
        now = time.monotonic()
        while self.queue and self.queue[0][0] <= now:
            _, _, nm, data = heapq.heappop(self.queue)
            self.pubs[nm].publish(data)
            self.forwarded[nm] += 1


def main(args=None) -> int:
    return run_node(LinkRelay, args, (ScenarioError,))


if __name__ == "__main__":
    raise SystemExit(main())
