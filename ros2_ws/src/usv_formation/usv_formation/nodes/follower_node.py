"""A follower node: observer, filters, LVTD and DSSMC on eq. (6) from the leader's state.

Lock-step: computes step k when it holds both its own `odom` of step k and the
leader's `formation_state` of step k (a scenario's `link` then decides, seeded, which
of the leader's states has reached it: core/link.py).  Real time (`lockstep:=false`):
computes on every `odom` with the newest leader state, carried from its stamp to the
odom's time with the leader's velocity and acceleration; if that state came longer
than `leader_timeout_s` ago (wall clock), it holds a safe command, zero thrust.
Adapter over usv_formation.core.formation.FollowerControl.

`followers` (main_group) runs several followers in one process on one executor:
one FollowerNode per vessel, each in its namespace, and one shared subscription to
the leader's state, so a step's leader state is delivered to the process once.
"""
from __future__ import annotations

import sys
import time

from trajectory_msgs.msg import MultiDOFJointTrajectory

from usv_transport import messages as msg
from usv_transport.lockstep import StepPairs
from usv_formation.scenario import ScenarioError, load_scenario
from usv_transport.qos import STEP_QOS
from usv_transport.node import NodeSetupError, pop_option, run_node, subscribe_decoded

from ..core.formation import FollowerControl
from ..core.geometry import LeaderState
from ..core.link import extrapolate
from .controller_node import ControllerNode


def leader_state_of(data: bytes) -> tuple[int, LeaderState]:
    """(stamp [ns], leader state) of a serialized formation_state; ValueError if malformed."""
    stamp, fields = msg.formation_state_of(data)
    return stamp, LeaderState(*fields)


def subscribe_leader_state(node, topic: str, clock: msg.StepClock, take) -> None:
    """Call take(step, leader state) for every well-formed formation_state on `topic`."""
    subscribe_decoded(node, MultiDOFJointTrajectory, topic, leader_state_of,
                      lambda m: take(clock.step_of_ns(m[0]), m[1]), STEP_QOS)


class LeaderWatch:
    """Real time: the newest leader state and whether it is fresh, saying so at the first
    check and whenever that changes."""

    def __init__(self, logger, timeout_s: float):
        self.logger, self.timeout = logger, timeout_s
        self.latest: LeaderState | None = None
        self.latest_k = 0                    # the step its stamp says
        self.latest_wall = -float("inf")
        self.stale: bool | None = None       # None: not checked yet

    def heard(self, ls: LeaderState, k: int) -> None:
        self.latest, self.latest_k, self.latest_wall = ls, k, time.monotonic()

    def fresh(self) -> bool:
        fresh = self.latest is not None and time.monotonic() - self.latest_wall <= self.timeout
        if not fresh and not self.stale:
            if self.latest is None:
                self.logger.info("no leader state yet: holding zero thrust")
            else:
                self.logger.warning(f"leader state stale (> {self.timeout:g} s): holding zero thrust")
        elif fresh and self.stale is not False:
            self.logger.info("leader state fresh: following")
        self.stale = not fresh
        return fresh


