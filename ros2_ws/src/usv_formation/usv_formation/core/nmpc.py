"""Nonlinear MPC baseline on the 3-DOF model, built on CasADi with IPOPT.

Every `period` seconds (a whole number of control periods) it solves, by multiple
shooting over `horizon` steps of `period`,

    min  sum_k  q_pos |p_k - p_d(t_k)|^2 + q_vel |R(psi_k) [u_k, v_k] - p_d'(t_k)|^2 + q_r r_k^2
              + r_rate |(tau_k - tau_k-1) / tau_max|^2 + r_effort |tau_k / tau_max|^2
    s.t. x_k+1 = RK4 step of eq. (3) with the nominal model and d_hat held   (the plant)
         |tau_k| <= tau_max,  |tau_k - tau_k-1| <= dtau_max period          (the limits)
         x_0 = the measured state, tau_-1 = the last command

(the yaw-rate weight q_r keeps a vessel from pirouetting on its point: without it, a plan
may hold the position by spinning, and a leader that spins whirls its followers' slots,
eq. 6), with the desired point extrapolated from its derivatives, p_d(t_k) = p_d + p_d' t_k +
p_d'' t_k^2 / 2 (the follower's slot, eq. 6, or the leader's path point), and d_hat
the DSSMC's observer (eq. 9), held over the horizon (offset-free MPC).  The first
command of the plan is held until the next solve; the control-rate limiter (laws.py)
ramps to it.  Each solve starts from the last plan, shifted.

Why CasADi and IPOPT: CasADi builds the exact derivatives of the shooting problem
(what an NMPC needs and what finite differences get wrong), and its wheel carries
IPOPT, so `pip install` is all the set-up; acados is faster but builds C code and has
no wheel.  A solve that fails (IPOPT does not report success) keeps the last feasible
command for at most `hold_s`, then commands zero thrust until a solve succeeds; every
failure and each held or zeroed step is counted (`stats`, in metrics.json).

Real time: after its first CHECK_SOLVES solves the law compares their median wall time
with `period` and, if it is longer, stops the run with one line naming
`controller.nmpc.horizon`: an MPC that cannot hold its own period would fall behind on
a vessel.  This check reads the clock; what the law computes never does.
"""
from __future__ import annotations

import time

import numpy as np

from usv_sim.core.strict_yaml import ScenarioError

from .laws import BaselineLaw

CHECK_SOLVES = 10     # solves timed before the real-time check
_SOLVERS: dict = {}   # one built solver per (model, limits, gains) and period: runs share it


def _build(p, lim, g, h: float):
    """The shooting problem as a CasADi nlpsol, with its bounds (built once per setup)."""
    import casadi as ca

    N = int(g.horizon)
    xs, us, ds = ca.SX.sym("x", 6), ca.SX.sym("u", 2), ca.SX.sym("d", 3)

    def f(x, u, d):
        psi, su, sv, r = x[2], x[3], x[4], x[5]
        d1 = p.d11 + p.d11_abs * ca.fabs(su)
        d2 = p.d22 + p.d22_abs * ca.fabs(sv)
        d3 = p.d33 + p.d33_abs * ca.fabs(r)
        return ca.vertcat(su * ca.cos(psi) - sv * ca.sin(psi),        # eq. (1)
                          su * ca.sin(psi) + sv * ca.cos(psi),
                          r,
                          (p.m22 * sv * r - d1 * su + u[0] + d[0]) / p.m11,    # eq. (3), rows 4-6
                          (-p.m11 * su * r - d2 * sv + d[1]) / p.m22,
                          ((p.m11 - p.m22) * su * sv - d3 * r + u[1] + d[2]) / p.m33)

    k1 = f(xs, us, ds)
    k2 = f(xs + h / 2 * k1, us, ds)
    k3 = f(xs + h / 2 * k2, us, ds)
    k4 = f(xs + h * k3, us, ds)
    F = ca.Function("F", [xs, us, ds], [xs + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)])

    X, U = ca.SX.sym("X", 6, N + 1), ca.SX.sym("U", 2, N)
    P = ca.SX.sym("P", 6 + 3 + 6 + 2)          # x0, d_hat, ref (x, y, x', y', x'', y''), tau_-1
    x0, d, ref, prev = P[0:6], P[6:9], P[9:15], P[15:17]
    scale = ca.DM([lim.tau_u_max, lim.tau_r_max])
    cost, g_eq, g_rate = 0, [X[:, 0] - x0], []
    for k in range(N):
        g_eq.append(X[:, k + 1] - F(X[:, k], U[:, k], d))
        du = U[:, k] - (prev if k == 0 else U[:, k - 1])
        g_rate.append(du)
        t = (k + 1) * h
        px = ref[0] + ref[2] * t + 0.5 * ref[4] * t * t
        py = ref[1] + ref[3] * t + 0.5 * ref[5] * t * t
        vx, vy = ref[2] + ref[4] * t, ref[3] + ref[5] * t
        xk = X[:, k + 1]
        wx = xk[3] * ca.cos(xk[2]) - xk[4] * ca.sin(xk[2])
        wy = xk[3] * ca.sin(xk[2]) + xk[4] * ca.cos(xk[2])
        cost += g.q_pos * ((xk[0] - px) ** 2 + (xk[1] - py) ** 2) + g.q_vel * ((wx - vx) ** 2 + (wy - vy) ** 2) \
            + g.q_r * xk[5] ** 2
        cost += g.r_rate * ca.sumsqr(du / scale) + g.r_effort * ca.sumsqr(U[:, k] / scale)
    w = ca.vertcat(ca.reshape(X, -1, 1), ca.reshape(U, -1, 1))
    nlp = {"x": w, "p": P, "f": cost, "g": ca.vertcat(*g_eq, *g_rate)}
    opts = {"ipopt.print_level": 0, "ipopt.sb": "yes", "print_time": 0, "ipopt.max_iter": int(g.max_iter)}
    solver = ca.nlpsol("nmpc", "ipopt", nlp, opts)
    n_x = 6 * (N + 1)
    lbw = np.concatenate([np.full(n_x, -np.inf), np.tile([-lim.tau_u_max, -lim.tau_r_max], N)])
    rate = np.array([lim.dtau_u_max, lim.dtau_r_max]) * h
    lbg = np.concatenate([np.zeros(6 * (N + 1)), np.tile(-rate, N)])
    return solver, lbw, -lbw, lbg, np.concatenate([np.zeros(6 * (N + 1)), np.tile(rate, N)]), N


