#!/usr/bin/env bash
# Benchmarks, measured in one run and printed as ratios (real-time factors):
#   scripts/bench.sh [--quick] [--json FILE]
set -euo pipefail
source "$(dirname "$0")/env.sh"
cd "$ROOT"
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
# the in-process graphs use this domain; the multi-process runs pick their own free one
export ROS_DOMAIN_ID="${ROS_DOMAIN_ID:-$(( 201 + RANDOM % 30 ))}"
exec python -m usv_formation.bench --repo "$ROOT" "$@"