class FollowerNode(ControllerNode):
    role = "follower"

    def __init__(self, subscribe_leader: bool = True, **kwargs):
        """`subscribe_leader=False`: someone else calls take_leader (a FollowerGroup)."""
        super().__init__("follower", **kwargs)
        leader = self.scenario.leader.name
        self.leader_topic = topic = self.params.declare("leader_state_topic", f"/{leader}/formation_state",
                                    "the leader's formation_state topic")
        self.leader_timeout = self.params.declare(
            "leader_timeout_s", 1.0, "real time: a leader state older than this is stale (wall s)", 0.001, 3600.0)
        self.params.check_overrides()
        self.core = FollowerControl(self.scenario, self.vessel, self.lvtd)
        self.take_start_gains()
        if subscribe_leader:
            subscribe_leader_state(self, topic, self.clock, self.take_leader)
        self.pairs = StepPairs()                  # lock-step: own odometry and the leader's state
        self.watch = LeaderWatch(self.get_logger(), self.leader_timeout)   # real time
        self.get_logger().info(f"follower '{self.vessel.name}' of '{leader}', offset "
                               f"({self.vessel.offset[0]:.3f}, {self.vessel.offset[1]:.3f}) m, "
                               f"LVTD {'on' if self.lvtd else 'off'}, {self.mode()}; waiting for odom and {topic}")

    @property
    def controller(self):
        return self.core.controller

    def take_leader(self, k: int, ls: LeaderState) -> None:
        self.watch.heard(ls, k)
        if self.lockstep:
            self.pairs.leader[k] = ls
            self._try_step(k)

    def on_state(self, k: int, state: tuple[float, ...]) -> None:
        if not self.lockstep:
            self._step_realtime(k, state)
            return
        self.pairs.own[k] = state
        self._try_step(k)

    def _try_step(self, k: int) -> None:
        pair = None if k == self.answers.last_k else self.pairs.pop(k)
        if pair is not None:
            tau, ref = self.core.step(*pair, k)
            self.answer(k, tau, ref)

    def _step_realtime(self, k: int, state) -> None:
        if not self.watch.fresh():
            self.controller.reset()         # re-initialise from the state when the leader is back
            self.cmd_pub.publish(msg.command(self.clock.ns(k), self.vessel.name, 0.0, 0.0))
            return
        # the leader's state as of its own stamp, carried to this step's time
        leader = extrapolate(self.watch.latest, (k - self.watch.latest_k) * self.clock.dt)
        tau, ref = self.core.step(state, leader)
        self.answer(k, tau, ref)


class FollowerGroup:
    """Followers of one scenario in one process: their nodes, one leader subscription.

    Parameters given to the process (`--ros-args -p name:=value`) reach every node.
    """

    def __init__(self, names: list[str], context=None, parameter_overrides=None):
        if not names:
            raise NodeSetupError("followers: no follower to run")
        self.nodes: list[FollowerNode] = []
        try:
            for nm in names:
                self.nodes.append(FollowerNode(subscribe_leader=False, context=context, namespace=f"/{nm}",
                                               parameter_overrides=parameter_overrides))
        except Exception:
            for node in self.nodes:
                node.destroy_node()
            raise
        self.hub = self.nodes[0]
        subscribe_leader_state(self.hub, self.hub.leader_topic, self.hub.clock, self._take_leader)

    def _take_leader(self, k: int, ls: LeaderState) -> None:
        """The leader's state, decoded once, for every follower."""
        for node in self.nodes:
            node.take_leader(k, ls)


def group_names(scenario, wanted: str, who: str = "followers") -> list[str]:
    """The followers to run: all of the scenario's (wanted == "") or a comma list of them."""
    names = [v.name for v in scenario.followers]
    if not wanted:
        return names
    picked = [w.strip() for w in wanted.split(",") if w.strip()]
    unknown = [w for w in picked if w not in names]
    if unknown:
        raise NodeSetupError(f"{who}: --vessels {', '.join(unknown)}: not a follower of "
                             f"{scenario.source} (followers: {', '.join(names)})")
    return picked


def scenario_argument(argv: list[str], who: str = "followers") -> str:
    """The value of `-p scenario:=PATH` after --ros-args (the group reads it before any node exists)."""
    args = argv[argv.index("--ros-args") + 1:] if "--ros-args" in argv else []
    for flag, value in zip(args, args[1:]):
        if flag in ("-p", "--param") and value.startswith("scenario:="):
            return value.split(":=", 1)[1]
    raise NodeSetupError(f"{who}: parameter 'scenario' is required (--ros-args -p scenario:=FILE)")


def main(args=None) -> int:
    return run_node(FollowerNode, args, (ScenarioError,))


def main_group(argv=None) -> int:
    """`followers [--executor events|single] [--vessels a,b] --ros-args -p scenario:=FILE ...`"""
    wanted, argv = pop_option(sys.argv if argv is None else argv, "--vessels", "")

    def make():
        return FollowerGroup(group_names(load_scenario(scenario_argument(argv)), wanted)).nodes
    return run_node(make, argv, (ScenarioError,))


if __name__ == "__main__":
    raise SystemExit(main())
