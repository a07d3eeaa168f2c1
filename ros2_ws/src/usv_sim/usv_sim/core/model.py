"""3-DOF surge/sway/yaw model of an underactuated USV, and a fixed-step RK4 integrator.

References (numbers are the paper's: Dong et al., Polish Maritime Research; docs/method.md):
  eq. (1)  eta' = R(psi) v                                  kinematics
  eq. (2)  M v' + C(v) v + D(v) v = tau + d                 dynamics
  eq. (3)  the two combined, unfolded per axis (implemented below)

State vector, world frame x/y (the paper's earth-fixed frame), body frame u/v/r:
  index  X  Y  PSI  U  V  R
  unit   m  m  rad  m/s m/s rad/s
Commands: tau = [tau_u (N), tau_r (N m)]; there is no sway actuator.
Disturbance: d = [d_u (N), d_v (N), d_r (N m)].

Every function takes arrays whose last axis is the vector above, so one call can
advance a whole fleet, or a batch of Monte Carlo runs, at once.  Parameters may be
floats or arrays broadcastable against the leading axes (see `stack_params`).
"""
from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

X, Y, PSI, U, V, R = range(6)
STATE_NAMES = ("x", "y", "psi", "u", "v", "r")


@dataclass(frozen=True)
class VesselParams:
    """Rigid-body plus added-mass inertia and hydrodynamic damping, eq. (2).

    Damping is linear plus quadratic: d11 = d11 + d11_abs |u|, and so on.
    Defaults are the paper's model (its ref. [37], Section 4).
    """

    m11: float = 25.8       # surge inertia [kg]
    m22: float = 33.8       # sway inertia [kg]
    m33: float = 2.76       # yaw inertia [kg m^2]
    d11: float = 12.0       # surge linear damping [kg/s]
    d11_abs: float = 2.5    # surge quadratic damping [kg/m]
    d22: float = 17.0       # sway linear damping [kg/s]
    d22_abs: float = 4.5    # sway quadratic damping [kg/m]
    d33: float = 0.5        # yaw linear damping [kg m^2/s]
    d33_abs: float = 0.1    # yaw quadratic damping [kg m^2]

    def damping(self, u, v, r):
        """Diagonal of D(v) [d1, d2, d3], eq. (2) with the paper's |.| terms."""
        return (self.d11 + self.d11_abs * abs(u),
                self.d22 + self.d22_abs * abs(v),
                self.d33 + self.d33_abs * abs(r))

    def scaled(self, mass_factor=1.0, damping_factor=1.0) -> "VesselParams":
        """Copy with masses and damping coefficients multiplied (plant parameter error)."""
        mf = np.broadcast_to(np.asarray(mass_factor, float), (3,))
        df = np.broadcast_to(np.asarray(damping_factor, float), (6,))
        return VesselParams(
            m11=self.m11 * mf[0], m22=self.m22 * mf[1], m33=self.m33 * mf[2],
            d11=self.d11 * df[0], d11_abs=self.d11_abs * df[1],
            d22=self.d22 * df[2], d22_abs=self.d22_abs * df[3],
            d33=self.d33 * df[4], d33_abs=self.d33_abs * df[5])


PARAM_NAMES = tuple(f.name for f in fields(VesselParams))


def stack_params(params: list[VesselParams]) -> VesselParams:
    """One VesselParams whose fields are arrays of shape (n,), for vectorised stepping."""
    return VesselParams(**{name: np.array([getattr(p, name) for p in params], float)
                           for name in PARAM_NAMES})


def body_acceleration(u, v, r, tau_u, tau_r, d_u, d_v, d_r, p: VesselParams):
    """[u', v', r'] from the dynamic rows of eq. (3).

    Scalars or arrays; the controller calls this with nominal parameters and a
    disturbance estimate, the plant with true parameters and true disturbance.
    """
    d1, d2, d3 = p.damping(u, v, r)
    # eq. (3), row 4: u' = (m22 v r - d11 u + tau_u + d_u) / m11
    u_dot = (p.m22 * v * r - d1 * u + tau_u + d_u) / p.m11
    # eq. (3), row 5: v' = (-m11 u r - d22 v + d_v) / m22   (no sway actuator)
    v_dot = (-p.m11 * u * r - d2 * v + d_v) / p.m22
    # eq. (3), row 6: r' = ((m11 - m22) u v - d33 r + tau_r + d_r) / m33
    r_dot = ((p.m11 - p.m22) * u * v - d3 * r + tau_r + d_r) / p.m33
    return u_dot, v_dot, r_dot


def dynamics(t, x, tau, d, p: VesselParams, current=None):
    """x' = f(t, x, tau, d, p): eq. (1)-(3).  x (..., 6), tau (..., 2), d (..., 3);
    `current` (..., 2): an ocean current's velocity in the world frame [m/s] (None: still water,
    and the expressions are eq. (3) to the bit).

    Returns a new array; inputs are not modified.  `t` is unused (the caller
    evaluates time-varying disturbances) but kept for the f(t, x, ...) signature.
    """
    psi, u, v, r = x[..., PSI], x[..., U], x[..., V], x[..., R]
    c, s = np.cos(psi), np.sin(psi)
    out = np.empty_like(x)
    # eq. (1)/(3), rows 1-3: [x', y', psi'] = R(psi) [u, v, r]
    out[..., X] = u * c - v * s
    out[..., Y] = u * s + v * c
    out[..., PSI] = r
    if current is None:
        out[..., U], out[..., V], out[..., R] = body_acceleration(
            u, v, r, tau[..., 0], tau[..., 1], d[..., 0], d[..., 1], d[..., 2], p)
        return out
    # An ocean current, constant and irrotational in the world frame: eq. (3) holds for the
    # velocity relative to the water, nu_r = nu - nu_c with nu_c = R(psi)^T [V_x, V_y, 0]
    # (Fossen, Handbook of Marine Craft Hydrodynamics and Motion Control, 2011, the current
    # model: for such a current M_RB nu' + C_RB(nu) nu = M_RB nu_r' + C_RB(nu_r) nu_r),
    # and nu_c' = [r v_c, -r u_c, 0] as the body turns under it.
    u_c = current[..., 0] * c + current[..., 1] * s
    v_c = -current[..., 0] * s + current[..., 1] * c
    ur_dot, vr_dot, r_dot = body_acceleration(u - u_c, v - v_c, r, tau[..., 0], tau[..., 1],
                                              d[..., 0], d[..., 1], d[..., 2], p)
    out[..., U], out[..., V], out[..., R] = ur_dot + r * v_c, vr_dot - r * u_c, r_dot
    return out


def rk4_step(f, t, x, h, *args):
    """One classical Runge-Kutta step of x' = f(t, x, *args); returns the new state."""
    k1 = f(t, x, *args)
    k2 = f(t + 0.5 * h, x + 0.5 * h * k1, *args)
    k3 = f(t + 0.5 * h, x + 0.5 * h * k2, *args)
    k4 = f(t + h, x + h * k3, *args)
    return x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
