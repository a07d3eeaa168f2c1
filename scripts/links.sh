#!/usr/bin/env bash
# The link table of docs/deploy.md (both cases, each link condition):
#   scripts/links.sh [--out DIR] [--scenarios DIR]
set -euo pipefail
source "$(dirname "$0")/env.sh"
export USV_CALLER_DIR="$PWD"     # relative paths in the arguments are the caller's (usv_formation/cli.py)
cd "$ROOT"
exec python -m usv_formation.links "$@"
