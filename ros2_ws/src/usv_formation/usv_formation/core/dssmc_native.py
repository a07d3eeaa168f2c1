"""The DSSMC of dssmc.py with its control period computed in C (`dssmc_native.c`).

Same interface as `DSSMCController` for one vessel (scalars): `step`, `reset`,
`terms`, `model_acceleration`, `set_gains`, and the parameters `g`, `lim`, `p`,
`cfg`, `dt`.  The C does the Python reference's operations in the same order, so
the commands and terms are equal bit for bit (tests/test_native.py); the state
lives in a flat array instead of the observer, filter and LVTD objects.
`make_controller` (formation.py) picks this class when the kernel is available
(usv_sim/core/native.py, `USV_NATIVE`).
"""
from __future__ import annotations

import ctypes
import dataclasses
from pathlib import Path

import numpy as np

from usv_sim.core import native
from usv_sim.core.actuator import ActuatorLimits
from usv_sim.core.model import VesselParams, body_acceleration

from .dssmc import GAIN_NAMES, TERM_NAMES, ControllerConfig, Gains
from .lvtd import TrackingDifferentiator
from .observer import DisturbanceObserver

_C_SOURCE = Path(__file__).resolve().parent / "dssmc_native.c"

_D_HAT = slice(TERM_NAMES.index("d_hat_u"), TERM_NAMES.index("d_hat_r") + 1)
_SIGNATURES = {"usv_dssmc_step": (None, [ctypes.c_void_p] * 6),
               "usv_dssmc_sizes": (ctypes.c_int, [ctypes.c_int])}


def native_lib():
    """The compiled DSSMC kernel, or None (Python reference)."""
    return native.load(_C_SOURCE, _SIGNATURES)


class NativeDSSMCController:
    """DSSMC for one vessel, eq. (14)-(36); see dssmc.DSSMCController for the maths."""

    def __init__(self, gains: Gains, limits: ActuatorLimits, model: VesselParams,
                 config: ControllerConfig, dt: float, lib=None):
        self._lib = lib or native_lib()
        if self._lib is None:
            raise native.NativeBuildError("NativeDSSMCController: the compiled kernel is switched off (USV_NATIVE)")
        self.g, self.lim, self.p, self.cfg, self.dt = gains, limits, model, config, float(dt)
        # the same checks and derived constants as the Python blocks
        obs = DisturbanceObserver(model, config.observer_bandwidth, dt)
        if config.use_lvtd:
            TrackingDifferentiator(config.lvtd_rr, dt)
        self._obs_constants = (*obs.L_d, *obs.decay)
        n_cfg, n_st, n_terms = (self._lib.usv_dssmc_sizes(i) for i in range(3))
        if n_terms != len(TERM_NAMES):
            raise native.NativeBuildError(f"dssmc_native.c writes {n_terms} terms, dssmc.TERM_NAMES names "
                                          f"{len(TERM_NAMES)}: the two lists differ")
        self._cfg, self._st = np.zeros(n_cfg), np.zeros(n_st)
        self._state, self._ref, self._tau, self._terms = np.zeros(6), np.zeros(6), np.zeros(2), np.zeros(n_terms)
        self._write_config()
        # the C's arguments, in order: (cfg, st, state, ref, tau, terms)
        self._addr = [a.ctypes.data for a in (self._cfg, self._st, self._state, self._ref, self._tau, self._terms)]

    def set_gains(self, **changes) -> None:
        """Change gains between periods (the ROS nodes' parameters); state is kept."""
        self.g = dataclasses.replace(self.g, **changes)
        self._write_config()

    def _write_config(self) -> None:
        g, lim, p, cfg = self.g, self.lim, self.p, self.cfg
        self._cfg[:] = ([getattr(g, n) for n in GAIN_NAMES]
                        + [lim.tau_u_max, lim.tau_r_max, lim.dtau_u_max, lim.dtau_r_max]
                        + [p.m11, p.m22, p.m33, p.d11, p.d11_abs, p.d22, p.d22_abs, p.d33, p.d33_abs]
                        + list(self._obs_constants)
                        + [self.dt, cfg.lvtd_rr, float(cfg.use_lvtd), cfg.alpha_u_min,
                           float(cfg.anti_windup), float(cfg.sway_estimate_in_vdot),
                           cfg.position_integral, cfg.position_integral_zone,
                           float(cfg.position_integral_form == "reference"), float(cfg.forward_only),
                           cfg.soft_start_s, cfg.approach_gain, cfg.approach_s])

    @property
    def _started(self) -> bool:
        return bool(self._st[0])

    @_started.setter
    def _started(self, value: bool) -> None:
        self._st[0] = 1.0 if value else 0.0

    def reset(self) -> None:
        """Forget all internal state; the next `step` re-initialises from its measurement."""
        self._st[:] = 0.0

    @property
    def terms(self) -> dict[str, float]:
        """The inner terms of the last step, by name (as DSSMCController.terms)."""
        return dict(zip(TERM_NAMES, self._terms.tolist()))

    @property
    def d_hat(self) -> tuple[float, float, float]:
        """The disturbance estimate of the last step [N, N, N m] (eq. 9)."""
        return tuple(self._terms[_D_HAT].tolist())

    def step(self, state, ref) -> tuple[float, float]:
        """One control period.  state = (x, y, psi, u, v, r) measured; returns (tau_u, tau_r)."""
        self._state[:] = state
        self._ref[:] = ref
        self._lib.usv_dssmc_step(*self._addr)
        tau_u, tau_r = self._tau.tolist()
        return tau_u, tau_r

    def model_acceleration(self, state, tau):
        """[u', v', r'] from the vessel's own model, command and estimate (eq. 3), as dssmc.py."""
        x, y, psi, u, v, r = state
        return body_acceleration(u, v, r, tau[0], tau[1], *self.d_hat, self.p)
