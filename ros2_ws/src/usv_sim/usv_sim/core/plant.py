"""The simulated fleet: every vessel's plant, integrated together.

One `FleetPlant` holds the true state of n vessels (shape (n, 6), see model.py),
their true (possibly perturbed) parameters, their disturbances and actuators.
`step(tau)` applies the actuator limits, holds the command over one control
period (zero-order hold) and integrates eq. (1)-(3) with RK4 sub-steps.

Both the headless runner and the ROS simulator node drive this same class.
The step runs in C when the compiled kernel is available (`plant_native.c`, see
native.py): the same operations in the same order, so the same numbers bit for bit;
the numpy code below is the reference, and what runs with USV_NATIVE=0.
"""
from __future__ import annotations

import ctypes
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import native

from .actuator import ActuatorLimits, limit_command
from .disturbance import FleetDisturbance
from .model import PSI, STATE_NAMES, VesselParams, dynamics, rk4_step, stack_params
from .waves import Sea, Waves
from .wind import Gusts, Wind
from .wind import loads as wind_loads


class DivergenceError(RuntimeError):
    """The simulated state left its bounds; names the vessel, the quantity and the step."""

    def __init__(self, vessel: str, quantity: str, value: float, step: int, bound: float):
        self.vessel, self.quantity, self.value, self.step = vessel, quantity, value, step
        super().__init__(f"vessel '{vessel}' diverged at step {step}: {quantity} = {value!r} "
                         f"(bound |{quantity}| <= {bound:g}, or non-finite)")


NOISE_BLOCK = 500              # steps of measurement noise drawn at a time

# Divergence bounds on |state|: far outside anything a converging run visits.
STATE_BOUNDS = np.array([1e6, 1e6, 1e6, 50.0, 50.0, 50.0])

_C_SOURCE = Path(__file__).resolve().parent / "plant_native.c"


_P, _I, _D = ctypes.c_void_p, ctypes.c_int, ctypes.c_double
_SIGNATURES = {"usv_plant_step": (_I, [_I, _I, _I, _D, _D] + [_P] * 10),
               "usv_apply_limits": (None, [_I, _D, _P, _P, _P, _P]),
               "usv_disturbance": (None, [_I, _I, _D, _P, _P, _P, _P, _P])}
# numpy sums 8 terms or more pairwise, the C in order: such disturbances stay in Python
_MAX_C_SINUSOIDS = 7


def _native_lib():
    """The compiled plant kernel, or None (Python reference)."""
    return native.load(_C_SOURCE, _SIGNATURES)


