"""The nodes' own CDR (usv_transport.cdr) against rclpy's serialization, both ways."""
import math
import struct

import numpy as np
import pytest
from geometry_msgs.msg import PoseStamped, Transform, Twist, WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, MultiArrayDimension
from trajectory_msgs.msg import MultiDOFJointTrajectory, MultiDOFJointTrajectoryPoint

from usv_formation.core.geometry import LeaderState
from usv_transport import cdr
from usv_transport import messages as msg

RNG = np.random.default_rng(7)
# frame names of every length modulo 8, so that every padding case occurs
FRAMES = ["", "m", "ab", "map", "leader/base_link", "follower_12/base_link", "abcdefg", "abcdefgh"]
STAMPS = [0, 10_000_000, 1_234_567_890_123, 2**31 * 1_000_000_000 - 1]


def _vec(n):
    return tuple(float(x) for x in RNG.normal(size=n) * 10.0 ** RNG.integers(-3, 4, size=n))


def _header(m, stamp_ns, frame):
    m.header.stamp.sec, m.header.stamp.nanosec = divmod(stamp_ns, 1_000_000_000)
    m.header.frame_id = frame


@pytest.mark.parametrize("frame", FRAMES)
@pytest.mark.parametrize("stamp", STAMPS)
def test_odometry_both_ways(frame, stamp):
    pos, ori, lin, ang = _vec(3), _vec(4), _vec(3), _vec(3)
    child = frame[::-1] + "x"
    ours = cdr.odometry_bytes(stamp, frame, child, pos, ori, lin, ang)
    m = Odometry()
    _header(m, stamp, frame)
    m.child_frame_id = child
    p, q = m.pose.pose.position, m.pose.pose.orientation
    p.x, p.y, p.z = pos
    q.x, q.y, q.z, q.w = ori
    t = m.twist.twist
    t.linear.x, t.linear.y, t.linear.z = lin
    t.angular.x, t.angular.y, t.angular.z = ang
    assert deserialize_message(ours, Odometry) == m
    m.pose.covariance[5] = 9.0                        # the covariances are skipped, wherever they are
    assert cdr.read_odometry(serialize_message(m)) == (stamp, pos, ori, lin, ang)
    assert cdr.read_odometry(ours) == (stamp, pos, ori, lin, ang)


@pytest.mark.parametrize("frame", FRAMES)
def test_wrench_and_pose_both_ways(frame):
    stamp, force, torque = 987_654_321_000, _vec(3), _vec(3)
    w = WrenchStamped()
    _header(w, stamp, frame)
    (w.wrench.force.x, w.wrench.force.y, w.wrench.force.z), (w.wrench.torque.x, w.wrench.torque.y,
                                                             w.wrench.torque.z) = force, torque
    ours = cdr.wrench_stamped_bytes(stamp, frame, force, torque)
    assert deserialize_message(ours, WrenchStamped) == w
    assert cdr.read_wrench_stamped(serialize_message(w)) == (stamp, force, torque)

    pos, ori = _vec(3), _vec(4)
    p = PoseStamped()
    _header(p, stamp, frame)
    p.pose.position.x, p.pose.position.y, p.pose.position.z = pos
    q = p.pose.orientation
    q.x, q.y, q.z, q.w = ori
    ours = cdr.pose_stamped_bytes(stamp, frame, pos, ori)
    assert deserialize_message(ours, PoseStamped) == p
    assert cdr.read_pose_stamped(serialize_message(p)) == (stamp, pos, ori)


def _twist(v):
    t = Twist()
    t.linear.x, t.linear.y, t.linear.z, t.angular.x, t.angular.y, t.angular.z = v
    return t


