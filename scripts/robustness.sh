#!/usr/bin/env bash
# The Monte Carlo grid of docs/robustness.md (both cases, LVTD on/off, clean/noisy):
#   scripts/robustness.sh [--runs N] [--out DIR] [--scenarios DIR]
set -euo pipefail
source "$(dirname "$0")/env.sh"
export USV_CALLER_DIR="$PWD"     # relative paths in the arguments are the caller's (usv_formation/cli.py)
cd "$ROOT"
exec python -m usv_formation.robustness "$@"
