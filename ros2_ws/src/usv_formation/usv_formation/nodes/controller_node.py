"""What the leader and follower nodes share: parameters, the step protocol, outputs.

A thin adapter over usv_formation.core.formation (no control maths here).  A node
runs in its vessel's namespace (`-r __ns:=/follower_1`) and uses relative topics:
it subscribes to `odom`, and per control step publishes `cmd_wrench` and
`desired_pose` (what the simulator waits for), then the diagnostic `control_terms`
(the observer's estimate d_hat, eq. (9), and the law's inner terms, in one message)
when anything subscribes to it.

With sensors (`sensors: rtk | standalone`), it subscribes instead to the vessel's sensor
topics (messages.py); a step is complete when every sample due in it (by the sensors'
rates and latencies) is in (usv_transport.lockstep.SensedSteps), and the vessel's estimator
(core/estimator.py) turns them into the state the law uses, published as
`odom/filtered` while anything subscribes, at `filtered_rate` (10 Hz unless told).

Steps are identified by their stamp (messages.StepClock).  The same step received
twice (the simulator's retry) is answered again from a cache, bit for bit; a step
older than the last one means the simulator restarted, and the controller resets
(usv_transport.lockstep.StepAnswers).
"""
from __future__ import annotations

import os
import time

from geometry_msgs.msg import PoseStamped, WrenchStamped
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from sensor_msgs.msg import JointState

import numpy as np

from usv_sim.core.sensors import PACER, Delivery, due, timing
from usv_transport import messages as msg
from usv_transport.lockstep import SensedSteps, StepAnswers
from usv_transport.node import DeclaredParameters, NodeSetupError, sched_policy, subscribe_decoded
from usv_transport.qos import PUBLISH_QOS, STEP_QOS

from ..core.config import GAIN_FIELDS, check_gain
from ..core.dssmc import GAIN_MAX, TERM_NAMES
from ..core.estimator import make_estimator
from ..scenario import load_scenario

_ARRIVED = np.ones(1, bool)  # a sample's mask in a one-vessel Delivery (read, never written)
FILTERED_RATE = 10.0        # [Hz] odom/filtered by default (every step of the law would add a
                            # message per vessel and step to what a recorded run writes)


