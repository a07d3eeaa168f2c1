"""Conversions between the graph's serialized messages and the core's plain numbers.

Every node publishes these bytes and subscribes with `raw=True` (cdr.py says why);
typed subscribers elsewhere see the standard message types below.

Topics and their meaning (README.md has the full graph):
  /clock                         rosgraph_msgs/Clock        simulation time t_k = k h
  <vessel>/odom                  nav_msgs/Odometry          measured state: pose in `map`
                                                             (REP-103/105), twist in <vessel>/base_link
  <vessel>/cmd_wrench            geometry_msgs/WrenchStamped force.x = tau_u [N], torque.z = tau_r [N m]
  <vessel>/desired_pose          geometry_msgs/PoseStamped  reference point (leader: path; follower: eq. 6)
  <vessel>/control_terms         sensor_msgs/JointState     observer estimate d_hat (eq. 9), sliding surfaces,
                                                             virtual velocities, ... (name, position)
  <leader>/formation_state       trajectory_msgs/MultiDOFJointTrajectory, one point: the leader's pose,
                                 world velocity (linear x, y; angular z = r) and world acceleration
                                 (linear x, y; angular z = r') -- what eq. (6) needs, twice differentiated
  <leader>/leader_pose           geometry_msgs/PoseStamped  the leader's pose, for tools
  /simulator/truth               sensor_msgs/JointState     what happened in step k, every vessel in one
                                 message (name "<vessel>/<field>", position): the true state at t_k,
                                 the true disturbance d(t_k) and the wrench the actuators applied
                                 (TRUTH_FIELDS); published while anything subscribes (a recorder)
With sensors (a scenario's `sensors: rtk | standalone`), instead of <vessel>/odom, each sample
on its own topic, stamped with the time it was measured (frames per REP-103/105):
  <vessel>/gnss/fix              sensor_msgs/NavSatFix      the fix, on the tangent plane at the
                                                             scenario's datum; covariance diagonal, ENU
  <vessel>/heading               sensor_msgs/Imu            orientation only (angular velocity's covariance[0] = -1)
  <vessel>/imu                   sensor_msgs/Imu            the gyro's yaw rate only (orientation's covariance[0] = -1)
  <vessel>/velocity              geometry_msgs/TwistWithCovarianceStamped  frame `map` (GNSS, world)
                                                             or <vessel>/base_link (a DVL, body)
A sample that dropped out comes as a marker at its stamp: a NavSatFix with status
STATUS_NO_FIX, an Imu or a twist whose covariance's first element is -1 ("not provided").
The gyro samples every step with no latency: its messages open each controller's step.
  <vessel>/odom/filtered         nav_msgs/Odometry          the controller's estimate, with covariance
  /scene                         visualization_msgs/MarkerArray in `map`, every 10th step while
                                 subscribed: hulls, desired points, trails, slots, disturbance
                                 arrows, the leader's path (usv_sim.core.scene; namespace
                                 "<vessel>/<kind>")
The fleet interface (the `fleet` node, `run_scenario.sh --fleet`): many followers in one
node, one message each way per step instead of one per vessel (fleet_states, fleet_commands):
  /fleet/odom                    std_msgs/Float64MultiArray [k, then x y psi u v r of every vessel]
  /fleet/cmd                     std_msgs/Float64MultiArray [k, then index tau_u tau_r x_d y_d per vessel]
  /fleet/members                 std_msgs/Int32MultiArray   (latched) indices of the vessels a fleet node steers
  /fleet/terms                   std_msgs/Float64MultiArray [k, then index and the control terms per vessel]
                                 (while subscribed: a recorder; the columns named in the layout)

Stamps carry the step: stamp = k * h in integer nanoseconds, and every node turns it
back into k and computes t = k * h exactly as the headless runner does.
"""
from __future__ import annotations

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import TwistWithCovarianceStamped
from sensor_msgs.msg import Imu, NavSatFix

from .frames import enu_to_geodetic, geodetic_to_enu, quaternion_to_yaw, yaw_to_quaternion

from . import cdr

