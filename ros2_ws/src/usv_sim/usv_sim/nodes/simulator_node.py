"""The simulator node: integrates every vessel's plant and publishes /clock and odometry.

Wiring only: the run (plant, lock-step barrier, metrics) is usv_sim.core.simulation.Simulation
and its rules are usv_sim.core.lockstep.StepBarrier.  Lock-step (default): publish step
k, wait for every vessel's cmd_wrench(k) and desired_pose(k), integrate, publish k+1.
Real time (`realtime:=true`): step on the wall clock at `rate` x real time.
With a recorder (`wait_for_recorder:=true`): wait for /recorder/ready, publish
/simulator/truth (every vessel's true state, disturbance and applied wrench of step k,
one message) while subscribed, /simulator/missed on degraded steps, and /simulator/done.
A fleet node (/fleet/members) gets /fleet/odom and answers on /fleet/cmd instead of
per-vessel topics.  At the end: metrics.json and run_info.json (`metrics_path`).
"""
from __future__ import annotations

import math
import time

import numpy as np
from geometry_msgs.msg import PoseStamped, WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.task import Future
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool, Int32MultiArray, UInt64
from visualization_msgs.msg import MarkerArray

from usv_sim.core.lockstep import StepBarrier
from usv_sim.core.plant import DivergenceError
from usv_sim.core.scenario import ScenarioError, load_scenario
from usv_sim.core.scene import Scene
from usv_sim.core.sensors import PACER
from usv_sim.core.simulation import Simulation
from usv_transport import messages as msg
from usv_transport.node import (DeclaredParameters, NodeSetupError, new_extra_publishers, run_node, subscribe_decoded,
                                wait_for_acks)
from usv_transport.qos import LATCHED, PUBLISH_QOS, STEP_QOS

from .fleet_link import FleetLink

WATCHDOG_PERIOD_S = 0.02


