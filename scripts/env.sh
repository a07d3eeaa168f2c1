# Sourced by the other scripts: run set-up, then enter the venv and the colcon overlay.
# Usage (from a script): source "$(dirname "$0")/env.sh"
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$ROOT/scripts/setup.sh"
# shellcheck disable=SC1091
source "$ROOT/.venv/bin/activate"
# colcon's setup.bash reads unset variables; relax nounset while sourcing it.
case $- in *u*) _usv_nounset=1; set +u ;; *) _usv_nounset=0 ;; esac
# shellcheck disable=SC1091
source "$ROOT/ros2_ws/install/setup.bash"
[ "$_usv_nounset" = 1 ] && set -u
# The ROS wheels install their share folders (message definitions, ament index) in the venv.
export AMENT_PREFIX_PATH="${AMENT_PREFIX_PATH:+$AMENT_PREFIX_PATH:}$ROOT/.venv"
unset _usv_nounset
export PYTHONDONTWRITEBYTECODE=1
# Fast DDS sends from the publishing thread (no hand-over to a sender thread): faster
# lock-step here (docs/performance.md). Set it yourself to choose otherwise.
export RMW_FASTRTPS_PUBLICATION_MODE="${RMW_FASTRTPS_PUBLICATION_MODE:-SYNCHRONOUS}"
# Reliable writers repair lost samples within 0.1 s, not Fast DDS's 3 s (see the file).
export FASTRTPS_DEFAULT_PROFILES_FILE="${FASTRTPS_DEFAULT_PROFILES_FILE:-$ROOT/scripts/fastdds_profiles.xml}"
