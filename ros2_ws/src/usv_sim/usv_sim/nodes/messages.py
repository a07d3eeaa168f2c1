"""Conversions between ROS messages and the core's plain numbers, for every node.

Topics and their meaning (README.md has the full graph):
  /clock                         rosgraph_msgs/Clock        simulation time t_k = k h
  <vessel>/odom                  nav_msgs/Odometry          measured state: pose in `map`
                                                             (REP-103/105), twist in <vessel>/base_link
  <vessel>/disturbance           geometry_msgs/WrenchStamped true d: force.x = d_u, force.y = d_v, torque.z = d_r
  <vessel>/cmd_wrench            geometry_msgs/WrenchStamped force.x = tau_u [N], torque.z = tau_r [N m]
  <vessel>/desired_pose          geometry_msgs/PoseStamped  reference point (leader: path; follower: eq. 6)
  <vessel>/disturbance_estimate  geometry_msgs/WrenchStamped observer estimate d_hat, eq. (9)
  <vessel>/control_terms         std_msgs/Float64MultiArray sliding surfaces, virtual velocities, ...
  <leader>/formation_state       trajectory_msgs/MultiDOFJointTrajectory, one point: the leader's pose,
                                 world velocity (linear x, y; angular z = r) and world acceleration
                                 (linear x, y; angular z = r') -- what eq. (6) needs, twice differentiated
  <leader>/leader_pose           geometry_msgs/PoseStamped  the leader's pose, for tools

Stamps carry the step: stamp = k * h in integer nanoseconds, and every node turns it
back into k and computes t = k * h exactly as the headless runner does.
"""
from __future__ import annotations

from builtin_interfaces.msg import Time
from geometry_msgs.msg import PoseStamped, Transform, Twist, WrenchStamped
from nav_msgs.msg import Odometry
from std_msgs.msg import Float64MultiArray, MultiArrayDimension
from trajectory_msgs.msg import MultiDOFJointTrajectory, MultiDOFJointTrajectoryPoint

from usv_sim.core.world import quaternion_to_yaw, yaw_to_quaternion

WORLD_FRAME = "map"


class StepClock:
    """Step index <-> stamp, with h in integer nanoseconds."""

    def __init__(self, dt: float):
        self.dt = float(dt)
        self.dt_ns = int(round(dt * 1e9))

    def stamp(self, k: int) -> Time:
        ns = k * self.dt_ns
        return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)

    def step_of(self, stamp: Time) -> int:
        ns = stamp.sec * 1_000_000_000 + stamp.nanosec
        return (ns + self.dt_ns // 2) // self.dt_ns

    def time(self, k: int) -> float:
        """t_k = k h, the same float the headless runner uses."""
        return k * self.dt


def odometry(stamp: Time, vessel: str, state) -> Odometry:
    x, y, psi, u, v, r = (float(s) for s in state)
    m = Odometry()
    m.header.stamp = stamp
    m.header.frame_id = WORLD_FRAME
    m.child_frame_id = f"{vessel}/base_link"
    m.pose.pose.position.x, m.pose.pose.position.y = x, y
    m.pose.pose.orientation.z, m.pose.pose.orientation.w = yaw_to_quaternion(psi)
    m.twist.twist.linear.x, m.twist.twist.linear.y, m.twist.twist.angular.z = u, v, r
    return m


def state_of(m: Odometry) -> tuple[float, ...]:
    """(x, y, psi, u, v, r) from an Odometry; psi in (-pi, pi]."""
    p, q, tw = m.pose.pose.position, m.pose.pose.orientation, m.twist.twist
    return (p.x, p.y, quaternion_to_yaw(q.z, q.w), tw.linear.x, tw.linear.y, tw.angular.z)


def wrench(stamp: Time, frame: str, fx: float, fy: float, tz: float) -> WrenchStamped:
    m = WrenchStamped()
    m.header.stamp = stamp
    m.header.frame_id = frame
    m.wrench.force.x, m.wrench.force.y, m.wrench.torque.z = float(fx), float(fy), float(tz)
    return m


def command(stamp: Time, vessel: str, tau_u: float, tau_r: float) -> WrenchStamped:
    return wrench(stamp, f"{vessel}/base_link", tau_u, 0.0, tau_r)


def pose(stamp: Time, x: float, y: float, psi: float = 0.0) -> PoseStamped:
    m = PoseStamped()
    m.header.stamp = stamp
    m.header.frame_id = WORLD_FRAME
    m.pose.position.x, m.pose.position.y = float(x), float(y)
    m.pose.orientation.z, m.pose.orientation.w = yaw_to_quaternion(psi)
    return m


def formation_state(stamp: Time, leader_name: str, ls) -> MultiDOFJointTrajectory:
    """The leader's state (a geometry.LeaderState) as a one-point trajectory."""
    m = MultiDOFJointTrajectory()
    m.header.stamp = stamp
    m.header.frame_id = WORLD_FRAME
    m.joint_names = [leader_name]
    tf, vel, acc = Transform(), Twist(), Twist()
    tf.translation.x, tf.translation.y = float(ls.x), float(ls.y)
    tf.rotation.z, tf.rotation.w = yaw_to_quaternion(ls.psi)
    vel.linear.x, vel.linear.y, vel.angular.z = float(ls.x_dot), float(ls.y_dot), float(ls.r)
    acc.linear.x, acc.linear.y, acc.angular.z = float(ls.x_ddot), float(ls.y_ddot), float(ls.r_dot)
    m.points = [MultiDOFJointTrajectoryPoint(transforms=[tf], velocities=[vel], accelerations=[acc])]
    return m


def leader_state_fields(m: MultiDOFJointTrajectory) -> tuple[float, ...]:
    """(x, y, psi, x', y', r, x'', y'', r') from formation_state(); raises ValueError if malformed."""
    if len(m.points) != 1 or not m.points[0].transforms or not m.points[0].velocities \
            or not m.points[0].accelerations:
        raise ValueError("formation_state must hold one point with a transform, a velocity and an acceleration")
    p = m.points[0]
    tf, vel, acc = p.transforms[0], p.velocities[0], p.accelerations[0]
    return (tf.translation.x, tf.translation.y, quaternion_to_yaw(tf.rotation.z, tf.rotation.w),
            vel.linear.x, vel.linear.y, vel.angular.z, acc.linear.x, acc.linear.y, acc.angular.z)


def terms_array(names: tuple[str, ...], values) -> Float64MultiArray:
    """Named values as a Float64MultiArray; the names are the dimension label, comma-separated."""
    m = Float64MultiArray()
    m.layout.dim = [MultiArrayDimension(label=",".join(names), size=len(names), stride=len(names))]
    m.data = [float(v) for v in values]
    return m
