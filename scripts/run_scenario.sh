#!/usr/bin/env bash
# Run a scenario through the ROS 2 graph, one process per node:
#   scripts/run_scenario.sh SCENARIO.yaml [--no-lvtd] [--out DIR] [--realtime [RATE]]
#                           [--executor events|single] [--step-timeout S] [--startup-timeout S]
#                           [--in-process] [--group-followers] [--fleet] [--fleet-leader] [--no-record] [--split-bag S]
#                           [--recorder-nice idle|N] [--record-topics REGEX] [--cpus LIST] [--low-latency] [--rt-priority N]
#                           [--transport auto|shm|udp] [--progress-period S]
# Starts the simulator, the leader and one process per follower, with localhost-only
# discovery and a free ROS_DOMAIN_ID (unless ROS_DOMAIN_ID is set); shows progress; stops
# every process on exit or Ctrl-C (they end with it even if it is killed); writes DIR/metrics.json and prints the summary.
# --group-followers: all followers in one process, on one executor. --fleet: one fleet node
# steers them all over /fleet/odom and /fleet/cmd, one message each way per step (--no-record).
# --fleet-leader: as --fleet, and the fleet node steers the leader too (no leader process:
# a simulator and a fleet process, two messages per step).
# Every run is recorded to DIR/<scenario>.mcap (rosbag2-compatible) unless --no-record;
# --split-bag S splits it into DIR/<scenario>_0.mcap, _1.mcap ... of S sim seconds each.
# --record-topics REGEX records only the topics whose whole name REGEX matches (Python re;
# at least one per-step topic): the others that only the recorder reads are then not sent.
# The recorder needs throughput, not latency: it runs at nice N (default 10, 0..19); idle runs it
# under SCHED_IDLE, on CPU time no node wants (faster, but see docs/reliability.md). The simulator
# holds its next step while the recorder is 300 steps behind, so a starved recorder loses nothing.
# --in-process runs every node in one process on one executor instead (not recorded).
# --cpus LIST runs the nodes (not the recorder) on those CPUs only (taskset -c LIST, e.g. 0):
# a lock-step step hops from process to process, and on one core no hop wakes another core.
# --low-latency keeps idle CPUs polling, not halted, while the run lasts (holds
# /dev/cpu_dma_latency at 0 us: needs root; idle CPUs spin meanwhile). Not with --in-process.
# --rt-priority N runs the nodes (not the recorder) under SCHED_FIFO at priority N (1..99,
# chrt -f N: needs root or CAP_SYS_NICE): a node woken by a message runs at once and is not
# preempted by its peers' wake-ups mid-step. Its CPU time is capped by the kernel's RT throttling.
# --transport udp: every message over UDP on 127.0.0.1 instead of shared memory (scripts/fastdds_udp.xml):
# a little slower for a few processes, as fast from about 10 followers one process each, and
# free of the shared-memory start-up hang that strikes 50 of them (docs/reliability.md). At most
# 120 processes. auto (the default): shared memory for up to 20 processes, UDP for more.
# --progress-period S: wall seconds between the simulator's progress lines (default 5; 0 = none).
# Exit: 0 done; 1 a node failed (died, or in lock-step missed steps: a degraded run); 2 bad input; 3 divergence;
# 130 interrupted.
set -euo pipefail
HERE="$(cd "$(dirname "$0")" && pwd)"
usage() { sed -n '2,35p' "$0" | sed 's/^# \{0,1\}//' >&2; exit 2; }

