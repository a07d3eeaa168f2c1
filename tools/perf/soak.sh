#!/usr/bin/env bash
# A long recorded lock-step run: memory of every process, sim-time monotonic, bag complete.
#   tools/perf/soak.sh [--sim-seconds S] [--out DIR]      (default 7200 s of simulated time)
set -euo pipefail
source "$(dirname "$0")/../../scripts/env.sh"
export USV_CALLER_DIR="$PWD"     # relative paths in the arguments are the caller's (usv_formation/cli.py)
cd "$ROOT"
exec python -m tools.perf.soak --repo "$ROOT" "$@"
