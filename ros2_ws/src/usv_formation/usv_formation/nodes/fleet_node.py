"""The fleet node: many followers in one node, one message each way per step.

`fleet [--vessels a,b] [--with-leader] [--executor events|single] --ros-args -p scenario:=FILE ...`

Each follower has its own FollowerControl (observer, filters, LVTD, DSSMC), exactly
as in a follower node; what changes is the transport.  Per step the node takes
`/fleet/odom` (every vessel's measured state, one message) and the leader's
`formation_state`, computes every follower it steers and publishes one `/fleet/cmd`
(command and desired point of each).  It announces its vessels on `/fleet/members`
(latched), so the simulator knows which vessels to serve this way.  With many
followers this replaces 2N message deliveries per step by 2, which is where a
large formation's time goes (docs/performance.md).

With `--with-leader` it steers the leader too (LeaderControl, as the leader node does),
so no leader node runs and the leader's state never leaves the process: per step the
node runs Formation.step, exactly as the headless runner does, and answers for all of
them in one `/fleet/cmd`.  A lock-step run is then two processes and two
messages per step.  It publishes the leader's `formation_state` and `leader_pose`
while anything subscribes (tools).

What a follower node has and this one has not: per-vessel `cmd_wrench`,
`desired_pose` and `control_terms` topics (a recorder takes `/fleet/cmd` and, while it
subscribes, `/fleet/terms`: every steered vessel's control terms in one message) and
run-time gain parameters.  Lock-step and real time behave as in follower_node: a repeated step is
answered from a cache, bit for bit; in real time a leader state older than
`leader_timeout_s` gives zero thrust (and no desired point: NaN) and re-initialises
the controllers.
"""
from __future__ import annotations

import sys
import uuid

import numpy as np
from rclpy.node import Node
from geometry_msgs.msg import PoseStamped
from std_msgs.msg import Float64MultiArray, Int32MultiArray
from trajectory_msgs.msg import MultiDOFJointTrajectory

from usv_formation.scenario import ScenarioError, load_scenario
from usv_transport.frames import as_measured
from usv_transport.lockstep import StepAnswers, StepPairs
from usv_transport import messages as msg
from usv_transport.qos import LATCHED, PUBLISH_QOS, STEP_QOS
from usv_transport.node import DeclaredParameters, NodeSetupError, pop_flag, pop_option, run_node

from ..core.dssmc import TERM_NAMES
from ..core.formation import Formation
from ..core.geometry import LeaderState
from ..core.link import extrapolate
from .follower_node import LeaderWatch, group_names, scenario_argument, subscribe_leader_state



