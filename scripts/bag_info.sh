#!/usr/bin/env bash
# What a recorded bag holds, as `ros2 bag info` prints it, with the run that made it:
#   scripts/bag_info.sh BAG.mcap [--scenario]
# Duration, message count, each topic with its count and type, the scenario and the command.
# Exit: 0; 2 not a bag; 4 a bag that was not finalized or is damaged (what could be read is shown).
set -euo pipefail
source "$(dirname "$0")/env.sh"
exec python -m usv_formation.bag.info "$@"