scenario="" lvtd_args=() out="" realtime=false rate=1.0 executor=events step_timeout=2.0 startup_timeout=30.0 inprocess=false record=true group=false split=0.0 fleet=false fleet_leader=false recorder_nice=10 record_topics="" transport=auto progress=5.0 cpus="" lowlat=false rt_priority=""
while [ $# -gt 0 ]; do
  case "$1" in
    --no-lvtd) lvtd_args=(-p lvtd:=false); shift ;;
    --lvtd) lvtd_args=(-p lvtd:=true); shift ;;
    --out) [ $# -ge 2 ] || usage; out="$2"; shift 2 ;;
    --realtime) realtime=true; shift
                if [ $# -gt 0 ] && [[ "$1" =~ ^[0-9]*\.?[0-9]+$ ]]; then rate="$1"; shift; fi ;;
    --executor) [ $# -ge 2 ] || usage; executor="$2"; shift 2 ;;
    --step-timeout) [ $# -ge 2 ] || usage; step_timeout="$2"; shift 2 ;;
    --startup-timeout) [ $# -ge 2 ] || usage; startup_timeout="$2"; shift 2 ;;
    --in-process) inprocess=true; shift ;;
    --no-record) record=false; shift ;;
    --group-followers) group=true; shift ;;
    --fleet) fleet=true; shift ;;
    --fleet-leader) fleet=true; fleet_leader=true; shift ;;
    --split-bag) [ $# -ge 2 ] || usage; split="$2"; shift 2 ;;
    --recorder-nice) [ $# -ge 2 ] || usage; recorder_nice="$2"; shift 2 ;;
    --record-topics) [ $# -ge 2 ] || usage; record_topics="$2"; shift 2 ;;
    --transport) [ $# -ge 2 ] || usage; transport="$2"; shift 2 ;;
    --progress-period) [ $# -ge 2 ] || usage; progress="$2"; shift 2 ;;
    --cpus) [ $# -ge 2 ] || usage; cpus="$2"; shift 2 ;;
    --low-latency) lowlat=true; shift ;;
    --rt-priority) [ $# -ge 2 ] || usage; rt_priority="$2"; shift 2 ;;
    -h|--help) usage ;;
    -*) echo "error: unknown option '$1'" >&2; usage ;;
    *) [ -z "$scenario" ] || { echo "error: more than one scenario given" >&2; usage; }; scenario="$1"; shift ;;
  esac
done
[ -n "$scenario" ] || { echo "error: no scenario file given" >&2; usage; }
case "$executor" in single|events) ;; *) echo "error: --executor must be single or events, got '$executor'" >&2; exit 2 ;; esac
case "$transport" in auto|shm|udp) ;; *) echo "error: --transport must be auto, shm or udp, got '$transport'" >&2; exit 2 ;; esac
if [ "$recorder_nice" = idle ]; then
  if command -v chrt >/dev/null && chrt -i 0 true 2>/dev/null; then recorder_prio=(chrt -i 0)
  else echo "[run] no chrt -i (util-linux): the recorder runs at nice 19, not SCHED_IDLE" >&2; recorder_prio=(nice -n 19); fi
elif [[ "$recorder_nice" =~ ^[0-9]+$ ]] && [ "$recorder_nice" -le 19 ]; then recorder_prio=(nice -n "$recorder_nice")
else echo "error: --recorder-nice must be idle or an integer in 0..19, got '$recorder_nice'" >&2; exit 2; fi
node_wrap=()
if [ -n "$cpus" ]; then
  [[ "$cpus" =~ ^[0-9]+(-[0-9]+)?(,[0-9]+(-[0-9]+)?)*$ ]] \
    || { echo "error: --cpus must be a CPU list such as 0 or 0,1 or 0-1, got '$cpus'" >&2; exit 2; }
  command -v taskset >/dev/null || { echo "error: --cpus needs taskset (util-linux), which is not installed" >&2; exit 2; }
  taskset -c "$cpus" true 2>/dev/null \
    || { echo "error: --cpus $cpus: not CPUs this machine lets us use ($(nproc) online)" >&2; exit 2; }
  node_wrap=(taskset -c "$cpus")
