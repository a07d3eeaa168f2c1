"""The leader node: tracks the reference path with its own DSSMC and shares its state.

Per step (on `odom`, or its sensors' step): publishes `formation_state` first (the followers wait for it),
then `cmd_wrench`, `desired_pose` (its reference point, eq. 45/46), diagnostics and
`leader_pose`.  Adapter over usv_formation.core.formation.LeaderControl.
"""
from __future__ import annotations

from geometry_msgs.msg import PoseStamped
from trajectory_msgs.msg import MultiDOFJointTrajectory

from usv_transport import messages as msg
from usv_transport.qos import PUBLISH_QOS
from usv_transport.node import run_node

from ..core.formation import LeaderControl
from ..scenario import ScenarioError
from .controller_node import ControllerNode


class LeaderNode(ControllerNode):
    role = "leader"

    def __init__(self, **kwargs):
        super().__init__("leader", **kwargs)
        self.params.check_overrides()
        self.core = LeaderControl(self.scenario, self.lvtd)
        self.take_start_gains()
        self.state_pub = self.create_publisher(MultiDOFJointTrajectory, "formation_state", PUBLISH_QOS)
        self.pose_pub = self.create_publisher(PoseStamped, "leader_pose", PUBLISH_QOS)
        self.get_logger().info(f"leader '{self.vessel.name}' on {self.scenario.reference['type']} path, "
                               f"LVTD {'on' if self.lvtd else 'off'}, {self.mode()}; waiting for odom")

    @property
    def controller(self):
        return self.core.controller

    def checks_steps(self) -> bool:
        return True                      # the leader answers a repeat from its cache in real time too

    def on_state(self, k: int, state: tuple[float, ...]) -> None:
        tau, ref, ls = self.core.step(self.clock.time(k), state)
        stamp = self.clock.ns(k)
        first = [(self.state_pub, msg.formation_state(stamp, self.vessel.name, ls))]
        self.answer(k, tau, ref, first)
        if self.readers(self.pose_pub, k):
            self.pose_pub.publish(msg.pose(stamp, state[0], state[1], state[2]))


def main(args=None) -> int:
    return run_node(LeaderNode, args, (ScenarioError,))


if __name__ == "__main__":
    raise SystemExit(main())
