#!/usr/bin/env bash
# Chromium for the HTML report's browser tests (tests/test_report.py): Debian's `chromium`
# package, installed with apt-get when it is missing and this runs as root. Elsewhere it
# says what to do, and the browser tests skip (or fail under CI=true).
#   scripts/setup_browser.sh
set -uo pipefail
command -v chromium >/dev/null 2>&1 && exit 0
if [ "$(id -u)" != 0 ] || ! command -v apt-get >/dev/null 2>&1; then
  echo "[setup] note: no chromium; the browser tests need it (as root: apt-get install chromium)" >&2
  exit 0
fi
echo "[setup] installing chromium with apt-get (the browser tests)" >&2
log=$(mktemp)
install() { DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends chromium >"$log" 2>&1; }
install || { apt-get update -q >>"$log" 2>&1 && install; } || {
  echo "[setup] warning: apt-get could not install chromium (the browser tests will say so):" >&2
  tail -5 "$log" >&2
}
rm -f "$log"
exit 0