fi
if [ -n "$rt_priority" ]; then
  { [[ "$rt_priority" =~ ^[0-9]+$ ]] && [ "$rt_priority" -ge 1 ] && [ "$rt_priority" -le 99 ]; } \
    || { echo "error: --rt-priority must be an integer in 1..99, got '$rt_priority'" >&2; exit 2; }
  command -v chrt >/dev/null || { echo "error: --rt-priority needs chrt (util-linux), which is not installed" >&2; exit 2; }
  chrt -f "$rt_priority" true 2>/dev/null \
    || { echo "error: --rt-priority $rt_priority: SCHED_FIFO refused (needs root or CAP_SYS_NICE)" >&2; exit 2; }
  node_wrap+=(chrt -f "$rt_priority")
fi
if $fleet; then
  $group && { echo "error: --fleet and --group-followers: choose one" >&2; exit 2; }
  $record && ! $inprocess && { echo "error: --fleet runs are not recorded (the fleet node has no per-vessel topics to record): add --no-record" >&2; exit 2; }
fi

as_double() {  # as_double OPTION VALUE: a positive number, written as a ROS double ("2" -> "2.0")
  [[ "$2" =~ ^[0-9]*\.?[0-9]+$ ]] || { echo "error: $1 must be a positive number, got '$2'" >&2; exit 2; }
  if [[ "$2" == *.* ]]; then echo "$2"; else echo "$2.0"; fi
}
rate=$(as_double --realtime "$rate") || exit 2
step_timeout=$(as_double --step-timeout "$step_timeout") || exit 2
startup_timeout=$(as_double --startup-timeout "$startup_timeout") || exit 2
split=$(as_double --split-bag "$split") || exit 2
progress=$(as_double --progress-period "$progress") || exit 2
awk -v s="$progress" 'BEGIN { exit !(s <= 3600) }' \
  || { echo "error: --progress-period must be at most 3600 s, got '$progress'" >&2; exit 2; }
source "$HERE/env.sh"
source "$HERE/domain.sh"
unset USV_PARENT_PID            # set below, for the nodes this script starts (not for --in-process)
scenario="$(realpath -m "$scenario")"
info="$(python -m usv_sim.check_scenario "$scenario")" || exit 2
rec_topics_p=()
if [ -n "$record_topics" ]; then
  { $record && ! $inprocess; } || { echo "error: --record-topics is for a recorded run (not with --no-record or --in-process)" >&2; exit 2; }
  python -m usv_formation.bag.topics "$scenario" "$record_topics" >/dev/null || exit 2
  rec_topics_p=(-p "topics_regex:='${record_topics//\'/\'\'}'")    # a YAML string, whatever REGEX holds
