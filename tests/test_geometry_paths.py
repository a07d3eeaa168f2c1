"""Formation geometry eq. (4)-(6) and reference paths eq. (45)/(46): derivatives against finite differences."""
import dataclasses
import math

import pytest
from numpy.testing import assert_allclose

from usv_formation.core.formation import FollowerControl
from usv_formation.core.geometry import (LeaderState, follower_reference, formation_offsets_in_leader_frame,
                                         leader_state, offset_from_polar)
from usv_formation.core.paths import Circle, Lemniscate, Line, Waypoints
from usv_formation.scenario import load_scenario


def _fd_check(f, t, h=1e-4, rtol=1e-5, atol=1e-6):
    """f(t) -> Reference; central differences of position and velocity vs the analytic ones."""
    r0, rp, rm = f(t), f(t + h), f(t - h)
    assert_allclose([(rp.x - rm.x) / (2 * h), (rp.y - rm.y) / (2 * h)], [r0.x_dot, r0.y_dot], rtol=rtol, atol=atol)
    assert_allclose([(rp.x_dot - rm.x_dot) / (2 * h), (rp.y_dot - rm.y_dot) / (2 * h)],
                    [r0.x_ddot, r0.y_ddot], rtol=rtol, atol=atol)


@pytest.mark.parametrize("path", [Circle(), Line(), Lemniscate(), Circle(7.0, -0.2, (3.0, -1.0), 0.4),
                                  Waypoints([[0, 0], [10, 5], [20, -5], [30, 0]], speed=0.8)])
@pytest.mark.parametrize("t", [0.5, 13.3, 40.0])
def test_path_derivatives(path, t):
    _fd_check(path.at, t)


def test_paper_paths_values():
    c = Circle().at(10.0)     # eq. (45)
    assert (c.x, c.y) == pytest.approx((20 * math.sin(0.5), -20 * math.cos(0.5)))
    ln = Line().at(8.0)       # eq. (46)
    assert (ln.x, ln.y, ln.x_dot, ln.y_dot) == pytest.approx((4.0, 2.0, 0.5, 0.25))


def test_waypoints_pass_through_points_and_hold_at_ends():
    pts = [[0, 0], [10, 5], [20, -5]]
    w = Waypoints(pts, speed=1.0)
    for p, tk in zip(pts, w.times):
        r = w.at(tk + 1e-12)
        assert (r.x, r.y) == pytest.approx(tuple(p), abs=1e-6)
    end = w.at(w.times[-1] + 5.0)
    assert (end.x, end.y, end.x_dot, end.x_ddot) == pytest.approx((20, -5, 0, 0))


def test_offset_convention():
    """theta from the leader's stern: +pi/2 to port (+y body), -pi/2 to starboard, 0 astern."""
    assert offset_from_polar(5.0, math.pi / 2) == pytest.approx((0.0, 5.0))
    assert offset_from_polar(5.0, -math.pi / 2) == pytest.approx((0.0, -5.0))
    assert offset_from_polar(5.0, 0.0) == pytest.approx((-5.0, 0.0))


def _leader_motion(t):
    """A leader turning and accelerating: body-frame state and accelerations, exactly consistent."""
    psi, r, r_dot = 0.3 + 0.1 * t + 0.02 * t * t, 0.1 + 0.04 * t, 0.04
    u, u_dot = 1.0 + 0.1 * math.sin(t), 0.1 * math.cos(t)
    v, v_dot = 0.2 * math.cos(0.5 * t), -0.1 * math.sin(0.5 * t)
    return psi, u, v, r, u_dot, v_dot, r_dot


def _leader_at(t, h=1e-3):
    """Integrate the leader's position with a fine RK4 so its pose is consistent with (u, v, psi)."""
    x = y = 0.0
    n = int(round(t / h))
    def vel(s):
        psi, u, v, *_ = _leader_motion(s)
        return u * math.cos(psi) - v * math.sin(psi), u * math.sin(psi) + v * math.cos(psi)
    for k in range(n):
        s = k * h
        k1, k2, k4 = vel(s), vel(s + h / 2), vel(s + h)
        x += h / 6 * (k1[0] + 4 * k2[0] + k4[0])
        y += h / 6 * (k1[1] + 4 * k2[1] + k4[1])
    psi, u, v, r, u_dot, v_dot, r_dot = _leader_motion(t)
    return leader_state(x, y, psi, u, v, r, u_dot, v_dot, r_dot)


@pytest.mark.parametrize("offset", [(0.0, 5.0), (-1.294, -4.83), (-3.0, 2.0)])
def test_follower_reference_derivatives(offset):
    """eq. (6) and its derivatives: compare with central differences of the desired point."""
    _fd_check(lambda t: follower_reference(_leader_at(t), *offset), 2.0, h=1e-2, rtol=2e-4, atol=2e-4)


def test_eq4_inverts_eq6():
    ls = leader_state(3.0, -2.0, 1.1, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    ref = follower_reference(ls, -1.5, 4.0)
    assert formation_offsets_in_leader_frame(ref.x, ref.y, ls) == pytest.approx((-1.5, 4.0))


def test_follower_can_drop_the_leader_yaw_acceleration(line_path):
    s = load_scenario(line_path)
    off = dataclasses.replace(s, controller={**s.controller, "leader_yaw_accel_feedforward": False})
    leader = LeaderState(1.0, 2.0, 0.3, 0.5, 0.2, 0.05, 0.01, -0.02, 0.4)
    state = (0.0, 0.0, 0.2, 0.4, 0.0, 0.0)
    _, with_ff = FollowerControl(s, s.followers[0]).step(state, leader)
    _, without = FollowerControl(off, off.followers[0]).step(state, leader)
    assert with_ff == follower_reference(leader, *s.followers[0].offset)
    assert without == follower_reference(leader._replace(r_dot=0.0), *s.followers[0].offset)
    assert without.x_ddot != with_ff.x_ddot and without[:4] == with_ff[:4]
