"""Serialized (CDR) messages written and read with `struct`, without rclpy's conversion.

Why: rclpy turns every message into a C struct to publish it and back into a Python
object to deliver it.  For the lock-step graph that conversion, not DDS, was most of
a step: its chain probe (bench keys lockstep_ceiling_typed_rtf and lockstep_ceiling_rtf,
docs/performance.md) runs about twice as fast with the same messages as bytes.  So the nodes publish bytes
(`Publisher.publish` takes a serialized message as it is) and subscribe with
`raw=True`; on the wire nothing changes, and any other ROS 2 node (a typed
subscriber, a recorder) sees ordinary nav_msgs/Odometry, geometry_msgs/WrenchStamped ...

The format is OMG CDR, version 1 (XCDR1), as Fast DDS writes it for ROS 2:
  * a 4-byte encapsulation header: 0x00 0x01 little endian, 0x00 0x00 big endian,
    then two option bytes (0);
  * the fields in their .msg order; a primitive is aligned to its own size (float64
    to 8), counted from after the header; a string is a uint32 length (the NUL
    included), the bytes and a NUL; a sequence is a uint32 count and its elements;
    a fixed array is its elements.
Padding is written as zeros (Fast DDS leaves whatever was in its buffer), so equal
messages give equal bytes.  tests/test_cdr.py checks every function here against
rclpy.serialization in both directions.

Reader raises ValueError for bytes that are not such a message (short, another
encapsulation), never struct.error.  This module does not import rclpy.
"""
from __future__ import annotations

import functools
import struct

import numpy as np

HEADER_LE = b"\x00\x01\x00\x00"
_PAD = bytes(8)


class Writer:
    """Little-endian CDR, field by field."""

    def __init__(self):
        self.buf = bytearray(HEADER_LE)

    def _align(self, size: int) -> None:
        pad = -(len(self.buf) - 4) % size
        if pad:
            self.buf += _PAD[:pad]

    def u32(self, *values: int) -> "Writer":
        self._align(4)
        self.buf += struct.pack(f"<{len(values)}I", *values)
        return self

    def i32(self, value: int) -> "Writer":
        self._align(4)
        self.buf += struct.pack("<i", value)
        return self

    def f64(self, *values: float) -> "Writer":
        self._align(8)
        self.buf += struct.pack(f"<{len(values)}d", *values)
        return self

    def f64_array(self, values: np.ndarray) -> "Writer":
        if len(values):                 # (an empty array is not aligned, as Fast CDR does)
            self._align(8)
            self.buf += np.ascontiguousarray(values, dtype="<f8").tobytes()
        return self

    def u8(self, value: int) -> "Writer":
        self.buf += struct.pack("<B", value)
        return self

    def i8_u16(self, a: int, b: int) -> "Writer":
        """An int8 then a uint16 (sensor_msgs/NavSatStatus)."""
        self.buf += struct.pack("<b", a)
        self._align(2)
        self.buf += struct.pack("<H", b)
        return self

    def zeros_f64(self, n: int) -> "Writer":
        self._align(8)
        self.buf += bytes(8 * n)
        return self

    def string(self, text: str) -> "Writer":
        raw = text.encode()
        self.u32(len(raw) + 1)
        self.buf += raw + b"\x00"
        return self

    def header(self, stamp_ns: int, frame_id: str) -> "Writer":
        """std_msgs/Header: builtin_interfaces/Time (int32 sec, uint32 nanosec), frame_id."""
        sec, nsec = divmod(int(stamp_ns), 1_000_000_000)
        return self.i32(sec).u32(nsec).string(frame_id)

    def bytes(self) -> bytes:
        return bytes(self.buf)


