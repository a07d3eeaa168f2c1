#!/usr/bin/env bash
# The robust configuration on larger formations (docs/robust.md):
#   scripts/formations.sh [--runs N] [--condition rtk|...] [--followers 5 10 20] [--shapes v line] [--paths circle wide]
#                     [--spacing M] [--duration S] [--robust SUFFIX] [--base-leader] [--with KEY=VALUE] [--workers W] [--out DIR]
set -euo pipefail
export USV_CALLER_DIR="$PWD"     # relative paths in the arguments are the caller's (usv_formation/cli.py)
source "$(dirname "$0")/env.sh"
exec python -m usv_formation.formations "$@"
