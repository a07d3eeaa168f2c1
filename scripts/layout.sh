#!/usr/bin/env bash
# A Foxglove layout for a scenario's runs, live (run_scenario.sh --view) or recorded (its bag):
#   scripts/layout.sh SCENARIO.yaml [--out FILE]     (default: print it)
# Import it in Foxglove: Layouts > Import from file.  docs/viewer.md shows what it holds.
set -euo pipefail
export USV_CALLER_DIR="$PWD"     # relative paths in the arguments are the caller's (usv_formation/cli.py)
source "$(dirname "$0")/env.sh"
exec python -m usv_formation.layout "$@"
