#!/usr/bin/env bash
# Recorder memory under load, without the rest of the graph:
#   scripts/recorder_memory_probe.sh events|single DOMAIN_ID (1..232)
# A feeder publishes /leader/odom at about 500 Hz for 75 s; prints the recorder's RSS at 10 s and 70 s.
set -euo pipefail
source "$(dirname "$0")/env.sh"
export ROS_DOMAIN_ID=$2 ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
$ROOT/ros2_ws/install/usv_formation/lib/usv_formation/recorder --executor $1 --ros-args \
  -p scenario:=$ROOT/scenarios/straight_triangle.yaml -p path:=${TMPDIR:-/tmp}/recprobe_$1.mcap > ${TMPDIR:-/tmp}/recprobe_$1.log 2>&1 &
rp=$!
python - <<PY &
import time, rclpy
from nav_msgs.msg import Odometry
from usv_sim.nodes.common import STEP_QOS
rclpy.init()
n = rclpy.create_node("feeder")
pub = n.create_publisher(Odometry, "/leader/odom", STEP_QOS)
t0 = time.time(); m = Odometry(); k = 0
while time.time() - t0 < 75:
    m.header.stamp.sec = k // 100; m.header.stamp.nanosec = (k % 100) * 10_000_000
    pub.publish(m); k += 1; time.sleep(0.002)
print("fed", k)
PY
fp=$!
sleep 10; a=$(grep VmRSS /proc/$rp/status | awk '{print $2}')
sleep 60; b=$(grep VmRSS /proc/$rp/status | awk '{print $2}')
echo "executor $1: recorder RSS $((a/1024)) -> $((b/1024)) MB over 60 s"
wait $fp; kill -INT $rp; wait $rp