class _CInput:
    """A FleetPlant attribute the C step reads a copy of: setting it refreshes the copy."""

    def __set_name__(self, owner, name):
        self.slot = "_" + name

    def __get__(self, plant, owner=None):
        return self if plant is None else getattr(plant, self.slot)

    def __set__(self, plant, value):
        setattr(plant, self.slot, value)
        plant._refresh_native()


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

    params = _CInput()          # true parameters, VesselParams with fields of shape (n,)
    limits = _CInput()          # actuator limits, ActuatorLimits with fields of shape (n,)
    disturbance = _CInput()     # FleetDisturbance

    def __init__(self, names: list[str], x0: np.ndarray, params: list[VesselParams],
                 limits: list[ActuatorLimits], disturbance: FleetDisturbance,
                 dt: float, substeps: int = 1, noise: MeasurementNoise | None = None,
                 noise_seed: int | list[int] = 0, use_native: bool | None = None,
                 current: tuple[float, float] = (0.0, 0.0), wind: Wind | None = None,
                 wind_seed: int | list[int] = 0, waves: Waves | None = None, wave_seed: int | list[int] = 0):
        """`noise_seed`: one seed, or one per group of vessels (a batch of runs: the vessels
        of run r are rows r V .. r V + V - 1, and their noise comes from seed r, exactly as
        a run of their own draws it).  `current`: the ocean current's velocity in the world
        frame [m/s]; the damping acts on the velocity relative to it (model.dynamics).  `wind`:
        the wind (wind.py), its gusts seeded by `wind_seed` (one per group, as the noise); `waves`:
        the sea state (waves.py), its phases seeded by `wave_seed` (one per group)."""
        self._lib = None                     # the C kernel, once the inputs are in
        self.current = None if not any(current) else np.broadcast_to(np.asarray(current, float), (len(names), 2))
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
        self._noisy = self.noise.any()
        self._noise_rngs = [np.random.default_rng(s) for s in self._groups(noise_seed, "noise")]
        self._noise_block, self._noise_k = None, NOISE_BLOCK
        self.wind = wind if wind is not None and wind.any() else None
        wind_seeds = self._groups(wind_seed, "wind")
        self._gusts = Gusts(self.wind, self.dt, wind_seeds) if self.wind is not None else None
        self._gust_rows = np.repeat(np.arange(len(wind_seeds)), self.n // len(wind_seeds))
        self.waves = waves if waves is not None and waves.any() else None
        wave_seeds = self._groups(wave_seed, "wave")
        self._sea = Sea(self.waves, wave_seeds) if self.waves is not None else None
        self._sea_rows = np.repeat(np.arange(len(wave_seeds)), self.n // len(wave_seeds))
        lib = _native_lib() if use_native is not False else None
        if use_native and lib is None:
            raise native.NativeBuildError("FleetPlant(use_native=True): the compiled kernel is switched off (USV_NATIVE)")
        self._lib = lib
        self._refresh_native()

    def _groups(self, seed, what: str) -> list[int]:
        """One seed, or one per group of vessels (a batch: one per run), as a list."""
        seeds = [seed] if np.isscalar(seed) else list(seed)
        if self.n % len(seeds):
            raise ValueError(f"FleetPlant: {self.n} vessels do not split into {len(seeds)} {what} groups")
        return seeds

    @property
    def backend(self) -> str:
        """'c' or 'python': what steps this plant."""
        return native.backend_name(self._lib)

    def _refresh_native(self) -> None:
        """Rebuild the C step's copies of the inputs (at start, and when one is replaced)."""
        if self._lib is None:
            return
        if (self.disturbance.amplitude.shape[-1] > _MAX_C_SINUSOIDS or self.current is not None
                or self.wind is not None or self.waves is not None):
            self._lib = None         # the C step has no current, wind or waves: the Python reference runs
        else:
            self._setup_native()

    def _setup_native(self) -> None:
        """Contiguous buffers for the C step, and their addresses."""
        p, dist, lim, n = self.params, self.disturbance, self.limits, self.n
        names = ("m11", "m22", "m33", "d11", "d11_abs", "d22", "d22_abs", "d33", "d33_abs")
        params = np.stack([np.broadcast_to(np.asarray(getattr(p, f), float), (n,)) for f in names], axis=1)
        limits = np.stack([lim.tau_u_max, lim.tau_r_max, lim.dtau_u_max, lim.dtau_r_max], axis=1)
        arrays = dict(params=params, limits=limits, bias=dist.bias, amp=dist.amplitude, omega=dist.omega,
                      phase=dist.phase, bounds=STATE_BOUNDS,
                      # written per call: state in and out, command, previous and applied
                      # command, disturbance, the C's scratch
                      x_in=np.zeros((n, 6)), x_out=np.zeros((n, 6)), cmd=np.zeros((n, 2)),
                      prev=np.zeros((n, 2)), applied=np.zeros((n, 2)), d=np.zeros((n, 3)), work=np.zeros(33 * n))
        self._c = {k: np.ascontiguousarray(a, float) for k, a in arrays.items()}
        self._c_at = {k: a.ctypes.data for k, a in self._c.items()}     # addresses for ctypes
        self._c_K = self._c["amp"].shape[-1]

    def true_disturbance(self) -> np.ndarray:
        """d(t_k) for every vessel, shape (n, 3): the disturbance, and the wind and wave loads at x(t_k)."""
        if self._lib is None:
            return self._d(self.t, self.x)
        a = self._c_at
        self._lib.usv_disturbance(self.n, self._c_K, self.t, a["bias"], a["amp"], a["omega"], a["phase"], a["d"])
        return self._c["d"].copy()

    def measure(self) -> np.ndarray:
        """The state the controllers see at t_k: true state plus seeded noise, shape (n, 6).

        Each call draws the next step's noise: call it once per step."""
        if not self._noisy:
            return self.x.copy()
        if self._noise_k == NOISE_BLOCK:
            # NOISE_BLOCK steps at a time: the same numbers as one draw per step, fewer calls
            g = self.n // len(self._noise_rngs)
            self._noise_block = np.concatenate([r.standard_normal((NOISE_BLOCK, g, 6)) for r in self._noise_rngs],
                                               axis=1)
            self._noise_k = 0
        z = self._noise_block[self._noise_k]
        self._noise_k += 1
        return self.x + z * self._noise_std

    def apply_limits(self, tau_cmd: np.ndarray) -> np.ndarray:
        """What the actuators deliver for a command (n, 2): rate limit, then saturation.

        A non-finite command is rejected: that axis gives zero thrust at once (a safety
        cut-off, not rate-limited).
        """
        if self._lib is not None:
            a = self._c_at
            self._c["cmd"][:] = tau_cmd
            self._c["prev"][:] = self.tau
            self._lib.usv_apply_limits(self.n, self.dt, a["cmd"], a["prev"], a["limits"], a["applied"])
            return self._c["applied"].copy()
        bad = ~np.isfinite(tau_cmd)
        tau_cmd = np.where(bad, 0.0, tau_cmd)
        tu, tr = limit_command(tau_cmd[:, 0], tau_cmd[:, 1], self.tau[:, 0], self.tau[:, 1],
                               self.limits, self.dt)
        return np.where(bad, 0.0, np.stack([tu, tr], axis=1))

    def step(self, tau_cmd: np.ndarray) -> np.ndarray:
        """Apply the commands (n, 2) over [t_k, t_k + dt); returns the applied commands."""
        self.tau = self.apply_limits(np.asarray(tau_cmd, float).reshape(self.n, 2))
        if self._lib is not None:
            return self._step_native()
        h = self.dt / self.substeps
        x, t = self.x, self.t
        for _ in range(self.substeps):
            x = rk4_step(self._f, t, x, h)
            t += h
        self.k += 1
        self.t = self.k * self.dt
        self._check(x)
        self.x = x
        if self._gusts is not None:
            self._gusts.advance()          # the next period's gust
        return self.tau

    def _step_native(self) -> np.ndarray:
        a = self._c_at
        self._c["x_in"][:] = self.x              # "applied" holds self.tau, from apply_limits
        bad = self._lib.usv_plant_step(self.n, self._c_K, self.substeps, self.t, self.dt, a["x_in"], a["applied"],
                                       a["params"], a["bias"], a["amp"], a["omega"], a["phase"], a["bounds"],
                                       a["work"], a["x_out"])
        x = self._c["x_out"].copy()
        self.k += 1
        self.t = self.k * self.dt
        if bad >= 0:
            i, j = divmod(bad, 6)
            raise DivergenceError(self.names[i], STATE_NAMES[j], float(x[i, j]), self.k, STATE_BOUNDS[j])
        self.x = x
        return self.tau

    def _d(self, t, x):
        d = self.disturbance.value(t)
        if self.wind is not None:
            d = d + wind_loads(x, self._gusts.speed()[self._gust_rows], self.wind)
        if self._sea is not None:
            d = d + self._sea.loads(t, x, self._sea_rows)
        return d

    def _f(self, t, x):
        return dynamics(t, x, self.tau, self._d(t, x), self.params, self.current)

    def _check(self, x: np.ndarray) -> None:
        bad = ~np.isfinite(x) | (np.abs(x) > STATE_BOUNDS)
        bad[:, PSI] = ~np.isfinite(x[:, PSI])      # heading is not wrapped; only finiteness counts
        if np.any(bad):
            # name the cause before its symptom: velocities first, then positions and heading
            order = [3, 4, 5, 0, 1, 2]
            i, jj = np.argwhere(bad[:, order])[0]
            j = order[jj]
            raise DivergenceError(self.names[i], STATE_NAMES[j], float(x[i, j]), self.k, STATE_BOUNDS[j])
