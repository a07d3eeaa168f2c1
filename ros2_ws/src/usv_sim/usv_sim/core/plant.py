"""The simulated fleet: every vessel's plant, integrated together.

One `FleetPlant` holds the true state of n vessels (shape (n, 6), see model.py),
their true (possibly perturbed) parameters, their disturbances and actuators.
`step(tau)` applies the actuator limits, holds the command over one control
period (zero-order hold) and integrates eq. (1)-(3) with RK4 sub-steps.

Both the headless runner and the ROS simulator node drive this same class.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .actuator import ActuatorLimits, limit_command
from .disturbance import FleetDisturbance
from .model import PSI, STATE_NAMES, VesselParams, dynamics, rk4_step, stack_params


class DivergenceError(RuntimeError):
    """The simulated state left its bounds; names the vessel, the quantity and the step."""

    def __init__(self, vessel: str, quantity: str, value: float, step: int, bound: float):
        self.vessel, self.quantity, self.value, self.step = vessel, quantity, value, step
        super().__init__(f"vessel '{vessel}' diverged at step {step}: {quantity} = {value!r} "
                         f"(bound |{quantity}| <= {bound:g}, or non-finite)")


# Divergence bounds on |state|: far outside anything a converging run visits.
STATE_BOUNDS = np.array([1e6, 1e6, 1e6, 50.0, 50.0, 50.0])


@dataclass
class MeasurementNoise:
    """Zero-mean Gaussian noise on the measured state (standard deviations)."""

    position: float = 0.0   # [m], on x and y
    heading: float = 0.0    # [rad]
    surge: float = 0.0      # [m/s]
    sway: float = 0.0       # [m/s]
    yaw_rate: float = 0.0   # [rad/s]

    def std(self) -> np.ndarray:
        return np.array([self.position, self.position, self.heading, self.surge, self.sway, self.yaw_rate])

    def any(self) -> bool:
        return bool(np.any(self.std() > 0.0))


class FleetPlant:
    """n vessel plants advanced in lock-step by one control period at a time."""

    def __init__(self, names: list[str], x0: np.ndarray, params: list[VesselParams],
                 limits: list[ActuatorLimits], disturbance: FleetDisturbance,
                 dt: float, substeps: int = 1, noise: MeasurementNoise | None = None,
                 noise_seed: int = 0):
        self.names = list(names)
        self.n = len(self.names)
        self.x = np.array(x0, float).reshape(self.n, 6)
        self.params = stack_params(params)
        self.limits = ActuatorLimits(*(np.array([getattr(l, f) for l in limits], float)
                                       for f in ("tau_u_max", "tau_r_max", "dtau_u_max", "dtau_r_max")))
        self.disturbance = disturbance
        self.dt, self.substeps = float(dt), int(substeps)
        self.tau = np.zeros((self.n, 2))     # command applied during the last step
        self.t = 0.0
        self.k = 0                           # step index: t = k * dt
        self.noise = noise or MeasurementNoise()
        self._noise_std = self.noise.std()
        self._rng = np.random.default_rng(noise_seed)

    def true_disturbance(self) -> np.ndarray:
        """d(t_k) for every vessel, shape (n, 3)."""
        return self.disturbance.value(self.t)

    def measure(self) -> np.ndarray:
        """The state the controllers see at t_k: true state plus seeded noise, shape (n, 6)."""
        if not self.noise.any():
            return self.x.copy()
        return self.x + self._rng.standard_normal(self.x.shape) * self._noise_std

    def apply_limits(self, tau_cmd: np.ndarray) -> np.ndarray:
        """What the actuators deliver for a command (n, 2): rate limit, then saturation.

        A non-finite command is rejected: that axis gives zero thrust at once (a safety
        cut-off, not rate-limited).
        """
        bad = ~np.isfinite(tau_cmd)
        tau_cmd = np.where(bad, 0.0, tau_cmd)
        tu, tr = limit_command(tau_cmd[:, 0], tau_cmd[:, 1], self.tau[:, 0], self.tau[:, 1],
                               self.limits, self.dt)
        return np.where(bad, 0.0, np.stack([tu, tr], axis=1))

    def step(self, tau_cmd: np.ndarray) -> np.ndarray:
        """Apply the commands (n, 2) over [t_k, t_k + dt); returns the applied commands."""
        self.tau = self.apply_limits(np.asarray(tau_cmd, float).reshape(self.n, 2))
        h = self.dt / self.substeps
        x, t = self.x, self.t
        for _ in range(self.substeps):
            x = rk4_step(self._f, t, x, h)
            t += h
        self.k += 1
        self.t = self.k * self.dt
        self._check(x)
        self.x = x
        return self.tau

    def _f(self, t, x):
        return dynamics(t, x, self.tau, self.disturbance.value(t), self.params)

    def _check(self, x: np.ndarray) -> None:
        bad = ~np.isfinite(x) | (np.abs(x) > STATE_BOUNDS)
        bad[:, PSI] = ~np.isfinite(x[:, PSI])      # heading is not wrapped; only finiteness counts
        if np.any(bad):
            # name the cause before its symptom: velocities first, then positions and heading
            order = [3, 4, 5, 0, 1, 2]
            i, jj = np.argwhere(bad[:, order])[0]
            j = order[jj]
            raise DivergenceError(self.names[i], STATE_NAMES[j], float(x[i, j]), self.k, STATE_BOUNDS[j])
