"""Wind: a mean speed and direction, gusts as a first-order random process, and the loads
they put on the hull.

Loads (surge force, sway force, yaw moment) from the wind relative to the moving hull:
    tau_wind = 1/2 rho_a V_rw^2 [C_X(gamma) A_F, C_Y(gamma) A_L, C_N(gamma) A_L L_oa]
with the relative wind (u_rw, v_rw) = (u - u_w, v - v_w), (u_w, v_w) the wind's velocity
in the body frame, V_rw = |(u_rw, v_rw)| and the angle of attack gamma = -atan2(v_rw, u_rw)
(0: wind on the bow).  The coefficients are Blendermann's (1994, "Parameter
identification of wind loads on ships", J. Wind Eng. Ind. Aerodyn. 51), as Fossen's
Handbook of Marine Craft Hydrodynamics and Motion Control tabulates them, for his
"speed boat" class, the nearest to a small USV:
    C_X = -CD_lAF cos(gamma) / den,   C_Y = CD_t sin(gamma) / den,
    den = 1 - delta/2 (1 - CD_l/CD_t) sin^2(2 gamma),   CD_l = CD_lAF A_F / A_L,
    C_N = (x_L / L_oa - 0.18 (gamma - pi/2)) C_Y        (gamma in [0, pi], odd in gamma)
with CD_lAF the bow value for |gamma| <= pi/2 and the stern value beyond.

Gusts: the wind speed is V_mean + g(t), with g a first-order Gauss-Markov process of
standard deviation `gust_std` and time constant `gust_time_constant`, held over each
control period and drawn exactly there: g(k+1) = a g(k) + sqrt(1 - a^2) gust_std xi(k),
a = exp(-h / T), xi standard normal from the scenario's seed (stream 4, world.py).
No rclpy here.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

RHO_AIR = 1.224                          # [kg/m^3], air at 20 C
# Blendermann (1994), speed boat: CD_t, CD_lAF at the bow (gamma = 0) and at the stern
# (gamma = pi), delta
CD_T, CD_LAF_BOW, CD_LAF_STERN, DELTA = 0.90, 0.55, 0.60, 0.60


@dataclass(frozen=True)
class Wind:
    speed: float = 0.0                   # mean speed [m/s]
    direction: float = 0.0               # the direction it blows towards [rad; world frame, CCW from east]
    gust_std: float = 0.0                # [m/s]
    gust_time_constant: float = 5.0      # [s]
    frontal_area: float = 0.03           # A_F [m^2] (a 1.3 m hull, about 0.3 m wide, 0.1 m freeboard)
    lateral_area: float = 0.12           # A_L [m^2]
    length: float = 1.255                # L_oa [m]
    lateral_centroid: float = 0.0        # x_L: centroid of A_L ahead of midships [m]

    def any(self) -> bool:
        return self.speed > 0.0 or self.gust_std > 0.0


def coefficients(gamma, w: Wind):
    """(C_X, C_Y, C_N) at angle of attack gamma [rad] (scalar or array)."""
    g = np.abs(np.asarray(gamma, float))                 # the loads are even/odd in gamma
    cd_laf = np.where(g <= 0.5 * math.pi, CD_LAF_BOW, CD_LAF_STERN)
    cd_l = cd_laf * w.frontal_area / w.lateral_area
    den = 1.0 - 0.5 * DELTA * (1.0 - cd_l / CD_T) * np.sin(2.0 * g) ** 2
    cx = -cd_laf * np.cos(g) / den
    cy = CD_T * np.sin(g) / den
    cn = (w.lateral_centroid / w.length - 0.18 * (g - 0.5 * math.pi)) * cy
    sign = np.sign(gamma) + (np.asarray(gamma) == 0)      # C_Y and C_N odd in gamma, C_X even
    return cx, sign * cy, sign * cn


def loads(x: np.ndarray, speed, w: Wind) -> np.ndarray:
    """Wind loads (..., 3) [N, N, N m] on hulls in state x (..., 6) in a wind of `speed`
    (..., ) [m/s] blowing towards w.direction."""
    psi, u, v = x[..., 2], x[..., 3], x[..., 4]
    rel = w.direction - psi                              # the wind's direction in the body frame
    u_rw = u - speed * np.cos(rel)
    v_rw = v - speed * np.sin(rel)
    gamma = -np.arctan2(v_rw, u_rw)
    cx, cy, cn = coefficients(gamma, w)
    q = 0.5 * RHO_AIR * (u_rw * u_rw + v_rw * v_rw)
    return np.stack([q * cx * w.frontal_area, q * cy * w.lateral_area, q * cn * w.lateral_area * w.length], axis=-1)


class Gusts:
    """The gust process of `groups` independent winds (a batch: one per run), seeded."""

    def __init__(self, w: Wind, dt: float, seeds: list[int]):
        self.w = w
        self.a = math.exp(-dt / w.gust_time_constant)
        self.rngs = [np.random.default_rng(s) for s in seeds]
        # the stationary start: g(0) ~ N(0, gust_std^2)
        self.g = np.array([r.standard_normal() * w.gust_std for r in self.rngs])

    def speed(self) -> np.ndarray:
        """The wind speed of each group during the current period [m/s]."""
        return self.w.speed + self.g

    def advance(self) -> None:
        xi = np.array([r.standard_normal() for r in self.rngs])
        self.g = self.a * self.g + math.sqrt(1.0 - self.a * self.a) * self.w.gust_std * xi
