"""The control laws a vessel can run (`controller.law`), their gains, and what they share.

    dssmc         the paper's dynamic surface sliding-mode controller (dssmc.py), the default
    pid_los       guidance to the moving desired point with PID speed and heading loops (baselines.py)
    backstepping  command-filtered Lyapunov backstepping on surge speed and heading (baselines.py)
    nmpc          nonlinear MPC on the 3-DOF model, force and rate limits as constraints (nmpc.py)

Every law has the DSSMC's interface: `step(state, ref) -> (tau_u, tau_r)` with the limits
applied, `reset()`, `terms` (TERM_NAMES; a baseline fills the ones it has: xe, ye, alpha_u
= its desired surge speed, u_e, d_hat_*, tau_*_raw, and 0 for the rest), `d_hat`, and
`model_acceleration(state, tau)` (the leader's shared accelerations, eq. 3).

A baseline's gains are one mapping for every vessel, `controller.<law>` in the scenario
file; a DSSMC's are each vessel's `gains` (Tables 2/4).  Each gain's unit and bound are
in its field's metadata, as for dssmc.Gains.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, fields

import numpy as np

from usv_sim.core.actuator import ActuatorLimits
from usv_sim.core.model import VesselParams, body_acceleration

from .dssmc import GAIN_MAX, SCALAR_MATH, TERM_NAMES, limited
from .geometry import Reference
from .observer import DisturbanceObserver

LAWS = ("dssmc", "pid_los", "backstepping", "nmpc")


def _gain(default: float, unit: str, positive: bool, hi: float = GAIN_MAX, integer: bool = False):
    return dataclasses.field(default=default, metadata={"unit": unit, "positive": positive, "hi": hi,
                                                        "integer": integer})


@dataclass(frozen=True)
class PidLosGains:
    """Constant-bearing guidance (Fossen 2021, Sec. 12.3) and PID surge-speed and heading loops."""

    U_a: float = _gain(1.0, "m/s", True, 10.0)        # largest approach speed to the desired point
    delta: float = _gain(2.0, "m", True, 1e3)         # distance at which the approach speed is U_a / sqrt(2)
    kff_u: float = _gain(12.0, "N s/m", False)        # speed map: feed-forward thrust per m/s of desired speed
    kp_u: float = _gain(50.0, "N s/m", False)         # surge speed P
    ki_u: float = _gain(20.0, "N/m", False)           # surge speed I
    kp_psi: float = _gain(40.0, "N m/rad", False)     # heading P
    ki_psi: float = _gain(5.0, "N m/(rad s)", False)  # heading I
    kd_psi: float = _gain(10.0, "N m s/rad", False)    # heading D, on the rate error r_d - r


@dataclass(frozen=True)
class BacksteppingGains:
    """Command-filtered backstepping (Farrell et al. 2009; Fossen 2021) on u and psi."""

    k_p: float = _gain(1.0, "m/s", True, 100.0)       # position gain of the commanded velocity (eq. 18's form)
    C: float = _gain(4.0, "m^2", True)                # smoothing constant of that gain
    k_u: float = _gain(2.0, "1/s", True)              # surge speed error gain
    k_psi: float = _gain(2.0, "1/s", True)            # heading error gain
    k_r: float = _gain(4.0, "1/s", True)              # yaw rate error gain
    T_f: float = _gain(0.2, "s", True, 10.0)          # command filter time constant


@dataclass(frozen=True)
class NmpcGains:
    """Weights and timing of the nonlinear MPC (nmpc.py)."""

    period: float = _gain(0.1, "s", True, 1.0)        # MPC sample time (a whole number of control periods)
    horizon: float = _gain(20, "steps", True, 500, True)   # prediction steps of `period`
    q_pos: float = _gain(1.0, "1/m^2", False)         # position error weight
    q_vel: float = _gain(0.5, "s^2/m^2", False)       # velocity error weight
    q_r: float = _gain(1.0, "s^2/rad^2", False)       # yaw rate weight
    r_rate: float = _gain(0.1, "", False)             # command change weight (per limit, squared)
    r_effort: float = _gain(0.01, "", False)          # command weight (per limit, squared)
    hold_s: float = _gain(0.5, "s", False, 60.0)      # after a failed solve: hold the last plan this long, then 0
    max_iter: float = _gain(50, "", True, 1000, True)  # IPOPT iterations per solve


LAW_GAINS = {"pid_los": PidLosGains, "backstepping": BacksteppingGains, "nmpc": NmpcGains}
LAW_GAIN_FIELDS = {law: {f.name: f.metadata for f in fields(cls)} for law, cls in LAW_GAINS.items()}


class MathPlus:
    """SCALAR_MATH or ARRAY_MATH and the two functions the baselines add (atan2, maximum)."""

    def __init__(self, xp):
        self.xp = xp
        self.scalar = xp is SCALAR_MATH
        self.atan2 = math.atan2 if self.scalar else np.arctan2
        self.maximum = max if self.scalar else np.maximum

    def __getattr__(self, name):
        return getattr(self.xp, name)

    def finite_or_zero(self, a):
        """a where finite, else 0: a command computed from a non-finite input is no thrust."""
        if self.scalar:
            return a if math.isfinite(a) else 0.0
        return np.where(np.isfinite(a), a, 0.0)

    def wrap(self, a):
        """An angle into (-pi, pi]."""
        return self.atan2(self.sin(a), self.cos(a))


class BaselineLaw:
    """What the baselines share: the limits (as dssmc.py applies them), the optional NDO
    (eq. 9, the DSSMC's observer), the terms, and the leader's shared accelerations."""

    uses_observer = True

    def __init__(self, gains, limits: ActuatorLimits, model: VesselParams, observer_bandwidth, dt: float,
                 xp=SCALAR_MATH):
        self.g, self.lim, self.p, self.dt = gains, limits, model, float(dt)
        self.m = MathPlus(xp)
        self.observer = DisturbanceObserver(model, observer_bandwidth, dt) if self.uses_observer else None
        self.terms: dict = {}
        self._started = False

    def reset(self) -> None:
        self._started = False

    def _start(self, state, ref) -> None:
        u = state[3]
        self.tau_prev = (0.0 * u, 0.0 * u)
        if self.observer is not None:
            self.observer.reset(*state[3:])
        self._started = True

    def estimate(self, state):
        """d_hat at this step: the NDO's (eq. 9), zeros without it."""
        if self.observer is None:
            z = 0.0 * state[3]
            return z, z, z
        return self.observer.estimate(*state[3:])

    def limit(self, tau_u_raw, tau_r_raw):
        """Rate limits, then magnitude limits (dssmc.py's order), of a finite command (a
        non-finite one, from a non-finite input, counts as zero thrust); remembers it."""
        xp = self.m
        self.tau_prev = limited(xp, xp.finite_or_zero(tau_u_raw), xp.finite_or_zero(tau_r_raw), self.tau_prev,
                                self.lim, self.dt)
        return self.tau_prev

    def finish(self, state, tau, raw, d_hat, **named) -> tuple:
        """Observer update with the applied command; the step's terms (0 where a law has none)."""
        if self.observer is not None:
            self.observer.apply(*state[3:], *tau)
        zero = 0.0 * state[3]
        self.terms = {n: zero for n in TERM_NAMES}
        self.terms.update(named, d_hat_u=d_hat[0], d_hat_v=d_hat[1], d_hat_r=d_hat[2],
                          tau_u_raw=raw[0], tau_r_raw=raw[1])
        return tau

    @property
    def d_hat(self) -> tuple:
        t = self.terms
        return t["d_hat_u"], t["d_hat_v"], t["d_hat_r"]

    def model_acceleration(self, state, tau):
        """[u', v', r'] from eq. (3) with the nominal model, the command and d_hat."""
        return body_acceleration(*state[3:], tau[0], tau[1], *self.d_hat, self.p)


class PerRun:
    """A batch of R runs (ARRAY_MATH shapes) for a law that steps one vessel at a time (the
    MPC): one instance per run, made at the first step, stepped in turn."""

    def __init__(self, make):
        self.make, self.runs = make, None

    def reset(self) -> None:
        for c in self.runs or ():
            c.reset()

    def step(self, state, ref):
        cols = [np.asarray(c, float) for c in state]
        R = cols[0].shape[0]
        if self.runs is None:
            self.runs = [self.make() for _ in range(R)]
        refs = [np.broadcast_to(np.asarray(c, float), (R,)) for c in ref]
        out = [c.step(tuple(float(a[r]) for a in cols), Reference(*(float(a[r]) for a in refs)))
               for r, c in enumerate(self.runs)]
        tau = np.array(out, float)
        return tau[:, 0], tau[:, 1]

    @property
    def terms(self) -> dict:
        return {n: np.array([c.terms[n] for c in self.runs], float) for n in TERM_NAMES}

    @property
    def d_hat(self) -> tuple:
        t = self.terms
        return t["d_hat_u"], t["d_hat_v"], t["d_hat_r"]

    def model_acceleration(self, state, tau):
        return body_acceleration(*state[3:], tau[0], tau[1], *self.d_hat, self.runs[0].p)

    def stats_per_run(self) -> list[dict]:
        return [c.stats() for c in self.runs]