class FleetNode(Node):
    def __init__(self, names: list[str] | None = None, with_leader: bool = False, **kwargs):
        """`names`: the followers to steer (default: all of the scenario's); `with_leader`:
        steer the leader too."""
        super().__init__("fleet", **kwargs)
        p = DeclaredParameters(self)
        path = p.declare("scenario", "", "scenario YAML file (required)")
        if not path:
            raise NodeSetupError("fleet: parameter 'scenario' (a YAML file) is required")
        s = self.scenario = load_scenario(path)
        if not s.sensors.ideal:
            raise NodeSetupError(f"fleet: {s.source} has sensors: {s.sensors.preset}; the fleet interface carries "
                                 "exact states only (sensors: ideal): run per-vessel nodes (without --fleet)")
        self.lvtd = p.declare("lvtd", s.lvtd, "use the LVTD, eq. (35) (default: the scenario's)")
        self.lockstep = p.declare("lockstep", True, "answer each simulator step exactly (false: real time)")
        leader_topic = p.declare("leader_state_topic", f"/{s.leader.name}/formation_state",
                                 "the leader's formation_state topic")
        self.leader_timeout = p.declare("leader_timeout_s", 1.0, "real time: a leader state older than this "
                                        "is stale (wall s)", 0.001, 3600.0)
        p.check_overrides()
        names = group_names(s, "", "fleet") if names is None else names
        if not names and not with_leader:
            raise NodeSetupError("fleet: no follower to steer")
        self.names = names
        self.formation = Formation(s, self.lvtd, followers=names, with_leader=with_leader)
        self.with_leader = with_leader
        # the rows of /fleet/cmd: the leader's first (with_leader), then the followers'
        self.indices = np.array(self.formation.rows, dtype=int)
        self.n_vessels = len(s.vessels)
        self.clock = msg.StepClock(s.control_period)

        self.cmd_pub = self.create_publisher(Float64MultiArray, msg.FLEET_COMMAND_TOPIC, PUBLISH_QOS)
        self.terms_pub = self.create_publisher(Float64MultiArray, msg.FLEET_TERMS_TOPIC, PUBLISH_QOS)
        members = self.create_publisher(Int32MultiArray, msg.FLEET_MEMBERS_TOPIC, LATCHED)
        # who claims them: the node's name and a token of its own (two fleet nodes may share a name)
        self.claim = f"{self.get_fully_qualified_name()} {uuid.uuid4().hex[:8]}"
        members.publish(msg.fleet_members(self.indices, self.claim))
        self.create_subscription(Float64MultiArray, msg.FLEET_STATE_TOPIC, self._on_states, STEP_QOS, raw=True)
        if with_leader:
            self.state_pub = self.create_publisher(MultiDOFJointTrajectory, leader_topic, PUBLISH_QOS)
            self.pose_pub = self.create_publisher(PoseStamped, f"/{s.leader.name}/leader_pose", PUBLISH_QOS)
        else:
            subscribe_leader_state(self, leader_topic, self.clock, self._on_leader)
        self.pairs = StepPairs()                    # lock-step: fleet states and the leader's state
        self.answers = StepAnswers(lambda data: self.cmd_pub.publish(data), self._restarted)  # cache: /fleet/cmd
        self.watch = LeaderWatch(self.get_logger(), self.leader_timeout)   # real time
        self.get_logger().info(f"fleet of {len(names)} followers ({', '.join(names)})"
                               f"{' and the leader ' + s.leader.name if with_leader else ''}, "
                               f"LVTD {'on' if self.lvtd else 'off'}, {'lock-step' if self.lockstep else 'real time'}")

    def _restarted(self, k: int, last_k: int) -> None:
        self.get_logger().warning(f"step {k} after step {last_k}: the simulator restarted; resetting")
        self.formation.reset()

    # --- inputs -------------------------------------------------------------------
    def _on_states(self, m: bytes) -> None:
        try:
            k, rows = msg.fleet_states_of(m, self.n_vessels)
        except ValueError as exc:
            self.get_logger().error(f"ignoring malformed fleet states: {exc}", throttle_duration_sec=1.0)
            return
        if not self.lockstep and not self.with_leader:
            self._step_realtime(k, rows)
            return
        if not self.answers.new_step(k):
            return
        if self.with_leader:
            self._step_with_leader(k, rows)
            return
        self.pairs.own[k] = rows
        self._try_step(k)

    def _on_leader(self, k: int, ls: LeaderState) -> None:
        self.watch.heard(ls, k)
        if self.lockstep:
            self.pairs.leader[k] = ls
            self._try_step(k)

    # --- stepping -----------------------------------------------------------------
    def _try_step(self, k: int) -> None:
        pair = None if k == self.answers.last_k else self.pairs.pop(k)
        if pair is not None:
            out = self.formation.step(k, *pair)
            self._answer(k, out.tau, out.desired)

    def _answer(self, k: int, tau: np.ndarray, desired: np.ndarray) -> None:
        """Lock-step: publish step k's /fleet/cmd (rows in self.indices' order) and cache it for a retry."""
        data = msg.fleet_commands(k, self.indices, tau, desired)
        self.cmd_pub.publish(data)
        self.answers.answered(k, data)
        self._publish_terms(k)

    def _publish_terms(self, k: int) -> None:
        """Step k's control terms of every steered vessel, while anything subscribes."""
        if self.terms_pub.get_subscription_count():
            values = [[c.terms[n] for n in TERM_NAMES] for c in self.formation.controllers]
            self.terms_pub.publish(msg.fleet_terms(k, self.indices, TERM_NAMES, np.array(values, float)))

    def _step_with_leader(self, k: int, rows: np.ndarray) -> None:
        """Formation.step, the headless runner's step: the leader (its path, eq. 45/46),
        then the followers on its state (eq. 6)."""
        out = self.formation.step(k, rows)
        stamp = self.clock.ns(k)
        if self.state_pub.get_subscription_count():
            self.state_pub.publish(msg.formation_state(stamp, self.scenario.leader.name, out.leader))
        self._answer(k, out.tau, out.desired)
        if self.pose_pub.get_subscription_count():
            own = as_measured(rows[0])
            self.pose_pub.publish(msg.pose(stamp, own[0], own[1], own[2]))

    def _step_realtime(self, k: int, rows: np.ndarray) -> None:
        if not self.watch.fresh():
            self.formation.reset()          # re-initialise from the state when the leader is back
            n = len(self.indices)
            self.cmd_pub.publish(msg.fleet_commands(k, self.indices, np.zeros((n, 2)), np.full((n, 2), np.nan)))
            return
        # the leader's state as of its own stamp, carried to this step's time
        leader = extrapolate(self.watch.latest, (k - self.watch.latest_k) * self.clock.dt)
        out = self.formation.step(k, rows, leader)
        self.cmd_pub.publish(msg.fleet_commands(k, self.indices, out.tau, out.desired))
        self._publish_terms(k)


def main(argv=None) -> int:
    """`fleet [--executor events|single] [--vessels a,b] [--with-leader] --ros-args -p scenario:=FILE ...`"""
    with_leader, argv = pop_flag(sys.argv if argv is None else argv, "--with-leader")
    wanted, argv = pop_option(argv, "--vessels", "")

    def make():
        return FleetNode(group_names(load_scenario(scenario_argument(argv, "fleet")), wanted, "fleet"),
                         with_leader=with_leader)
    return run_node(make, argv, (ScenarioError,))


if __name__ == "__main__":
    raise SystemExit(main())
