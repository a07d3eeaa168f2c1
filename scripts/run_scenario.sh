#!/usr/bin/env bash
# Run a scenario through the ROS 2 graph, one process per node:
#   scripts/run_scenario.sh SCENARIO.yaml [--no-lvtd | --lvtd] [--out DIR] [--realtime [RATE]]
#                           [--step-timeout S] [--startup-timeout S] [--in-process]
#                           [--group-followers | --fleet | --fleet-leader] [--no-record]
#                           [--split-bag S] [--record-topics REGEX]
# --help lists what each option does; the launcher is usv_formation/launcher.py.
# Exit: 0 done; 1 a node failed (or, in lock-step, a vessel missed steps); 2 bad input;
# 3 divergence; 130 interrupted.
set -euo pipefail
source "$(dirname "$0")/env.sh"
export USV_ROOT="$ROOT"
exec python -m usv_formation.launcher "$@"
