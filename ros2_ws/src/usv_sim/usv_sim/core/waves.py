"""Waves: a sea state (JONSWAP or Pierson-Moskowitz), long-crested, and the loads it puts
on a box-shaped hull: first-order Froude-Krylov forces and a mean drift force.

Spectrum (DNV-RP-C205, sec. 3.5.5; gamma = 1 is Pierson-Moskowitz):
    S(w) = A_g 5/16 H_s^2 w_p^4 w^-5 exp(-5/4 (w_p / w)^4) gamma^exp(-(w - w_p)^2 / (2 s^2 w_p^2))
    w_p = 2 pi / T_p,  s = 0.07 (w <= w_p) or 0.09,  A_g = 1 - 0.287 ln(gamma)
so that H_s = 4 sqrt(m0), m0 = integral of S (exactly for PM, within about 1 % for
JONSWAP through A_g).  The sea is a sum of N regular components at equally spaced
frequencies over [0.5 w_p, 3 w_p] (components beyond carry under 1 % of the energy),
amplitude zeta_i = sqrt(2 S(w_i) dw), deep-water wave number k_i = w_i^2 / g, all
travelling towards `direction` (world frame), phases phi_i uniform from the scenario's
seed (stream 5, world.py):
    elevation(X, Y, t) = sum_i zeta_i cos(k_i (X cos b + Y sin b) - w_i t + phi_i).

First-order loads: the undisturbed (Froude-Krylov) pressure rho g zeta e^{k z} cos(theta)
integrated over the wall sides of a box of length L, beam B and draft T, in closed form.
With beta = b - psi (the waves' direction in the body frame), a = k cos(beta),
c = k sin(beta), chi = k (x_n cos b + y_n sin b) - w t + phi (the phase at the hull's
centre; its motion gives the encounter frequency) and D = (1 - e^{-k T}) / k:
    X = 2 rho g zeta D B sinc(c B/2) sin(a L/2) sin(chi)
    Y = 2 rho g zeta D L sinc(a L/2) sin(c B/2) sin(chi)
    N = 2 rho g zeta D cos(chi) [sin(c B/2) I(a, L) - sin(a L/2) I(c, B)]
    I(q, l) = integral_{-l/2}^{l/2} s sin(q s) ds = 2 (sin(q l/2)/q^2 - (l/2) cos(q l/2)/q)
Diffraction and radiation are neglected: the hull is short against the waves it meets
(at T_p = 1 s the peak wave is 1.6 m long, the hull 1.26 m), where Froude-Krylov
dominates the first-order load (Faltinsen, Sea Loads on Ships and Offshore Structures,
1990, ch. 3).

Mean drift: a wall that reflects a regular wave fully takes 1/2 rho g zeta^2 per unit
width (Longuet-Higgins' radiation stress); the hull reflects what reaches its draft, a
fraction 1 - e^{-2 k T} of the wave's energy flux, over its width across the waves,
W = L |sin beta| + B |cos beta|:
    F_drift = sum_i 1/2 rho g zeta_i^2 W (1 - e^{-2 k_i T}),  along the waves' direction,
no yaw moment (a symmetric box).  A simplification: the shape of the drift curve of a
real hull needs its panel model.  No rclpy here.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

G = 9.81                    # [m/s^2]
RHO_WATER = 1025.0          # [kg/m^3]
MAX_STEEPNESS = 1.0 / 7.0   # H_s / lambda_p: beyond this, waves break (Stokes' limit)


@dataclass(frozen=True)
class Waves:
    significant_height: float = 0.0      # H_s [m]
    peak_period: float = 1.0             # T_p [s]
    direction: float = 0.0               # the direction they travel towards [rad; world frame, CCW from east]
    gamma: float = 3.3                   # JONSWAP peak enhancement (1: Pierson-Moskowitz)
    components: int = 30                 # N
    length: float = 1.255                # hull L [m]
    beam: float = 0.29                   # hull B [m]
    draft: float = 0.065                 # hull T [m] (25.8 kg ~ rho L B T)

    def any(self) -> bool:
        return self.significant_height > 0.0

    @property
    def peak_wavelength(self) -> float:
        return G * self.peak_period ** 2 / (2.0 * math.pi)


def spectrum(w, waves: Waves):
    """S(w) [m^2 s] of the sea state at angular frequencies w [rad/s] (> 0)."""
    w = np.asarray(w, float)
    wp, hs, gm = 2.0 * math.pi / waves.peak_period, waves.significant_height, waves.gamma
    s = np.where(w <= wp, 0.07, 0.09)
    peak = gm ** np.exp(-((w - wp) ** 2) / (2.0 * s * s * wp * wp))
    return (1.0 - 0.287 * math.log(gm)) * 5.0 / 16.0 * hs * hs * wp ** 4 * w ** -5.0 \
        * np.exp(-1.25 * (wp / w) ** 4) * peak


def components(waves: Waves):
    """(w, dw, zeta, k): the N component frequencies [rad/s], their spacing, amplitudes [m]
    and wave numbers [rad/m]."""
    wp = 2.0 * math.pi / waves.peak_period
    dw = 2.5 * wp / waves.components
    w = 0.5 * wp + dw * (np.arange(waves.components) + 0.5)
    return w, dw, np.sqrt(2.0 * spectrum(w, waves) * dw), w * w / G


def _sinc(z):
    return np.sinc(z / math.pi)              # numpy's sinc is sin(pi x) / (pi x)


def _moment_arm(q, l):
    """I(q, l) = integral_{-l/2}^{l/2} s sin(q s) ds; its small-q limit q l^3 / 12."""
    q = np.asarray(q, float)
    small = np.abs(q * l) < 1e-4
    qs = np.where(small, 1.0, q)
    full = 2.0 * (np.sin(qs * l / 2) / qs ** 2 - (l / 2) * np.cos(qs * l / 2) / qs)
    return np.where(small, q * l ** 3 / 12.0, full)


class Sea:
    """One realisation per group of vessels (a batch: one per run): loads(t, x)."""

    def __init__(self, waves: Waves, seeds: list[int]):
        self.w = waves
        self.omega, _, self.zeta, self.k = components(waves)
        # (groups, N) phases, one generator per group
        self.phase = np.array([np.random.default_rng(s).uniform(0.0, 2.0 * math.pi, waves.components)
                               for s in seeds])
        self.depth = (1.0 - np.exp(-self.k * waves.draft)) / self.k                  # D_i
        self.drift = 0.5 * RHO_WATER * G * self.zeta ** 2 * (1.0 - np.exp(-2.0 * self.k * waves.draft))

    def loads(self, t: float, x: np.ndarray, rows: np.ndarray) -> np.ndarray:
        """(n, 3) [N, N, N m]: first-order plus mean drift loads on hulls in state x (n, 6);
        `rows[i]`: the group (sea realisation) of vessel i."""
        w, b = self.w, self.w.direction
        L, B = w.length, w.beam
        beta = (b - x[:, 2])[:, None]                                      # (n, 1)
        a, c = self.k * np.cos(beta), self.k * np.sin(beta)                # (n, N)
        chi = (self.k * (x[:, 0:1] * math.cos(b) + x[:, 1:2] * math.sin(b)) - self.omega * t
               + self.phase[rows])
        amp = 2.0 * RHO_WATER * G * self.zeta * self.depth                # (N,)
        sin_chi, cos_chi = np.sin(chi), np.cos(chi)
        fx = amp * B * _sinc(c * B / 2) * np.sin(a * L / 2) * sin_chi
        fy = amp * L * _sinc(a * L / 2) * np.sin(c * B / 2) * sin_chi
        mz = amp * cos_chi * (np.sin(c * B / 2) * _moment_arm(a, L) - np.sin(a * L / 2) * _moment_arm(c, B))
        width = L * np.abs(np.sin(beta[:, 0])) + B * np.abs(np.cos(beta[:, 0]))
        drift = width * np.sum(self.drift)
        return np.stack([fx.sum(axis=1) + drift * np.cos(beta[:, 0]),
                         fy.sum(axis=1) + drift * np.sin(beta[:, 0]), mz.sum(axis=1)], axis=1)
