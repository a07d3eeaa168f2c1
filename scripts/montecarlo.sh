#!/usr/bin/env bash
# Robustness over many headless runs, vectorised and spread over the cores:
#   scripts/montecarlo.sh SCENARIO.yaml --runs N [--seed S] [--no-lvtd] [--plant-error F]
#                         [--spread M] [--no-random-phases] [--workers W | --cluster ADDRESS] [--out DIR] [--html]
# --cluster tcp://HOST:8786 runs on that Dask scheduler's workers (docs/robust.md, "A cluster")
set -euo pipefail
source "$(dirname "$0")/env.sh"
exec python -m usv_formation.montecarlo "$@"
