"""The simulator node: integrates every vessel's plant and publishes /clock and odometry.

A thin adapter over usv_sim.core.plant.FleetPlant (no plant maths here).

Lock-step (default): publish step k (clock, each vessel's odom),
wait for every vessel's cmd_wrench(k) and desired_pose(k), integrate, publish k+1.
  * Messages lost at start-up are recovered: after `retry_s` without an answer the
    simulator publishes step k again for the vessels that have not answered.
  * A vessel that has not answered after `step_timeout_s` (step 0: `startup_timeout_s`,
    if longer) gets zero thrust for the step, is counted as missed and marked degraded;
    a degraded vessel is no longer waited for until it is heard from again (then it
    is, and rejoins when it answers a step in time).  If every vessel is degraded (a stall of the whole machine),
    each step waits up to 0.1 s for them.
Real time (`realtime:=true`): steps on the wall clock at `rate` x real time; each
vessel holds its last command, and one older than `cmd_timeout_s` gives zero thrust.

For a recorder (`wait_for_recorder:=true`) it waits for `/recorder/ready` before
step 0, publishes `/simulator/truth` while it is subscribed (after integrating step k:
every vessel's true state at t_k, true disturbance d(t_k) and the wrench its actuators
delivered, in one message), `/simulator/missed` ([step, indices of
vessels given zero thrust]) on degraded steps, and at the end `/simulator/done` (the
step count, latched), waiting until subscribers have acknowledged everything.

Fleet interface (messages.py): a fleet node (`fleet`) steers many followers with one
message each way per step.  It announces its vessels on `/fleet/members`; for them the
simulator publishes `/fleet/odom` (every vessel's measured state) and takes
`/fleet/cmd` (command and desired point of each) instead of their own topics.  A
vessel's own `odom` is published only while something subscribes to it.

At the end it writes metrics.json (`metrics_path`), logs the summary table and exits.
"""
from __future__ import annotations

import json
import math
import os
import time
from pathlib import Path

import numpy as np
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.task import Future
from rclpy.duration import Duration
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock as ClockMsg
from geometry_msgs.msg import PoseStamped, WrenchStamped
from nav_msgs.msg import Odometry
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool, Float64MultiArray, Int32MultiArray, UInt64

from usv_sim import cpu_latency
from usv_sim.core.metrics import MetricsAccumulator, write_metrics
from usv_sim.core.plant import DivergenceError
from usv_sim.core.scenario import load_scenario
from usv_sim.core.world import build_plant

from . import messages as msg
from .common import (PUBLISH_QOS, STEP_QOS, DeclaredParameters, NodeSetupError, run_node, sched_policy,
                     subscribe_decoded)

WATCHDOG_PERIOD_S = 0.02
# When every vessel is degraded nothing drives the pace: wait this long per step for any
# of them (an answer rejoins it) instead of racing ahead of controllers that are merely slow.
ALL_DEGRADED_WAIT_S = 0.1
# A watchdog tick this late means the simulator itself did not run (SIGSTOP, a starved
# CPU): that time is not held against the vessels' step timeouts.
STALL_S = 0.5
LATCHED = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
# fleet members: the last announcement of each fleet node (there may be several)
MEMBERS_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)


