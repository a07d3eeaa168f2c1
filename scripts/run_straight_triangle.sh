#!/usr/bin/env bash
# Paper case (straight_triangle) through the ROS 2 graph; extra arguments pass through to run_scenario.sh.
exec "$(dirname "$0")/run_scenario.sh" "$(dirname "$0")/../scenarios/straight_triangle.yaml" "$@"