WORLD_FRAME = "map"
FLEET_STATE_TOPIC, FLEET_COMMAND_TOPIC, FLEET_MEMBERS_TOPIC = "/fleet/odom", "/fleet/cmd", "/fleet/members"
FLEET_TERMS_TOPIC = "/fleet/terms"
STATE_COLUMNS = ("x", "y", "psi", "u", "v", "r")
COMMAND_COLUMNS = ("index", "tau_u", "tau_r", "x_d", "y_d")
TRUTH_TOPIC = "/simulator/truth"
SCENE_TOPIC = "/scene"
# per vessel, in this order: true state, true disturbance (force.x, force.y, torque.z of
# eq. (1)), applied wrench (after the actuator limits)
TRUTH_FIELDS = STATE_COLUMNS + ("d_u", "d_v", "d_r", "tau_u", "tau_r")


def fleet_members(indices, claim: str):
    """/fleet/members: the vessel indices a fleet node steers, its claim (who it is) as the
    layout's one label."""
    from std_msgs.msg import Int32MultiArray, MultiArrayDimension, MultiArrayLayout
    idx = [int(i) for i in indices]
    return Int32MultiArray(layout=MultiArrayLayout(dim=[MultiArrayDimension(label=claim, size=len(idx),
                                                                            stride=len(idx))]), data=idx)


def fleet_members_of(data, n_vessels: int) -> list[int]:
    """The vessel indices a fleet node announced on /fleet/members; ValueError if one is
    not a vessel of the scenario."""
    idx = [int(i) for i in data]
    bad = [i for i in idx if not 0 <= i < n_vessels]
    if bad:
        raise ValueError(f"vessel indices {bad} not in 0..{n_vessels - 1}")
    return idx


