#!/usr/bin/env bash
# The tables and figure of docs/sensing.md (both cases, each sensing condition):
#   scripts/sensing.sh [--runs N] [--out DIR] [--scenarios DIR] [--cases A,B] [--conditions C,D]
set -euo pipefail
source "$(dirname "$0")/env.sh"
export USV_CALLER_DIR="$PWD"     # relative paths in the arguments are the caller's (usv_formation/cli.py)
cd "$ROOT"
exec python -m usv_formation.sensing "$@"
