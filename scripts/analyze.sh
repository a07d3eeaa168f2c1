#!/usr/bin/env bash
# Metrics and the paper's figures from a recorded bag (no live ROS graph needed):
#   scripts/analyze.sh BAG.mcap [--compare OTHER.mcap] [--out DIR] [--no-figures]
set -euo pipefail
source "$(dirname "$0")/env.sh"
exec python -m usv_formation.analyze "$@"
