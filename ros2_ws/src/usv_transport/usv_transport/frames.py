"""Headings as they travel over the graph: a rotation about z in a quaternion.

REP-103: the world frame `map` is ENU (x east, y north), yaw counter-clockwise.  Odometry
and the leader's formation_state carry a heading as (q_z, q_w); a node decodes it back.
The headless runner and the batch pass every heading through the same round trip, so a
lock-step ROS run and a headless run compute with bit-identical numbers.  No rclpy here.
"""
from __future__ import annotations

import math

import numpy as np

PSI = 2                       # the heading's column in a state (x, y, psi, u, v, r)


def yaw_to_quaternion(psi: float) -> tuple[float, float]:
    """Heading [rad] -> (q_z, q_w) of the rotation about z."""
    return math.sin(0.5 * psi), math.cos(0.5 * psi)


def quaternion_to_yaw(q_z: float, q_w: float) -> float:
    """(q_z, q_w) -> heading in (-pi, pi]."""
    return 2.0 * math.atan2(q_z, q_w)


def heading_roundtrip(psi):
    """A heading as it arrives after a trip through a quaternion message (a float, or an
    array of them: the batch's vectorised form, same formula)."""
    if isinstance(psi, np.ndarray):
        return 2.0 * np.arctan2(np.sin(0.5 * psi), np.cos(0.5 * psi))
    return quaternion_to_yaw(*yaw_to_quaternion(psi))


def as_measured(state_row) -> tuple[float, ...]:
    """A vessel's state (x, y, psi, u, v, r) as a controller receives it over odometry."""
    s = state_row.tolist() if isinstance(state_row, np.ndarray) else [float(v) for v in state_row]
    s[PSI] = heading_roundtrip(s[PSI])
    return tuple(s)
