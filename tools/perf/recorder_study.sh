#!/usr/bin/env bash
# What recording costs, by the set of topics recorded (interleaved runs of case 2):
#   tools/perf/recorder_study.sh [--rounds N] [--duration S] [--low-latency] [--rt-priority N] [--json FILE]
#   tools/perf/recorder_study.sh --report FILE       # the report of an earlier --json FILE
set -euo pipefail
source "$(dirname "$0")/../../scripts/env.sh"
export USV_CALLER_DIR="$PWD"     # relative paths in the arguments are the caller's (usv_formation/cli.py)
cd "$ROOT"
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
exec python -m tools.perf.recorder_study --repo "$ROOT" "$@"
