#!/usr/bin/env bash
# Republish a recorded bag onto its topics with /clock, like `ros2 bag play`:
#   scripts/replay.sh BAG.mcap [--rate R] [--delay S] [--wait-for N [--topic TOPIC]]
#   --rate R        playback speed relative to the recorded time (default 1)
#   --delay S       wall seconds to wait before playing (default 0.5)
#   --wait-for N    start only once N subscriptions match TOPIC (default: any recorded topic)
# Uses ROS_DOMAIN_ID as set (default 0) and localhost-only discovery.
set -euo pipefail
HERE="$(cd "$(dirname "$0")" && pwd)"
usage() { sed -n '2,7p' "$0" | sed 's/^# \{0,1\}//' >&2; exit "${1:-2}"; }
positive() {  # positive OPTION VALUE: a number >= 0, written as a ROS double
  [[ "$2" =~ ^[0-9]*\.?[0-9]+$ ]] || { echo "error: $1 must be a positive number, got '$2'" >&2; exit 2; }
  if [[ "$2" == *.* ]]; then echo "$2"; else echo "$2.0"; fi
}
bag="" rate=1.0 delay=0.5 wait_n=0 topic=""
while [ $# -gt 0 ]; do
  case "$1" in
    -h|--help) usage 0 ;;
    --rate|--delay|--wait-for|--topic)
      [ $# -ge 2 ] || { echo "error: $1 needs a value" >&2; usage; }
      case "$1" in
        --rate) rate=$(positive --rate "$2") ;;
        --delay) delay=$(positive --delay "$2") ;;
        --wait-for) [[ "$2" =~ ^[0-9]+$ ]] || { echo "error: --wait-for must be a whole number, got '$2'" >&2; exit 2; }
                    wait_n="$2" ;;
        --topic) topic="$2" ;;
      esac
      shift 2 ;;
    -*) echo "error: unknown option '$1'" >&2; usage ;;
    *) [ -z "$bag" ] || { echo "error: more than one bag given" >&2; usage; }; bag="$1"; shift ;;
  esac
done
[ -n "$bag" ] || { echo "error: no bag given" >&2; usage; }
bag="$(realpath -m "$bag")"
[ -f "$bag" ] || { echo "error: $bag: file not found" >&2; exit 2; }
source "$HERE/env.sh"
export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
exec "$ROOT/ros2_ws/install/usv_formation/lib/usv_formation/replay" --ros-args \
  -p bag:="$bag" -p rate:="$rate" -p delay_s:="$delay" -p wait_for_subscribers:="$wait_n" -p wait_for_topic:="$topic"
