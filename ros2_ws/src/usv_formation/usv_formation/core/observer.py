"""Nonlinear disturbance observer (NDO), eq. (8)-(13), one per vessel.

Derived form (shared/notes/paper-notes.md; eq. (9) as printed has a stray dot):
    d_hat = Z + L M v                                     (eq. 9, line 1)
    Z'    = -L d_hat - L (-C(v) v - D(v) v + tau)         (eq. 9, line 2)
so that d_hat' = L (d - d_hat): each axis estimate is the true disturbance through
a first-order lag of bandwidth L (eq. 11), error bounded by |d'| / L (eq. 13).

Discretisation: with v and tau held over a period h, Z' = -L (Z + w) with
w = L M v + (-C v - D v + tau) constant, whose exact solution is
    Z(k+1) = -w + (Z(k) + w) exp(-L h)
stable for every L h.  Works on scalars or on batch arrays alike.
"""
from __future__ import annotations

import math

from usv_sim.core.model import VesselParams, body_acceleration


class DisturbanceObserver:
    """Estimates [d_u, d_v, d_r] from the measured velocities and the applied command."""

    def __init__(self, params: VesselParams, bandwidth: tuple[float, float, float], dt: float):
        self.p = params
        self.L = tuple(float(b) for b in bandwidth)          # [1/s] per axis
        self.M = (params.m11, params.m22, params.m33)
        self.decay = tuple(math.exp(-b * dt) for b in self.L)
        self.Z = [0.0, 0.0, 0.0]

    def reset(self, u, v, r, d_hat0=(0.0, 0.0, 0.0)) -> None:
        """Start so that the estimate equals d_hat0 at the current velocity."""
        self.Z = [d0 - L * m * vel for d0, L, m, vel in zip(d_hat0, self.L, self.M, (u, v, r))]

    def estimate(self, u, v, r):
        """d_hat = Z + L M v (eq. 9, corrected).  Returns (d_hat_u, d_hat_v, d_hat_r)."""
        return tuple(z + L * m * vel for z, L, m, vel in zip(self.Z, self.L, self.M, (u, v, r)))

    def update(self, u, v, r, tau_u, tau_r) -> None:
        """Advance Z over one period with the velocities measured and the command applied."""
        # M v' - d = -C(v) v - D(v) v + tau: eq. (3) with d = 0, times the inertias
        acc = body_acceleration(u, v, r, tau_u, tau_r, 0.0, 0.0, 0.0, self.p)
        for i, (z, L, m, vel, a, e) in enumerate(zip(self.Z, self.L, self.M, (u, v, r), acc, self.decay)):
            w = L * m * vel + m * a
            # exact zero-order-hold solution of eq. (9), line 2
            self.Z[i] = -w + (z + w) * e
