"""State estimation before the control law: an extended Kalman filter on the 3-DOF model,
or (`estimator: none` with real sensors) the newest raw samples held.

The EKF's state, per vessel (13):
    [x, y, psi, u, v, r,  d_u, d_v, d_r,  b_x, b_y, b_psi, b_r]
the vessel's state, the disturbance of eq. (2) as random walks (intensity
`estimator_disturbance_rate`), and the sensors' biases as the simulator models them
(usv_sim.core.sensors): GNSS Gauss-Markov (b_x, b_y), the heading's constant b_psi,
the gyro's random walk b_r (on a moving-base RTK, `sensors.gnss.moving_base`, b_x, b_y
model only the baseline's own error: the fixes' common error is the formation's frame).
Its process model is eq. (1)-(3) with the *nominal*
parameters, driven by the wrench the controller commanded (already within the
actuator limits, dssmc.py), stepped by Euler over one control period:
    z(k+1) = z(k) + h f(z(k), tau(k)),  P(k+1) = F P F^T + Q,  F = I + h df/dz,
its accelerations u', v', r' with white noise of `estimator_accel_noise` (the model's error).
Measurements (Joseph-form updates, one sensor at a time):
    gnss      x + b_x, y + b_y           heading  psi + b_psi (innovation wrapped to (-pi, pi])
    gyro      r + b_r                    velocity (u, v) body, or R(psi) (u, v) world
A sample that arrives late is applied at its own stamp: the filter keeps its priors,
samples and commands of the last steps, goes back to the sample's step, updates there
and predicts forward again, every sample of the steps between applied again
(re-filtering: what a filter that had the sample on time would hold now, at the cost of
a few predictions per late sample).  The ring holds at most one sample per sensor and
step (one that comes again replaces it), in the order they came.  A sample whose
innovation exceeds 100 standard deviations is refused as an outlier.

The whole step also runs in C (`estimator_native.c`, `usv_ekf_step`, loaded as the other
kernels are: usv_sim/core/native.py, `USV_NATIVE`), on the same ring arrays, agreeing with
the numpy code below (`_refilter`, the reference) to rounding; a node's one-vessel filter
spends most of its time in numpy's per-call overhead otherwise.

Every array has a leading axis of vessels (one vessel in a node, all the runs' vessels
in a Monte Carlo batch).  The covariance is kept symmetric after every operation; a
covariance that loses positive diagonal or finiteness is reset to its initial value
for that vessel, and counted (`repairs`).  No rclpy here.
"""
from __future__ import annotations

import ctypes
import math
from pathlib import Path

import numpy as np

from usv_sim.core import native
from usv_sim.core.model import PARAM_NAMES, VesselParams
from usv_sim.core.sensors import KINDS, Delivery, SensorSuite, timing

NZ = 13
X, Y, PSI, U, V, R, DU, DV, DR, BX, BY, BPSI, BR = range(NZ)
# model error on u', v', r' [m/s^2, m/s^2, rad/s^2 per sqrt(Hz)]; `estimator_accel_noise` sets it
ACCEL_NOISE = (0.02, 0.02, 0.02)
GATE = 1e4                           # a sample whose innovation^2 is > GATE S (100 sigma) is refused
BOUNDS = np.array([1e6, 1e6, 1e6, 50.0, 50.0, 50.0] + [1e6] * 7)     # |state| beyond: lost, repaired


# the entries of df/dz that depend on the state, in _F's order
_F_VARIABLE = np.array([X * NZ + PSI, X * NZ + U, X * NZ + V, Y * NZ + PSI, Y * NZ + U, Y * NZ + V,
                        U * NZ + U, U * NZ + V, U * NZ + R, V * NZ + U, V * NZ + V, V * NZ + R,
                        R * NZ + U, R * NZ + V, R * NZ + R])


_C_SOURCE = Path(__file__).resolve().parent / "estimator_native.c"
_P, _I, _D = ctypes.c_void_p, ctypes.c_int, ctypes.c_double
_SIGNATURES = {"usv_ekf_predict": (None, [_I, _D, _P, _D, _P, _P, _P, _P, _P, _P, _P, _P]),
               "usv_ekf_step": (_I, [_P, _I, _I, _I])}