class SimulatorNode(Node):
    def __init__(self, **kwargs):
        super().__init__("simulator", **kwargs)
        p = DeclaredParameters(self)
        path = p.declare("scenario", "", "scenario YAML file (required)")
        if not path:
            raise NodeSetupError("simulator: parameter 'scenario' (a YAML file) is required")
        self.scenario = s = load_scenario(path)
        self.lvtd = p.declare("lvtd", s.lvtd, "label for metrics.json: were controllers run with the LVTD")
        self.realtime = p.declare("realtime", False, "step on the wall clock instead of lock-step")
        self.wait_for_recorder = p.declare("wait_for_recorder", False, "wait for /recorder/ready before step 0")
        self.metrics_path = p.declare("metrics_path", "", "where to write metrics.json ('' = do not write)")
        v = {name: p.declare(name, default, what, lo, hi) for name, default, what, lo, hi in (
            ("rate", 1.0, "real-time factor in realtime mode", 0.01, 1000.0),
            ("step_timeout_s", 2.0, "lock-step: wall seconds to wait for a vessel", 0.01, 3600.0),
            ("retry_s", 0.25, "lock-step: republish a step after this many wall seconds", 0.001, 60.0),
            ("startup_timeout_s", 30.0, "wall seconds to wait for every controller", 0.0, 3600.0),
            ("cmd_timeout_s", 0.5, "realtime: a command older than this gives zero thrust", 0.001, 60.0),
            ("progress_period_s", 5.0, "wall seconds between progress lines (0 = none)", 0.0, 3600.0),
            ("steps", s.steps, "number of control steps to run", 1, 2**62),
            ("clock_every_steps", 10, "publish /clock every this many steps (nodes compute from message "
             "stamps; /clock only drives ROS time)", 1, 1000000),
            ("scene_every_steps", 10, "publish /scene (MarkerArray) every this many steps while "
             "subscribed", 1, 1000000),
            ("recorder_max_lag_steps", 300, "lock-step with a recorder: hold the next step while "
             "/recorder/progress is more than this many steps behind (below the publishers' 1000-sample "
             "history)", 1, 900))}
        self.rate, self.startup_timeout, self.cmd_timeout = v["rate"], v["startup_timeout_s"], v["cmd_timeout_s"]
        self.progress_s, self.steps, self.clock_every = v["progress_period_s"], v["steps"], v["clock_every_steps"]
        self.scene_every = v["scene_every_steps"]
        p.check_overrides()

        self.clock = msg.StepClock(s.control_period)
        self.names = names = [v.name for v in s.vessels]
        n = len(names)
        self.barrier = StepBarrier(n, v["step_timeout_s"], v["retry_s"], self.startup_timeout,
                                   v["recorder_max_lag_steps"] if self.wait_for_recorder else None, self.realtime)
        self.sim = Simulation(s, self.barrier, self.steps)
        self.clock_pub = self.create_publisher(ClockMsg, "/clock", 10)
        # per vessel, what opens its step: its odometry, or with sensors its samples, each on
        # its own topic, the gyro's every step (messages.py)
        if self.sim.sensors is None:
            self.odom_pubs = [self.create_publisher(Odometry, f"/{nm}/odom", PUBLISH_QOS) for nm in names]
        else:
            self.sensor_pubs = [{kind: self.create_publisher(msg.SENSOR_TYPES[kind], f"/{nm}/{topic}", PUBLISH_QOS)
                                 for kind, topic in msg.SENSOR_TOPICS.items()} for nm in names]
            self.odom_pubs = [pubs[PACER] for pubs in self.sensor_pubs]
        # for a recorder: one message per step for the whole fleet, not three per vessel
        self.truth_pub = self.create_publisher(JointState, msg.TRUTH_TOPIC, PUBLISH_QOS)
        self.truth_names = msg.truth_names(names)
        self.missed_pub = self.create_publisher(Int32MultiArray, "/simulator/missed", PUBLISH_QOS)
        # the scene for a 3D view (core/scene.py), while something subscribes
        self.scene_pub = self.create_publisher(MarkerArray, msg.SCENE_TOPIC, PUBLISH_QOS)
        self.scene = Scene(names, s.offsets, s.control_period, s.waves.length, s.waves.beam)
        self.done_pub = self.create_publisher(UInt64, "/simulator/done", LATCHED)
        self.recorder_ready = not self.wait_for_recorder
        if self.wait_for_recorder:
            self.create_subscription(Bool, "/recorder/ready", lambda m: setattr(self, "recorder_ready", m.data), LATCHED)
            self.progress_sub = self.create_subscription(UInt64, "/recorder/progress", self._on_recorder_progress, 10)
        self.cmd_subs = [subscribe_decoded(self, WrenchStamped, f"/{nm}/cmd_wrench", msg.command_of,
                                           lambda m, i=i: self._on_cmd(i, *m), STEP_QOS) for i, nm in enumerate(names)]
        for i, nm in enumerate(names):
            subscribe_decoded(self, PoseStamped, f"/{nm}/desired_pose", msg.point_of,
                              lambda m, i=i: self._on_desired(i, *m), STEP_QOS)
        self.fleet = FleetLink(self, names, self._on_fleet_rows)
        self.extra_publishers: dict[str, int] = {}   # vessel -> most publishers seen on its cmd_wrench
        self.phase = "startup"
        self.done_future, self.exit_code = Future(), 0
        wall = Clock(clock_type=ClockType.STEADY_TIME)
        self._t0_wall = self._last_progress = self._last_graph_check = time.monotonic()
        self.create_timer(WATCHDOG_PERIOD_S, self._watchdog, clock=wall)
        self.rt_timer = None
        if self.realtime:
            self.rt_timer = self.create_timer(s.control_period / self.rate, self._realtime_tick, clock=wall,
                                              autostart=False)
        self.get_logger().info(
            f"scenario '{s.name}': {n} vessels, {self.steps} steps of {s.control_period:g} s, "
            f"{'real time x%g' % self.rate if self.realtime else 'lock-step'}; waiting for controllers")

    # --- inputs -------------------------------------------------------------------
    def _on_recorder_progress(self, m: UInt64) -> None:
        if self.barrier.recorder_at(self.clock.step_of_ns(m.data), time.monotonic()):
            self._publish_step(range(len(self.names)))

    def _on_cmd(self, i: int, stamp_ns: int, tau_u: float, tau_r: float) -> None:
        if self._take_cmd(i, self.clock.step_of_ns(stamp_ns), (tau_u, tau_r)):
            self._maybe_advance()

    def _on_desired(self, i: int, stamp_ns: int, x: float, y: float) -> None:
        if self.barrier.take_desired(i, self.clock.step_of_ns(stamp_ns), (x, y), time.monotonic()):
            self._maybe_advance()

    def _on_fleet_rows(self, k: int, idx, tau, desired) -> None:
        if self.barrier.take_rows(k, idx, tau, desired, time.monotonic(), self._warn_non_finite):
            self._maybe_advance()

    def _take_cmd(self, i: int, k: int, tau: tuple[float, float]) -> bool:
        self._warn_non_finite(i, tau)
        return self.barrier.take_cmd(i, k, tau, time.monotonic())

    def _warn_non_finite(self, i: int, tau) -> None:
        if not (math.isfinite(tau[0]) and math.isfinite(tau[1])):
            # the actuator gives zero thrust for it (FleetPlant.apply_limits); say so, once a second
            self.get_logger().warning(f"{self.names[i]}: non-finite command {tau}: zero thrust",
                                      throttle_duration_sec=1.0)

    # --- stepping -----------------------------------------------------------------
    def _publish_step(self, vessels) -> None:
        k = self.barrier.k
        stamp = self.clock.ns(k)
        if k % self.clock_every == 0:
            self.clock_pub.publish(ClockMsg(clock=self.clock.stamp(k)))
        measured = self.sim.measured()
        if self.sim.sensors is not None:
            for i in vessels:
                self._publish_samples(i, measured)
        else:
            for i in vessels:
                if self.odom_pubs[i].get_subscription_count():
                    self.odom_pubs[i].publish(msg.odometry(stamp, self.names[i], measured[i]))
            self.fleet.publish(k, measured, vessels)
        self.barrier.published(time.monotonic())

    def _publish_samples(self, i: int, delivery) -> None:
        """Vessel i's samples of this step, each stamped when it was measured (a dropped one as
        its marker), the gyro's last: it opens the controller's step."""
        suite = self.scenario.sensors
        for kind, (j, mask, values) in sorted(delivery.samples.items(), key=lambda kv: kv[0] == PACER):
            self.sensor_pubs[i][kind].publish(msg.sensor_sample(
                self.clock.ns(j), self.names[i], kind, values[i] if mask[i] else None, suite.sensor(kind).noise_std,
                suite.datum, suite.velocity.frame))

    def _maybe_advance(self) -> None:
        missing = self.barrier.ready_to_step(time.monotonic())
        if missing is not None:
            if self.barrier.rejoined.any():
                self.get_logger().info("rejoined: " + ", ".join(np.array(self.names)[self.barrier.rejoined]))
            self._advance(missing)

    def _advance(self, missing: np.ndarray) -> None:
        """Score step k, integrate to k+1 and publish it (or finish)."""
        scene = self.barrier.k % self.scene_every == 0 and self.scene_pub.get_subscription_count() > 0
        truth = self.truth_pub.get_subscription_count() > 0
        try:
            rec = self.sim.advance(missing, time.monotonic(), truth=truth or scene)
        except DivergenceError as exc:
            self.get_logger().error(str(exc))
            self._finish(exit_code=3)
            return
        # step k's record goes out before step k+1: a split bag cuts files at step boundaries
        if truth:
            self.truth_pub.publish(msg.truth(self.clock.ns(rec.k), self.truth_names, rec.x, rec.d, rec.applied))
        if scene:
            self.scene_pub.publish(msg.scene(self.clock.ns(rec.k), self.scene.add(rec.k, rec.x, rec.desired, rec.d)))
        if missing.any():
            # [step, vessel indices...]: self-describing, whatever order topics arrive in
            self.missed_pub.publish(Int32MultiArray(data=[int(rec.k)] + [int(i) for i in np.nonzero(missing)[0]]))
        if self.sim.done:
            self._finish()
        elif not self.realtime:
            if self.barrier.recorder_behind():
                # the recorder is starved: wait for it rather than let it lose messages
                self.barrier.hold(time.monotonic())
                self.get_logger().info(f"step {self.barrier.k}: waiting for the recorder (at step "
                                       f"{self.barrier.recorder_k})", throttle_duration_sec=5.0)
            else:
                self._publish_step(range(len(self.names)))

    def _realtime_tick(self) -> None:
        if self.phase == "running":
            self._advance(self.barrier.realtime_commands(time.monotonic(), self.cmd_timeout))
            if self.phase == "running":
                self._publish_step(range(len(self.names)))

    # --- start-up and the watchdog --------------------------------------------------
    def _ready(self) -> np.ndarray:
        """Per vessel: its odom and its cmd_wrench (or the fleet topics, for a fleet member)
        matched to a controller (not only discovered)."""
        fleet = self.fleet.matched()
        return np.array([(self.fleet.members[i] and fleet) or (self.odom_pubs[i].get_subscription_count() >= 1
                                                          and self.cmd_subs[i].get_publisher_count() >= 1)
                         for i in range(len(self.names))])

    def _start(self, ready: np.ndarray) -> None:
        if not ready.all():
            self.get_logger().warning(
                "starting without controller(s) for " + ", ".join(np.array(self.names)[~ready])
                + f" after {self.startup_timeout:g} s: zero thrust until they answer")
        self.phase = "running"
        self._t0_wall = time.monotonic()
        self.barrier.start(ready, self._t0_wall)
        if self.realtime:
            self.rt_timer.reset()
        self._publish_step(range(len(self.names)))

    def _watchdog(self) -> None:
        now = time.monotonic()
        if self.phase == "startup":
            if not self.recorder_ready:
                if now - self._t0_wall >= self.startup_timeout:
                    self.get_logger().error(f"no /recorder/ready within {self.startup_timeout:g} s")
                    self._finish(exit_code=1)
                return
            ready = self._ready()
            if ready.all() or now - self._t0_wall >= self.startup_timeout:
                self._start(ready)
            elif now - self._last_progress >= 5.0:      # say what it waits for, every 5 s
                self._last_progress = now
                self.get_logger().info("waiting for the controllers of " + ", ".join(np.array(self.names)[~ready])
                                       + f" (their odom or gyro subscription and cmd_wrench publisher; at most "
                                       f"{self.startup_timeout:g} s)")
            return
        if self.phase != "running":
            return
        if now - self._last_graph_check >= 1.0:
            self._last_graph_check = now
            self._check_intruders()
        if self.progress_s > 0 and now - self._last_progress >= self.progress_s:
            self._last_progress = now
            self.get_logger().info(self.sim.progress_line(now - self._t0_wall))
        if self.barrier.held_since is not None and self.progress_sub.get_publisher_count() == 0:
            self.get_logger().error("the recorder is gone: not waiting for it any more")
            self.barrier.recorder_gone(now)
            self._publish_step(range(len(self.names)))
        tick = self.barrier.tick(now)
        if tick.stalled_s:
            self.get_logger().warning(f"the simulator did not run for {tick.stalled_s:.1f} s: "
                                      "not counted against the vessels' step timeouts")
        if tick.timed_out is not None:
            self.get_logger().warning(f"step {self.barrier.k}: no answer from "
                                      f"{', '.join(np.array(self.names)[tick.timed_out])} within "
                                      f"{self.barrier.timeout_now:g} s: zero thrust, marked degraded")
        if tick.advance is not None:
            self._advance(tick.advance)
        elif tick.retry is not None:
            self._publish_step(tick.retry)

    def _check_intruders(self) -> None:
        """More than one publisher on a vessel's cmd_wrench: someone else is steering it."""
        for nm, count, nodes in new_extra_publishers(self, {nm: f"/{nm}/cmd_wrench" for nm in self.names},
                                                     self.extra_publishers):
            self.get_logger().error(f"/{nm}/cmd_wrench has {count} publishers ({', '.join(nodes)}): "
                                    "the run is marked in metrics.json (extra_publishers)")

    def _finish(self, exit_code: int = 0) -> None:
        self.phase, self.exit_code = "done", exit_code
        wall = time.monotonic() - self._t0_wall
        if self.sim.acc.count:
            self._check_intruders()
            marks = {k: v for k, v in (("extra_publishers", self.extra_publishers),
                                       ("fleet_conflicts", self.fleet.conflicts)) if v}
            metrics = self.sim.finish(self.lvtd, self.metrics_path, wall, "realtime" if self.realtime else "lockstep",
                                      marks or None)
            self.get_logger().info(self.sim.done_line(metrics, wall))
        self.done_pub.publish(UInt64(data=self.barrier.k))
        # let every subscriber (a recorder) acknowledge what was published before we exit
        sensor_pubs = [p for pubs in getattr(self, "sensor_pubs", []) for p in pubs.values() if p not in self.odom_pubs]
        if not wait_for_acks([self.done_pub, self.fleet.pub, *self.odom_pubs, *sensor_pubs, self.truth_pub, self.missed_pub,
                              self.clock_pub], 3.0):
            self.get_logger().warning("not every subscriber acknowledged the last messages")
        self.done_future.set_result(exit_code)


def main(args=None) -> int:
    return run_node(SimulatorNode, args, (ScenarioError,))


if __name__ == "__main__":
    raise SystemExit(main())
