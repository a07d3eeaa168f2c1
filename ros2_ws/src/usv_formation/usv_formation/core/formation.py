"""The formation's control side, assembled from a scenario: one leader, N followers.

`LeaderControl` tracks the reference path; `FollowerControl` tracks eq. (6) from
the leader's actual pose.  `Formation.step` is one control step of the whole
formation (measure, leader, the leader's state as sent over ROS, followers): the
headless runner, the Monte Carlo batch and the fleet node call it, and the leader and
follower nodes call the same two classes, so a lock-step ROS run computes exactly
what the headless run does.
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np

from usv_sim.core.scenario import Scenario, VesselSpec
from usv_sim.core.sensors import Delivery
from usv_sim.core.world import link_seeds
from usv_transport.frames import PSI, heading_roundtrip, samples_as_received

from .baselines import Backstepping, PidLos
from .dssmc import SCALAR_MATH, ControllerConfig, DSSMCController, Gains
from .dssmc_native import NativeDSSMCController, native_lib
from .laws import LAW_GAINS, PerRun
from .estimator import make_estimator
from .filters import FirstOrderFilter
from .link import LeaderLink, LinkSpec, extrapolate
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


def controller_config(scenario: Scenario, lvtd: bool | None = None, role: str = "follower") -> ControllerConfig:
    """The DSSMC options of a vessel of `role`: the scenario's, and the leader's position
    integral and approach (`controller.leader_position_integral`, `leader_approach_*`) for
    the leader only."""
    c, leader = scenario.controller, role == "leader"
    return ControllerConfig(observer_bandwidth=tuple(c["observer_bandwidth"]), lvtd_rr=c["lvtd_rr"],
                            use_lvtd=scenario.lvtd if lvtd is None else lvtd,
                            alpha_u_min=c["alpha_u_min"], anti_windup=c["anti_windup"], forward_only=c["forward_only"],
                            soft_start_s=c["soft_start_s"],
                            approach_gain=c["leader_approach_gain"] if leader else 1.0,
                            approach_s=c["leader_approach_s"] if leader else 0.0,
                            sway_estimate_in_vdot=c["sway_estimate_in_vdot"],
                            position_integral=c["leader_position_integral"] if leader else 0.0,
                            position_integral_zone=c["position_integral_zone"],
                            position_integral_form=c["position_integral_form"])


def make_controller(scenario: Scenario, vessel: VesselSpec, lvtd: bool | None = None,
                    xp=SCALAR_MATH):
    """The vessel's law (`controller.law`, laws.py) with the scenario's gains and limits and
    the *nominal* model.

    A DSSMC of one vessel runs in C when the kernel is available (dssmc_native.py, same
    numbers); a batch (`xp=ARRAY_MATH`), or USV_NATIVE=0, runs the Python reference.  The
    MPC runs one solver per run of a batch (laws.PerRun).
    """
    law = scenario.controller["law"]
    if law != "dssmc":
        from .nmpc import Nmpc        # CasADi is imported only by a run that uses it
        gains = LAW_GAINS[law](**scenario.controller[law])
        base = (gains, vessel.limits, scenario.model, tuple(scenario.controller["observer_bandwidth"]),
                scenario.control_period)
        if law == "nmpc":
            if xp is SCALAR_MATH:
                return Nmpc(*base, source=scenario.source)
            return PerRun(lambda: Nmpc(*base, source=scenario.source))
        return {"pid_los": PidLos, "backstepping": Backstepping}[law](*base, xp)
    args = (Gains(**vessel.gains), vessel.limits, scenario.model, controller_config(scenario, lvtd, vessel.role),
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


class HeadingFilter:
    """The formation frame from a filtered leader heading (`controller.leader_heading_filter_s:
    T`, 0 = off).  A follower's slot, eq. (6), turns with the leader's heading, so every
    jitter d_psi of it moves the slot by L d_psi, and its rate r_l and acceleration r_l'
    (eq. 6's derivatives) carry that jitter differentiated.  psi_f, r_f, r_f' replace
    psi_l, r_l, r_l'.  Two forms (`controller.leader_heading_filter_form`), w = 1 / T,
    e = wrap(psi_l - psi_f):

    * `tracker`: a critically damped second-order tracking filter of psi_l alone,
          psi_f' = r_f + 2 w e,   r_f' = w^2 e
      (type 2: a steady turn passes with no lag), and eq. (21)'s first-order filter of r_f
      gives r_f'.  Its transfer function (2 w s + w^2) / (s + w)^2 has a zero, so a turn's
      start (a step of the leader's rate) overshoots, and the overshoot dies as
      (1 + w t) e^(-w t): slowly when T is long.
    * `complementary`: the leader's own yaw rate carries the turn and its heading corrects
      the integral,
          psi_f' = r_l + w e,
      and eq. (21)'s filter of r_l (time constant T) gives r_f and r_f'.  When r_l is the
      rate of psi_l (the leader's estimator gives both), psi_f follows psi_l with no lag
      and no overshoot, however the leader turns; the rate's noise enters integrated.

    Either way, jitter faster than w is smoothed; the leader's own yaw oscillations slower
    than w pass."""

    def __init__(self, T: float, dt: float, form: str = "tracker"):
        self.w, self.dt = 1.0 / T, dt
        self.complementary = form == "complementary"
        self.rate = FirstOrderFilter(T, dt)
        self.psi = self.r = None          # psi_f; r_f, the tracker's own state (unused when complementary)

    def __call__(self, leader: LeaderState) -> LeaderState:
        if self.psi is None:
            self.psi, self.r = leader.psi + 0.0, leader.r + 0.0
            self.rate.reset(leader.r)
        e = np.arctan2(np.sin(leader.psi - self.psi), np.cos(leader.psi - self.psi))
        if self.complementary:
            self.psi = self.psi + self.dt * (leader.r + self.w * e)
            r_f, r_dot = self.rate(leader.r)
            return leader._replace(psi=self.psi, r=r_f, r_dot=r_dot)
        self.psi = self.psi + self.dt * (self.r + 2.0 * self.w * e)
        self.r = self.r + self.dt * self.w * self.w * e
        _, r_dot = self.rate(self.r)
        return leader._replace(psi=self.psi, r=self.r, r_dot=r_dot)


class AccelFilter:
    """The leader's acceleration through a first-order filter (`controller.leader_accel_filter_s:
    T`, 0 = off).  A follower's desired point, eq. (6), has the second derivative
    x_fd'' = x_l'' - r_l' b - r_l^2 a (geometry.follower_reference), and the leader's
    acceleration x_l'' comes from its model, its command and its disturbance estimate
    (LeaderControl), which carry every jitter of its command.  Through eq. (28) and the
    dynamic-surface filter's derivative X_p' (eq. 30, divided by T2) it reaches the
    follower's yaw moment.  Here x_l'', y_l'' go through eq. (21)'s filter of time constant
    T; a steady turn's acceleration turns slowly (r_l a_l), so its lag is r_l T of it."""

    def __init__(self, T: float, dt: float):
        self.x, self.y = FirstOrderFilter(T, dt), FirstOrderFilter(T, dt)
        self.started = False

    def __call__(self, leader: LeaderState) -> LeaderState:
        if not self.started:
            self.x.reset(leader.x_ddot + 0.0)
            self.y.reset(leader.y_ddot + 0.0)
            self.started = True
        return leader._replace(x_ddot=self.x(leader.x_ddot)[0], y_ddot=self.y(leader.y_ddot)[0])


class VelocityFilter:
    """The leader's velocity through a complementary filter (`controller.leader_velocity_filter_s:
    T`, 0 = off).  The leader's estimated velocity x_l' enters eq. (6)'s first derivative
    x_fd' = x_l' - r_l b one to one, so its noise reaches the virtual velocities, eq. (18),
    unscaled.  A plain low-pass filter would lag an accelerating leader by T x_l''; this one
    integrates the leader's acceleration (its model's, after AccelFilter when that is on)
    and corrects towards the received velocity with time constant T,

        v_f(k) = v_f(k-1) + h (a_l(k) + (v_l(k) - v_f(k-1)) / T),

    so a smooth motion passes with no lag and velocity noise faster than 1/T is smoothed."""

    def __init__(self, T: float, dt: float):
        self.T, self.dt = T, dt
        self.vx = self.vy = None

    def __call__(self, leader: LeaderState) -> LeaderState:
        if self.vx is None:
            self.vx, self.vy = leader.x_dot + 0.0, leader.y_dot + 0.0
        else:
            self.vx = self.vx + self.dt * (leader.x_ddot + (leader.x_dot - self.vx) / self.T)
            self.vy = self.vy + self.dt * (leader.y_ddot + (leader.y_dot - self.vy) / self.T)
        return leader._replace(x_dot=self.vx, y_dot=self.vy)


class FollowerControl:
    """One follower: DSSMC on the desired point eq. (6) offset (L_x, L_y) from the leader.

    `controller.leader_yaw_accel_feedforward: false` drops the leader's yaw
    acceleration r_l' from the desired point's acceleration (the terms -r_l' b and
    r_l' a of geometry.follower_reference).  Those terms scale with the slot's
    distance from the leader: in a large formation they turn the leader's response
    to the oscillating yaw disturbance into a lateral acceleration that a far,
    underactuated follower cannot follow (docs/robustness.md, "A 20-follower V").
    """

    def __init__(self, scenario: Scenario, vessel: VesselSpec, lvtd: bool | None = None, xp=SCALAR_MATH):
        self.offset = vessel.offset
        self.controller = make_controller(scenario, vessel, lvtd, xp)
        self.yaw_accel_feedforward = scenario.controller["leader_yaw_accel_feedforward"]
        T, form = scenario.controller["leader_heading_filter_s"], scenario.controller["leader_heading_filter_form"]
        self.heading_filter = HeadingFilter(T, scenario.control_period, form) if T > 0 else None
        T = scenario.controller["leader_accel_filter_s"]
        self.accel_filter = AccelFilter(T, scenario.control_period) if T > 0 else None
        T = scenario.controller["leader_velocity_filter_s"]
        self.velocity_filter = VelocityFilter(T, scenario.control_period) if T > 0 else None
        spec = LinkSpec(**scenario.link)
        self.link = None
        if spec.any():
            if xp is not SCALAR_MATH:
                raise ValueError(f"{scenario.source}: link: a lossy link is simulated run by run, not in the "
                                 "Monte Carlo batch")
            i = [v.name for v in scenario.vessels].index(vessel.name)
            self.link = LeaderLink(spec, scenario.control_period, link_seeds(scenario)[i])
        self.dt, self.holding, self.last_ref = scenario.control_period, False, None

    def step(self, state, leader: LeaderState, k: int | None = None) -> tuple[tuple[float, float], Reference]:
        """Step k's command and desired point.  With a link (scenario `link`), `leader` is the
        state the leader sent at step k: the follower steers on what has arrived, extrapolated
        from its stamp to t_k, and holds zero thrust (reporting its last desired point, or
        its own position) while nothing younger than the link's timeout has.  `k` None:
        no link model (real time: the caller has carried `leader` to now)."""
        if self.link is not None and k is not None:
            self.link.send(k, leader)
            held = self.link.receive(k)
            if held is None:
                if not self.holding:
                    self.controller.reset()          # re-initialised from the state when the leader is back
                self.holding = True
                ref = self.last_ref or Reference(state[0], state[1], 0.0, 0.0, 0.0, 0.0)
                return (0.0, 0.0), ref
            self.holding = False
            leader = extrapolate(held[1], (k - held[0]) * self.dt)
        if self.heading_filter is not None:
            leader = self.heading_filter(leader)
        if self.accel_filter is not None:
            leader = self.accel_filter(leader)
        if self.velocity_filter is not None:
            leader = self.velocity_filter(leader)
        if not self.yaw_accel_feedforward:
            leader = leader._replace(r_dot=0.0 * leader.r_dot)   # keeps a batch's array shape
        ref = follower_reference(leader, *self.offset)
        self.last_ref = ref
        return self.controller.step(state, ref), ref


class FormationStep(NamedTuple):
    """One step's outputs, one row per vessel steered (the leader first, if steered).

    Scalar: tau (n, 2) [N, N m], desired (n, 2) [m; world]; a batch of R runs (ARRAY_MATH):
    (R, n, 2).  `leader` is the leader's state as the followers received it (its heading
    through a quaternion), None when the leader is steered elsewhere.
    """

    tau: np.ndarray
    desired: np.ndarray
    leader: LeaderState | None


class Formation:
    """The control side of a whole formation, one step at a time.

    `measured` holds every vessel's measured state, in the scenario's vessel order:
    shape (V, 6) for one run, (R, V, 6) for a batch of R runs (`xp=ARRAY_MATH`).  A
    controller receives a state as odometry carries it, so each heading goes through a
    quaternion (usv_transport.frames), exactly as over ROS.  With sensors (not ideal),
    `measured` is instead the step's Delivery of sensor samples (usv_sim.core.sensors;
    a batch's rows in run-major order, as the plant's), received as over ROS, and each
    steered vessel's estimator (estimator.py) turns it into the state its law uses.

    `followers`: the names of the followers steered here (default: all);
    `with_leader=False`: the leader is steered elsewhere (the fleet node beside a
    leader node) and `step` takes the leader's state as received.
    """

    def __init__(self, scenario: Scenario, lvtd: bool | None = None, xp=SCALAR_MATH,
                 followers: list[str] | None = None, with_leader: bool = True):
        names = [v.name for v in scenario.vessels]
        followers = [v.name for v in scenario.followers] if followers is None else list(followers)
        self.leader = LeaderControl(scenario, lvtd, xp) if with_leader else None
        self.followers = [FollowerControl(scenario, scenario.vessel(nm), lvtd, xp) for nm in followers]
        self.follower_rows = [names.index(nm) for nm in followers]
        # the rows of the outputs: the leader's first (if steered here), then the followers'
        self.rows = ([0] if with_leader else []) + self.follower_rows
        self.dt = scenario.control_period
        self.scenario, self.V = scenario, len(names)
        self.scalar = xp is SCALAR_MATH
        self.estimators = None       # per steered vessel, in the order of `rows`; made at the first step
        self.estimate = None         # the last step's estimates, shaped as `measured`

    @property
    def controllers(self) -> list:
        """Each steered vessel's DSSMC, in the order of `rows`."""
        return ([self.leader.controller] if self.leader else []) + [f.controller for f in self.followers]

    def reset(self) -> None:
        for c in self.controllers:
            c.reset()

    def step(self, k: int, measured, leader: LeaderState | None = None) -> FormationStep:
        """Step k (t = k h): every steered vessel's command and desired point.

        `leader`: the leader's state as received (needed, and only allowed, when the
        leader is steered elsewhere).
        """
        if isinstance(measured, Delivery):
            received = self._estimate(k, measured)
        else:
            received = _as_received(np.asarray(measured, float))
        tau, desired = [], []
        if self.leader is not None:
            if leader is not None:
                raise ValueError("Formation.step: the leader is steered here; do not pass its state")
            tau0, ref0, ls = self.leader.step(k * self.dt, _row(received, 0))
            # the followers receive the leader's heading through a quaternion, as over ROS
            leader = ls._replace(psi=heading_roundtrip(ls.psi))
            tau.append(tau0)
            desired.append((ref0.x, ref0.y))
        elif leader is None:
            raise ValueError("Formation.step: the leader is steered elsewhere; pass its state")
        for f, i in zip(self.followers, self.follower_rows):
            tau_i, ref = f.step(_row(received, i), leader, k)
            tau.append(tau_i)
            desired.append((ref.x, ref.y))
        runs = received.shape[0] if received.ndim == 3 else None
        out = FormationStep(_stack(tau, runs), _stack(desired, runs), leader if self.leader else None)
        if self.estimators is not None:
            for j, est in enumerate(self.estimators):
                est.commanded(out.tau[..., j, :].reshape(-1, 2))
        return out

    def _estimate(self, k: int, delivery: Delivery) -> np.ndarray:
        """Every steered vessel's estimate at step k from its samples: (V, 6) or (R, V, 6)."""
        if self.estimators is None:
            self._runs = delivery.n // self.V
            self.estimators = [make_estimator(self.scenario, self.scenario.vessels[i], self._runs) for i in self.rows]
        R = self._runs
        samples = samples_as_received(delivery.samples, self.scenario.sensors.datum)
        received = np.zeros((R, self.V, 6))
        for est, i in zip(self.estimators, self.rows):
            rows = Delivery(k, delivery.n, samples).rows(np.arange(i, delivery.n, self.V))
            received[:, i] = est.step(k, rows)
        self.estimate = received[0] if self.scalar else received
        return self.estimate


def _as_received(measured: np.ndarray) -> np.ndarray:
    """Every heading through a quaternion (the same formula for one run and a batch)."""
    out = measured.copy()
    out[..., PSI] = heading_roundtrip(out[..., PSI]) if out.ndim > 2 else [heading_roundtrip(float(p))
                                                                          for p in out[:, PSI]]
    return out


def _row(received: np.ndarray, i: int):
    """Vessel i's state as the controller takes it: a tuple of floats (one run) or of (R,) arrays."""
    if received.ndim == 2:
        return tuple(received[i].tolist())
    return tuple(received[:, i, c] for c in range(6))


def _stack(pairs: list, runs: int | None) -> np.ndarray:
    """[(a, b) per vessel] -> (n, 2); for a batch of R runs, a and b are (R,) arrays (or one
    value for all, as the leader's path point) -> (R, n, 2)."""
    if runs is None:
        return np.array(pairs, float).reshape(len(pairs), 2)
    out = np.empty((runs, len(pairs), 2))
    for j, (a, b) in enumerate(pairs):
        out[:, j, 0], out[:, j, 1] = a, b
    return out
