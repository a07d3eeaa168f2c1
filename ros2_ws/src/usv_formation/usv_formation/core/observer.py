"""Nonlinear disturbance observer (NDO), eq. (8)-(13), one per vessel.

Derived form (docs/method.md; eq. (9) as printed has a stray dot):
    d_hat = Z + L M v                                     (eq. 9, line 1)
    Z'    = -L d_hat - L (-C(v) v - D(v) v + tau)         (eq. 9, line 2)
so that d_hat' = L (d - d_hat): each axis estimate is the true disturbance through
a first-order lag of bandwidth L (eq. 11), error bounded by |d'| / L (eq. 13).

Discretisation.  Write n(v, tau) = -C(v) v - D(v) v + tau (so M v' = n + d).  With
e = exp(-L h) and the discrete bandwidth L_d = (1 - e) / h (L_d -> L as h -> 0):
    d_hat(k)  = Z(k) + L_d M v(k)
    Z(k+1)    = -w + (Z(k) + w) e,   w = L_d M v(k) + [n(v(k), tau(k)) + n(v(k+1), tau(k))] / 2
the zero-order-hold solution of Z' = -L_d (Z + w).  Substituting, the estimate is
    d_hat(k+1) = e d_hat(k) + (1 - e) [M (v(k+1) - v(k)) / h - n_avg]
a first-order lag (pole e, bandwidth L) of a one-step measurement of d: stable for
every L h, unbiased to O(h^2) (trapezoidal n), deadbeat as L h -> infinity.
Using L instead of L_d, or n(v(k)) alone, leaves biases of O(L h) n and O(h) n'.

The update needs v(k+1), so it completes when the next measurement arrives:
call `estimate(v(k))` at the start of a control step and `apply(v(k), tau(k))`
once the command is known.  Scalars or batch arrays alike.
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
        self.L_d = tuple((1.0 - e) / dt for e in self.decay)  # discrete bandwidth, see above
        self.Z = [0.0, 0.0, 0.0]
        self._pending = None                                  # (velocities, tau, n) of the last step

    def reset(self, u, v, r, d_hat0=(0.0, 0.0, 0.0)) -> None:
        """Start so that the estimate equals d_hat0 at the current velocity."""
        self.Z = [d0 - L * m * vel for d0, L, m, vel in zip(d_hat0, self.L_d, self.M, (u, v, r))]
        self._pending = None

    def _n(self, u, v, r, tau_u, tau_r):
        """n = -C(v) v - D(v) v + tau: eq. (3) with d = 0, times the inertias."""
        acc = body_acceleration(u, v, r, tau_u, tau_r, 0.0, 0.0, 0.0, self.p)
        return tuple(m * a for m, a in zip(self.M, acc))

    def estimate(self, u, v, r):
        """d_hat(k) = Z(k) + L M v(k) (eq. 9, corrected), completing the last update first."""
        if self._pending is not None:
            vel0, (tau_u, tau_r), n0 = self._pending
            n1 = self._n(u, v, r, tau_u, tau_r)
            for i in range(3):
                # eq. (9), line 2: zero-order-hold solution over one period
                w = self.L_d[i] * self.M[i] * vel0[i] + 0.5 * (n0[i] + n1[i])
                self.Z[i] = -w + (self.Z[i] + w) * self.decay[i]
            self._pending = None
        return tuple(z + L * m * vel for z, L, m, vel in zip(self.Z, self.L_d, self.M, (u, v, r)))

    def apply(self, u, v, r, tau_u, tau_r) -> None:
        """The command applied from v(k) on; the next `estimate` integrates over it."""
        self._pending = ((u, v, r), (tau_u, tau_r), self._n(u, v, r, tau_u, tau_r))
