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
The fleet interface (the `fleet` node, `run_scenario.sh --fleet`): many followers in one
node, one message each way per step instead of one per vessel (fleet_states, fleet_commands):
  /fleet/odom                    std_msgs/Float64MultiArray [k, then x y psi u v r of every vessel]
  /fleet/cmd                     std_msgs/Float64MultiArray [k, then index tau_u tau_r x_d y_d per vessel]
  /fleet/members                 std_msgs/Int32MultiArray   (latched) indices of the vessels a fleet node steers

Stamps carry the step: stamp = k * h in integer nanoseconds, and every node turns it
back into k and computes t = k * h exactly as the headless runner does.
"""
from __future__ import annotations

import array

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import PoseStamped, Transform, Twist, WrenchStamped
from nav_msgs.msg import Odometry
from std_msgs.msg import Float64MultiArray, MultiArrayDimension
from trajectory_msgs.msg import MultiDOFJointTrajectory, MultiDOFJointTrajectoryPoint

from usv_sim.core.world import quaternion_to_yaw, yaw_to_quaternion

WORLD_FRAME = "map"
FLEET_STATE_TOPIC, FLEET_COMMAND_TOPIC, FLEET_MEMBERS_TOPIC = "/fleet/odom", "/fleet/cmd", "/fleet/members"
STATE_COLUMNS = ("x", "y", "psi", "u", "v", "r")
COMMAND_COLUMNS = ("index", "tau_u", "tau_r", "x_d", "y_d")


class StepClock:
    """Step index <-> stamp, with h in integer nanoseconds."""

    def __init__(self, dt: float):
        self.dt = float(dt)
        self.dt_ns = int(round(dt * 1e9))

    def stamp(self, k: int) -> Time:
        ns = k * self.dt_ns
        return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)

    def step_of(self, stamp: Time) -> int:
        return self.step_of_ns(stamp.sec * 1_000_000_000 + stamp.nanosec)

    def step_of_ns(self, ns: int) -> int:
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


def _doubles(values: np.ndarray) -> array.array:
    """A float64 array as the array.array rclpy takes without checking element by element."""
    out = array.array("d")
    out.frombytes(np.ascontiguousarray(values, dtype=np.float64).tobytes())
    return out


def _table(k: int, rows: np.ndarray, columns: tuple[str, ...]) -> Float64MultiArray:
    """[k, rows flattened]: the step in the padding element (layout.data_offset = 1)."""
    n, c = rows.shape
    m = Float64MultiArray()
    m.layout.data_offset = 1
    m.layout.dim = [MultiArrayDimension(label="vessel", size=n, stride=n * c),
                    MultiArrayDimension(label=",".join(columns), size=c, stride=c)]
    m.data = _doubles(np.concatenate(([float(k)], rows.ravel())))
    return m


def _untable(m: Float64MultiArray, columns: tuple[str, ...], what: str) -> tuple[int, np.ndarray]:
    data = np.frombuffer(m.data, dtype=np.float64) if isinstance(m.data, array.array) else np.asarray(m.data, float)
    c = len(columns)
    if m.layout.data_offset != 1 or len(data) < 1 or (len(data) - 1) % c:
        raise ValueError(f"{what}: expected [k, then rows of {c} ({', '.join(columns)})] with layout.data_offset 1, "
                         f"got {len(data)} values, data_offset {m.layout.data_offset}")
    k = data[0]
    if not (np.isfinite(k) and k >= 0 and k == int(k)):
        raise ValueError(f"{what}: step {k} is not a whole number >= 0")
    return int(k), data[1:].reshape(-1, c)


def fleet_states(k: int, states: np.ndarray) -> Float64MultiArray:
    """Step k's measured states (n, 6) of every vessel, in the scenario's order (heading raw:
    the receiver decodes it as odometry would, world.as_measured)."""
    return _table(k, np.asarray(states, float), STATE_COLUMNS)


def fleet_states_of(m: Float64MultiArray, n: int) -> tuple[int, np.ndarray]:
    """(k, states (n, 6)) of fleet_states(); ValueError if it is not n vessels' states."""
    k, rows = _untable(m, STATE_COLUMNS, FLEET_STATE_TOPIC)
    if len(rows) != n:
        raise ValueError(f"{FLEET_STATE_TOPIC}: {len(rows)} vessels, the scenario has {n}")
    return k, rows


def fleet_commands(k: int, indices, tau: np.ndarray, desired: np.ndarray) -> Float64MultiArray:
    """Step k's commands (tau_u, tau_r) and desired points (x_d, y_d; NaN: none) of the vessels `indices`."""
    rows = np.column_stack([np.asarray(indices, float), np.asarray(tau, float), np.asarray(desired, float)])
    return _table(k, rows.reshape(-1, len(COMMAND_COLUMNS)), COMMAND_COLUMNS)


def fleet_commands_of(m: Float64MultiArray, n: int) -> tuple[int, np.ndarray, np.ndarray, np.ndarray]:
    """(k, vessel indices, tau (m, 2), desired (m, 2)) of fleet_commands(); ValueError if an
    index is not one of the n vessels'."""
    k, rows = _untable(m, COMMAND_COLUMNS, FLEET_COMMAND_TOPIC)
    idx = rows[:, 0]
    if not np.all((idx >= 0) & (idx < n) & (idx == np.floor(idx))):
        raise ValueError(f"{FLEET_COMMAND_TOPIC}: vessel indices {idx.tolist()} not all in 0..{n - 1}")
    return k, idx.astype(int), rows[:, 1:3], rows[:, 3:5]
