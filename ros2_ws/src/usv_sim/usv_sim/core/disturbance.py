"""Time-varying environmental disturbance d(t) = [d_u, d_v, d_r], eq. (2).

Each axis is a constant plus a sum of sinusoids:
    d_axis(t) = bias + sum_k a_k sin(w_k t + phi_k)
The paper's Section 4 uses, for every vessel,
    d(t) = [1 + 4 sin(0.5 t), 0.8 sin(0.01 t), 1 + 4 sin(0.5 t)]   [N, N, N m].
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

AXES = ("surge", "sway", "yaw")


@dataclass(frozen=True)
class Sinusoid:
    amplitude: float        # [N] or [N m]
    omega: float            # angular frequency [rad/s]
    phase: float = 0.0      # [rad]


@dataclass(frozen=True)
class AxisDisturbance:
    bias: float = 0.0
    terms: tuple[Sinusoid, ...] = ()


@dataclass(frozen=True)
class DisturbanceSpec:
    """One vessel's disturbance, axis by axis."""

    surge: AxisDisturbance = AxisDisturbance()
    sway: AxisDisturbance = AxisDisturbance()
    yaw: AxisDisturbance = AxisDisturbance()

    @staticmethod
    def paper() -> "DisturbanceSpec":
        """The disturbance of the paper's Section 4 (both cases)."""
        return DisturbanceSpec(
            surge=AxisDisturbance(1.0, (Sinusoid(4.0, 0.5),)),
            sway=AxisDisturbance(0.0, (Sinusoid(0.8, 0.01),)),
            yaw=AxisDisturbance(1.0, (Sinusoid(4.0, 0.5),)))

    def with_random_phases(self, rng: np.random.Generator) -> "DisturbanceSpec":
        """Same amplitudes and frequencies, phases drawn uniformly from [0, 2 pi)."""
        def axis(a: AxisDisturbance) -> AxisDisturbance:
            return AxisDisturbance(a.bias, tuple(
                Sinusoid(s.amplitude, s.omega, float(rng.uniform(0.0, 2.0 * np.pi))) for s in a.terms))
        return DisturbanceSpec(axis(self.surge), axis(self.sway), axis(self.yaw))


class FleetDisturbance:
    """d(t) for n vessels at once: `value(t)` has shape (n, 3).

    Sinusoid terms are padded into (n, 3, K) arrays so one evaluation is a few
    numpy operations whatever the fleet size.
    """

    def __init__(self, specs: list[DisturbanceSpec]):
        n = len(specs)
        k = max([1] + [len(getattr(s, a).terms) for s in specs for a in AXES])
        self.bias = np.zeros((n, 3))
        self.amplitude = np.zeros((n, 3, k))
        self.omega = np.zeros((n, 3, k))
        self.phase = np.zeros((n, 3, k))
        for i, spec in enumerate(specs):
            for j, name in enumerate(AXES):
                axis = getattr(spec, name)
                self.bias[i, j] = axis.bias
                for m, term in enumerate(axis.terms):
                    self.amplitude[i, j, m] = term.amplitude
                    self.omega[i, j, m] = term.omega
                    self.phase[i, j, m] = term.phase

    def value(self, t: float) -> np.ndarray:
        """Disturbance at time t [s]; shape (n, 3): [d_u (N), d_v (N), d_r (N m)]."""
        return self.bias + np.sum(self.amplitude * np.sin(self.omega * t + self.phase), axis=-1)