fi
name=$(echo "$info" | awk 'NR==1 {print $2}')
default_lvtd=$(echo "$info" | awk 'NR==1 {print $3}')
lvtd_suffix=""
if [ ${#lvtd_args[@]} -gt 0 ]; then
  [ "${lvtd_args[1]}" = "lvtd:=false" ] && lvtd_suffix="_nolvtd"
elif [ "$default_lvtd" = nolvtd ]; then lvtd_suffix="_nolvtd"; fi
out="${out:-$ROOT/runs/${name}${lvtd_suffix}_ros}"
mkdir -p "$out/logs" || { echo "error: --out $out: cannot create folder" >&2; exit 2; }
out="$(realpath "$out")"
rm -f "$out/metrics.json"

[ -n "${ROS_DOMAIN_ID:-}" ] || take_free_domain || exit 1
export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
# one DDS participant per process: the simulator, the leader, the followers' processes, the recorder
if $inprocess; then n_proc=1
else
  n_proc=$(echo "$info" | awk '$2 == "follower"' | wc -l)          # one process per follower
  if $group || $fleet; then n_proc=1; fi
  $fleet_leader || n_proc=$((n_proc + 1))                            # the leader
  $record && n_proc=$((n_proc + 1))                                  # the recorder
  n_proc=$((n_proc + 1))                                             # the simulator
fi
transport_why=""
if [ "$transport" = auto ]; then
  # shared memory is a little faster for a few processes; with many, it has hung at start-up
  # (Fast DDS #6485, docs/reliability.md), and UDP is as fast from about 10 followers on
  if [ "$n_proc" -gt 20 ]; then transport=udp; else transport=shm; fi
  transport_why=" (auto: $n_proc processes)"
fi
if [ "$transport" = udp ]; then
  if [ "$n_proc" -gt 120 ]; then
    if [ -n "$transport_why" ]; then
      echo "error: $n_proc processes: more than the 120 that UDP discovery reaches (scripts/fastdds_udp.xml), and shared memory hangs with many (docs/reliability.md): use --group-followers or --fleet, or choose --transport shm"
    else
      echo "error: --transport udp: $n_proc processes, more than the 120 its discovery reaches (scripts/fastdds_udp.xml): use --group-followers or --fleet"
    fi >&2
    exit 2
  fi
  export FASTRTPS_DEFAULT_PROFILES_FILE="$HERE/fastdds_udp.xml" ROS_AUTOMATIC_DISCOVERY_RANGE=SYSTEM_DEFAULT
fi
if $inprocess; then
  $realtime && { echo "error: --in-process runs lock-step only" >&2; exit 2; }
  $lowlat && { echo "error: --low-latency is for runs across processes, not --in-process" >&2; exit 2; }
  inproc_lvtd=(); [ "${lvtd_args[1]:-}" = "lvtd:=false" ] && inproc_lvtd=(--no-lvtd)
  inproc_fleet=(); $fleet && inproc_fleet=(--fleet); $fleet_leader && inproc_fleet+=(--fleet-leader)
  echo "[run] scenario $name in one process, domain $ROS_DOMAIN_ID, executor $executor" >&2
  exec "${node_wrap[@]}" python -m usv_formation.inprocess "$scenario" "${inproc_lvtd[@]}" --out "$out" --executor "$executor" "${inproc_fleet[@]}"
fi

bin_sim="$ROOT/ros2_ws/install/usv_sim/lib/usv_sim/simulator"
bin_leader="$ROOT/ros2_ws/install/usv_formation/lib/usv_formation/leader"
bin_follower="$ROOT/ros2_ws/install/usv_formation/lib/usv_formation/follower"
bin_followers="$ROOT/ros2_ws/install/usv_formation/lib/usv_formation/followers"
bin_recorder="$ROOT/ros2_ws/install/usv_formation/lib/usv_formation/recorder"
bin_fleet="$ROOT/ros2_ws/install/usv_formation/lib/usv_formation/fleet"
# every process started below ends when this script does, even by SIGKILL: each asks Linux
# for a SIGTERM when its parent dies (usv_sim/parent.py), and a reaper that outlives a killed
# script SIGKILLs, 5 s later, what SIGTERM did not end (a process hung inside Fast DDS)
export USV_PARENT_PID=$$
pidfile="$(mktemp "${TMPDIR:-/tmp}/usv_run_pids.XXXXXX")"
( trap '' INT TERM HUP
  while kill -0 "$USV_PARENT_PID" 2>/dev/null; do sleep 1; done
  sleep 5
  while read -r p; do kill -KILL "$p" 2>/dev/null || true; done < "$pidfile"
  rm -f "$pidfile" ) </dev/null >/dev/null 2>&1 &
reaper_pid=$!
disown "$reaper_pid"      # not a job of ours: bash would report its SIGKILL by cleanup as "Killed"
pids=() names=()
interrupted=false
stop_within() {  # stop_within SECONDS PID...: SIGINT, then SIGKILL what still runs after SECONDS (returns 1 then)
  local secs="$1" pid; shift
  for pid in "$@"; do kill -INT "$pid" 2>/dev/null || true; done
  for _ in $(seq 1 $((secs * 10))); do
    local alive=0
    for pid in "$@"; do kill -0 "$pid" 2>/dev/null && alive=1; done
    [ "$alive" = 0 ] && return 0
    sleep 0.1
  done
  for pid in "$@"; do kill -KILL "$pid" 2>/dev/null || true; done
  return 1
}
cleanup() { stop_within 5 "${pids[@]}" || true; kill -KILL "$reaper_pid" 2>/dev/null || true; rm -f "$pidfile"; }
on_signal() { interrupted=true; echo "[run] interrupted: stopping every node" >&2; cleanup; exit 130; }
trap on_signal INT TERM
trap cleanup EXIT

start() {  # start NAME LOGFILE CMD...
  local nm="$1" log="$2"; shift 2
  "$@" >"$log" 2>&1 &
  pids+=($!); names+=("$nm"); echo $! >> "$pidfile"
}
if $lowlat; then
  start cpu_latency "$out/logs/cpu_latency.log" python -m usv_sim.cpu_latency
  for _ in $(seq 1 100); do
    grep -q '^holding' "$out/logs/cpu_latency.log" 2>/dev/null && break
    kill -0 "${pids[-1]}" 2>/dev/null || break
    sleep 0.1
  done
  grep -q '^holding' "$out/logs/cpu_latency.log" 2>/dev/null \
    || { cat "$out/logs/cpu_latency.log" >&2; echo "error: --low-latency: could not hold the CPUs awake" >&2; exit 2; }
fi
echo "[run] scenario $name, domain $ROS_DOMAIN_ID, transport $transport$transport_why, executor $executor, $( $realtime && echo "real time x$rate" || echo lock-step ); logs in $out/logs" >&2
lockstep_p=(-p lockstep:=true); $realtime && lockstep_p=(-p lockstep:=false)
rec_pid="" wait_rec=false
if $record; then
  bag="$out/$name${lvtd_suffix}.mcap"
  rm -f "$bag" "${bag%.mcap}"_[0-9]*.mcap
  start recorder "$out/logs/recorder.log" "${recorder_prio[@]}" "$bin_recorder" --executor "$executor" --ros-args \
    -p scenario:="$scenario" -p path:="$bag" -p max_bag_duration_s:="$split" "${rec_topics_p[@]}" "${lvtd_args[@]}"
  rec_pid=${pids[-1]}; wait_rec=true
fi
while read -r vname role; do
  case "$role" in
    leader) $fleet_leader && continue
            start "$vname" "$out/logs/$vname.log" "${node_wrap[@]}" "$bin_leader" --executor "$executor" --ros-args \
              -r __ns:=/"$vname" -p scenario:="$scenario" "${lvtd_args[@]}" "${lockstep_p[@]}" -p use_sim_time:=true ;;
    follower) { $group || $fleet; } && continue
              start "$vname" "$out/logs/$vname.log" "${node_wrap[@]}" "$bin_follower" --executor "$executor" --ros-args \
              -r __ns:=/"$vname" -p scenario:="$scenario" "${lvtd_args[@]}" "${lockstep_p[@]}" -p use_sim_time:=true ;;
  esac