class Reader:
    """Reads CDR (either byte order) field by field; `what` names the message in errors."""

    def __init__(self, data: bytes, what: str):
        self.data, self.what = data, what
        if len(data) < 4 or data[0] != 0 or data[1] not in (0, 1):
            raise ValueError(f"{what}: not a CDR message (encapsulation {bytes(data[:2]).hex() or 'missing'}, "
                             "expected 0001 or 0000)")
        self.end = "<" if data[1] == 1 else ">"
        self.pos = 4

    def _take(self, fmt: str, size: int, align: int):
        self.pos += -(self.pos - 4) % align
        try:
            values = struct.unpack_from(self.end + fmt, self.data, self.pos)
        except struct.error:
            raise ValueError(f"{self.what}: message ends at byte {len(self.data)}, "
                             f"expected {size} more bytes at {self.pos}") from None
        self.pos += size
        return values

    def u32(self) -> int:
        return self._take("I", 4, 4)[0]

    def i32(self) -> int:
        return self._take("i", 4, 4)[0]

    def f64(self, n: int) -> tuple[float, ...]:
        return self._take(f"{n}d", 8 * n, 8)

    def f64_array(self, n: int) -> np.ndarray:
        if n == 0:
            return np.zeros(0)
        self.pos += -(self.pos - 4) % 8
        if self.pos + 8 * n > len(self.data):
            raise ValueError(f"{self.what}: {n} float64 announced at byte {self.pos}, "
                             f"the message has {len(self.data)} bytes")
        out = np.frombuffer(self.data, dtype=self.end + "f8", count=n, offset=self.pos)
        self.pos += 8 * n
        return out

    def skip_f64(self, n: int) -> None:
        self.f64_array(n)

    def string(self) -> str:
        n = self.u32()
        if n == 0 or self.pos + n > len(self.data):
            raise ValueError(f"{self.what}: string of {n} bytes at byte {self.pos}, "
                             f"the message has {len(self.data)} bytes")
        text = bytes(self.data[self.pos:self.pos + n - 1]).decode(errors="replace")
        self.pos += n
        return text

    def count(self, limit: int = 1 << 20) -> int:
        """A sequence's length, refusing one no message of ours could hold."""
        n = self.u32()
        if n > limit or n > len(self.data):
            raise ValueError(f"{self.what}: sequence of {n} elements in a message of {len(self.data)} bytes")
        return n

    def header(self) -> tuple[int, str]:
        """(stamp [ns], frame_id) of a std_msgs/Header."""
        sec, nsec = self.i32(), self.u32()
        return sec * 1_000_000_000 + nsec, self.string()


# --- the message types of the lock-step graph ------------------------------------------
# Each `*_bytes` writes a message with the fields the graph uses and the others zero;
# each `read_*` returns what the graph reads.

def odometry_bytes(stamp_ns: int, frame_id: str, child_frame_id: str, position, orientation, linear, angular) -> bytes:
    """nav_msgs/Odometry: header, child_frame_id, pose (Pose, float64[36]), twist (Twist, float64[36])."""
    w = Writer().header(stamp_ns, frame_id).string(child_frame_id)
    w.f64(*position, *orientation).zeros_f64(36)
    w.f64(*linear, *angular).zeros_f64(36)
    return w.bytes()


def odometry_cov_bytes(stamp_ns: int, frame_id: str, child_frame_id: str, position, orientation, linear, angular,
                       pose_cov, twist_cov) -> bytes:
    """nav_msgs/Odometry with its two 6x6 covariances (row-major float64[36])."""
    w = Writer().header(stamp_ns, frame_id).string(child_frame_id)
    w.f64(*position, *orientation).f64_array(np.asarray(pose_cov, float))
    w.f64(*linear, *angular).f64_array(np.asarray(twist_cov, float))
    return w.bytes()


def read_odometry_cov(data: bytes):
    """(stamp [ns], position, orientation, linear, angular, pose covariance (36), twist covariance (36))."""
    r = Reader(data, "nav_msgs/Odometry")
    stamp, _ = r.header()
    r.string()
    pose, pcov = r.f64(7), r.f64_array(36).copy()
    twist, tcov = r.f64(6), r.f64_array(36).copy()
    return stamp, pose[:3], pose[3:], twist[:3], twist[3:], pcov, tcov


