#!/usr/bin/env bash
# The recorder's memory under load, without the rest of the graph:
#   tools/perf/recorder_memory_probe.sh BAG.mcap DOMAIN_ID [SECONDS [RATE]]
# Replays the messages of a recorded bag (serialized, in order, looping) on their topics at
# RATE messages per wall second (default 5000) for SECONDS (default 600) to a recorder that
# records the bag's scenario, and prints the recorder's RSS every 5 s. A 3-USV lock-step run
# at 2x makes about 5000 messages per second, so 600 s here is about 20 minutes of sim time.
set -euo pipefail
[ $# -ge 2 ] || { sed -n '2,7p' "$0" | sed 's/^# \{0,1\}//' >&2; exit 2; }
source "$(dirname "$0")/../../scripts/env.sh"
bag="$(realpath "$1")" secs="${3:-600}" rate="${4:-5000}"
export ROS_DOMAIN_ID=$2 ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
work="$(mktemp -d)"; trap 'rm -rf "$work"' EXIT
python - "$bag" "$work/scenario.yaml" <<'PY'
import sys
from mcap.reader import make_reader
with open(sys.argv[1], "rb") as f:
    att = next((a for a in make_reader(f).iter_attachments() if a.media_type == "application/yaml"), None)
if att is None:
    sys.exit(f"error: {sys.argv[1]}: no scenario attachment (not a bag of this project's recorder)")
open(sys.argv[2], "wb").write(att.data)
PY
"$ROOT/ros2_ws/install/usv_formation/lib/usv_formation/recorder" --executor events --ros-args \
  -p scenario:="$work/scenario.yaml" -p path:="$work/probe.mcap" > "$work/recorder.log" 2>&1 &
rp=$!
python - "$bag" "$secs" "$rate" <<'PY' &
import importlib, sys, time
import rclpy
from mcap.reader import make_reader
from usv_transport.node import STEP_QOS
bag, seconds, rate = sys.argv[1], float(sys.argv[2]), float(sys.argv[3])
rclpy.init()
node = rclpy.create_node("bag_feeder")
pubs, msgs = {}, []
with open(bag, "rb") as f:
    for schema, channel, message in make_reader(f).iter_messages():
        if channel.topic.startswith(("/rosout", "/parameter_events")):
            continue
        if channel.topic not in pubs:
            pkg, _, name = schema.name.split("/")
            cls = getattr(importlib.import_module(f"{pkg}.msg"), name)
            pubs[channel.topic] = node.create_publisher(cls, channel.topic, STEP_QOS)
        msgs.append((pubs[channel.topic], message.data))
        if len(msgs) >= 400_000:
            break
time.sleep(3.0)                                   # discovery
t0, k = time.monotonic(), 0
while time.monotonic() - t0 < seconds:
    for _ in range(200):
        pub, data = msgs[k % len(msgs)]
        pub.publish(data)                         # serialized bytes: no conversion
        k += 1
    ahead = k / rate - (time.monotonic() - t0)
    if ahead > 0:
        time.sleep(ahead)
print(f"fed {k} messages on {len(pubs)} topics in {time.monotonic() - t0:.0f} s")
PY
fp=$!
series=""
while kill -0 $fp 2>/dev/null; do
  sleep 5
  kb=$(awk '/VmRSS/ {print $2}' /proc/$rp/status)
  series="$series $((kb / 1024))"
done
wait $fp
kill -INT $rp; wait $rp || true
echo "recorder RSS [MB] every 5 s:$series"
