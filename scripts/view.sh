#!/usr/bin/env bash
# Serve whatever runs on this ROS domain to Foxglove, live (a graph, or replay.sh):
#   scripts/view.sh [--scenario S.yaml] [--host H] [--port P] [--period S]
#   --scenario S the scenario that runs: its topics are served from the start (else as they appear;
#                a client connected before a topic appears may have to connect again: docs/viewer.md)
#   --host H     address to listen on (default 127.0.0.1: this machine only)
#   --port P     port to listen on (default 8765; 0: any free port)
#   --period S   forward one message per topic every S s of simulation time (default 0.1)
# Uses ROS_DOMAIN_ID as set (default 0) and localhost-only discovery.  Layouts: docs/foxglove/.
set -euo pipefail
HERE="$(cd "$(dirname "$0")" && pwd)"
usage() { sed -n '2,8p' "$0" | sed 's/^# \{0,1\}//' >&2; exit "${1:-2}"; }
host=127.0.0.1 port=8765 period=0.1 scenario=""
while [ $# -gt 0 ]; do
  case "$1" in
    -h|--help) usage 0 ;;
    --host|--port|--period|--scenario)
      [ $# -ge 2 ] || { echo "error: $1 needs a value" >&2; usage; }
      case "$1" in
        --host) host="$2" ;;
        --scenario) scenario="$(realpath -m "$2")"
                    [ -f "$scenario" ] || { echo "error: --scenario $2: file not found" >&2; exit 2; } ;;
        --port) [[ "$2" =~ ^[0-9]+$ ]] || { echo "error: --port must be a whole number in 0..65535, got '$2'" >&2; exit 2; }
                port="$2" ;;
        --period) [[ "$2" =~ ^[0-9]*\.?[0-9]+$ ]] || { echo "error: --period must be a positive number, got '$2'" >&2; exit 2; }
                  period="$2"; [[ "$period" == *.* ]] || period="$period.0" ;;
      esac
      shift 2 ;;
    *) echo "error: unknown argument '$1'" >&2; usage ;;
  esac
done
source "$HERE/env.sh"
export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
exec "$ROOT/ros2_ws/install/usv_formation/lib/usv_formation/viewer" --ros-args \
  -p host:="'$host'" -p port:="$port" -p period_s:="$period" -p scenario:="'$scenario'"