def navsatfix_bytes(stamp_ns: int, frame_id: str, lat: float, lon: float, alt: float, cov, status: int = 0,
                    cov_type: int = 2) -> bytes:
    """sensor_msgs/NavSatFix: status (default STATUS_FIX 0; SERVICE_GPS 1), position, an ENU
    covariance (default COVARIANCE_TYPE_DIAGONAL_KNOWN = 2)."""
    w = Writer().header(stamp_ns, frame_id).i8_u16(status, 1)
    return w.f64(lat, lon, alt).f64_array(np.asarray(cov, float)).u8(cov_type).bytes()


def read_navsatfix(data: bytes) -> tuple[int, int, float, float, float]:
    """(stamp [ns], status, latitude, longitude, altitude)."""
    r = Reader(data, "sensor_msgs/NavSatFix")
    stamp, _ = r.header()
    status = r._take("b", 1, 1)[0]
    r._take("H", 2, 2)                       # service
    lat, lon, alt = r.f64(3)
    r.skip_f64(9)
    r._take("B", 1, 1)                       # position_covariance_type
    return stamp, status, lat, lon, alt


@functools.lru_cache(maxsize=256)
def _head(frame_id: str) -> bytes:
    """A header (stamp 0) with `frame_id`, padded to 8: what every stamped message here starts
    with before its float64 fields (written once per frame name)."""
    w = Writer().header(0, frame_id)
    w._align(8)
    return w.bytes()


def _stamped_doubles(stamp_ns: int, frame_id: str, fmt: struct.Struct, values) -> bytes:
    """A header and float64 fields only (Imu, TwistWithCovarianceStamped), in one pack."""
    buf = bytearray(_head(frame_id))
    struct.pack_into("<iI", buf, 4, *divmod(int(stamp_ns), 1_000_000_000))
    return bytes(buf) + fmt.pack(*values)


_IMU = struct.Struct("<4d9d3d9d3d9d")
_IMU_NO_ACCEL = (0.0, 0.0, 0.0, -1.0) + (0.0,) * 8
_TWIST_COV = struct.Struct("<6d36d")


