#!/usr/bin/env bash
# Headless run of a scenario through the pure core (no ROS):
#   scripts/simulate.sh SCENARIO.yaml [--no-lvtd | --lvtd] [--out DIR] [--quiet] [--html] [--errors-at T ...]
#                        [--effort-until T]
# Writes DIR/metrics.json and DIR/timeseries.csv, prints the summary table.
set -euo pipefail
source "$(dirname "$0")/env.sh"
exec python -m usv_formation.headless "$@"
