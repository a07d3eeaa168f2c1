#!/usr/bin/env bash
# The whole test suite, with all set-up done first (fresh machine included):
#   scripts/test.sh [pytest args...]
# Tests that start ROS nodes pick their own ROS_DOMAIN_ID and localhost-only discovery.
# It ends with the 20 slowest tests (CI must stay under 30 minutes on 2 cores).
set -euo pipefail
source "$(dirname "$0")/env.sh"
cd "$ROOT"
"$ROOT/scripts/setup_browser.sh"     # Chromium for the HTML report's browser tests
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
set +e
python -m pytest -q -p no:cacheprovider --timeout=600 --durations=20 "${@:-tests}"
rc=$?
set -e
if [ "$rc" -eq 5 ]; then
  echo "error: pytest collected no tests" >&2
  exit 1
fi
exit "$rc"
