#!/usr/bin/env bash
# Run one or more tests N times in a row and count how often they fail:
#   tools/perf/repeat_test.sh [-n N] TEST [TEST ...]
# TEST is a pytest node id, e.g. tests/test_faults.py::test_stopped_recorder_holds_the_simulator.
# For the counts in docs/reliability.md ("k of N runs"): each run is a fresh pytest process
# (scripts/test.sh), its output kept in runs/repeat/<stamp>/run_<i>.log; prints one line per
# run and a summary. Exit 0 if every run passed, 1 if any failed, 2 on bad arguments.
set -euo pipefail
HERE="$(cd "$(dirname "$0")" && pwd)"
usage() { sed -n '2,7p' "$0" | sed 's/^# \{0,1\}//' >&2; exit 2; }
n=5
tests=()
while [ $# -gt 0 ]; do
  case "$1" in
    -n) [ $# -ge 2 ] || usage; n="$2"; shift 2 ;;
    -h|--help) usage ;;
    -*) echo "error: unknown option '$1'" >&2; usage ;;
    *) tests+=("$1"); shift ;;
  esac
done
[[ "$n" =~ ^[0-9]+$ ]] && [ "$n" -ge 1 ] || { echo "error: -n must be a whole number >= 1, got '$n'" >&2; exit 2; }
[ ${#tests[@]} -gt 0 ] || { echo "error: no test given" >&2; usage; }
ROOT="$(cd "$HERE/../.." && pwd)"
logs="$ROOT/runs/repeat/$(date -u +%Y%m%dT%H%M%SZ)"
mkdir -p "$logs"
failed=0
for i in $(seq 1 "$n"); do
  if "$ROOT/scripts/test.sh" "${tests[@]}" > "$logs/run_$i.log" 2>&1; then
    echo "run $i of $n: passed"
  else
    failed=$((failed + 1))
    echo "run $i of $n: FAILED ($logs/run_$i.log)"
  fi
done
echo "$((n - failed)) of $n runs passed: ${tests[*]}"
[ "$failed" -eq 0 ]