class SimulatorNode(Node):
    def __init__(self, **kwargs):
        super().__init__("simulator", **kwargs)
        p = DeclaredParameters(self)
        path = p.declare("scenario", "", "scenario YAML file (required)")
        if not path:
            raise NodeSetupError("simulator: parameter 'scenario' (a YAML file) is required")
        self.scenario = load_scenario(path)
        s = self.scenario
        self.lvtd = p.declare("lvtd", s.lvtd, "label for metrics.json: were controllers run with the LVTD")
        self.realtime = p.declare("realtime", False, "step on the wall clock instead of lock-step")
        self.rate = p.declare("rate", 1.0, "real-time factor in realtime mode", 0.01, 1000.0)
        self.step_timeout = p.declare("step_timeout_s", 2.0, "lock-step: wall seconds to wait for a vessel", 0.01, 3600.0)
        self.retry_s = p.declare("retry_s", 0.25, "lock-step: republish a step after this many wall seconds", 0.001, 60.0)
        self.startup_timeout = p.declare("startup_timeout_s", 30.0, "wall seconds to wait for every controller", 0.0, 3600.0)
        self.cmd_timeout = p.declare("cmd_timeout_s", 0.5, "realtime: a command older than this gives zero thrust", 0.001, 60.0)
        self.metrics_path = p.declare("metrics_path", "", "where to write metrics.json ('' = do not write)")
        self.progress_s = p.declare("progress_period_s", 5.0, "wall seconds between progress lines (0 = none)", 0.0, 3600.0)
        self.steps = p.declare("steps", s.steps, "number of control steps to run", 1, 2**62)
        self.clock_every = p.declare("clock_every_steps", 10, "publish /clock every this many steps "
                                     "(nodes compute from message stamps; /clock only drives ROS time)", 1, 1000000)
        self.wait_for_recorder = p.declare("wait_for_recorder", False, "wait for /recorder/ready before step 0")
        self.recorder_max_lag = p.declare("recorder_max_lag_steps", 300, "lock-step with a recorder: hold the next "
                                          "step while /recorder/progress is more than this many steps behind "
                                          "(below the publishers' 1000-sample history)", 1, 900)
        p.check_overrides()

        self.plant = build_plant(s)
        self.clock = msg.StepClock(s.control_period)
        self.names = [v.name for v in s.vessels]
        n = len(self.names)
        self.acc = MetricsAccumulator(self.names, [v.role for v in s.vessels], s.control_period, s.band_m)
        self.clock_pub = self.create_publisher(ClockMsg, "/clock", 10)
        self.odom_pubs = [self.create_publisher(Odometry, f"/{nm}/odom", PUBLISH_QOS) for nm in self.names]
        # for a recorder: one message per step for the whole fleet, not three per vessel
        # (each message costs its sender and the recorder alike; docs/performance.md)
        self.truth_pub = self.create_publisher(JointState, msg.TRUTH_TOPIC, PUBLISH_QOS)
        self.truth_names = msg.truth_names(self.names)
        self.missed_pub = self.create_publisher(Int32MultiArray, "/simulator/missed", PUBLISH_QOS)
        self.done_pub = self.create_publisher(UInt64, "/simulator/done", LATCHED)
        self.recorder_ready = not self.wait_for_recorder
        self.recorder_k = 0                          # the newest step the recorder has written
        self._held_since: float | None = None        # wall time the simulator began to wait for it
        self.held_s = 0.0
        if self.wait_for_recorder:
            self.create_subscription(Bool, "/recorder/ready", self._on_recorder_ready, LATCHED)
            self.progress_sub = self.create_subscription(UInt64, "/recorder/progress", self._on_recorder_progress, 10)
        self.cmd_subs = []
        for i, nm in enumerate(self.names):
            self.cmd_subs.append(subscribe_decoded(self, WrenchStamped, f"/{nm}/cmd_wrench", msg.command_of,
                                                   lambda m, i=i: self._on_cmd(i, *m), STEP_QOS))
            subscribe_decoded(self, PoseStamped, f"/{nm}/desired_pose", msg.point_of,
                              lambda m, i=i: self._on_desired(i, *m), STEP_QOS)
        self.fleet_pub = self.create_publisher(Float64MultiArray, msg.FLEET_STATE_TOPIC, PUBLISH_QOS)
        self.fleet_cmd_sub = self.create_subscription(Float64MultiArray, msg.FLEET_COMMAND_TOPIC, self._on_fleet_cmd,
                                                      STEP_QOS, raw=True)
        self.create_subscription(Int32MultiArray, msg.FLEET_MEMBERS_TOPIC, self._on_fleet_members, MEMBERS_QOS)
        self.in_fleet = np.zeros(n, bool)            # steered over the fleet interface

        self.k = 0
        self.cmd = np.zeros((n, 2))                  # command received for the current step
        self.has_cmd = np.zeros(n, bool)
        self.desired = np.full((n, 2), np.nan)       # desired point of the current step
        self.has_desired = np.zeros(n, bool)
        self.n_answered = 0                          # vessels with both of the step's answers in
        self.last_cmd = np.zeros((n, 2))             # realtime: last command and its wall time
        self.last_cmd_wall = np.full(n, -math.inf)
        self.last_desired = np.full((n, 2), np.nan)
        self.degraded = np.zeros(n, bool)
        self.last_heard = np.full(n, -math.inf)     # wall time of any message from the vessel
        self.extra_publishers: dict[str, int] = {}   # vessel -> most publishers seen on its cmd_wrench
        self._last_graph_check = 0.0
        self.missed = np.zeros(n, dtype=np.int64)
        self._measured, self._measured_k = None, -1
        self.phase = "startup"
        self.done_future = Future()
        self.exit_code = 0
        wall = Clock(clock_type=ClockType.STEADY_TIME)
        self._t0_wall = self._step_wall = self._last_publish_wall = self._last_progress = time.monotonic()
        self._last_watchdog = self._t0_wall
        self.watchdog = self.create_timer(WATCHDOG_PERIOD_S, self._watchdog, clock=wall)
        self.rt_timer = None
        if self.realtime:
            self.rt_timer = self.create_timer(s.control_period / self.rate, self._realtime_tick, clock=wall,
                                              autostart=False)
        self.get_logger().info(
            f"scenario '{s.name}': {n} vessels, {self.steps} steps of {s.control_period:g} s, "
            f"{'real time x%g' % self.rate if self.realtime else 'lock-step'}; waiting for controllers")

    # --- start-up ----------------------------------------------------------------
    def _on_recorder_ready(self, m: Bool) -> None:
        self.recorder_ready = bool(m.data)

    def _on_recorder_progress(self, m: UInt64) -> None:
        self.recorder_k = self.clock.step_of_ns(m.data)
        if self._held_since is not None and not self._recorder_behind():
            self._release_hold()

    def _recorder_behind(self) -> bool:
        return self.wait_for_recorder and not self.realtime and self.k - self.recorder_k > self.recorder_max_lag

    def _release_hold(self) -> None:
        """Publish the held step; the hold is not held against the vessels' step timeouts."""
        held = time.monotonic() - self._held_since
        self._held_since = None
        self.held_s += held
        self._shift_deadlines(held)
        self._publish_step(range(len(self.names)))

    def _shift_deadlines(self, seconds: float) -> None:
        """Time the simulator did not step the vessels does not count against their timeouts."""
        self._step_wall += seconds
        self._last_publish_wall += seconds
        self.last_heard += seconds

    def _on_fleet_members(self, m: Int32MultiArray) -> None:
        idx = [int(i) for i in m.data]
        bad = [i for i in idx if not 0 <= i < len(self.names)]
        if bad:
            self.get_logger().error(f"{msg.FLEET_MEMBERS_TOPIC}: vessel indices {bad} not in 0..{len(self.names) - 1}: ignored")
            return
        new = [i for i in idx if not self.in_fleet[i]]
        self.in_fleet[idx] = True
        if new:
            self.get_logger().info("steered by a fleet node: " + ", ".join(self.names[i] for i in new))

    def _ready(self) -> np.ndarray:
        """Per vessel: its odom and its cmd_wrench (or the fleet topics, for a fleet member)
        matched to a controller (not only discovered)."""
        fleet = self.fleet_pub.get_subscription_count() >= 1 and self.fleet_cmd_sub.get_publisher_count() >= 1
        return np.array([(self.in_fleet[i] and fleet) or (self.odom_pubs[i].get_subscription_count() >= 1
                                                          and self.cmd_subs[i].get_publisher_count() >= 1)
                         for i in range(len(self.names))])

    def _start(self, ready: np.ndarray) -> None:
        if not ready.all():
            self.degraded[~ready] = True
            self.get_logger().warning(
                "starting without controller(s) for " + ", ".join(np.array(self.names)[~ready])
                + f" after {self.startup_timeout:g} s: zero thrust until they answer")
        self.phase = "running"
        self._t0_wall = time.monotonic()
        if self.realtime:
            self.rt_timer.reset()
        self._publish_step(range(len(self.names)))

    # --- stepping -----------------------------------------------------------------
    def _publish_step(self, vessels) -> None:
        stamp = self.clock.ns(self.k)
        if self.k % self.clock_every == 0:
            self.clock_pub.publish(ClockMsg(clock=self.clock.stamp(self.k)))
        if self._measured_k != self.k:      # a retry republishes the same measurement (same noise)
            self._measured, self._measured_k = self.plant.measure(), self.k
        measured = self._measured
        fleet = False
        for i in vessels:
            if self.odom_pubs[i].get_subscription_count():
                self.odom_pubs[i].publish(msg.odometry(stamp, self.names[i], measured[i]))
            fleet |= bool(self.in_fleet[i])
        if fleet and self.fleet_pub.get_subscription_count():
            self.fleet_pub.publish(msg.fleet_states(self.k, measured))
        self._last_publish_wall = time.monotonic()

    def _skipped(self) -> np.ndarray:
        """Degraded vessels not heard from within step_timeout_s: not waited for.

        A degraded vessel that speaks again (a restarted follower answering late) is
        waited for like any other, so it can catch up and rejoin instead of racing
        one step behind the others for ever.
        """
        return self.degraded & (time.monotonic() - self.last_heard > self.step_timeout)

    def _on_cmd(self, i: int, stamp_ns: int, tau_u: float, tau_r: float) -> None:
        if self._take_cmd(i, self.clock.step_of_ns(stamp_ns), (tau_u, tau_r)):
            self._maybe_advance()

    def _on_desired(self, i: int, stamp_ns: int, x: float, y: float) -> None:
        if self._take_desired(i, self.clock.step_of_ns(stamp_ns), (x, y)):
            self._maybe_advance()

    def _on_fleet_cmd(self, m: bytes) -> None:
        try:
            k, idx, tau, desired = msg.fleet_commands_of(m, len(self.names))
        except ValueError as exc:
            self.get_logger().error(f"ignoring a malformed fleet command: {exc}", throttle_duration_sec=1.0)
            return
        took = False
        for row, i in enumerate(idx):
            took |= self._take_cmd(i, k, (float(tau[row, 0]), float(tau[row, 1])))
            if np.isfinite(desired[row]).all():       # NaN: no desired point this step (a stale leader)
                took |= self._take_desired(i, k, (float(desired[row, 0]), float(desired[row, 1])))
        if took:
            self._maybe_advance()

    def _take_cmd(self, i: int, k: int, tau: tuple[float, float]) -> bool:
        """Vessel i's command for step k; True if it is the awaited one (lock-step)."""
        self.last_heard[i] = time.monotonic()
        if not (math.isfinite(tau[0]) and math.isfinite(tau[1])):
            # the actuator gives zero thrust for it (FleetPlant.apply_limits); say so, once a second
            self.get_logger().warning(f"{self.names[i]}: non-finite command {tau}: zero thrust",
                                      throttle_duration_sec=1.0)
        if self.realtime:
            self.last_cmd[i] = tau
            self.last_cmd_wall[i] = time.monotonic()
            return False
        if self.phase != "running" or k != self.k or self.has_cmd[i]:
            return False
        self.cmd[i], self.has_cmd[i] = tau, True
        self.n_answered += bool(self.has_desired[i])
        return True

    def _take_desired(self, i: int, k: int, xy: tuple[float, float]) -> bool:
        self.last_heard[i] = time.monotonic()
        if self.realtime:
            self.last_desired[i] = xy
            return False
        if self.phase != "running" or k != self.k or self.has_desired[i]:
            return False
        self.desired[i], self.has_desired[i] = xy, True
        self.n_answered += bool(self.has_cmd[i])
        return True

    def _answered(self) -> np.ndarray:
        return self.has_cmd & self.has_desired

    def _maybe_advance(self) -> None:
        # every answer of a step but its last: a vessel is still awaited, and none is degraded
        # (so none may be skipped); a plain count, this runs 2 n times a step
        if self.n_answered < len(self.names) and not self.degraded.any():
            return
        answered = self._answered()
        skipped = self._skipped()
        if skipped.all():
            if not answered.all():
                return          # the watchdog gives up after ALL_DEGRADED_WAIT_S
        elif not np.all(answered | skipped):
            return
        rejoined = self.degraded & answered
        if rejoined.any():
            self.degraded[rejoined] = False
            self.get_logger().info("rejoined: " + ", ".join(np.array(self.names)[rejoined]))
        self._advance(~answered)

    def _advance(self, missing: np.ndarray) -> None:
        """Record step k, integrate to k+1 and publish it (or finish)."""
        tau = np.where(missing[:, None], 0.0, self.cmd)
        self.missed += missing
        desired = np.where(missing[:, None] & ~self.has_desired[:, None], self.last_desired, self.desired)
        self.last_desired = np.where(self.has_desired[:, None], self.desired, self.last_desired)
        err = np.hypot(self.plant.x[:, 0] - desired[:, 0], self.plant.x[:, 1] - desired[:, 1])
        truth = self.truth_pub.get_subscription_count() > 0
        if truth:
            x_k, d_k = self.plant.x.copy(), self.plant.true_disturbance()
        try:
            applied = self.plant.step(tau)
        except DivergenceError as exc:
            self.get_logger().error(str(exc))
            self._finish(exit_code=3)
            return
        self.acc.add(err, applied, missing)
        # step k's record goes out before step k+1: a split bag cuts files at step boundaries
        if truth:
            self.truth_pub.publish(msg.truth(self.clock.ns(self.k), self.truth_names, x_k, d_k, applied))
        if missing.any():
            # [step, vessel indices...]: self-describing, whatever order topics arrive in
            self.missed_pub.publish(Int32MultiArray(data=[int(self.k)] + [int(i) for i in np.nonzero(missing)[0]]))
        self.has_cmd[:] = False
        self.has_desired[:] = False
        self.n_answered = 0
        self.k += 1
        self._step_wall = time.monotonic()
        if self.k >= self.steps:
            self._finish()
        elif not self.realtime:
            if self._recorder_behind():
                # the recorder is starved: wait for it rather than let it lose messages
                self._held_since = time.monotonic()
                self.get_logger().info(f"step {self.k}: waiting for the recorder (at step {self.recorder_k})",
                                       throttle_duration_sec=5.0)
            else:
                self._publish_step(range(len(self.names)))

    def _realtime_tick(self) -> None:
        if self.phase != "running":
            return
        now = time.monotonic()
        fresh = now - self.last_cmd_wall <= self.cmd_timeout
        self.cmd[:] = np.where(fresh[:, None], self.last_cmd, 0.0)
        self.desired[:] = self.last_desired
        self.has_desired[:] = ~np.isnan(self.last_desired[:, 0])
        self._advance(~fresh)
        if self.phase == "running":
            self._publish_step(range(len(self.names)))

    def _watchdog(self) -> None:
        now = time.monotonic()
        stalled, self._last_watchdog = now - self._last_watchdog, now
        if stalled > STALL_S and self.phase == "running":
            # the answers that came meanwhile are still queued: give them their time
            self._shift_deadlines(stalled)
            self.get_logger().warning(f"the simulator did not run for {stalled:.1f} s: "
                                      "not counted against the vessels' step timeouts")
        if self.phase == "startup":
            if not self.recorder_ready:
                if now - self._t0_wall >= self.startup_timeout:
                    self.get_logger().error(f"no /recorder/ready within {self.startup_timeout:g} s")
                    self._finish(exit_code=1)
                return
            ready = self._ready()
            if ready.all() or now - self._t0_wall >= self.startup_timeout:
                self._start(ready)
            return
        if self.phase != "running":
            return
        if now - self._last_graph_check >= 1.0:
            self._last_graph_check = now
            self._check_intruders()
        if self.progress_s > 0 and now - self._last_progress >= self.progress_s:
            self._last_progress = now
            t = self.k * self.scenario.control_period
            self.get_logger().info(f"t = {t:.1f} / {self.steps * self.scenario.control_period:g} s, "
                                   f"real-time factor {t / max(now - self._t0_wall, 1e-9):.1f}")
        if self.realtime:
            return
        if self._held_since is not None:
            if self.progress_sub.get_publisher_count() == 0:
                self.get_logger().error("the recorder is gone: not waiting for it any more")
                self.wait_for_recorder = False
                self._release_hold()
            return
        skipped = self._skipped()
        waiting = ~(self._answered() | skipped)
        # step 0 is still start-up: a controller already matched may not be spinning yet
        timeout = max(self.step_timeout, self.startup_timeout) if self.k == 0 else self.step_timeout
        if skipped.all():
            if now - self._step_wall >= min(self.step_timeout, ALL_DEGRADED_WAIT_S):
                self._advance(~self._answered())
            elif now - self._last_publish_wall >= self.retry_s:
                self._publish_step(np.nonzero(~self._answered())[0])
        elif now - self._step_wall >= timeout:
            names = ", ".join(np.array(self.names)[waiting])
            self.get_logger().warning(f"step {self.k}: no answer from {names} within {timeout:g} s: "
                                      "zero thrust, marked degraded")
            self.degraded |= waiting
            self._advance(~self._answered())
        elif now - self._last_publish_wall >= self.retry_s:
            # the leader answers a repeated step from its cache, formation_state included,
            # so a follower that lost the leader's message gets it again
            retry = waiting.copy()
            retry[0] |= waiting[1:].any()
            self._publish_step(np.nonzero(retry)[0])

    def _check_intruders(self) -> None:
        """More than one publisher on a vessel's cmd_wrench: someone else is steering it."""
        for nm in self.names:
            count = self.count_publishers(f"/{nm}/cmd_wrench")
            if count > 1 and count > self.extra_publishers.get(nm, 1):
                self.extra_publishers[nm] = count
                nodes = [f"{i.node_namespace.rstrip('/')}/{i.node_name}"
                         for i in self.get_publishers_info_by_topic(f"/{nm}/cmd_wrench")]
                self.get_logger().error(f"/{nm}/cmd_wrench has {count} publishers ({', '.join(nodes)}): "
                                        "the run is marked in metrics.json (extra_publishers)")

    def _finish(self, exit_code: int = 0) -> None:
        self.phase = "done"
        self.exit_code = exit_code
        wall = time.monotonic() - self._t0_wall
        sim_t = self.k * self.scenario.control_period
        if self.acc.count:
            self._check_intruders()
            metrics = self.acc.result(self.scenario.name, self.lvtd,
                                      extra={"extra_publishers": self.extra_publishers} if self.extra_publishers else None)
            if self.metrics_path:
                write_metrics(metrics, self.metrics_path)
                # timing apart from metrics.json, which must equal the headless run's
                Path(self.metrics_path).with_name("run_info.json").write_text(json.dumps({
                    "mode": "realtime" if self.realtime else "lockstep", "steps": self.k,
                    "sim_time_s": sim_t, "wall_time_s": wall, "real_time_factor": sim_t / max(wall, 1e-9),
                    "recorder_wait_s": self.held_s, "cpu_affinity": sorted(os.sched_getaffinity(0)),
                    # the idle-latency bound in force (run_scenario.sh --low-latency: 0); None: unknown
                    "cpu_dma_latency_us": cpu_latency.current_us(),
                    # the simulator's scheduling (run_scenario.sh --rt-priority N: "SCHED_FIFO N")
                    "sched_policy": sched_policy(),
                    "missed_steps": metrics["missed_steps"]}, indent=2) + "\n")
            missed = {k: v for k, v in metrics["missed_steps"].items() if v}
            self.get_logger().info(f"done: {sim_t:g} s simulated in {wall:.1f} s wall "
                                   f"({sim_t / max(wall, 1e-9):.1f}x real time)"
                                   + (f", {self.held_s:.1f} s of it waiting for the recorder" if self.held_s else "")
                                   + (f"; DEGRADED, missed steps {missed}" if missed else ""))
        self.done_pub.publish(UInt64(data=self.k))
        # let every subscriber (a recorder) acknowledge what was published before we exit
        deadline = time.monotonic() + 3.0
        for pub in [self.done_pub, self.fleet_pub, *self.odom_pubs, self.truth_pub, self.missed_pub, self.clock_pub]:
            left = deadline - time.monotonic()
            if left <= 0 or not pub.wait_for_all_acked(Duration(nanoseconds=int(left * 1e9))):
                self.get_logger().warning("not every subscriber acknowledged the last messages")
                break
        self.done_future.set_result(exit_code)


def main(args=None) -> int:
    return run_node(SimulatorNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
