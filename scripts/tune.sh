#!/usr/bin/env bash
# Search the controller's gains and options on Monte Carlo batches (Optuna; docs/robust.md):
#   scripts/tune.sh SCENARIO.yaml --trials N [--runs M] [--objective robust|rms|settling|targets|effort|followers]
#                   [--space SPACE.yaml] [--out DIR] [--storage URL] [--cluster ADDRESS]
#                   [--final-runs K] [--seed S] [--workers W]
# Resumable: the same command goes on from DIR/study.journal.  --help says what each option does.
set -euo pipefail
export USV_CALLER_DIR="$PWD"     # relative paths in the arguments are the caller's (usv_formation/cli.py)
source "$(dirname "$0")/env.sh"
exec python -m usv_formation.tune "$@"
