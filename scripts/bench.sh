#!/usr/bin/env bash
# Benchmarks, measured in one run and printed as ratios (real-time factors):
#   scripts/bench.sh [--quick] [--only sensed|viewer|cluster|laws] [--json FILE]
set -euo pipefail
source "$(dirname "$0")/env.sh"
export USV_CALLER_DIR="$PWD"     # relative paths in the arguments are the caller's (usv_formation/cli.py)
cd "$ROOT"
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
# the in-process graphs use USV_BENCH_DOMAIN; the multi-process runs pick their own free one
export USV_BENCH_DOMAIN="${ROS_DOMAIN_ID:-$(( 201 + RANDOM % 30 ))}"
unset ROS_DOMAIN_ID
exec python -m tools.perf.bench --repo "$ROOT" "$@"