class StepClock:
    """Step index <-> stamp, with h in integer nanoseconds."""

    def __init__(self, dt: float):
        self.dt = float(dt)
        self.dt_ns = int(round(dt * 1e9))

    def ns(self, k: int) -> int:
        """Step k's stamp [ns]."""
        return k * self.dt_ns

    def stamp(self, k: int) -> Time:
        ns = k * self.dt_ns
        return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)

    def step_of_ns(self, ns: int) -> int:
        return (ns + self.dt_ns // 2) // self.dt_ns

    def time(self, k: int) -> float:
        """t_k = k h, the same float the headless runner uses."""
        return k * self.dt


def odometry(stamp_ns: int, vessel: str, state) -> bytes:
    """A vessel's state (x, y, psi, u, v, r) as a serialized nav_msgs/Odometry."""
    x, y, psi, u, v, r = (float(s) for s in state)
    qz, qw = yaw_to_quaternion(psi)
    return cdr.odometry_bytes(stamp_ns, WORLD_FRAME, f"{vessel}/base_link", (x, y, 0.0), (0.0, 0.0, qz, qw),
                              (u, v, 0.0), (0.0, 0.0, r))


def odometry_of(data: bytes) -> tuple[int, tuple[float, ...]]:
    """(stamp [ns], (x, y, psi, u, v, r)) of a serialized Odometry; psi in (-pi, pi]."""
    stamp, p, q, lin, ang = cdr.read_odometry(data)
    return stamp, (p[0], p[1], quaternion_to_yaw(q[2], q[3]), lin[0], lin[1], ang[2])


def wrench(stamp_ns: int, frame: str, fx: float, fy: float, tz: float) -> bytes:
    """force.x, force.y, torque.z as a serialized WrenchStamped (the rest zero)."""
    return cdr.wrench_stamped_bytes(stamp_ns, frame, (float(fx), float(fy), 0.0), (0.0, 0.0, float(tz)))


def command(stamp_ns: int, vessel: str, tau_u: float, tau_r: float) -> bytes:
    return wrench(stamp_ns, f"{vessel}/base_link", tau_u, 0.0, tau_r)


def command_of(data: bytes) -> tuple[int, float, float]:
    """(stamp [ns], tau_u = force.x, tau_r = torque.z) of a serialized WrenchStamped."""
    stamp, force, torque = cdr.read_wrench_stamped(data)
    return stamp, force[0], torque[2]


def pose(stamp_ns: int, x: float, y: float, psi: float = 0.0) -> bytes:
    """A point (and heading) in `map` as a serialized PoseStamped."""
    qz, qw = yaw_to_quaternion(psi)
    return cdr.pose_stamped_bytes(stamp_ns, WORLD_FRAME, (float(x), float(y), 0.0), (0.0, 0.0, qz, qw))


def point_of(data: bytes) -> tuple[int, float, float]:
    """(stamp [ns], x, y) of a serialized PoseStamped."""
    stamp, p, _ = cdr.read_pose_stamped(data)
    return stamp, p[0], p[1]


def formation_state(stamp_ns: int, leader_name: str, ls) -> bytes:
    """The leader's state (a geometry.LeaderState) as a serialized one-point trajectory."""
    qz, qw = yaw_to_quaternion(ls.psi)
    return cdr.trajectory_point_bytes(
        stamp_ns, WORLD_FRAME, leader_name, (float(ls.x), float(ls.y), 0.0), (0.0, 0.0, qz, qw),
        (float(ls.x_dot), float(ls.y_dot), 0.0, 0.0, 0.0, float(ls.r)),
        (float(ls.x_ddot), float(ls.y_ddot), 0.0, 0.0, 0.0, float(ls.r_dot)))


def formation_state_of(data: bytes) -> tuple[int, tuple[float, ...]]:
    """(stamp [ns], (x, y, psi, x', y', r, x'', y'', r')) of formation_state(); ValueError if malformed."""
    stamp, tf, vel, acc = cdr.read_trajectory_point(data)
    return stamp, (tf[0], tf[1], quaternion_to_yaw(tf[5], tf[6]), vel[0], vel[1], vel[5], acc[0], acc[1], acc[5])


def control_terms(stamp_ns: int, vessel: str, names: tuple[str, ...], values) -> bytes:
    """Named values of step k as a serialized sensor_msgs/JointState (name[], position[]):
    stamped, so a recording puts them at their step, and plotted by name in common tools."""
    return cdr.joint_state_bytes(stamp_ns, f"{vessel}/base_link", names, [float(v) for v in values])


def _table(k: int, rows: np.ndarray, columns: tuple[str, ...]) -> bytes:
    """[k, rows flattened]: the step in the padding element (layout.data_offset = 1)."""
    n, c = rows.shape
    return cdr.float64_array_bytes([("vessel", n, n * c), (",".join(columns), c, c)], 1,
                                   np.concatenate(([float(k)], rows.ravel())))


def _untable(data: bytes, columns: tuple[str, ...], what: str) -> tuple[int, np.ndarray]:
    _, offset, values = cdr.read_float64_array(data)
    c = len(columns)
    if offset != 1 or len(values) < 1 or (len(values) - 1) % c:
        raise ValueError(f"{what}: expected [k, then rows of {c} ({', '.join(columns)})] with layout.data_offset 1, "
                         f"got {len(values)} values, data_offset {offset}")
    k = values[0]
    if not (np.isfinite(k) and k >= 0 and k == int(k)):
        raise ValueError(f"{what}: step {k} is not a whole number >= 0")
    return int(k), values[1:].reshape(-1, c)


def fleet_states(k: int, states: np.ndarray) -> bytes:
    """Step k's measured states (n, 6) of every vessel, in the scenario's order (heading raw:
    the receiver decodes it as odometry would, usv_transport.frames.as_measured)."""
    return _table(k, np.asarray(states, float), STATE_COLUMNS)


def fleet_states_of(m: bytes, n: int) -> tuple[int, np.ndarray]:
    """(k, states (n, 6)) of fleet_states(); ValueError if it is not n vessels' states."""
    k, rows = _untable(m, STATE_COLUMNS, FLEET_STATE_TOPIC)
    if len(rows) != n:
        raise ValueError(f"{FLEET_STATE_TOPIC}: {len(rows)} vessels, the scenario has {n}")
    return k, rows


def fleet_commands(k: int, indices, tau: np.ndarray, desired: np.ndarray) -> bytes:
    """Step k's commands (tau_u, tau_r) and desired points (x_d, y_d; NaN: none) of the vessels `indices`."""
    rows = np.column_stack([np.asarray(indices, float), np.asarray(tau, float), np.asarray(desired, float)])
    return _table(k, rows.reshape(-1, len(COMMAND_COLUMNS)), COMMAND_COLUMNS)


def fleet_commands_of(m: bytes, n: int) -> tuple[int, np.ndarray, np.ndarray, np.ndarray]:
    """(k, vessel indices, tau (m, 2), desired (m, 2)) of fleet_commands(); ValueError if an
    index is not one of the n vessels'."""
    k, rows = _untable(m, COMMAND_COLUMNS, FLEET_COMMAND_TOPIC)
    idx = rows[:, 0]
    if not np.all((idx >= 0) & (idx < n) & (idx == np.floor(idx))):
        raise ValueError(f"{FLEET_COMMAND_TOPIC}: vessel indices {idx.tolist()} not all in 0..{n - 1}")
    return k, idx.astype(int), rows[:, 1:3], rows[:, 3:5]


def fleet_terms(k: int, indices, names: tuple[str, ...], values: np.ndarray) -> bytes:
    """Step k's control terms (rows of `names`, control_terms' values) of the vessels `indices`."""
    rows = np.column_stack([np.asarray(indices, float), np.asarray(values, float)])
    return _table(k, rows, ("index",) + tuple(names))


def fleet_terms_of(m: bytes, names: tuple[str, ...]) -> tuple[int, np.ndarray, np.ndarray]:
    """(k, vessel indices, terms (m, len(names))) of fleet_terms()."""
    k, rows = _untable(m, ("index",) + tuple(names), FLEET_TERMS_TOPIC)
    return k, rows[:, 0].astype(int), rows[:, 1:]


def truth_names(vessels) -> tuple[str, ...]:
    """The joint names of a truth message: "<vessel>/<field>" for every vessel and TRUTH_FIELDS."""
    return tuple(f"{v}/{f}" for v in vessels for f in TRUTH_FIELDS)


def truth(stamp_ns: int, names: tuple[str, ...], state: np.ndarray, d: np.ndarray, applied: np.ndarray) -> bytes:
    """Step k of every vessel -- true state (n, 6), true disturbance (n, 3), applied wrench
    (n, 2) -- as one serialized JointState with `names` = truth_names(vessels)."""
    values = np.concatenate([np.asarray(state, float), np.asarray(d, float), np.asarray(applied, float)], axis=1)
    return cdr.joint_state_bytes(stamp_ns, WORLD_FRAME, names, values.ravel())


def truth_of(data: bytes, vessels) -> tuple[int, np.ndarray, np.ndarray, np.ndarray]:
    """(stamp [ns], state (n, 6), disturbance (n, 3), applied (n, 2)) of truth(); ValueError
    if its names are not truth_names(vessels)."""
    stamp, names, values = cdr.read_joint_state(data)
    want = truth_names(vessels)
    if tuple(names) != want or len(values) != len(want):
        raise ValueError(f"{TRUTH_TOPIC}: expected {len(want)} values named {want[0]} ... {want[-1]}, "
                         f"got {len(values)} values for {len(names)} names")
    rows = np.asarray(values, float).reshape(len(vessels), len(TRUTH_FIELDS))
    s = len(STATE_COLUMNS)
    return stamp, rows[:, :s], rows[:, s:s + 3], rows[:, s + 3:]


# --- sensors -------------------------------------------------------------------------------
SENSOR_TOPICS = {"gnss": "gnss/fix", "heading": "heading", "gyro": "imu", "velocity": "velocity"}
SENSOR_TYPES = {"gnss": NavSatFix, "heading": Imu, "gyro": Imu, "velocity": TwistWithCovarianceStamped}
FILTERED_TOPIC = "odom/filtered"
_NOT_PROVIDED = (-1.0,) + (0.0,) * 8


def _diag3(var: float) -> tuple[float, ...]:
    return (var, 0.0, 0.0, 0.0, var, 0.0, 0.0, 0.0, var)


def sensor_sample(stamp_ns: int, vessel: str, kind: str, value, std: float, datum, velocity_frame: str) -> bytes:
    """One sample of `kind` (usv_sim.core.sensors: gnss (x, y), heading (psi,), gyro (r,),
    velocity (2,)) measured at stamp_ns, as its message; `std` its noise (covariances).
    `value` None: the sample dropped out, and the message says so."""
    var = float(std) ** 2
    if kind == "gnss":
        if value is None:        # STATUS_NO_FIX, COVARIANCE_TYPE_UNKNOWN
            return cdr.navsatfix_bytes(stamp_ns, f"{vessel}/gnss", 0.0, 0.0, 0.0, (0.0,) * 9, status=-1, cov_type=0)
        lat, lon = enu_to_geodetic(float(value[0]), float(value[1]), datum)
        return cdr.navsatfix_bytes(stamp_ns, f"{vessel}/gnss", lat, lon, 0.0, (var, 0.0, 0.0, 0.0, var, 0.0, 0.0, 0.0, 0.0))
    if kind == "heading":
        q = (0.0, 0.0, 0.0, 1.0) if value is None else (0.0, 0.0, *yaw_to_quaternion(float(value[0])))
        return cdr.imu_bytes(stamp_ns, f"{vessel}/base_link", q, _NOT_PROVIDED if value is None else _diag3(var),
                             (0.0, 0.0, 0.0), _NOT_PROVIDED)
    if kind == "gyro":
        w = (0.0, 0.0, 0.0 if value is None else float(value[0]))
        return cdr.imu_bytes(stamp_ns, f"{vessel}/base_link", (0.0, 0.0, 0.0, 1.0), _NOT_PROVIDED,
                             w, _NOT_PROVIDED if value is None else _diag3(var))
    frame = WORLD_FRAME if velocity_frame == "world" else f"{vessel}/base_link"
    cov = np.zeros(36)
    cov[0], cov[7] = (-1.0, 0.0) if value is None else (var, var)
    lin = (0.0, 0.0, 0.0) if value is None else (float(value[0]), float(value[1]), 0.0)
    return cdr.twist_cov_bytes(stamp_ns, frame, lin, (0.0, 0.0, 0.0), cov)


def sensor_sample_of(kind: str, data: bytes, datum) -> tuple[int, tuple[float, ...] | None]:
    """(stamp [ns], value, or None for a sample that dropped out) of sensor_sample();
    ValueError if it is not such a message."""
    if kind == "gnss":
        stamp, status, lat, lon, _ = cdr.read_navsatfix(data)
        return stamp, (None if status < 0 else geodetic_to_enu(lat, lon, datum))
    if kind in ("heading", "gyro"):
        stamp, q, qc0, w, wc0 = cdr.read_imu(data)
        if kind == "heading":
            return stamp, (None if qc0 == -1.0 else (quaternion_to_yaw(q[2], q[3]),))
        return stamp, (None if wc0 == -1.0 else (w[2],))
    stamp, _, lin, _, c0 = cdr.read_twist_cov(data)
    return stamp, (None if c0 == -1.0 else (lin[0], lin[1]))


def filtered_odometry(stamp_ns: int, vessel: str, state, cov6) -> bytes:
    """An estimate (x, y, psi, u, v, r) with its 6x6 covariance as nav_msgs/Odometry: pose
    (x, y, yaw) and twist (u, v, yaw rate) covariances in their 6x6 slots (x y z rx ry rz)."""
    x, y, psi, u, v, r = (float(c) for c in state)
    c = np.asarray(cov6, float)
    slot = [0, 1, 5]
    pose_cov, twist_cov = np.zeros((6, 6)), np.zeros((6, 6))
    pose_cov[np.ix_(slot, slot)] = c[:3, :3]
    twist_cov[np.ix_(slot, slot)] = c[3:, 3:]
    qz, qw = yaw_to_quaternion(psi)
    return cdr.odometry_cov_bytes(stamp_ns, WORLD_FRAME, f"{vessel}/base_link", (x, y, 0.0), (0.0, 0.0, qz, qw),
                                  (u, v, 0.0), (0.0, 0.0, r), pose_cov.ravel(), twist_cov.ravel())


# --- the scene ------------------------------------------------------------------------------
# per kind: (Marker type, line width or point diameter [m], colour r g b a)
SCENE_STYLE = {"hull": (4, 0.05, (0.10, 0.35, 0.80, 1.0)), "desired": (2, 0.4, (1.0, 0.55, 0.0, 0.9)),
               "trail": (4, 0.04, (0.10, 0.35, 0.80, 0.5)), "slot": (2, 0.5, (0.2, 0.7, 0.2, 0.6)),
               "force": (0, 0.08, (0.85, 0.1, 0.1, 0.9)), "path": (4, 0.03, (0.4, 0.4, 0.4, 0.8))}


def scene(stamp_ns: int, items) -> bytes:
    """/scene: usv_sim.core.scene's items [(vessel, kind, points (m, 2))] as a serialized
    MarkerArray in `map`: LINE_STRIP through the points, SPHERE at its one point, ARROW from
    points[0] to points[1]; namespace "<vessel>/<kind>", id 0."""
    markers = []
    for vessel, kind, pts in items:
        mtype, size, rgba = SCENE_STYLE[kind]
        if mtype == 2:                                   # SPHERE: its pose
            markers.append((f"{vessel}/{kind}", mtype, (float(pts[0][0]), float(pts[0][1])), (size,) * 3, rgba, ()))
        else:                                            # a line: its width; an arrow: shaft, head, head length
            scale = (size, 2.0 * size, 2.0 * size) if mtype == 0 else (size, 0.0, 0.0)
            markers.append((f"{vessel}/{kind}", mtype, (0.0, 0.0), scale, rgba, pts))
    return cdr.marker_array_bytes(stamp_ns, WORLD_FRAME, markers)
