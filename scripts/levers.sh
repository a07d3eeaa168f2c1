#!/usr/bin/env bash
# What each lever of the robust configuration does (docs/robust.md's table):
#   scripts/levers.sh [--runs N] [--condition plant_error|rtk|standalone|moving_base|sea] [--robust _robust|_robust_rtk|_robust_mb]
#                     [--cases circle_parallel straight_triangle] [--band M] [--shipped-only] [--with KEY=VALUE]
#                     [--workers W] [--out DIR]
set -euo pipefail
export USV_CALLER_DIR="$PWD"     # relative paths in the arguments are the caller's (usv_formation/cli.py)
source "$(dirname "$0")/env.sh"
exec python -m usv_formation.levers "$@"
