#!/usr/bin/env bash
# Every control law on the same vessels, seas, sensors and limits, in one table (docs/comparison.md):
#   scripts/compare.sh [--scenarios A,B] [--laws dssmc,pid_los,backstepping,nmpc,paper]
#                      [--conditions ideal,plant_error,rtk,standalone,sea] [--runs N]
#                      [--trials T] [--tune-runs M] [--duration S] [--workers W] [--out DIR]
set -euo pipefail
export USV_CALLER_DIR="$PWD"     # relative paths in the arguments are the caller's (usv_formation/cli.py)
source "$(dirname "$0")/env.sh"
exec python -m usv_formation.compare "$@"