class _Filter(ctypes.Structure):
    """estimator_native.c's `filter`: the constants and arrays of one EKF."""
    _fields_ = ([(f, _I) for f in ("n", "L", "velocity_world")] + [(f, _D) for f in ("h", "a_gnss", "gate")]
                + [(f, _P) for f in ("prm", "Q", "F0", "Rd", "bounds", "hist_z", "hist_P", "hist_tau", "count",
                                     "kind", "mask", "value", "z", "P", "F", "z_out", "P_out")])


KIND_CODES = {kd: i for i, kd in enumerate(KINDS)}     # the sensors' codes in the C kernel


def native_lib():
    """The compiled EKF kernel, or None (numpy reference)."""
    return native.load(_C_SOURCE, _SIGNATURES)


def wrap(a):
    return (a + np.pi) % (2.0 * np.pi) - np.pi


class EKF:
    """The EKF of n vessels (rows) with one sensor suite."""

    def __init__(self, model: VesselParams, suite: SensorSuite, dt: float, initial: np.ndarray,
                 initial_std: np.ndarray, disturbance_rate: tuple[float, float, float], max_latency_steps: int,
                 use_native: bool | None = None, gnss_std: float = 0.0,
                 accel_noise: tuple[float, float, float] = ACCEL_NOISE):
        n = len(initial)
        self._lib = native_lib() if use_native is not False else None
        if use_native and self._lib is None:
            raise native.NativeBuildError("EKF(use_native=True): the compiled kernel is switched off (USV_NATIVE)")
        self._prm = np.array([float(getattr(model, f)) for f in PARAM_NAMES])
        self.p, self.s, self.dt, self.n = model, suite, float(dt), n
        self.z = np.zeros((n, NZ))
        self.z[:, :6] = initial
        gn, hd, gy = suite.gnss, suite.heading, suite.gyro
        # On a moving-base RTK (sensors.py) every vessel's fix carries the leader's error: the
        # formation's common frame.  Each EKF then models only the baseline's own error, so all
        # follow the common error alike; separating it, as its own bias, each would split it
        # differently (it is not observable), and the formation would see the differences.
        b_gnss = gn.relative_noise_std if gn.moving_base else gn.bias_std
        std0 = np.concatenate([np.broadcast_to(initial_std, (6,)), [5.0, 5.0, 5.0],
                               [b_gnss, b_gnss, hd.bias_std, gy.bias_std]])
        self.P0 = np.diag(np.maximum(std0, 1e-6) ** 2)
        self.P = np.broadcast_to(self.P0, (n, NZ, NZ)).copy()
        self.a_gnss = math.exp(-dt / gn.bias_time_constant)
        q = np.zeros(NZ)
        q[[U, V, R]] = np.square(accel_noise) * dt
        q[[DU, DV, DR]] = np.square(disturbance_rate) * dt
        q[[BX, BY]] = b_gnss ** 2 * (1.0 - self.a_gnss ** 2)
        q[BR] = gy.bias_walk ** 2 * dt
        q[[X, Y, PSI]] = 1e-10                  # Euler's error on the kinematics
        self.Q = np.diag(q)
        F0 = np.eye(NZ)
        F0[PSI, R] = dt
        F0[U, DU], F0[V, DV], F0[R, DR] = dt / model.m11, dt / model.m22, dt / model.m33
        F0[BX, BX] = F0[BY, BY] = self.a_gnss
        self._F0 = F0
        self.I = np.eye(NZ)
        self._H = {"gnss": _rows(2, [(0, X), (0, BX), (1, Y), (1, BY)]), "heading": _rows(1, [(0, PSI), (0, BPSI)]),
                   "gyro": _rows(1, [(0, R), (0, BR)]), "velocity": _rows(2, [(0, U), (1, V)])}
        # a fix's noise as assumed (`estimator_gnss_std`, default the sensor's): larger smooths
        self.R = {"gnss": np.eye(2) * (gnss_std or gn.noise_std) ** 2, "heading": np.eye(1) * hd.noise_std ** 2,
                  "gyro": np.eye(1) * gy.noise_std ** 2, "velocity": np.eye(2) * suite.velocity.noise_std ** 2}
        # the ring of the last L steps (slot i % L): priors, commands, and each step's samples
        # (at most one per sensor, in the order they came: count, kinds by KIND_CODES, masks, values)
        self.L = L = max_latency_steps + 2
        self.hist_z = np.zeros((L, n, NZ))
        self.hist_P = np.zeros((L, n, NZ, NZ))
        self.hist_tau = np.zeros((L, n, 2))
        self.m_count = np.zeros(L, np.int32)
        self.m_kind = np.zeros((L, len(KINDS)), np.int32)
        self.m_mask = np.zeros((L, len(KINDS), n), np.uint8)
        self.m_value = np.zeros((L, len(KINDS), n, 2))
        self.k = self.k0 = -1
        self.repairs = np.zeros(n, int)
        if self._lib is not None:
            self._buffers()

    # --- the model --------------------------------------------------------------------
    def _f(self, z: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """z(k+1) by Euler: eq. (1)-(3), nominal model, the estimated disturbance."""
        p, h = self.p, self.dt
        tau = np.where(np.isfinite(tau), tau, 0.0)      # a non-finite command: zero thrust, as the actuators make it
        psi, u, v, r = z[:, PSI], z[:, U], z[:, V], z[:, R]
        c, s = np.cos(psi), np.sin(psi)
        d1, d2, d3 = p.damping(u, v, r)
        out = z.copy()
        out[:, X] += h * (u * c - v * s)
        out[:, Y] += h * (u * s + v * c)
        out[:, PSI] += h * r
        # eq. (3), rows 4-6
        out[:, U] += h * (p.m22 * v * r - d1 * u + tau[:, 0] + z[:, DU]) / p.m11
        out[:, V] += h * (-p.m11 * u * r - d2 * v + z[:, DV]) / p.m22
        out[:, R] += h * ((p.m11 - p.m22) * u * v - d3 * r + tau[:, 1] + z[:, DR]) / p.m33
        out[:, BX:BY + 1] *= self.a_gnss
        return out

    def _F(self, z: np.ndarray) -> np.ndarray:
        """F = I + h df/dz at z (n, NZ, NZ): the constant part once, the rest by index."""
        p, h = self.p, self.dt
        psi, u, v, r = z[:, PSI], z[:, U], z[:, V], z[:, R]
        c, s = np.cos(psi), np.sin(psi)
        m12 = p.m11 - p.m22
        vals = np.stack([-u * s - v * c, c, -s, u * c - v * s, s, c,
                         -(p.d11 + 2.0 * p.d11_abs * np.abs(u)) / p.m11, p.m22 * r / p.m11, p.m22 * v / p.m11,
                         -p.m11 * r / p.m22, -(p.d22 + 2.0 * p.d22_abs * np.abs(v)) / p.m22, -p.m11 * u / p.m22,
                         m12 * v / p.m33, m12 * u / p.m33, -(p.d33 + 2.0 * p.d33_abs * np.abs(r)) / p.m33], axis=1)
        F = np.repeat(self._F0[None], len(z), axis=0)
        F.reshape(len(z), NZ * NZ)[:, _F_VARIABLE] += h * vals
        return F

    @property
    def backend(self) -> str:
        return native.backend_name(self._lib)

    def _predict(self, z, P, tau):
        if self._lib is not None:
            return self._predict_native(z, P, tau)
        F = self._F(z)
        P = F @ P @ np.swapaxes(F, 1, 2) + self.Q
        return self._f(z, tau), 0.5 * (P + np.swapaxes(P, 1, 2))

    def _buffers(self) -> None:
        """The C calls' arrays, allocated once, and their addresses."""
        n = self.n
        shapes = dict(z=(n, NZ), P=(n, NZ, NZ), tau=(n, 2), F=(n, NZ, NZ), z_out=(n, NZ), P_out=(n, NZ, NZ))
        self._c = {k: np.zeros(sh) for k, sh in shapes.items()}
        Rd = np.zeros((len(KINDS), 2))
        for kd, r in self.R.items():
            Rd[KIND_CODES[kd], :len(r)] = np.diagonal(r)
        self._c.update(prm=self._prm, Q=self.Q, F0=self._F0, Rd=Rd, bounds=BOUNDS, hist_z=self.hist_z,
                       hist_P=self.hist_P, hist_tau=self.hist_tau, count=self.m_count, kind=self.m_kind,
                       mask=self.m_mask, value=self.m_value)
        self._at = {k: a.ctypes.data for k, a in self._c.items()}
        self._filter = _Filter(n=n, L=self.L, velocity_world=int(self.s.velocity.frame == "world"), h=self.dt,
                               a_gnss=self.a_gnss, gate=GATE,
                               **{f: self._at[f] for f, _ in _Filter._fields_[6:]})
        self._filter_at = ctypes.addressof(self._filter)

    def _predict_native(self, z, P, tau):
        c, at = self._c, self._at
        c["z"][:], c["P"][:], c["tau"][:] = z, P, tau
        self._lib.usv_ekf_predict(self.n, self.dt, at["prm"], self.a_gnss, at["Q"], at["F0"], at["tau"], at["z"],
                                  at["P"], at["F"], at["z_out"], at["P_out"])
        return c["z_out"].copy(), c["P_out"].copy()

    # --- measurements ---------------------------------------------------------------------
    def _h(self, kind: str, z: np.ndarray):
        """(predicted measurement (n, m), H (m, NZ) or (n, m, NZ))."""
        if kind == "gnss":
            return z[:, [X, Y]] + z[:, [BX, BY]], self._H[kind]
        if kind == "heading":
            return (z[:, PSI] + z[:, BPSI])[:, None], self._H[kind]
        if kind == "gyro":
            return (z[:, R] + z[:, BR])[:, None], self._H[kind]
        if self.s.velocity.frame == "body":
            return z[:, [U, V]], self._H[kind]
        psi, u, v = z[:, PSI], z[:, U], z[:, V]
        c, s = np.cos(psi), np.sin(psi)
        H = np.zeros((len(z), 2, NZ))
        H[:, 0, PSI], H[:, 0, U], H[:, 0, V] = -u * s - v * c, c, -s
        H[:, 1, PSI], H[:, 1, U], H[:, 1, V] = u * c - v * s, s, c
        return np.column_stack([u * c - v * s, u * s + v * c]), H

    def _update(self, kind: str, z, P, mask, value):
        value = np.asarray(value, float)
        mask = mask & np.isfinite(value).all(axis=1)           # a non-finite sample is ignored
        if not mask.any():
            return z, P
        pred, H = self._h(kind, z)
        nu = value - pred
        if kind == "heading":
            nu = wrap(nu)
        Rm = self.R[kind]
        Ht = np.swapaxes(H, -1, -2)
        PHt = P @ Ht
        S = H @ PHt + Rm
        # the gate, per component (|nu| <= 100 sigma)
        mask = mask & np.all(np.abs(nu) <= math.sqrt(GATE) * np.sqrt(np.diagonal(S, axis1=1, axis2=2)), axis=1)
        K = PHt @ _inverse(S)
        z_new = z + (K @ nu[:, :, None])[:, :, 0]
        IKH = self.I - K @ H
        P_new = IKH @ P @ np.swapaxes(IKH, 1, 2) + K @ Rm @ np.swapaxes(K, 1, 2)
        P_new = 0.5 * (P_new + np.swapaxes(P_new, 1, 2))
        m = mask[:, None]
        return np.where(m, z_new, z), np.where(m[:, :, None], P_new, P)

    # --- one step -----------------------------------------------------------------------
    def step(self, k: int, delivery: Delivery | None) -> np.ndarray:
        """The estimate at step k (n, 6) after the samples delivered with step k.  Call
        `commanded(tau)` with the step's command before the next step."""
        k_from = self.k
        if k_from < 0:
            self.k0 = k_from = k
            self.hist_z[k % self.L], self.hist_P[k % self.L] = self.z, self.P
        for i in range(k_from + 1, k + 1):    # (more than one if steps were skipped: zero thrust in them)
            self.m_count[i % self.L] = 0
            self.hist_tau[i % self.L] = 0.0
        # the samples within the window (older ones, or from before the filter started, are dropped)
        i0 = k
        for kind, (j, mask, value) in (delivery.samples.items() if delivery is not None else ()):
            if max(k - self.L, self.k0 - 1) < j <= k:
                self._store(j, kind, mask, value)
                i0 = min(i0, j)
        # from the oldest new sample's step: that step's prior, every sample of each step
        # (those applied before and the new ones), predictions in between
        if self._lib is not None:
            lost = self._step_native(k_from, i0, k)
            z, P = self._c["z_out"].copy(), self._c["P_out"].copy()
        else:
            z, P = self._refilter(k_from, i0, k)
            lost = True
        self.k = k
        self.z, self.P = self._repair(z, P, self.z) if lost else (z, P)
        return self.z[:, :6].copy()

    def _store(self, j: int, kind: str, mask, value) -> None:
        """A sample measured at step j into j's slot (a second one of the same sensor replaces it;
        a non-finite one is ignored by the update)."""
        slot, code = j % self.L, KIND_CODES[kind]
        count, kinds = int(self.m_count[slot]), self.m_kind[slot]
        e = next((e for e in range(count) if kinds[e] == code), count)
        if e == count:
            self.m_count[slot] = count + 1
            kinds[e] = code
        self.m_mask[slot, e] = mask
        self.m_value[slot, e, :, :np.shape(value)[1]] = value

    def _refilter(self, k_from: int, i0: int, k: int):
        """numpy's step (the reference of usv_ekf_step): the priors of k_from + 1 .. i0 (no samples
        there), then from i0 to k each step's samples and a prediction to the next."""
        L = self.L
        z, P = self.z, self.P
        for i in range(k_from + 1, i0 + 1):
            z, P = self._predict(z, P, self.hist_tau[(i - 1) % L])
            self.hist_z[i % L], self.hist_P[i % L] = z, P
        z, P = self.hist_z[i0 % L], self.hist_P[i0 % L]
        for i in range(i0, k + 1):
            if i > i0:
                z, P = self._predict(z, P, self.hist_tau[(i - 1) % L])
                self.hist_z[i % L], self.hist_P[i % L] = z, P
            slot = i % L
            for e in range(self.m_count[slot]):
                kind = KINDS[self.m_kind[slot, e]]
                m = len(self.R[kind])                   # the sample's components
                z, P = self._update(kind, z, P, self.m_mask[slot, e].astype(bool), self.m_value[slot, e, :, :m])
        return z.copy(), P.copy()

    def _step_native(self, k_from: int, i0: int, k: int) -> bool:
        """usv_ekf_step; whether a vessel is lost (to be repaired)."""
        self._c["z"][:], self._c["P"][:] = self.z, self.P
        return self._lib.usv_ekf_step(self._filter_at, k_from, i0, k) > 0

    def commanded(self, tau: np.ndarray) -> None:
        """Step k's command (n, 2): what drives the prediction to k + 1 (a non-finite one is
        zero thrust there, as the actuators make it)."""
        self.hist_tau[self.k % self.L] = tau

    def _repair(self, z, P, z_before):
        """A vessel whose covariance lost finiteness or a positive diagonal: back to its
        initial covariance, its state the last finite one (counted in `repairs`)."""
        finite = np.isfinite(P.sum(axis=(1, 2))) & np.all(np.abs(z) <= BOUNDS, axis=1)   # (NaN fails <=)
        if finite.all() and np.diagonal(P, axis1=1, axis2=2).min() > 0.0:
            return z, P
        bad = ~finite | (np.diagonal(P, axis1=1, axis2=2).min(axis=1) <= 0.0)
        if bad.any():
            self.repairs += bad
            P = np.where(bad[:, None, None], self.P0, P)
            lost = bad[:, None] & ~(np.abs(z) <= BOUNDS)
            z = np.where(lost, np.where(np.abs(z_before) <= BOUNDS, z_before, 0.0), z)
        return z, P

    def covariance(self) -> np.ndarray:
        """(n, 6, 6): the vessel state's covariance."""
        return self.P[:, :6, :6]


def _rows(m: int, ones) -> np.ndarray:
    H = np.zeros((m, NZ))
    for i, j in ones:
        H[i, j] = 1.0
    return H


def _inverse(S: np.ndarray) -> np.ndarray:
    """S^-1 of (n, m, m) innovation covariances, m = 1 or 2, in closed form."""
    if S.shape[-1] == 1:
        return 1.0 / S
    a, b, c, d = S[:, 0, 0], S[:, 0, 1], S[:, 1, 0], S[:, 1, 1]
    det = a * d - b * c
    return np.stack([np.stack([d, -b], -1), np.stack([-c, a], -1)], -2) / det[:, None, None]


class SampleHold:
    """`estimator: none` with real sensors: the newest sample of each sensor, as it is
    (world velocity turned into the body frame with the newest heading)."""

    def __init__(self, suite: SensorSuite, initial: np.ndarray):
        self.s = suite
        self.x = np.array(initial, float)          # (n, 6)
        self.world_velocity = np.zeros((len(initial), 2))
        self.world_velocity[:] = _to_world(self.x)
        self.repairs = np.zeros(len(initial), int)
        self.k = -1

    def covariance(self) -> np.ndarray:
        """The raw samples' error covariance is not tracked: zeros (n, 6, 6)."""
        return np.zeros((len(self.x), 6, 6))

    def step(self, k: int, delivery: Delivery | None) -> np.ndarray:
        self.k = k
        for kind, (_, mask, value) in (delivery.samples.items() if delivery is not None else ()):
            m = mask[:, None]
            if kind == "gnss":
                self.x[:, 0:2] = np.where(m, value, self.x[:, 0:2])
            elif kind == "heading":
                self.x[:, 2:3] = np.where(m, value, self.x[:, 2:3])
            elif kind == "gyro":
                self.x[:, 5:6] = np.where(m, value, self.x[:, 5:6])
            elif self.s.velocity.frame == "body":
                self.x[:, 3:5] = np.where(m, value, self.x[:, 3:5])
            else:
                self.world_velocity = np.where(m, value, self.world_velocity)
        if self.s.velocity.frame == "world":
            c, s = np.cos(self.x[:, 2]), np.sin(self.x[:, 2])
            vx, vy = self.world_velocity[:, 0], self.world_velocity[:, 1]
            self.x[:, 3], self.x[:, 4] = vx * c + vy * s, -vx * s + vy * c
        return self.x.copy()

    def commanded(self, tau) -> None:
        pass


def _to_world(x):
    c, s = np.cos(x[:, 2]), np.sin(x[:, 2])
    return np.column_stack([x[:, 3] * c - x[:, 4] * s, x[:, 3] * s + x[:, 4] * c])


def make_estimator(scenario, vessel, runs: int = 1):
    """The estimator the scenario asks for, for one vessel (`runs` copies of it side by side,
    a batch), starting from the vessel's nominal initial state: an EKF, a SampleHold
    (`estimator: none` with sensors), or None (sensors: ideal, the state as measured)."""
    if scenario.sensors.ideal:
        return None
    initial = np.tile(np.asarray(vessel.initial, float), (runs, 1))
    if scenario.controller["estimator"] == "none":
        return SampleHold(scenario.sensors, initial)
    spread = scenario.initial_spread
    std = np.array([max(spread["position"], 0.1), max(spread["position"], 0.1), max(spread["heading"], 0.05),
                    0.1, 0.1, 0.05])
    lat = max(t[1] for t in timing(scenario.sensors, scenario.control_period).values())
    return EKF(scenario.model, scenario.sensors, scenario.control_period, initial, std,
               tuple(scenario.controller["estimator_disturbance_rate"]), lat,
               gnss_std=scenario.controller["estimator_gnss_std"],
               accel_noise=tuple(scenario.controller["estimator_accel_noise"]))
