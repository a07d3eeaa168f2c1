#!/usr/bin/env bash
# Both paper cases, with and without LVTD, through the ROS 2 graph (recorded), then the
# bags analyzed: figures and the comparison table in one folder.
#   scripts/reproduce_paper.sh [OUT]        (default runs/paper; about 6 minutes on 2 cores)
# OUT/<case>[_nolvtd]/   metrics.json, the .mcap bag, logs
# OUT/figures/<case>/    trajectories, states, disturbance_observer, commands,
#                        position_error_comparison (.png), metrics from the bags
# OUT/comparison.md      the table of docs/reproduction.md, from these ROS runs
set -euo pipefail
HERE="$(cd "$(dirname "$0")" && pwd)"
source "$HERE/env.sh"
out="$(realpath -m "${1:-$ROOT/runs/paper}")"
mkdir -p "$out"
for case in circle_parallel straight_triangle; do
  "$HERE/run_scenario.sh" "$ROOT/scenarios/$case.yaml" --out "$out/$case"
  "$HERE/run_scenario.sh" "$ROOT/scenarios/$case.yaml" --no-lvtd --out "$out/${case}_nolvtd"
  "$HERE/analyze.sh" "$out/$case/$case.mcap" --compare "$out/${case}_nolvtd/${case}_nolvtd.mcap" \
    --out "$out/figures/$case"
done
python -m usv_formation.reproduce --from-runs "$out"
echo "[reproduce] figures in $out/figures, table in $out/comparison.md" >&2