@pytest.mark.parametrize("frame", FRAMES[:4])
@pytest.mark.parametrize("joint", FRAMES[1:5])
def test_trajectory_point_both_ways(frame, joint):
    stamp, tf7, vel, acc = 5_000_000_000, _vec(7), _vec(6), _vec(6)
    m = MultiDOFJointTrajectory()
    _header(m, stamp, frame)
    m.joint_names = [joint]
    tf = Transform()
    (tf.translation.x, tf.translation.y, tf.translation.z,
     tf.rotation.x, tf.rotation.y, tf.rotation.z, tf.rotation.w) = tf7
    m.points = [MultiDOFJointTrajectoryPoint(transforms=[tf], velocities=[_twist(vel)], accelerations=[_twist(acc)])]
    ours = cdr.trajectory_point_bytes(stamp, frame, joint, tf7[:3], tf7[3:], vel, acc)
    assert deserialize_message(ours, MultiDOFJointTrajectory) == m
    assert cdr.read_trajectory_point(serialize_message(m)) == (stamp, tf7, vel, acc)
    # more joints and more entries than the graph sends: the first of each is read
    m.joint_names = [joint, "other"]
    m.points[0].transforms.append(Transform())
    m.points[0].velocities.append(_twist(_vec(6)))
    m.points[0].time_from_start.sec = 3
    assert cdr.read_trajectory_point(serialize_message(m)) == (stamp, tf7, vel, acc)


@pytest.mark.parametrize("n", [0, 1, 2, 7, 301])
@pytest.mark.parametrize("labels", [[], ["vessel"], ["vessel", "x,y,psi,u,v,r"], ["a", "bb", "ccc"]])
def test_float64_array_both_ways(n, labels):
    data = np.array(_vec(n)) if n else np.zeros(0)
    dims = [(lab, i + 1, 2 * i + 3) for i, lab in enumerate(labels)]
    m = Float64MultiArray(data=data.tolist())
    m.layout.dim = [MultiArrayDimension(label=lab, size=s, stride=st) for lab, s, st in dims]
    m.layout.data_offset = n % 3
    ours = cdr.float64_array_bytes(dims, n % 3, data)
    assert deserialize_message(ours, Float64MultiArray) == m
    got_dims, got_offset, got = cdr.read_float64_array(serialize_message(m))
    assert got_dims == dims and got_offset == n % 3 and np.array_equal(got, data)


@pytest.mark.parametrize("n", [0, 1, 17])
def test_joint_state_both_ways(n):
    names, values = [f"term_{i}" * (i % 3 + 1) for i in range(n)], _vec(n)
    m = JointState(name=names, position=list(values))
    _header(m, 42, "follower_1/base_link")
    ours = cdr.joint_state_bytes(42, "follower_1/base_link", names, values)
    assert deserialize_message(ours, JointState) == m
    m.velocity = [1.0] * n                          # velocity and effort are skipped
    assert cdr.read_joint_state(serialize_message(m)) == (42, names, values)


def test_the_graphs_messages_round_trip_through_rclpy():
    """messages.py's functions give what the typed messages held before them."""
    state = (12.5, -3.25, 3.0, 1.5, -0.25, 0.125)
    stamp, back = msg.odometry_of(msg.odometry(70_000_000, "follower_1", state))
    assert stamp == 70_000_000 and back[:2] == state[:2] and back[3:] == state[3:]
    assert math.isclose(back[2], state[2], abs_tol=1e-15)
    typed = deserialize_message(msg.odometry(0, "follower_1", state), Odometry)
    assert typed.header.frame_id == "map" and typed.child_frame_id == "follower_1/base_link"
    assert msg.command_of(msg.command(5, "v", 1.5, -2.5)) == (5, 1.5, -2.5)
    assert msg.point_of(msg.pose(6, 3.0, 4.0, 1.0)) == (6, 3.0, 4.0)
    ls = LeaderState(1.0, 2.0, -0.5, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6)
    stamp, fields = msg.formation_state_of(msg.formation_state(9, "leader", ls))
    assert stamp == 9 and np.allclose(fields, tuple(ls), rtol=0, atol=1e-15)
    terms = deserialize_message(msg.control_terms(8, "v", ("a", "b"), (1.0, 2.0)), JointState)
    assert terms.header.stamp.nanosec == 8 and terms.name == ["a", "b"] and list(terms.position) == [1.0, 2.0]


