# Sourced by run_scenario.sh: take_free_domain exports a ROS_DOMAIN_ID of 1..100 that no
# other run holds, and holds it (an flock on $lockdir/ID.lock, released when the shell exits).
#
# Runs take turns: the first free id after the one the run before took ($lockdir/last),
# wrapping after 100, so that a run does not open the shared-memory files
# (/dev/shm/fastrtps_*) that one just before left behind when a node of it was killed.
# Whether such files help set off the start-up hang of docs/reliability.md is not known;
# turns cost nothing. Tests use 101..200 (tests/rosutil.py).
take_free_domain() {
  local lockdir="${TMPDIR:-/tmp}/usv_formation_domains" last k id
  mkdir -p "$lockdir"
  last="$(cat "$lockdir/last" 2>/dev/null || true)"
  [[ "$last" =~ ^[1-9][0-9]{0,2}$ ]] && [ "$last" -le 100 ] || last=0
  for k in $(seq 1 100); do
    id=$(( (last + k - 1) % 100 + 1 ))
    exec {USV_DOMAIN_LOCK_FD}>"$lockdir/$id.lock"
    if flock -n "$USV_DOMAIN_LOCK_FD"; then
      export ROS_DOMAIN_ID=$id
      echo "$id" > "$lockdir/last"
      return 0
    fi
    exec {USV_DOMAIN_LOCK_FD}>&-
  done
  echo "error: no free ROS_DOMAIN_ID in 1..100 (each held by a run: locks in $lockdir)" >&2
  return 1
}
