"""The QoS profiles of the graph's topics, defined once."""
from __future__ import annotations

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

# Lock-step traffic: reliable, a few messages deep (at most one step is in flight).
STEP_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10, reliability=ReliabilityPolicy.RELIABLE)
# Per-step publishers keep 10 s of history (at 100 Hz) for reliable delivery: a recorder
# starved of CPU for a while catches up instead of losing messages (the lock-step does
# not wait for it).  Subscribers keep STEP_QOS.
PUBLISH_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000, reliability=ReliabilityPolicy.RELIABLE)
# A state that a late joiner must still get (the simulator's done, the recorder's ready,
# one fleet node's members).
LATCHED = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
# The simulator's view of /fleet/members: the last announcement of every fleet node.
MEMBERS_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