def test_padding_is_zero_so_equal_messages_give_equal_bytes():
    a = cdr.odometry_bytes(1, "map", "x", (1.0, 2.0, 3.0), (0, 0, 0, 1.0), (0, 0, 0), (0, 0, 0))
    assert a == cdr.odometry_bytes(1, "map", "x", (1.0, 2.0, 3.0), (0, 0, 0, 1.0), (0, 0, 0), (0, 0, 0))
    # stamp 8, frame_id 4 + 4 ("map\0"), child_frame_id 4 + 2 ("x\0"): 2 bytes pad the first double to 24
    assert a[4 + 22:4 + 24] == bytes(2) and struct.unpack_from("<d", a, 4 + 24) == (1.0,)


def test_big_endian_is_read():
    frame = b"map\x00"
    body = struct.pack(">iII", 7, 8, len(frame)) + frame + struct.pack(">6d", 1, 2, 3, 4, 5, 6)
    assert cdr.read_wrench_stamped(b"\x00\x00\x00\x00" + body) == (7_000_000_008, (1.0, 2.0, 3.0), (4.0, 5.0, 6.0))


@pytest.mark.parametrize("data, expect", [
    (b"", "not a CDR message"),
    (b"\x00\x07\x00\x00" + bytes(60), "encapsulation 0007"),
    (cdr.wrench_stamped_bytes(1, "map", (0, 0, 0), (0, 0, 0))[:-8], "expected 48 more bytes"),
    (cdr.wrench_stamped_bytes(1, "map", (0, 0, 0), (0, 0, 0))[:18], "string of 4 bytes"),
])
def test_malformed_bytes_are_named(data, expect):
    with pytest.raises(ValueError, match="geometry_msgs/WrenchStamped") as e:
        cdr.read_wrench_stamped(data)
    assert expect in str(e.value)


def test_absurd_sequence_lengths_are_refused():
    bad = bytearray(cdr.float64_array_bytes([], 0, np.zeros(2)))
    struct.pack_into("<I", bad, 12, 10**9)          # the data's element count
    with pytest.raises(ValueError, match="std_msgs/Float64MultiArray"):
        cdr.read_float64_array(bytes(bad))
    with pytest.raises(ValueError, match="expected one point"):
        cdr.read_trajectory_point(cdr.Writer().header(0, "map").u32(0).u32(2).bytes())


# --- the sensor messages (sensors: rtk | standalone) ---------------------------------------

@pytest.mark.parametrize("frame", FRAMES)
def test_navsatfix_both_ways(frame):
    from sensor_msgs.msg import NavSatFix
    lat, lon, alt = 63.43 + RNG.normal() * 1e-3, 10.39 + RNG.normal() * 1e-3, 0.0
    cov = [1e-4, 0, 0, 0, 2e-4, 0, 0, 0, 0]
    ours = cdr.navsatfix_bytes(STAMPS[2], frame, lat, lon, alt, cov)
    m = NavSatFix()
    _header(m, STAMPS[2], frame)
    m.status.status, m.status.service = 0, 1
    m.latitude, m.longitude, m.altitude = lat, lon, alt
    m.position_covariance = [float(c) for c in cov]
    m.position_covariance_type = 2
    assert deserialize_message(ours, NavSatFix) == m      # (rclpy's padding bytes are not zeroed)
    assert cdr.read_navsatfix(serialize_message(m)) == (STAMPS[2], 0, lat, lon, alt)


@pytest.mark.parametrize("frame", FRAMES)
def test_imu_both_ways(frame):
    from sensor_msgs.msg import Imu
    q, w = _vec(4), _vec(3)
    qc, wc = [-1.0] + [0.0] * 8, [3e-6, 0, 0, 0, 3e-6, 0, 0, 0, 3e-6]
    ours = cdr.imu_bytes(STAMPS[1], frame, q, qc, w, wc)
    m = Imu()
    _header(m, STAMPS[1], frame)
    m.orientation.x, m.orientation.y, m.orientation.z, m.orientation.w = q
    m.orientation_covariance = qc
    m.angular_velocity.x, m.angular_velocity.y, m.angular_velocity.z = w
    m.angular_velocity_covariance = [float(c) for c in wc]
    m.linear_acceleration_covariance = [-1.0] + [0.0] * 8
    assert deserialize_message(ours, Imu) == m
    assert cdr.read_imu(serialize_message(m)) == (STAMPS[1], q, -1.0, w, 3e-6)