class Nmpc(BaselineLaw):
    """Nonlinear MPC with the NDO's estimate; one vessel (a batch runs one per run, PerRun)."""

    def __init__(self, gains, limits, model, observer_bandwidth, dt, xp=None, source: str = "scenario"):
        super().__init__(gains, limits, model, observer_bandwidth, dt)
        self.source = source
        self.every = round(gains.period / dt)
        if self.every < 1 or abs(self.every * dt - gains.period) > 1e-9:
            raise ScenarioError(f"{source}: controller.nmpc.period: must be a whole number of control periods "
                                f"({dt:g} s), got {gains.period:g}")
        key = (model, limits, gains, dt)
        if key not in _SOLVERS:
            _SOLVERS[key] = _build(model, limits, gains, gains.period)
        self.solver, self.lbw, self.ubw, self.lbg, self.ubg, self.N = _SOLVERS[key]
        self.hold_steps = round(gains.hold_s / dt)     # the oldest command held after a failed solve [steps]
        self.failures = self.held_steps = self.zero_steps = 0
        self.solve_s: list[float] = []

    def _start(self, state, ref) -> None:
        super()._start(state, ref)
        self.k = 0
        self.plan = None                 # the last solution (warm start)
        self.command = (0.0, 0.0)        # the command held between solves
        self.last_ok = 0                 # step of the last successful solve
        self.stale = False               # the last solve failed
        self.predicted_u = state[3]

    def _solve(self, state, ref, d_hat) -> bool:
        P = np.concatenate([state, d_hat, ref, self.tau_prev])
        if self.plan is None:
            w0 = np.concatenate([np.tile(state, self.N + 1), np.zeros(2 * self.N)])
        else:                            # the last plan, one step on
            X = self.plan[:6 * (self.N + 1)].reshape(self.N + 1, 6)
            U = self.plan[6 * (self.N + 1):].reshape(self.N, 2)
            w0 = np.concatenate([np.vstack([X[1:], X[-1:]]).ravel(), np.vstack([U[1:], U[-1:]]).ravel()])
            w0[:6] = state
        t0 = time.perf_counter()
        try:
            sol = self.solver(x0=w0, p=P, lbx=self.lbw, ubx=self.ubw, lbg=self.lbg, ubg=self.ubg)
            ok = bool(self.solver.stats()["success"])
        except RuntimeError:                 # CasADi raises on NaN in the problem's data
            ok = False
        self.solve_s.append(time.perf_counter() - t0)
        if len(self.solve_s) == CHECK_SOLVES:
            self._check_real_time()
        if not ok:
            return False
        w = np.asarray(sol["x"]).ravel()
        if not np.isfinite(w).all():
            return False
        self.plan = w
        self.predicted_u = float(w[6 + 3])
        n_x = 6 * (self.N + 1)
        self.command = (float(w[n_x]), float(w[n_x + 1]))
        return True

    def _check_real_time(self) -> None:
        median = float(np.median(self.solve_s))
        if median > self.g.period:
            raise ScenarioError(
                f"{self.source}: controller.nmpc.horizon: {int(self.g.horizon)} steps take {1e3 * median:.0f} ms "
                f"a solve (median of the first {CHECK_SOLVES}), more than controller.nmpc.period "
                f"{1e3 * self.g.period:g} ms: shorten the horizon or lengthen the period")

    def step(self, state, ref):
        if not self._started:
            self._start(state, ref)
        state = np.asarray(state, float)
        d_hat = self.estimate(state)
        if self.k % self.every == 0:
            finite = np.isfinite(state).all() and np.isfinite(ref).all() and np.isfinite(d_hat).all()
            self.stale = not (finite and self._solve(state, np.asarray(ref, float), np.asarray(d_hat, float)))
            if self.stale:
                self.failures += 1
            else:
                self.last_ok = self.k
        raw = self.command
        if self.stale and self.k - self.last_ok > self.hold_steps:     # held too long: zero thrust
            raw = (0.0, 0.0)
            self.zero_steps += 1
        elif self.stale:                                                       # the last feasible command
            self.held_steps += 1
        self.k += 1
        tau = self.limit(*raw)
        return self.finish(tuple(state), tau, raw, d_hat, xe=state[0] - ref.x, ye=state[1] - ref.y,
                           alpha_u=self.predicted_u, u_e=state[3] - self.predicted_u)

    def stats(self) -> dict:
        """What metrics.json reports for this vessel's MPC (no wall times: metrics are deterministic)."""
        return {"solver_failures": self.failures, "held_s": self.held_steps * self.dt,
                "zero_thrust_s": self.zero_steps * self.dt}
