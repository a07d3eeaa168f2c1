"""Two baseline laws beside the DSSMC, on the same inputs and outputs (laws.py).

Both steer to the same moving desired point as the DSSMC: the leader's path point
(eq. 45/46) or a follower's slot, eq. (6), with its first two derivatives.

PidLos: what practitioners fly.  Constant-bearing guidance to the moving point
(T. I. Fossen, Handbook of Marine Craft Hydrodynamics and Motion Control, 2nd ed.,
Wiley 2021, Sec. 12.3, target tracking),

    v_d = p_d' - U_a (p - p_d) / sqrt(|p - p_d|^2 + delta^2)

gives a desired course chi_d = atan2(v_d) and speed |v_d|.  The heading follows the
course (no sideslip correction: an integral takes up what the sway leaves), the
surge speed is |v_d| cos(psi_d - psi) (slow down while turning toward it):

    tau_u = kff_u u_d + kp_u (u_d - u) + ki_u int (u_d - u)
    tau_r = kp_psi e_psi + ki_psi int e_psi + kd_psi (r_d - r),  e_psi = wrap(psi_d - psi)

with r_d = chi_d' from v_d's leading term (p_d'' rotated), and conditional
integration as anti-windup: an integral holds while its command is limited.  No model,
no observer.

Backstepping: a Lyapunov design on the 3-DOF model, eq. (3), with the DSSMC's
observer (eq. 9) for d.  Step 1, the position: the commanded world velocity
v_c = p_d' - k_p (p - p_d) / sqrt(|p - p_d|^2 + C) (eq. 18's form), flown at surge
speed u_d = |v_c| on heading psi_d = chi_c = atan2(v_c); the sway the vessel picks up
turns its course off its heading, and the position loop takes that up.  (Compensating
the sideslip with the measured sway, psi_d = chi_c - atan2(v, u_d) as in Fossen 2021,
Sec. 12.1, closes a fast loop psi_d -> r -> v -> psi_d through the command filter, and
it diverged in Monte Carlo runs of case 1 where this law held.)  Step 2,
surge: V_u = m11 z_u^2 / 2, z_u = u - u_d, and

    tau_u = m11 (u_d' - k_u z_u) - m22 v r + d11(u) u - d_hat_u       =>  V_u' = -k_u m11 z_u^2

Step 3, heading and yaw rate: z_psi = wrap(psi - psi_d), r_d = psi_d' - k_psi z_psi,
z_r = r - r_d, V = z_psi^2 / 2 + m33 z_r^2 / 2, and

    tau_r = m33 (r_d' - k_r z_r) - (m11 - m22) u v + d33(r) r - d_hat_r - z_psi
                                                 =>  V' = -k_psi z_psi^2 - k_r m33 z_r^2

(up to the observer's error).  The derivatives u_d', psi_d', r_d' come from first-order
command filters of time constant T_f (J. A. Farrell, M. Polycarpou, M. Sharma, W. Dong,
"Command filtered backstepping", IEEE Trans. Automatic Control 54(6), 2009), the same
filter as the DSSMC's eq. (21), so no derivative is taken by hand.

Scalars (one vessel) or batch arrays (ARRAY_MATH), as dssmc.py.
"""
from __future__ import annotations

from .filters import FirstOrderFilter
from .laws import BaselineLaw

_V_MIN = 1e-6        # [m/s] below this commanded speed the heading is held


