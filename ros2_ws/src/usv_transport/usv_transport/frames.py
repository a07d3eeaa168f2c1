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


# WGS-84, for a local tangent plane at a datum (sensor_msgs/NavSatFix <-> map)
_A, _E2 = 6378137.0, 6.69437999014e-3


def _radii(lat0_deg: float) -> tuple[float, float]:
    """(meridian, prime-vertical) radii of curvature [m] at latitude lat0."""
    s2 = math.sin(math.radians(lat0_deg)) ** 2
    return _A * (1.0 - _E2) / (1.0 - _E2 * s2) ** 1.5, _A / math.sqrt(1.0 - _E2 * s2)


def enu_to_geodetic(x: float, y: float, datum: tuple[float, float]) -> tuple[float, float]:
    """A point of `map` (x east, y north [m]) -> (latitude, longitude) [deg], on the tangent
    plane at `datum` (lat, lon [deg]): exact enough for a formation's few kilometres."""
    rm, rn = _radii(datum[0])
    return (datum[0] + math.degrees(y / rm),
            datum[1] + math.degrees(x / (rn * math.cos(math.radians(datum[0])))))


def geodetic_to_enu(lat: float, lon: float, datum: tuple[float, float]) -> tuple[float, float]:
    """The inverse of enu_to_geodetic."""
    rm, rn = _radii(datum[0])
    return (math.radians(lon - datum[1]) * rn * math.cos(math.radians(datum[0])),
            math.radians(lat - datum[0]) * rm)


def gnss_roundtrip(x: float, y: float, datum: tuple[float, float]) -> tuple[float, float]:
    """A GNSS fix as it arrives after a trip through a NavSatFix message."""
    return geodetic_to_enu(*enu_to_geodetic(x, y, datum), datum)


def samples_as_received(samples: dict, datum: tuple[float, float]) -> dict:
    """A step's sensor samples ({kind: (stamp step, mask, values)}, usv_sim.core.sensors) as
    a controller receives them over ROS: each heading through a quaternion, each fix
    through latitude and longitude (scalar maths, as the node decodes)."""
    out = {}
    for kind, (j, mask, values) in samples.items():
        v = np.array(values, float)
        if kind == "heading":
            v[:, 0] = [heading_roundtrip(float(p)) for p in v[:, 0]]
        elif kind == "gnss":
            v = np.array([gnss_roundtrip(float(a), float(b), datum) for a, b in v]).reshape(-1, 2)
        out[kind] = (j, mask, v)
    return out