@pytest.mark.parametrize("frame", FRAMES)
def test_twist_with_covariance_and_odometry_covariance_both_ways(frame):
    from geometry_msgs.msg import TwistWithCovarianceStamped
    lin, ang, cov = _vec(3), _vec(3), np.arange(36) * 1e-3
    ours = cdr.twist_cov_bytes(STAMPS[3], frame, lin, ang, cov)
    m = TwistWithCovarianceStamped()
    _header(m, STAMPS[3], frame)
    m.twist.twist.linear.x, m.twist.twist.linear.y, m.twist.twist.linear.z = lin
    m.twist.twist.angular.x, m.twist.twist.angular.y, m.twist.twist.angular.z = ang
    m.twist.covariance = cov
    assert deserialize_message(ours, TwistWithCovarianceStamped) == m
    assert cdr.read_twist_cov(serialize_message(m)) == (STAMPS[3], frame, lin, ang, 0.0)
    pos, ori = _vec(3), _vec(4)
    odo = cdr.odometry_cov_bytes(STAMPS[0], frame, "x/base_link", pos, ori, lin, ang, cov, cov[::-1])
    back = deserialize_message(odo, Odometry)
    assert list(back.pose.covariance) == list(cov) and list(back.twist.covariance) == list(cov[::-1])
    assert back.child_frame_id == "x/base_link" and back.twist.twist.angular.z == ang[2]
    s, p, o, li, an, pc, tc = cdr.read_odometry_cov(odo)
    assert (s, p, o, li, an) == (STAMPS[0], pos, ori, lin, ang) and np.array_equal(tc, cov[::-1])


def test_marker_array_bytes_read_back_as_rclpys():
    """/scene's MarkerArray, hand-written: as long as rclpy's (which differ only in their
    padding, left unwritten there), and rclpy reads it back as the message built field by field."""
    from geometry_msgs.msg import Point
    from visualization_msgs.msg import Marker, MarkerArray
    stamp = 12 * 10**9 + 340_000_000
    markers = [("leader/hull", 4, (0.0, 0.0), (0.05, 0.0, 0.0), (0.1, 0.35, 0.8, 1.0), [(1.0, 2.0), (3.5, -4.25)]),
               ("leader/desired", 2, (7.0, -1.5), (0.4, 0.4, 0.4), (1.0, 0.55, 0.0, 0.9), ()),
               ("f1/force", 0, (0.0, 0.0), (0.08, 0.16, 0.16), (0.85, 0.1, 0.1, 0.9), [(0.0, 0.0), (0.5, 0.25)])]
    want = MarkerArray()
    for ns, mtype, (px, py), scale, rgba, pts in markers:
        m = Marker(ns=ns, id=0, type=mtype, action=Marker.ADD)
        m.header.stamp.sec, m.header.stamp.nanosec, m.header.frame_id = 12, 340_000_000, "map"
        m.pose.position.x, m.pose.position.y, m.pose.orientation.w = px, py, 1.0
        m.scale.x, m.scale.y, m.scale.z = scale
        m.color.r, m.color.g, m.color.b, m.color.a = rgba
        m.points = [Point(x=x, y=y, z=0.0) for x, y in pts]
        want.markers.append(m)
    ours = cdr.marker_array_bytes(stamp, "map", markers)
    assert len(ours) == len(serialize_message(want))
    # (through rclpy's bytes too: the colours are float32 there)
    assert deserialize_message(ours, MarkerArray) == deserialize_message(serialize_message(want), MarkerArray)
