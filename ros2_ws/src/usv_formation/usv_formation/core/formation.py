"""The formation's control side, assembled from a scenario: one leader, N followers.

`LeaderControl` tracks the reference path; `FollowerControl` tracks eq. (6) from
the leader's actual pose.  The headless runner and the ROS nodes both call these
two classes, so a lock-step ROS run computes exactly what the headless run does.
"""
from __future__ import annotations

from usv_sim.core.scenario import Scenario, VesselSpec

from .dssmc import SCALAR_MATH, ControllerConfig, DSSMCController, Gains
from .dssmc_native import NativeDSSMCController, native_lib
from .geometry import LeaderState, Reference, follower_reference, leader_state
from .paths import Circle, Lemniscate, Line, Waypoints


def make_path(ref: dict):
    kind = ref["type"]
    if kind == "circle":
        return Circle(ref["radius"], ref["omega"], tuple(ref["center"]), ref["phase"])
    if kind == "line":
        return Line(tuple(ref["velocity"]), tuple(ref["start"]))
    if kind == "lemniscate":
        return Lemniscate(ref["size"], ref["omega"], tuple(ref["center"]))
    if kind == "waypoints":
        return Waypoints(ref["points"], ref["speed"])
    raise ValueError(f"unknown reference type '{kind}'")


def controller_config(scenario: Scenario, lvtd: bool | None = None) -> ControllerConfig:
    c = scenario.controller
    return ControllerConfig(observer_bandwidth=tuple(c["observer_bandwidth"]), lvtd_rr=c["lvtd_rr"],
                            use_lvtd=scenario.lvtd if lvtd is None else lvtd,
                            alpha_u_min=c["alpha_u_min"], anti_windup=c["anti_windup"],
                            sway_estimate_in_vdot=c["sway_estimate_in_vdot"])


def make_controller(scenario: Scenario, vessel: VesselSpec, lvtd: bool | None = None,
                    xp=SCALAR_MATH):
    """The vessel's DSSMC with the scenario's gains and limits and the *nominal* model.

    One vessel runs in C when the kernel is available (dssmc_native.py, same numbers);
    a batch (`xp=ARRAY_MATH`), or USV_NATIVE=0, runs the Python reference.
    """
    args = (Gains(**vessel.gains), vessel.limits, scenario.model, controller_config(scenario, lvtd),
            scenario.control_period)
    if xp is SCALAR_MATH and native_lib() is not None:
        return NativeDSSMCController(*args)
    return DSSMCController(*args, xp)


class LeaderControl:
    """The leader: DSSMC on its reference path (eq. 45/46), and its state for the followers."""

    def __init__(self, scenario: Scenario, lvtd: bool | None = None, xp=SCALAR_MATH):
        self.path = make_path(scenario.reference)
        self.controller = make_controller(scenario, scenario.leader, lvtd, xp)

    def step(self, t: float, state) -> tuple[tuple[float, float], Reference, LeaderState]:
        """state = (x, y, psi, u, v, r) measured at t [s]; returns (tau, reference, leader state)."""
        ref = self.path.at(t)
        tau = self.controller.step(state, ref)
        # accelerations the leader expects from its model, command and estimate (eq. 3)
        acc = self.controller.model_acceleration(state, tau)
        return tau, ref, leader_state(*state, *acc)


class FollowerControl:
    """One follower: DSSMC on the desired point eq. (6) offset (L_x, L_y) from the leader.

    `controller.leader_yaw_accel_feedforward: false` drops the leader's yaw
    acceleration r_l' from the desired point's acceleration (the terms -r_l' b and
    r_l' a of geometry.follower_reference).  Those terms scale with the slot's
    distance from the leader: in a large formation they turn the leader's response
    to the oscillating yaw disturbance into a lateral acceleration that a far,
    underactuated follower cannot follow (docs/performance.md, the 20-follower V).
    """

    def __init__(self, scenario: Scenario, vessel: VesselSpec, lvtd: bool | None = None, xp=SCALAR_MATH):
        self.offset = vessel.offset
        self.controller = make_controller(scenario, vessel, lvtd, xp)
        self.yaw_accel_feedforward = scenario.controller["leader_yaw_accel_feedforward"]

    def step(self, state, leader: LeaderState) -> tuple[tuple[float, float], Reference]:
        if not self.yaw_accel_feedforward:
            leader = leader._replace(r_dot=0.0 * leader.r_dot)   # keeps a batch's array shape
        ref = follower_reference(leader, *self.offset)
        return self.controller.step(state, ref), ref