def _body(data: bytes, what: str, fmt: struct.Struct) -> tuple[int, str, tuple[float, ...]]:
    """(stamp, frame_id, the float64 fields) of a header followed by float64 only."""
    r = Reader(data, what)
    stamp, frame = r.header()
    r.pos += -(r.pos - 4) % 8
    if r.end == ">" or r.pos + fmt.size > len(data):
        return stamp, frame, r.f64(fmt.size // 8)           # (the slow path says what is wrong)
    return stamp, frame, fmt.unpack_from(data, r.pos)


def imu_bytes(stamp_ns: int, frame_id: str, orientation, orientation_cov, angular, angular_cov) -> bytes:
    """sensor_msgs/Imu: orientation xyzw and angular velocity xyz with their covariances (a
    covariance whose first element is -1 marks that part "not provided"), no acceleration
    (its covariance's first element -1)."""
    return _stamped_doubles(stamp_ns, frame_id, _IMU, (*orientation, *orientation_cov, *angular, *angular_cov,
                                                       *_IMU_NO_ACCEL))


def read_imu(data: bytes) -> tuple[int, tuple[float, ...], float, tuple[float, ...], float]:
    """(stamp [ns], orientation xyzw, its covariance's first element, angular xyz, its first element)."""
    stamp, _, v = _body(data, "sensor_msgs/Imu", _IMU)
    return stamp, v[0:4], v[4], v[13:16], v[16]


def twist_cov_bytes(stamp_ns: int, frame_id: str, linear, angular, cov) -> bytes:
    """geometry_msgs/TwistWithCovarianceStamped."""
    return _stamped_doubles(stamp_ns, frame_id, _TWIST_COV, (*linear, *angular, *np.asarray(cov, float).tolist()))


def read_twist_cov(data: bytes) -> tuple[int, str, tuple[float, ...], tuple[float, ...], float]:
    """(stamp [ns], frame_id, linear xyz, angular xyz, the covariance's first element)."""
    stamp, frame, v = _body(data, "geometry_msgs/TwistWithCovarianceStamped", _TWIST_COV)
    return stamp, frame, v[0:3], v[3:6], v[6]


def read_odometry(data: bytes) -> tuple[int, tuple[float, ...], tuple[float, ...], tuple[float, ...], tuple[float, ...]]:
    """(stamp [ns], position xyz, orientation xyzw, linear xyz, angular xyz)."""
    r = Reader(data, "nav_msgs/Odometry")
    stamp, _ = r.header()
    r.string()
    pose = r.f64(7)
    r.skip_f64(36)
    twist = r.f64(6)
    r.skip_f64(36)
    return stamp, pose[:3], pose[3:], twist[:3], twist[3:]


def wrench_stamped_bytes(stamp_ns: int, frame_id: str, force, torque) -> bytes:
    """geometry_msgs/WrenchStamped: header, force xyz, torque xyz."""
    return Writer().header(stamp_ns, frame_id).f64(*force, *torque).bytes()


def _header_and_doubles(data: bytes, what: str, n: int) -> tuple[int, tuple[float, ...]]:
    """(stamp [ns], the n float64 after it) of a message that is a Header and n float64."""
    r = Reader(data, what)
    stamp, _ = r.header()
    return stamp, r.f64(n)


def read_wrench_stamped(data: bytes) -> tuple[int, tuple[float, ...], tuple[float, ...]]:
    """(stamp [ns], force xyz, torque xyz)."""
    stamp, w = _header_and_doubles(data, "geometry_msgs/WrenchStamped", 6)
    return stamp, w[:3], w[3:]


def pose_stamped_bytes(stamp_ns: int, frame_id: str, position, orientation) -> bytes:
    """geometry_msgs/PoseStamped: header, position xyz, orientation xyzw."""
    return Writer().header(stamp_ns, frame_id).f64(*position, *orientation).bytes()


def read_pose_stamped(data: bytes) -> tuple[int, tuple[float, ...], tuple[float, ...]]:
    """(stamp [ns], position xyz, orientation xyzw)."""
    stamp, p = _header_and_doubles(data, "geometry_msgs/PoseStamped", 7)
    return stamp, p[:3], p[3:]


def trajectory_point_bytes(stamp_ns: int, frame_id: str, joint: str, translation, rotation, velocity,
                           acceleration) -> bytes:
    """trajectory_msgs/MultiDOFJointTrajectory with one joint and one point: one Transform
    (translation xyz, rotation xyzw), one velocity and one acceleration Twist (linear xyz,
    angular xyz), time_from_start 0."""
    w = Writer().header(stamp_ns, frame_id).u32(1).string(joint)
    w.u32(1)                                        # points
    w.u32(1).f64(*translation, *rotation)           # transforms
    w.u32(1).f64(*velocity)                         # velocities
    w.u32(1).f64(*acceleration)                     # accelerations
    w.i32(0).u32(0)                                 # time_from_start
    return w.bytes()


def read_trajectory_point(data: bytes) -> tuple[int, tuple[float, ...], tuple[float, ...], tuple[float, ...]]:
    """(stamp [ns], transform (7), velocity (6), acceleration (6)) of the first point's first
    entries; ValueError unless there is exactly one point and it has all three."""
    what = "trajectory_msgs/MultiDOFJointTrajectory"
    r = Reader(data, what)
    stamp, _ = r.header()
    for _ in range(r.count()):
        r.string()
    if r.count() != 1:
        raise ValueError(f"{what}: expected one point")
    parts = []
    for n in (7, 6, 6):                      # transforms, velocities, accelerations
        m = r.count()
        if m == 0:
            raise ValueError(f"{what}: the point needs a transform, a velocity and an acceleration")
        parts.append(r.f64(n))
        r.skip_f64(n * (m - 1))
    r.i32(), r.u32()
    return stamp, parts[0], parts[1], parts[2]


def float64_array_bytes(dims: list[tuple[str, int, int]], data_offset: int, data) -> bytes:
    """std_msgs/Float64MultiArray: layout (dim: label, size, stride; data_offset), data."""
    w = Writer().u32(len(dims))
    for label, size, stride in dims:
        w.string(label).u32(size, stride)
    values = np.asarray(data, dtype=np.float64).ravel()
    w.u32(data_offset, len(values)).f64_array(values)
    return w.bytes()


def read_float64_array(data: bytes) -> tuple[list[tuple[str, int, int]], int, np.ndarray]:
    """(dims, data_offset, data as a read-only float64 array)."""
    r = Reader(data, "std_msgs/Float64MultiArray")
    dims = []
    for _ in range(r.count()):
        label = r.string()
        dims.append((label, r.u32(), r.u32()))
    offset = r.u32()
    return dims, offset, r.f64_array(r.count())


@functools.lru_cache(maxsize=64)
def _joint_state_head(frame_id: str, names: tuple[str, ...]) -> bytes:
    """A JointState's header (stamp 0) and name[]: the same every step, so written once."""
    w = Writer().header(0, frame_id).u32(len(names))
    for name in names:
        w.string(name)
    return w.bytes()


def joint_state_bytes(stamp_ns: int, frame_id: str, names, positions) -> bytes:
    """sensor_msgs/JointState: header, name[], position[], velocity[] and effort[] empty."""
    w = Writer()
    w.buf = bytearray(_joint_state_head(frame_id, tuple(names)))
    struct.pack_into("<iI", w.buf, 4, *divmod(int(stamp_ns), 1_000_000_000))
    w.u32(len(positions)).f64_array(np.asarray(positions, dtype=np.float64))
    w.u32(0).u32(0)
    return w.bytes()


def read_joint_state(data: bytes) -> tuple[int, list[str], tuple[float, ...]]:
    """(stamp [ns], names, positions); velocity and effort are skipped."""
    r = Reader(data, "sensor_msgs/JointState")
    stamp, _ = r.header()
    names = [r.string() for _ in range(r.count())]
    positions = tuple(float(x) for x in r.f64_array(r.count()))
    r.skip_f64(r.count())
    r.skip_f64(r.count())
    return stamp, names, positions


def marker_array_bytes(stamp_ns: int, frame_id: str, markers) -> bytes:
    """visualization_msgs/MarkerArray of plain markers: each (ns, type, position (x, y),
    scale (3), colour rgba (4), points (m, 2) in the plane), id 0, action ADD, orientation
    identity, lifetime 0; colors, texture, uv_coordinates, text and mesh empty."""
    w = Writer()
    w.u32(len(markers))
    for ns, mtype, (px, py), scale, rgba, points in markers:
        w.header(stamp_ns, frame_id).string(ns)
        w._align(4)
        w.buf += struct.pack("<3i", 0, mtype, 0)                       # id, type, action ADD
        w.f64(px, py, 0.0, 0.0, 0.0, 0.0, 1.0, *scale)                   # pose, scale
        w.buf += struct.pack("<4f", *rgba)                              # (aligned: 8 doubles before)
        w.buf += struct.pack("<iI", 0, 0)                               # lifetime
        w.u8(0)                                                         # frame_locked
        pts = np.asarray(points, dtype="<f8").reshape(-1, 2)
        w.u32(len(pts)).f64_array(np.column_stack([pts, np.zeros(len(pts))]))
        w.u32(0).string("")                                             # colors, texture_resource
        w.header(0, "").string("").u32(0)                               # texture: header, format, data
        w.u32(0).string("").string("")                                  # uv_coordinates, text, mesh_resource
        w.string("").u32(0)                                             # mesh_file: filename, data
        w.u8(0)                                                         # mesh_use_embedded_materials
    return w.bytes()


def stamp_ns(data: bytes, offset: int = 4) -> int:
    """A serialized message's stamp in ns: sec (int32) and nanosec (uint32) at `offset`, by
    default right after the 4-byte encapsulation header (a Header or a Time first)."""
    sec, nsec = struct.unpack_from("<iI" if data[1] == 1 else ">iI", data, offset)
    return sec * 1_000_000_000 + nsec


def marker_array_stamp_ns(data: bytes) -> int:
    """A serialized MarkerArray's stamp in ns (it has no header of its own): its first
    marker's, right after the array's length; -1 for an empty array."""
    if struct.unpack_from("<I" if data[1] == 1 else ">I", data, 4)[0] == 0:
        return -1
    return stamp_ns(data, 8)