done < <(echo "$info" | tail -n +2)
if $fleet; then
  with_leader=(); $fleet_leader && with_leader=(--with-leader)
  start fleet "$out/logs/fleet.log" "${node_wrap[@]}" "$bin_fleet" --executor "$executor" "${with_leader[@]}" --ros-args \
    -p scenario:="$scenario" "${lvtd_args[@]}" "${lockstep_p[@]}" -p use_sim_time:=true
fi
if $group; then
  start followers "$out/logs/followers.log" "${node_wrap[@]}" "$bin_followers" --executor "$executor" --ros-args \
    -p scenario:="$scenario" "${lvtd_args[@]}" "${lockstep_p[@]}" -p use_sim_time:=true
fi
sim_lvtd=(); [ ${#lvtd_args[@]} -gt 0 ] && sim_lvtd=("${lvtd_args[@]}")
"${node_wrap[@]}" "$bin_sim" --executor "$executor" --ros-args -p scenario:="$scenario" "${sim_lvtd[@]}" \
  -p metrics_path:="$out/metrics.json" -p realtime:=$realtime -p rate:="$rate" \
  -p step_timeout_s:="$step_timeout" -p startup_timeout_s:="$startup_timeout" -p progress_period_s:="$progress" -p wait_for_recorder:=$wait_rec > >(tee "$out/logs/simulator.log" >&2) 2>&1 &
sim_pid=$!
pids+=($sim_pid); names+=(simulator); echo "$sim_pid" >> "$pidfile"

set +e
wait "$sim_pid"; sim_rc=$?
if [ -n "$rec_pid" ]; then
  # the recorder finalizes by itself once it holds every step; give it 10 s, then ask it to
  # (SIGINT: it finalizes within 2 s), and 5 s later kill it: one hung on its way out (in
  # Fast DDS's shutdown, say) must not hang the run
  for _ in $(seq 1 100); do kill -0 "$rec_pid" 2>/dev/null || break; sleep 0.1; done
  stop_within 5 "$rec_pid" \
    || echo "[run] warning: the recorder had not exited 5 s after SIGINT: killed it (a bag it finalized is whole: see 'wrote' in $out/logs/recorder.log)" >&2
  wait "$rec_pid"; rec_rc=$?
  [ "$rec_rc" -eq 0 ] || echo "[run] warning: the recorder exited with $rec_rc (see $out/logs/recorder.log)" >&2
fi
set -e
# Controllers must still be alive at the end; one that died early is a failure.
failed=()
for i in "${!pids[@]}"; do
  [ "${pids[$i]}" = "$sim_pid" ] && continue
  [ "${pids[$i]}" = "$rec_pid" ] && continue
  if ! kill -0 "${pids[$i]}" 2>/dev/null; then
    set +e; wait "${pids[$i]}"; rc=$?; set -e
    failed+=("${names[$i]} (exit $rc, see $out/logs/${names[$i]}.log)")
  fi
done
cleanup
trap - EXIT
if [ "$sim_rc" -ne 0 ]; then
  echo "[run] error: the simulator exited with $sim_rc (see $out/logs/simulator.log)" >&2
  [ ${#failed[@]} -gt 0 ] && printf '[run] also stopped early: %s\n' "${failed[@]}" >&2
  exit "$sim_rc"
fi
if [ ${#failed[@]} -gt 0 ]; then
  printf '[run] error: node stopped before the end: %s\n' "${failed[@]}" >&2
  exit 1
fi
# the summary; then, in lock-step, if a vessel missed steps (a node alive but silent: zero
# thrust for it meanwhile), the run is not the graph asked for: exit 1, as for a node that
# died. In real time a command that ages out is part of the mode (a warning only).
set +e
python - "$out/metrics.json" "$realtime" <<'PY'
import json, sys
from usv_sim.core.metrics import most_missed, summary_table
m = json.load(open(sys.argv[1]))
print(summary_table(m))
missed = most_missed(m)
if missed:
    names = ", ".join(f"{v} {n}" for v, n in missed[:10]) + (", ..." if len(missed) > 10 else "")
    lockstep = sys.argv[2] != "true"
    print(f"[run] {'error' if lockstep else 'warning'}: degraded: {len(missed)} vessel(s) missed steps, zero thrust "
          f"given meanwhile ({names})", file=sys.stderr)
    sys.exit(1 if lockstep else 0)
PY
degraded=$?
set -e
[ -n "$rec_pid" ] && ! [[ "$split" =~ ^0*\.?0*$ ]] && bag="${bag%.mcap}_*.mcap (a split bag; read as $bag)"
echo "[run] wrote $out/metrics.json${rec_pid:+ and $bag}" >&2
exit "$degraded"
