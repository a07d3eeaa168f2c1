"""The simulator's side of the fleet interface: many followers, one message each way per step.

A fleet node announces the vessels it steers on /fleet/members (latched); for them the
simulator publishes /fleet/odom (every vessel's measured state, one message) and takes
/fleet/cmd (command and desired point of each) instead of their own topics
(usv_transport.messages has the layouts).
"""
from __future__ import annotations

import numpy as np
from std_msgs.msg import Float64MultiArray, Int32MultiArray

from usv_transport import messages as msg
from usv_transport.qos import MEMBERS_QOS, PUBLISH_QOS, STEP_QOS


class FleetLink:
    def __init__(self, node, names: list[str], on_rows):
        """`on_rows(k, idx, tau, desired)`: a well-formed /fleet/cmd of step k."""
        self.node, self.names, self.on_rows = node, names, on_rows
        self.members = np.zeros(len(names), bool)           # steered over the fleet interface
        self.owner: dict[int, str] = {}                       # vessel index -> the fleet node's claim
        self.conflicts: dict[str, list[str]] = {}             # vessel -> the claims of every fleet node on it
        self.pub = node.create_publisher(Float64MultiArray, msg.FLEET_STATE_TOPIC, PUBLISH_QOS)
        self.cmd_sub = node.create_subscription(Float64MultiArray, msg.FLEET_COMMAND_TOPIC, self._on_cmd,
                                                STEP_QOS, raw=True)
        node.create_subscription(Int32MultiArray, msg.FLEET_MEMBERS_TOPIC, self._on_members, MEMBERS_QOS)

    def matched(self) -> bool:
        """A fleet node is there: it takes /fleet/odom and publishes /fleet/cmd."""
        return self.pub.get_subscription_count() >= 1 and self.cmd_sub.get_publisher_count() >= 1

    def publish(self, k: int, measured: np.ndarray, vessels) -> None:
        """Step k's /fleet/odom, if any of `vessels` is a member and someone listens."""
        if self.members[list(vessels)].any() and self.pub.get_subscription_count():
            self.pub.publish(msg.fleet_states(k, measured))

    def _on_members(self, m: Int32MultiArray) -> None:
        try:
            idx = msg.fleet_members_of(m.data, len(self.names))
        except ValueError as exc:
            self.node.get_logger().error(f"{msg.FLEET_MEMBERS_TOPIC}: {exc}: ignored")
            return
        claim = m.layout.dim[0].label if m.layout.dim else "(a fleet node)"
        for i in idx:
            if self.owner.setdefault(i, claim) != claim:
                claims = sorted(set(self.conflicts.get(self.names[i], [self.owner[i]])) | {claim})
                self.conflicts[self.names[i]] = claims
                self.node.get_logger().error(f"{self.names[i]} is claimed by {len(claims)} fleet nodes "
                                             f"({', '.join(claims)}): the run is marked in metrics.json "
                                             "(fleet_conflicts)")
        new = [i for i in idx if not self.members[i]]
        self.members[idx] = True
        if new:
            self.node.get_logger().info("steered by a fleet node: " + ", ".join(self.names[i] for i in new))

    def _on_cmd(self, data: bytes) -> None:
        try:
            k, idx, tau, desired = msg.fleet_commands_of(data, len(self.names))
        except ValueError as exc:
            self.node.get_logger().error(f"ignoring a malformed fleet command: {exc}", throttle_duration_sec=1.0)
            return
        self.on_rows(k, idx, tau, desired)