class ControllerNode(Node):
    role = ""

    def __init__(self, node_name: str, **kwargs):
        super().__init__(node_name, **kwargs)
        self.params = p = DeclaredParameters(self)
        path = p.declare("scenario", "", "scenario YAML file (required)")
        if not path:
            raise NodeSetupError(f"{node_name}: parameter 'scenario' (a YAML file) is required")
        self.scenario = load_scenario(path)
        ns = self.get_namespace().strip("/")
        name = p.declare("vessel", ns, "vessel name in the scenario (default: the node's namespace)")
        if not name:
            raise NodeSetupError(f"{node_name}: run it in the vessel's namespace (-r __ns:=/<vessel>) "
                                 "or set the parameter 'vessel'")
        if ns != name:
            raise NodeSetupError(f"{node_name}: namespace '/{ns}' must be the vessel's name '/{name}' "
                                 "(topics are relative to it)")
        self.vessel = self.scenario.vessel(name)
        if self.vessel.role != self.role:
            raise NodeSetupError(f"{node_name}: vessel '{name}' is a {self.vessel.role} in "
                                 f"{self.scenario.source}, not a {self.role}")
        self.lvtd = p.declare("lvtd", self.scenario.lvtd, "use the LVTD, eq. (35) (default: the scenario's)")
        self.lockstep = p.declare("lockstep", True, "answer each simulator step exactly (false: real time)")
        # the DSSMC's gains as parameters, settable at run time; a baseline law (core/laws.py)
        # takes its gains from the scenario's controller.<law> only
        dssmc = self.scenario.controller["law"] == "dssmc"
        self.start_gains = {g: p.declare(g, float(self.vessel.gains[g]), f"gain {g} [{meta['unit']}] (Tables 2/4); "
                                         "settable at run time", 0.0, GAIN_MAX, dynamic=True)
                            for g, meta in GAIN_FIELDS.items()} if dssmc else {}
        self.clock = msg.StepClock(self.scenario.control_period)
        rate = 1.0 / self.scenario.control_period
        filtered_rate = p.declare("filtered_rate", min(FILTERED_RATE, rate), "rate [Hz] of odom/filtered "
                                  "(with sensors): the control rate or a whole fraction of it", 1e-3, rate)
        self.filtered_every = max(1, round(rate / filtered_rate))
        if abs(rate / filtered_rate - self.filtered_every) > 1e-6:
            raise NodeSetupError(f"{node_name}: parameter 'filtered_rate' = {filtered_rate:g} Hz: must be the "
                                 f"control rate {rate:g} Hz divided by a whole number")

        self.cmd_pub = self.create_publisher(WrenchStamped, "cmd_wrench", PUBLISH_QOS)
        self.desired_pub = self.create_publisher(PoseStamped, "desired_pose", PUBLISH_QOS)
        self.terms_pub = self.create_publisher(JointState, "control_terms", PUBLISH_QOS)
        self.sensors = None if self.scenario.sensors.ideal else self.scenario.sensors
        if self.sensors is None:
            subscribe_decoded(self, Odometry, "odom", msg.odometry_of, self._on_odom, STEP_QOS)
        else:
            self._subscribe_sensors()
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self._readers: dict = {}                  # diagnostics publisher -> its matched subscriptions
        self.answers = StepAnswers(self._publish, self._restarted)    # cache: [(publisher, message)]

    # --- subclass interface -------------------------------------------------------
    @property
    def controller(self):
        raise NotImplementedError

    def on_state(self, k: int, state: tuple[float, ...]) -> None:
        """Step k's state (as measured on odom, or as estimated from the sensors), a step
        to compute (a repeat was answered from the cache before this)."""
        raise NotImplementedError

    def checks_steps(self) -> bool:
        """Whether a repeated step is answered from the cache (lock-step), not computed."""
        return self.lockstep

    def reset(self) -> None:
        self.controller.reset()
        if self.sensors is not None:
            self.estimator = make_estimator(self.scenario, self.vessel)
            self.sensed.clear()

    # --- the state: odometry, or sensors and the estimator ------------------------------
    def _on_odom(self, m: tuple[int, tuple[float, ...]]) -> None:
        """m: (stamp [ns], measured state) of this vessel's odom (messages.odometry_of)."""
        self._take_state(self.clock.step_of_ns(m[0]), lambda: m[1])

    def _take_state(self, k: int, state_of) -> None:
        """Step k: answered again from the cache if it is a repeat; else `state_of()` (after
        a restart's reset) goes to the law."""
        if self.checks_steps() and not self.answers.new_step(k):
            return
        self.on_state(k, state_of())

    def _subscribe_sensors(self) -> None:
        datum = self.sensors.datum
        self.estimator = make_estimator(self.scenario, self.vessel)
        tim = timing(self.sensors, self.scenario.control_period)
        self.sensed = SensedSteps(lambda k: due(tim, k), PACER)
        for kind, topic in msg.SENSOR_TOPICS.items():
            subscribe_decoded(self, msg.SENSOR_TYPES[kind], topic,
                              lambda d, kind=kind: msg.sensor_sample_of(kind, d, datum),
                              lambda m, kind=kind: self._on_sample(kind, *m), STEP_QOS)
        self.filtered_pub = self.create_publisher(Odometry, msg.FILTERED_TOPIC, PUBLISH_QOS)

    def _on_sample(self, kind: str, stamp_ns: int, value) -> None:
        self.sensed.sample(kind, self.clock.step_of_ns(stamp_ns), value)
        self._drain()

    def _drain(self) -> None:
        """Every complete step, in order: the estimator, then the law."""
        for k, entries in list(self.sensed.ready(wait=self.lockstep)):
            self._take_state(k, lambda k=k, entries=entries: self._estimate(k, entries))

    def _estimate(self, k: int, entries) -> tuple[float, ...]:
        delivery = Delivery(k, 1, {kind: (j, _ARRIVED, np.array([value], float)) for kind, j, value in entries})
        repairs = int(self.estimator.repairs[0])
        state = tuple(self.estimator.step(k, delivery)[0].tolist())
        if self.estimator.repairs[0] > repairs:
            self.get_logger().error(f"step {k}: the estimator's covariance lost finiteness or a positive diagonal: "
                                    "reset to its initial covariance and the last finite state "
                                    f"({int(self.estimator.repairs[0])} time(s) so far)")
        if k % self.filtered_every == 0 and self.readers(self.filtered_pub, k):
            self.filtered_pub.publish(msg.filtered_odometry(self.clock.ns(k), self.vessel.name, state,
                                                            self.estimator.covariance()[0]))
        return state

    def take_start_gains(self) -> None:
        """Gains given at start (`-p k1:=3`) over the scenario's, checked as at run time."""
        changed = {g: v for g, v in self.start_gains.items() if v != self.vessel.gains[g]}
        for g, v in changed.items():
            why = check_gain(g, v)
            if why:
                raise NodeSetupError(f"{self.get_name()}: parameter '{g}': {why}")
        if changed:
            self.controller.set_gains(**changed)
            self.get_logger().info("gains from parameters: " + ", ".join(f"{k}={v:g}" for k, v in changed.items()))

    # --- shared mechanics ----------------------------------------------------------
    def mode(self) -> str:
        """For the start-up line: lock-step or real time, the process's scheduling and CPUs."""
        return f"{'lock-step' if self.lockstep else 'real time'}, {sched_policy()}, CPUs {sorted(os.sched_getaffinity(0))}"

    @staticmethod
    def _publish(out) -> None:
        for pub, m in out:
            pub.publish(m)

    def _restarted(self, k: int, last_k: int) -> None:
        self.get_logger().warning(f"step {k} after step {last_k}: the simulator restarted; resetting")
        self.reset()

    def answer(self, k: int, tau, ref, first=()) -> None:
        """Publish step k's outputs (`first` before the command), diagnostics last; cache them."""
        failures = getattr(self.controller, "failures", 0)       # the MPC's failed solves (core/nmpc.py)
        if failures > getattr(self, "_failures_said", 0):
            self.get_logger().warning(f"step {k}: the MPC's solve failed ({failures} so far): holding its last "
                                      "feasible command, zero thrust once that is older than hold_s")
            self._failures_said = failures
        stamp = self.clock.ns(k)
        out = list(first) + [(self.cmd_pub, msg.command(stamp, self.vessel.name, *tau)),
                             (self.desired_pub, msg.pose(stamp, ref.x, ref.y))]
        if self.readers(self.terms_pub, k):              # the terms' dict only when someone reads it
            t = self.controller.terms
            out.append((self.terms_pub, msg.control_terms(stamp, self.vessel.name, TERM_NAMES, (t[n] for n in TERM_NAMES))))
        self._publish(out)
        self.answers.answered(k, out)
        if self.sensors is not None:
            self.estimator.commanded(np.array([tau], float))
        self.last_answer_wall = time.monotonic()

    def readers(self, pub, k: int) -> int:
        """How many subscriptions `pub` (a diagnostics publisher) is matched to; a change is
        logged, so a recorder lost by this side shows in this node's log (docs/reliability.md)."""
        n, before = pub.get_subscription_count(), self._readers.get(pub, 0)
        if n != before:
            self.get_logger().info(f"step {k}: {pub.topic_name} has {n} subscriber(s), {before} before")
            self._readers[pub] = n
        return n

    def _on_set_parameters(self, params) -> SetParametersResult:
        changes = {}
        for prm in params:
            if prm.name in self.start_gains:
                value = float(prm.value)
                why = check_gain(prm.name, value)
                if why:
                    reason = f"{why}; keeping {getattr(self.controller.g, prm.name):g}"
                    self.get_logger().warning(f"refused: {reason}")
                    return SetParametersResult(successful=False, reason=reason)
                changes[prm.name] = value
        if changes:
            self.controller.set_gains(**changes)
            self.get_logger().info("gains changed: " + ", ".join(f"{k}={v:g}" for k, v in changes.items()))
        return SetParametersResult(successful=True)