class PidLos(BaselineLaw):
    """Constant-bearing guidance with PID surge-speed and heading loops."""

    uses_observer = False

    def _start(self, state, ref) -> None:
        super()._start(state, ref)
        z = 0.0 * state[3]
        self.int_u, self.int_psi = z, z

    def step(self, state, ref):
        if not self._started:
            self._start(state, ref)
        m, g = self.m, self.g
        x, y, psi, u, v, r = state
        xe, ye = x - ref.x, y - ref.y
        # constant-bearing guidance: v_d = p_d' - U_a p~ / sqrt(p~^T p~ + delta^2)
        k = g.U_a / m.sqrt(xe * xe + ye * ye + g.delta * g.delta)
        vx, vy = ref.x_dot - k * xe, ref.y_dot - k * ye
        speed2 = vx * vx + vy * vy
        moving = speed2 > _V_MIN * _V_MIN
        psi_d = m.where(moving, m.atan2(vy, vx), psi)
        # r_d = chi_d' from the leading term of v_d' (the desired point's acceleration)
        r_d = m.where(moving, (vx * ref.y_ddot - vy * ref.x_ddot) / m.maximum(speed2, _V_MIN), 0.0 * psi)
        e_psi = m.wrap(psi_d - psi)
        u_d = m.sqrt(speed2) * m.maximum(m.cos(e_psi), 0.0 * psi)
        e_u = u_d - u
        raw_u = g.kff_u * u_d + g.kp_u * e_u + g.ki_u * self.int_u
        raw_r = g.kp_psi * e_psi + g.ki_psi * self.int_psi + g.kd_psi * (r_d - r)
        d_hat = self.estimate(state)
        tau = self.limit(raw_u, raw_r)
        # conditional integration (anti-windup): hold an integral while its axis is limited
        self.int_u = self.int_u + m.where(tau[0] == raw_u, self.dt * e_u, 0.0 * u)
        self.int_psi = self.int_psi + m.where(tau[1] == raw_r, self.dt * e_psi, 0.0 * u)
        return self.finish(state, tau, (raw_u, raw_r), d_hat, xe=xe, ye=ye, alpha_u=u_d, u_e=-e_u)


class Backstepping(BaselineLaw):
    """Command-filtered backstepping on surge speed and heading, with the NDO."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        T, h = self.g.T_f, self.dt
        self.filter_u, self.filter_psi, self.filter_r = (FirstOrderFilter(T, h) for _ in range(3))

    def _targets(self, state, ref):
        """Step 1: u_d and psi_d from the commanded velocity."""
        m, g = self.m, self.g
        x, y, psi, u, v, r = state
        xe, ye = x - ref.x, y - ref.y
        k = g.k_p / m.sqrt(xe * xe + ye * ye + g.C)
        vx, vy = ref.x_dot - k * xe, ref.y_dot - k * ye
        speed2 = vx * vx + vy * vy
        psi_d = m.where(speed2 > _V_MIN * _V_MIN, m.atan2(vy, vx), psi)
        return xe, ye, m.sqrt(speed2), psi_d

    def _start(self, state, ref) -> None:
        super()._start(state, ref)
        _, _, u_d, psi_d = self._targets(state, ref)
        self.filter_u.reset(u_d)
        self.filter_psi.reset(psi_d)
        self.filter_r.reset(0.0 * u_d)

    def step(self, state, ref):
        if not self._started:
            self._start(state, ref)
        m, g, p = self.m, self.g, self.p
        x, y, psi, u, v, r = state
        xe, ye, u_d, psi_d = self._targets(state, ref)
        # the command filters: X and X' of u_d, psi_d (kept continuous across +-pi), r_d
        psi_d = self.filter_psi.X + m.wrap(psi_d - self.filter_psi.X)
        U, U_dot = self.filter_u(u_d)
        Psi, Psi_dot = self.filter_psi(psi_d)
        d_hat = self.estimate(state)
        d1, _, d3 = p.damping(u, v, r)
        # step 2, surge: tau_u = m11 (u_d' - k_u z_u) - m22 v r + d11 u - d_hat_u
        z_u = u - U
        raw_u = p.m11 * (U_dot - g.k_u * z_u) - p.m22 * v * r + d1 * u - d_hat[0]
        # step 3, heading: r_d = psi_d' - k_psi z_psi; tau_r = m33 (r_d' - k_r z_r) - (m11 - m22) u v
        #                  + d33 r - d_hat_r - z_psi
        z_psi = m.wrap(psi - Psi)
        R, R_dot = self.filter_r(Psi_dot - g.k_psi * z_psi)
        z_r = r - R
        raw_r = p.m33 * (R_dot - g.k_r * z_r) - (p.m11 - p.m22) * u * v + d3 * r - d_hat[2] - z_psi
        tau = self.limit(raw_u, raw_r)
        return self.finish(state, tau, (raw_u, raw_r), d_hat, xe=xe, ye=ye, alpha_u=U, u_e=z_u,
                           X_u=U, X_u_dot=U_dot)
