#!/usr/bin/env bash
# Paper case (circle_parallel) through the ROS 2 graph; extra arguments pass through to run_scenario.sh.
exec "$(dirname "$0")/run_scenario.sh" "$(dirname "$0")/../scenarios/circle_parallel.yaml" "$@"
