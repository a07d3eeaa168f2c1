"""Actuator limits: magnitude saturation and rate limit, per vessel and per axis.

The paper (Section 4) bounds each vessel's surge force and yaw moment, and their
rates of change.  The controller limits its own command with `limit_command`, and
the simulated actuator applies the same function to whatever it receives, so a
command that already respects the limits passes through unchanged.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class ActuatorLimits:
    tau_u_max: float        # |tau_u| bound [N]
    tau_r_max: float        # |tau_r| bound [N m]
    dtau_u_max: float       # |d tau_u / dt| bound [N/s]
    dtau_r_max: float       # |d tau_r / dt| bound [N m/s]


def limit_command(tau_u, tau_r, prev_u, prev_r, lim: ActuatorLimits, dt: float):
    """Rate-limit against the previous command over one period dt [s], then saturate.

    Scalars or arrays (with array-valued limits).  Returns (tau_u, tau_r).
    """
    du = dt * lim.dtau_u_max
    dr = dt * lim.dtau_r_max
    tau_u = np.clip(np.clip(tau_u, prev_u - du, prev_u + du), -lim.tau_u_max, lim.tau_u_max)
    tau_r = np.clip(np.clip(tau_r, prev_r - dr, prev_r + dr), -lim.tau_r_max, lim.tau_r_max)
    return tau_u, tau_r
