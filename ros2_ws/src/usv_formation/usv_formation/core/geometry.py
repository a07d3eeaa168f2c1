"""Leader-follower formation geometry, eq. (4)-(7).

Frames: world (the paper's earth-fixed frame, x/y in m) and the leader's body
frame (x forward, y to port).  A follower's offset (L_x, L_y) is fixed in the
leader's body frame.  The paper gives offsets as a distance L and an angle theta
("positive clockwise") without drawing the zero direction; the convention that
fits both of its cases' initial conditions (followers abreast in case 1, behind
in case 2) is theta measured from the leader's stern:
    L_x = -L cos(theta),   L_y = L sin(theta)
so theta = +pi/2 puts the follower L metres to port, -pi/2 to starboard, and
+-5pi/12 slightly behind on either side.  Scenarios may also give L_x, L_y.
"""
from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np


def _cos_sin(psi):
    """cos and sin for a float (math) or for a batch of runs (numpy)."""
    if isinstance(psi, np.ndarray):
        return np.cos(psi), np.sin(psi)
    return math.cos(psi), math.sin(psi)


class Reference(NamedTuple):
    """A desired point and its first two time derivatives [m, m/s, m/s^2; world frame]."""

    x: float
    y: float
    x_dot: float
    y_dot: float
    x_ddot: float
    y_ddot: float


class LeaderState(NamedTuple):
    """What a follower needs from the leader [world frame; m, rad, m/s, rad/s, m/s^2, rad/s^2]."""

    x: float
    y: float
    psi: float
    x_dot: float
    y_dot: float
    r: float
    x_ddot: float
    y_ddot: float
    r_dot: float


# (L, theta) -> (L_x, L_y), the convention above; defined once, where scenario files are read
from usv_sim.core.scenario import offset_from_polar  # noqa: E402,F401


def leader_state(x, y, psi, u, v, r, u_dot, v_dot, r_dot) -> LeaderState:
    """World-frame velocity and acceleration of the leader from its body-frame state.

    eq. (1): p' = R(psi) [u, v];  differentiated: p'' = R(psi) [u' - r v, v' + r u].
    """
    c, s = _cos_sin(psi)
    ax, ay = u_dot - r * v, v_dot + r * u
    return LeaderState(x, y, psi, u * c - v * s, u * s + v * c, r,
                       ax * c - ay * s, ax * s + ay * c, r_dot)


def follower_reference(leader: LeaderState, L_x: float, L_y: float) -> Reference:
    """Desired follower point, eq. (6), with its first and second derivatives.

    With a = L_x cos(psi_l) - L_y sin(psi_l) and b = L_x sin(psi_l) + L_y cos(psi_l):
        x_fd = x_l + a,                  y_fd = y_l + b                    (eq. 6)
        x_fd' = x_l' - r_l b,            y_fd' = y_l' + r_l a
        x_fd'' = x_l'' - r_l' b - r_l^2 a, y_fd'' = y_l'' + r_l' a - r_l^2 b
    """
    c, s = _cos_sin(leader.psi)
    a = L_x * c - L_y * s
    b = L_x * s + L_y * c
    r, r_dot = leader.r, leader.r_dot
    return Reference(
        leader.x + a, leader.y + b,
        leader.x_dot - r * b, leader.y_dot + r * a,
        leader.x_ddot - r_dot * b - r * r * a, leader.y_ddot + r_dot * a - r * r * b)


def formation_offsets_in_leader_frame(x_f, y_f, leader: LeaderState) -> tuple[float, float]:
    """Actual (L_x, L_y) of a point relative to the leader, eq. (4)/(5)."""
    dx, dy = x_f - leader.x, y_f - leader.y
    c, s = _cos_sin(leader.psi)
    return dx * c + dy * s, -dx * s + dy * c
