#!/usr/bin/env bash
# Both paper cases, with and without LVTD, clean and noisy, through the headless core:
#   scripts/reproduce_headless.sh [--out DIR] [--scenarios DIR] [--sweeps] [--from-runs DIR]   (default runs/reproduction)
# Prints the comparison table of docs/reproduction.md and writes DIR/comparison.md.
set -euo pipefail
source "$(dirname "$0")/env.sh"
export USV_CALLER_DIR="$PWD"     # relative paths in the arguments are the caller's (usv_formation/cli.py)
cd "$ROOT"
exec python -m usv_formation.reproduce "$@"
