#!/usr/bin/env bash
# Republish a recorded bag onto its topics with /clock, like `ros2 bag play`:
#   scripts/replay.sh BAG.mcap [--rate R]
# Uses ROS_DOMAIN_ID as set (default 0) and localhost-only discovery.
set -euo pipefail
HERE="$(cd "$(dirname "$0")" && pwd)"
[ $# -ge 1 ] || { echo "usage: scripts/replay.sh BAG.mcap [--rate R]" >&2; exit 2; }
bag="$(realpath -m "$1")"; shift
rate=1.0
while [ $# -gt 0 ]; do
  case "$1" in
    --rate) [ $# -ge 2 ] || { echo "error: --rate needs a value" >&2; exit 2; }; rate="$2"; shift 2 ;;
    *) echo "error: unknown option '$1'" >&2; exit 2 ;;
  esac
done
[[ "$rate" =~ ^[0-9]*\.?[0-9]+$ ]] || { echo "error: rate must be a positive number, got '$rate'" >&2; exit 2; }
[[ "$rate" == *.* ]] || rate="$rate.0"     # a ROS double parameter
[ -f "$bag" ] || { echo "error: $bag: file not found" >&2; exit 2; }
source "$HERE/env.sh"
export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
exec "$ROOT/ros2_ws/install/usv_formation/lib/usv_formation/replay" --executor events --ros-args \
  -p bag:="$bag" -p rate:="$rate"
