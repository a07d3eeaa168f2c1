"""Which topics a run's graph publishes, and the subset a recorder is asked to keep.

The launcher checks `--record-topics REGEX` here (selected_topics) before it starts
any node, as the recorder will apply it.
"""
from __future__ import annotations

import re

from usv_transport.messages import (FILTERED_TOPIC, FLEET_COMMAND_TOPIC, FLEET_STATE_TOPIC, FLEET_TERMS_TOPIC,
                                    SCENE_TOPIC, SENSOR_TOPICS, TRUTH_TOPIC)

VESSEL_TOPICS = {  # relative to /<vessel>: published every step while recorded
    "odom": "nav_msgs/msg/Odometry",
    "cmd_wrench": "geometry_msgs/msg/WrenchStamped", "desired_pose": "geometry_msgs/msg/PoseStamped",
    "control_terms": "sensor_msgs/msg/JointState",
}
# with sensors (not ideal), instead of odom: the gyro (every step), the estimate, and the other samples
SENSED_TOPICS = {SENSOR_TOPICS["gyro"]: "sensor_msgs/msg/Imu", FILTERED_TOPIC: "nav_msgs/msg/Odometry"}
SAMPLE_TOPICS = {SENSOR_TOPICS["gnss"]: "sensor_msgs/msg/NavSatFix", SENSOR_TOPICS["heading"]: "sensor_msgs/msg/Imu",
                 SENSOR_TOPICS["velocity"]: "geometry_msgs/msg/TwistWithCovarianceStamped"}
LEADER_TOPICS = {"formation_state": "trajectory_msgs/msg/MultiDOFJointTrajectory",
                 "leader_pose": "geometry_msgs/msg/PoseStamped"}
# Topics only the recorder reads: their publishers send them only while subscribed
# (docs/performance.md, "What was tried and rejected"); the rest of the per-step topics also reach a node.
DIAGNOSTICS = r"/simulator/truth|/.+/control_terms|/.+/leader_pose|/.+/odom/filtered|/fleet/terms|/scene"
FLEET = ("", "followers", "all")     # who a fleet node steers: nobody, the followers, everyone
FLEET_TOPICS = {FLEET_STATE_TOPIC: "std_msgs/msg/Float64MultiArray", FLEET_COMMAND_TOPIC: "std_msgs/msg/Float64MultiArray",
                FLEET_TERMS_TOPIC: "std_msgs/msg/Float64MultiArray"}


def expected_topics(scenario, fleet: str = "") -> tuple[dict[str, str], set[str]]:
    """(topic -> type for everything the graph publishes, the per-step topics among them).
    `fleet`: the vessels a fleet node steers ("followers" or "all"): theirs go over the
    fleet topics instead of their own."""
    topics = {"/clock": "rosgraph_msgs/msg/Clock", "/simulator/missed": "std_msgs/msg/Int32MultiArray",
              TRUTH_TOPIC: "sensor_msgs/msg/JointState", SCENE_TOPIC: "visualization_msgs/msg/MarkerArray"}
    steered = {v.name for v in scenario.followers} | ({scenario.leader.name} if fleet == "all" else set())
    if fleet:
        topics.update(FLEET_TOPICS)
    sensed = not scenario.sensors.ideal
    vessel_topics = dict(VESSEL_TOPICS)
    if sensed:
        del vessel_topics["odom"]
        vessel_topics.update(SENSED_TOPICS)
    samples = set()
    for v in scenario.vessels:
        if fleet and v.name in steered:
            continue
        topics.update({f"/{v.name}/{t}": ty for t, ty in vessel_topics.items()})
        if sensed:
            topics.update({f"/{v.name}/{t}": ty for t, ty in SAMPLE_TOPICS.items()})
            samples |= {f"/{v.name}/{t}" for t in SAMPLE_TOPICS}
    topics.update({f"/{scenario.leader.name}/{t}": ty for t, ty in LEADER_TOPICS.items()})
    per_step = {t for t in topics if t not in ("/clock", "/simulator/missed", SCENE_TOPIC) and t not in samples}
    return topics, per_step


def topic_filter(regex: str):
    """A predicate on topic names: re.fullmatch(regex, name); every name for "".
    ValueError, naming the pattern, if it is not a regular expression."""
    if not regex:
        return lambda name: True
    try:
        pattern = re.compile(regex)
    except re.error as exc:
        raise ValueError(f"'{regex}' is not a regular expression ({exc})") from None
    return lambda name: pattern.fullmatch(name) is not None


def selected_topics(scenario, regex: str, fleet: str = "") -> tuple[dict[str, str], set[str]]:
    """expected_topics() cut to the names `regex` matches in full.

    ValueError if it keeps none of the per-step topics: the simulator paces itself on the
    recorder's progress through them, so a recorder must hold at least one."""
    keep = topic_filter(regex)
    topics, per_step = expected_topics(scenario, fleet)
    topics = {t: ty for t, ty in topics.items() if keep(t)}
    if not per_step & set(topics):
        raise ValueError(f"'{regex}' matches none of the per-step topics of scenario '{scenario.name}' "
                         f"({', '.join(sorted(per_step))}); the recorder needs at least one")
    return topics, per_step & set(topics)
