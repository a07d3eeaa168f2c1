"""Dynamic surface sliding-mode controller (DSSMC) of one USV, eq. (14)-(36).

The same class controls the leader (reference: its path, eq. 45/46) and each
follower (reference: eq. 6 from the leader's actual pose).  One call of `step`
is one control period:

  1. disturbance estimate d_hat                         eq. (9)
  2. position error, virtual velocities alpha_u/v       eq. (14), (18)
  3. filter alpha_u -> X_u, X_u'                        eq. (21)-(22)
  4. surge law: s1, tau_u                               eq. (19), (23)-(24)
  5. intermediate p, filter p -> X_p, X_p'              eq. (28)-(30)
  6. alpha_v' = X_p - r alpha_u                         eq. (31)
  7. v'_f from the model, smoothed by the LVTD           eq. (3), (35)
  8. yaw law: s2, r'_d, tau_r                           eq. (25), (33)-(36)
  9. magnitude and rate limits; observer update

Derived forms used where the printed equations carry slips (docs/method.md):
  eq. (24)/(36) compensate with the estimate d_hat, not the error d_tilde;
  eq. (27)/(28) bracket starts with x''_fd / y''_fd;
  eq. (32)/(34) use r X'_u (not r X_p) and -v''_f (not -v'_f);
  eq. (36) Coriolis term is -(m11 - m22) u v.
Choices the paper leaves open (documented in docs/method.md):
  v'_f is eq. (3) with the measured state, nominal parameters and, by default, no
  sway disturbance term (sway is not compensated; `sway_estimate_in_vdot` adds
  the observer's d_hat_v); "without LVTD" uses that v'_f and
  its backward difference as v''_f; |alpha_u| in eq. (34) is floored at
  alpha_u_min, keeping its sign.
Beyond the paper (options, off by default): position_integral adds k_i times the
  integrals of x_e, y_e to eq. (18), advanced only within position_integral_zone of
  the reference (formation.py gives it to the leader only); position_integral_form
  "exact" takes its exact derivative into eq. (27), "reference" instead corrects the
  reference's velocity and acceleration (x_d' - k_i int x_e, x_d'' - k_i x_e) everywhere
  they appear in eq. (15), (18) and (27); forward_only floors alpha_u itself (not only
  its magnitude) at alpha_u_min, so no vessel backs onto its point and sails astern;
  soft_start_s raises the position gains k1, k2 of eq. (18) from 0 to their value over
  the first soft_start_s seconds (a smoothstep, its derivative in eq. (27)), so a vessel
  that starts metres from its point is not kicked by the whole error at once;
  approach_gain G multiplies them by g(t) = G - (G - 1) s(t / approach_s) besides (s the same
  smoothstep, G at the start to 1 at approach_s; its derivative in eq. (27) too), so a
  vessel whose gains are gentle near its point closes a start error at G times their rate
  (formation.py gives it to the leader only).

Scalars (one vessel, `math`) or batch arrays (`ARRAY_MATH`, numpy) alike.  This
class is the reference; dssmc_native.py runs the same period in C, bit for bit.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, fields

import numpy as np

from usv_sim.core.actuator import ActuatorLimits
from usv_sim.core.model import VesselParams, body_acceleration

from .filters import FirstOrderFilter
from .geometry import Reference
from .lvtd import TrackingDifferentiator
from .observer import DisturbanceObserver


def _gain(default: float, unit: str, positive: bool):
    return dataclasses.field(default=default, metadata={"unit": unit, "positive": positive})


@dataclass(frozen=True)
class Gains:
    """Controller parameters of Tables 2 and 4 (units for the paper's SI model).

    Each field's metadata holds its unit and its bound: `positive` (> 0) or not (>= 0);
    every gain is at most GAIN_MAX.  The scenario file and the nodes' parameters are
    checked against these (config.py).
    """

    k1: float = _gain(4.0, "m/s", True)          # virtual-velocity gain, x, eq. (18)
    k2: float = _gain(4.0, "m/s", True)          # virtual-velocity gain, y, eq. (18)
    C: float = _gain(10.0, "m^2", True)          # smoothing constant of W, eq. (18)
    T1: float = _gain(0.1, "s", True)            # alpha_u filter time constant, eq. (21)
    T2: float = _gain(0.1, "s", True)            # p filter time constant, eq. (29)
    lambda1: float = _gain(1e-4, "1/s", False)   # surge integral weight, eq. (19)
    lambda2: float = _gain(25.0, "1/s", True)    # sway error weight, eq. (25)
    lambda3: float = _gain(0.55, "1/s^2", False)  # sway integral weight, eq. (25)
    eta1: float = _gain(0.1, "1/s", True)        # surge reaching gain, eq. (23)
    eta2: float = _gain(0.1, "1/s", True)        # yaw reaching gain, eq. (33)
    eps1: float = _gain(0.01, "m/s^2", False)    # surge switching gain, eq. (23)
    eps2: float = _gain(0.01, "m/s^3", False)    # yaw switching gain, eq. (33)


GAIN_NAMES = tuple(f.name for f in fields(Gains))
GAIN_MAX = 1e6

# The inner terms of one control period, by name, in this order: what `terms` holds, what
# the C kernel writes (dssmc_native.c's `terms` enum) and what a node publishes on
# `control_terms`.  The one list of them.
TERM_NAMES = ("xe", "ye", "alpha_u", "alpha_v", "u_e", "v_e", "s1", "s2", "X_u", "X_u_dot", "X_p",
              "X_p_dot", "v_dot", "v_ddot", "r_dot_d", "d_hat_u", "d_hat_v", "d_hat_r", "tau_u_raw",
              "tau_r_raw")


POSITION_INTEGRAL_FORMS = ("exact", "reference")    # ControllerConfig.position_integral_form


@dataclass(frozen=True)
class ControllerConfig:
    """What Tables 2/4 do not give; defaults documented in docs/method.md (a starting point)."""

    observer_bandwidth: tuple[float, float, float] = (10.0, 10.0, 10.0)   # L_u, L_v, L_r [1/s]
    lvtd_rr: float = 30.0            # LVTD parameter rr [1/s], eq. (35)
    use_lvtd: bool = True            # False: v'_f from eq. (3), v''_f its backward difference
    alpha_u_min: float = 0.1         # floor on |alpha_u| in eq. (34) [m/s]
    anti_windup: bool = False        # hold the integrals of eq. (19)/(25) while the command saturates
    sway_estimate_in_vdot: bool = False   # include d_hat_v in v'_f (eq. 3, row 5); the paper leaves sway uncompensated
    position_integral: float = 0.0   # k_i [1/s^2] of the position error's integral in eq. (18); 0: the paper's
    position_integral_zone: float = 0.3   # ... which integrates while |(x_e, y_e)| < this [m]
    position_integral_form: str = "exact"   # "exact": in A, B and A', B'; "reference": in x_d', x_d''
    forward_only: bool = False       # floor alpha_u itself at +alpha_u_min: never a reference astern
    soft_start_s: float = 0.0        # k1, k2 of eq. (18) rise from 0 over this many seconds [s]; 0: the paper's
    approach_gain: float = 1.0       # ... and start at this many times their value, easing to it ...
    approach_s: float = 0.0          # ... over this many seconds [s] (approach); gain 1 or 0 s: off


class _ScalarMath:
    sin, cos, tanh, sqrt = math.sin, math.cos, math.tanh, math.sqrt

    @staticmethod
    def floor_abs(a, floor):
        """Sign-preserving floor: |a| >= floor (0 counts as positive)."""
        return a if abs(a) >= floor else math.copysign(floor, a)

    @staticmethod
    def clip(a, lo, hi):
        return lo if a < lo else hi if a > hi else a

    @staticmethod
    def where(cond, a, b):
        return a if cond else b


class _ArrayMath:
    sin, cos, tanh, sqrt = np.sin, np.cos, np.tanh, np.sqrt
    clip, where = staticmethod(np.clip), staticmethod(np.where)

    @staticmethod
    def floor_abs(a, floor):
        return np.where(np.abs(a) >= floor, a, np.copysign(floor, a))


SCALAR_MATH, ARRAY_MATH = _ScalarMath(), _ArrayMath()


def limited(xp, tau_u, tau_r, prev, lim: ActuatorLimits, dt: float):
    """The command after the rate limits (from the last command `prev`), then the magnitude
    limits: what every law (laws.py too) sends."""
    pu, pr = prev
    du, dr = dt * lim.dtau_u_max, dt * lim.dtau_r_max
    return (xp.clip(xp.clip(tau_u, pu - du, pu + du), -lim.tau_u_max, lim.tau_u_max),
            xp.clip(xp.clip(tau_r, pr - dr, pr + dr), -lim.tau_r_max, lim.tau_r_max))


def soft_start(t: float, duration: float) -> tuple[float, float]:
    """soft_start_s's scale of k1, k2 at time t and its rate: a smoothstep f = x^2 (3 - 2x),
    x = t / duration, from 0 at the start to 1 at `duration` with zero slope at both ends;
    (1, 0) when `duration` is 0 (off) and after it."""
    if duration <= 0.0 or t >= duration:
        return 1.0, 0.0
    x = t / duration
    return x * x * (3.0 - 2.0 * x), 6.0 * x * (1.0 - x) / duration


def approach(t: float, gain: float, duration: float) -> tuple[float, float]:
    """approach_gain's scale of k1, k2 at time t and its rate: `gain` at the start, easing to 1
    at `duration` along soft_start's smoothstep s, g = gain - (gain - 1) s(t / duration);
    (1, 0) when off (`gain` 1 or `duration` 0) and after it."""
    if gain == 1.0 or duration <= 0.0 or t >= duration:
        return 1.0, 0.0
    s, s_dot = soft_start(t, duration)
    return gain - (gain - 1.0) * s, -(gain - 1.0) * s_dot


class DSSMCController:
    """DSSMC for one vessel (or a batch of identical-structure vessels with ARRAY_MATH)."""

    def __init__(self, gains: Gains, limits: ActuatorLimits, model: VesselParams,
                 config: ControllerConfig, dt: float, xp=SCALAR_MATH):
        self.g, self.lim, self.p, self.cfg, self.dt, self.xp = gains, limits, model, config, float(dt), xp
        self.observer = DisturbanceObserver(model, config.observer_bandwidth, dt)
        self.filter_u = FirstOrderFilter(gains.T1, dt)      # eq. (21)
        self.filter_p = FirstOrderFilter(gains.T2, dt)      # eq. (29)
        self.lvtd = TrackingDifferentiator(config.lvtd_rr, dt) if config.use_lvtd else None
        self.terms: dict[str, float] = {}
        self.n_steps = 0                 # control periods since the start (soft_start_s)
        self._started = False

    def reset(self) -> None:
        """Forget all internal state; the next `step` re-initialises from its measurement."""
        self._started = False

    def set_gains(self, **changes) -> None:
        """Change gains between periods (the ROS nodes' parameters); state is kept."""
        self.g = dataclasses.replace(self.g, **changes)
        self.filter_u.T, self.filter_p.T = self.g.T1, self.g.T2

    def _start(self, state, ref: Reference) -> None:
        x, y, psi, u, v, r = state
        self.observer.reset(u, v, r)
        self.int_ue = 0.0 * u            # integral of u_e, eq. (19)
        self.int_ve = 0.0 * u            # integral of v_e, eq. (25)
        self.int_xe = 0.0 * u            # integrals of x_e, y_e (position_integral; not in the paper)
        self.int_ye = 0.0 * u
        self.tau_prev = (0.0 * u, 0.0 * u)
        self.n_steps = 0
        alpha_u, _, p, _ = self._alpha_and_p(state, ref)
        self.filter_u.reset(alpha_u)     # X_u(0) = alpha_u(0), eq. (21)
        self.filter_p.reset(p)           # X_p(0) = p(0), eq. (29)
        v_dot0 = self._sway_acceleration(u, v, r, 0.0 * u)
        if self.lvtd is not None:
            self.lvtd.reset(v_dot0)
        self.v_dot_prev = v_dot0
        self._started = True

    def _sway_acceleration(self, u, v, r, d_hat_v):
        """v'_f from eq. (3), row 5, nominal model; d_hat_v only with sway_estimate_in_vdot."""
        d_v = d_hat_v if self.cfg.sway_estimate_in_vdot else 0.0
        return body_acceleration(u, v, r, 0.0, 0.0, 0.0, d_v, 0.0, self.p)[1]

    def _integral_rates(self, xe, ye):
        """The rates of the position error's integrals (position_integral): x_e, y_e within
        position_integral_zone of the reference, 0 farther off (conditional integration, so
        a start far off winds nothing up).  Evaluated once a step, in _alpha_and_p: eq. (27)
        takes them in, and step advances the integrals by them."""
        near = self.xp.sqrt(xe * xe + ye * ye) < self.cfg.position_integral_zone
        return self.xp.where(near, xe, 0.0), self.xp.where(near, ye, 0.0)

    def _alpha_and_p(self, state, ref: Reference):
        """Virtual velocities, eq. (18), the intermediate quantity p, eq. (28) corrected, and
        the position integrals' rates (0 without position_integral)."""
        xp, g = self.xp, self.g
        x, y, psi, u, v, r = state
        c, s = xp.cos(psi), xp.sin(psi)
        # eq. (14): position error
        xe, ye = x - ref.x, y - ref.y
        x_dot, y_dot, x_ddot, y_ddot = ref.x_dot, ref.y_dot, ref.x_ddot, ref.y_ddot
        ki = self.cfg.position_integral
        reference = ki != 0.0 and self.cfg.position_integral_form == "reference"
        exact = ki != 0.0 and not reference
        xe_rate = ye_rate = 0.0
        if ki != 0.0:
            xe_rate, ye_rate = self._integral_rates(xe, ye)        # in eq. (27) below
        if reference:
            # not in the paper ("reference" form): the integral corrects the reference's velocity,
            # its derivative the acceleration; eq. (15), (18) and (27) then read them as printed
            x_dot, y_dot = x_dot - ki * self.int_xe, y_dot - ki * self.int_ye
            x_ddot, y_ddot = x_ddot - ki * xe_rate, y_ddot - ki * ye_rate
        # not in the paper (soft_start_s): the position gains scaled by f(t), 0 to 1, f' its rate
        f, f_dot = soft_start(self.n_steps * self.dt, self.cfg.soft_start_s)
        # not in the paper (approach_gain): eq. (18)'s k1, k2 times g(t) too, approach_gain to 1, and
        # eq. (27) the product's rate (f g)' = f' g + f g' (off: g = 1, g' = 0, f and f' as they were)
        a, a_dot = approach(self.n_steps * self.dt, self.cfg.approach_gain, self.cfg.approach_s)
        f, f_dot = f * a, f_dot * a + f * a_dot
        k1, k2 = f * g.k1, f * g.k2
        # eq. (18): W = sqrt(xe^2 + ye^2 + C)
        W = xp.sqrt(xe * xe + ye * ye + g.C)
        A = x_dot - k1 * xe / W
        B = y_dot - k2 * ye / W
        if exact:
            # not in the paper ("exact" form): A, B also steer by k_i times the position error's
            # integral (an integral line-of-sight's remedy for a current), so A', B' get -k_i x_e, -k_i y_e
            A, B = A - ki * self.int_xe, B - ki * self.int_ye
        # eq. (18): [alpha_u, alpha_v] = R(psi)^T [A, B]
        alpha_u = c * A + s * B
        alpha_v = -s * A + c * B
        if self.cfg.forward_only:
            # not in the paper: eq. (18)'s surge reference astern becomes alpha_u_min ahead
            alpha_u = xp.where(alpha_u < self.cfg.alpha_u_min, self.cfg.alpha_u_min, alpha_u)
        # eq. (15): position error rate from the measured velocities
        xe_dot = u * c - v * s - x_dot
        ye_dot = u * s + v * c - y_dot
        # eq. (27)/(28), bracket derivatives, with x''_fd / y''_fd (corrected)
        W1, W3 = 1.0 / W, 1.0 / (W * W * W)
        A_dot = x_ddot - k1 * (W1 - W3 * xe * xe) * xe_dot + k1 * W3 * xe * ye * ye_dot
        B_dot = y_ddot - k2 * (W1 - W3 * ye * ye) * ye_dot + k2 * W3 * xe * ye * xe_dot
        if f_dot != 0.0:
            # soft_start_s: eq. (27)'s d/dt of -f k xe / W has the term -f' k xe / W
            A_dot, B_dot = A_dot - f_dot * g.k1 * xe / W, B_dot - f_dot * g.k2 * ye / W
        if exact:
            A_dot, B_dot = A_dot - ki * xe_rate, B_dot - ki * ye_rate
        # eq. (28): p = -A' sin(psi) + B' cos(psi)
        p = -A_dot * s + B_dot * c
        return alpha_u, alpha_v, p, (xe_rate, ye_rate)

    def step(self, state, ref: Reference):
        """One control period.  state = (x, y, psi, u, v, r) measured; returns (tau_u, tau_r).

        The returned command already respects the magnitude and rate limits; the
        inner terms of this step are in `self.terms` for logging.
        """
        if not self._started:
            self._start(state, ref)
        xp, g, m, dt = self.xp, self.g, self.p, self.dt
        x, y, psi, u, v, r = state

        # eq. (9): disturbance estimate from the observer state
        d_hat_u, d_hat_v, d_hat_r = self.observer.estimate(u, v, r)
        alpha_u, alpha_v, p, (xe_rate, ye_rate) = self._alpha_and_p(state, ref)
        # eq. (14): position error (for the logged terms)
        xe, ye = x - ref.x, y - ref.y

        # --- surge ---------------------------------------------------------
        # eq. (21)-(22): X_u, X_u' replace alpha_u and its derivative
        X_u, X_u_dot = self.filter_u(alpha_u)
        u_e = u - alpha_u
        # eq. (19): s1 = u_e + lambda1 int u_e
        s1 = u_e + g.lambda1 * self.int_ue
        d1, d2, d3 = m.damping(u, v, r)
        # eq. (24), with d_hat_u: tau_u = -d_hat_u - m22 v r + d11 u
        #                                 + m11 (X_u' - lambda1 u_e - eps1 tanh(s1) - eta1 s1)
        tau_u = (-d_hat_u - m.m22 * v * r + d1 * u
                 + m.m11 * (X_u_dot - g.lambda1 * u_e - g.eps1 * xp.tanh(s1) - g.eta1 * s1))

        # --- yaw -----------------------------------------------------------
        # eq. (29)-(30): X_p, X_p' replace p and its derivative
        X_p, X_p_dot = self.filter_p(p)
        # eq. (31): alpha_v' = X_p - r alpha_u
        alpha_v_dot = X_p - r * alpha_u
        # v'_f from eq. (3); eq. (35): LVTD gives x1 ~ v'_f and x2 ~ v''_f
        v_dot_model = self._sway_acceleration(u, v, r, d_hat_v)
        if self.lvtd is not None:
            v_dot, v_ddot = self.lvtd(v_dot_model)
        else:
            v_dot, v_ddot = v_dot_model, (v_dot_model - self.v_dot_prev) / dt
        self.v_dot_prev = v_dot_model
        v_e = v - alpha_v
        v_e_dot = v_dot - alpha_v_dot
        # eq. (25): s2 = v_e' + lambda2 v_e + lambda3 int v_e
        s2 = v_e_dot + g.lambda2 * v_e + g.lambda3 * self.int_ve
        # eq. (34), corrected: r'_d = (-v''_f + X_p' - r X_u' - lambda2 v_e' - lambda3 v_e
        #                              - eps2 tanh(s2) - eta2 s2) / alpha_u
        alpha_u_g = xp.floor_abs(alpha_u, self.cfg.alpha_u_min)
        r_dot_d = (-v_ddot + X_p_dot - r * X_u_dot - g.lambda2 * v_e_dot - g.lambda3 * v_e
                   - g.eps2 * xp.tanh(s2) - g.eta2 * s2) / alpha_u_g
        # eq. (36), corrected: tau_r = -d_hat_r - (m11 - m22) u v + d33 r + m33 r'_d
        tau_r = -d_hat_r - (m.m11 - m.m22) * u * v + d3 * r + m.m33 * r_dot_d

        # --- limits, observer, integrals ----------------------------------
        tau_u_raw, tau_r_raw = tau_u, tau_r
        tau_u, tau_r = self.tau_prev = limited(xp, tau_u, tau_r, self.tau_prev, self.lim, dt)
        self.observer.apply(u, v, r, tau_u, tau_r)
        if self.cfg.anti_windup:
            # conditional integration: hold an integral while its axis is limited
            self.int_ue = self.int_ue + xp.where(tau_u == tau_u_raw, dt * u_e, 0.0)
            self.int_ve = self.int_ve + xp.where(tau_r == tau_r_raw, dt * v_e, 0.0)
        else:
            self.int_ue = self.int_ue + dt * u_e
            self.int_ve = self.int_ve + dt * v_e
        if self.cfg.position_integral != 0.0:
            self.int_xe = self.int_xe + dt * xe_rate
            self.int_ye = self.int_ye + dt * ye_rate
        self.n_steps += 1

        self.terms = dict(
            xe=xe, ye=ye, alpha_u=alpha_u, alpha_v=alpha_v, u_e=u_e, v_e=v_e, s1=s1, s2=s2,
            X_u=X_u, X_u_dot=X_u_dot, X_p=X_p, X_p_dot=X_p_dot, v_dot=v_dot, v_ddot=v_ddot,
            r_dot_d=r_dot_d, d_hat_u=d_hat_u, d_hat_v=d_hat_v, d_hat_r=d_hat_r,
            tau_u_raw=tau_u_raw, tau_r_raw=tau_r_raw)
        return tau_u, tau_r

    @property
    def d_hat(self) -> tuple[float, float, float]:
        """The disturbance estimate of the last step [N, N, N m] (eq. 9)."""
        t = self.terms
        return t["d_hat_u"], t["d_hat_v"], t["d_hat_r"]

    def model_acceleration(self, state, tau):
        """[u', v', r'] the vessel expects from its own model, command and estimate (eq. 3).

        The leader shares this so followers can differentiate eq. (6) twice.
        Uses the estimate computed at the start of the last `step`.
        """
        x, y, psi, u, v, r = state
        return body_acceleration(u, v, r, tau[0], tau[1], *self.d_hat, self.p)
