#!/usr/bin/env bash
# Soak across hosts (not in CI): gimbal_controller on `vehicle`, gimbal_sim
# (real time) on `platform`, and on `ground` the rclpy monitor plus
# gimbal_experiment --realtime (the azimuth tracking command under the
# paper's base disturbance) for SOAK_S seconds (default 1800), over the
# three-namespace harness of hosts.sh. Needs root.
#
#   launch_scripts/hosts_soak.sh [OUT_DIR]     (default: a new directory under /tmp)
#
# Every minute: RSS (VmRSS, RssAnon) of both nodes. At the end OUT_DIR holds
# soak.csv (per minute: RSS, loop period p50/p99/max so far, deadline misses,
# late IMU samples and stale steps in the minute, tracking IAE of the
# minute), soak.svg (RSS and IAE over time), the nodes' smaps at minutes 1,
# 10, 20, 30 and the logs; the summary is printed.
#
# SOAK_LOSS_PCT=N drops N % of the UDP packets in and out of the vehicle
# host (its controller's link; nftables, as hosts.sh loss) for the whole run.
# SOAK_HOGS=N:ON:OFF starves the machine on purpose: N CPU hogs (busy
# loops) run for ON s, then none for OFF s, over and over (e.g. 2:20:40, a
# third of the time both cores taken). The experiment's count of reliable
# ~/truth samples lost (`... samples lost in real time`, none when absent)
# and the controller's deadline misses are in the summary.
#
# SOAK_KINEMATICS=jacobian|paper is the mapping the experiment sets on the
# controller (default jacobian, as params/realtime.yaml ships).
#
# SOAK_HEAPTRACK=ctl|sim|both runs that node under heaptrack (the trace in
# OUT_DIR/heaptrack.NODE.*; `heaptrack_print -M OUT.massif TRACE` gives the
# heap over time by allocation site). RSS is then the node's own process
# (heaptrack's wrapper script is not counted), heaptrack's bookkeeping included.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
root="$(dirname "$here")"
[ "$(id -u)" = 0 ] || { echo "hosts_soak.sh: needs root (network namespaces)" >&2; exit 1; }
soak="${SOAK_S:-1800}"
out="${1:-$(mktemp -d /tmp/gimbal_soak.XXXXXX)}"
mkdir -p "$out"
export GIMBAL_HOSTS_PREFIX="${GIMBAL_HOSTS_PREFIX:-gs}"
export ROS_DOMAIN_ID="${ROS_DOMAIN_ID:-21}" ROS_DISTRO="${ROS_DISTRO:-kilted}"
params="${GIMBAL_PARAMS:-$root/params/realtime.yaml}"
bin="$root/target/release"
py="$root/.venv/bin/python"
(cd "$root" && cargo build --release --quiet --bins)
h="$here/hosts.sh"
"$h" up
loss_pct="${SOAK_LOSS_PCT:-0}"
[[ "$loss_pct" =~ ^[0-9]+$ ]] && [ "$loss_pct" -le 100 ] || { echo "hosts_soak.sh: SOAK_LOSS_PCT must be an integer 0..100, got '$loss_pct'" >&2; exit 1; }
hogs="${SOAK_HOGS:-}"
if [ -n "$hogs" ] && ! [[ "$hogs" =~ ^[0-9]+:[0-9]+:[0-9]+$ ]]; then
  echo "hosts_soak.sh: SOAK_HOGS must be N:ON:OFF (hogs, seconds on, seconds off), got '$hogs'" >&2
  exit 1
fi
pids=() # our children, waited for
sig=()  # what gets SIGINT: the nodes themselves (not heaptrack's script) and the rest
cleanup() {
  local p i
  for p in "${sig[@]}"; do kill -INT "$p" 2>/dev/null || true; done
  for p in "${sig[@]}"; do
    for i in $(seq 100); do kill -0 "$p" 2>/dev/null || break; sleep 0.1; done
  done
  # The hog loop is a background subshell, which ignores SIGINT: TERM.
  [ -z "${hog_loop:-}" ] || kill -TERM "$hog_loop" 2>/dev/null || true
  for p in "${pids[@]}"; do kill -INT "$p" 2>/dev/null || true; done
  for p in "${pids[@]}"; do wait "$p" 2>/dev/null || true; done
  "$h" down
}
trap cleanup EXIT
case "${SOAK_HEAPTRACK:-}" in
  "" | ctl | sim | both) ;;
  *) echo "hosts_soak.sh: SOAK_HEAPTRACK must be ctl, sim or both, got '$SOAK_HEAPTRACK'" >&2; exit 1 ;;
esac
traced() { # NODE: the command prefix that runs NODE (under heaptrack if asked)
  case "${SOAK_HEAPTRACK:-}" in
    "$1" | both) command -v heaptrack >/dev/null || { echo "hosts_soak.sh: heaptrack not found" >&2; exit 1; }
      echo "heaptrack -o $out/heaptrack.$1" ;;
  esac
}
node_pid() { # PID COMM: PID, or its descendant named COMM (under heaptrack the node is a child of its script)
  local i p q todo
  for i in $(seq 50); do
    todo=("$1")
    while [ ${#todo[@]} -gt 0 ]; do
      p="${todo[0]}"
      todo=("${todo[@]:1}")
      [ "$(cat "/proc/$p/comm" 2>/dev/null)" = "$2" ] && { echo "$p"; return; }
      for q in $(pgrep -P "$p"); do todo+=("$q"); done
    done
    sleep 0.1
  done
  echo "hosts_soak.sh: no process $2 under $1" >&2
  echo "$1"
}
# shellcheck disable=SC2046 # traced's output is words on purpose
"$h" exec platform $(traced sim) "$bin/gimbal_sim" --ros-args --params-file "$params" -p mode:=realtime > "$out/sim.log" 2>&1 &
sim=$!
pids+=("$sim")
# shellcheck disable=SC2046
"$h" exec vehicle $(traced ctl) "$bin/gimbal_controller" --ros-args --params-file "$params" > "$out/controller.log" 2>&1 &
ctl=$!
pids+=("$ctl")
if [ -x "$py" ]; then
  "$h" exec ground "$py" "$here/ground_monitor.py" "$out/ground.csv" > "$out/ground.log" 2>&1 &
  pids+=("$!")
else
  echo "hosts_soak.sh: no $py (python3 -m venv .venv && .venv/bin/pip install -r tests/interop/requirements.txt): no per-minute diagnostics" >&2
fi
# The nodes themselves (comm is cut at 15 characters).
ctl="$(node_pid "$ctl" gimbal_controll)"
sim="$(node_pid "$sim" gimbal_sim)"
sig=("$ctl" "$sim")
sample() { # minute: wall s, VmRSS and RssAnon (kB) of both nodes, the 1-minute load average
  local p
  printf '%s,%s' "$1" "$(date +%s.%N)"
  for p in "$ctl" "$sim"; do
    printf ',%s,%s' "$(awk '/^VmRSS/ {print $2}' "/proc/$p/status" 2>/dev/null || echo nan)" \
      "$(awk '/^RssAnon/ {print $2}' "/proc/$p/status" 2>/dev/null || echo nan)"
  done
  printf ',%s\n' "$(cut -d' ' -f1 /proc/loadavg)"
}
sleep 5
[ "$loss_pct" = 0 ] || "$h" loss vehicle "$loss_pct"
if [ -n "$hogs" ]; then
  IFS=: read -r hog_n hog_on hog_off <<<"$hogs"
  (
    trap 'kill $(jobs -p) 2>/dev/null; exit 0' INT TERM
    while true; do
      for _ in $(seq "$hog_n"); do timeout "$hog_on" sh -c 'while :; do :; done' & done
      wait
      sleep "$hog_off" & wait $!
    done
  ) &
  hog_loop=$!
  pids+=("$hog_loop")
fi
echo "minute,wall_s,ctl_rss_kb,ctl_anon_kb,sim_rss_kb,sim_anon_kb,load1" > "$out/rss.csv"
# --kinematics: the experiment sets the controller's mapping; its default is
# the paper's pairing (for the tables), which loses the payload once the
# roll and pitch joints move far (a starved stretch can push them there).
# The soak runs what params/realtime.yaml ships, the Jacobian, unless
# SOAK_KINEMATICS says otherwise.
"$h" exec ground "$bin/gimbal_experiment" --transport ros --realtime --params "$params" --controller fsmc \
  --adaptation bounded --axes azimuth --kinematics "${SOAK_KINEMATICS:-jacobian}" --duration "$soak" \
  --json "$out/soak.json" > "$out/experiment.txt" 2>&1 &
exp=$!
pids+=("$exp")
t0=$(date +%s)
sample 0 >> "$out/rss.csv"
m=1
while kill -0 "$exp" 2>/dev/null; do
  sleep 1
  if [ $(($(date +%s) - t0)) -ge $((m * 60)) ]; then
    sample "$m" >> "$out/rss.csv"
    # Which mappings grow: the full smaps of both nodes now and then.
    case "$m" in 1 | 10 | 20 | 30) cp "/proc/$ctl/smaps" "$out/ctl.smaps.$m" 2>/dev/null || true
      cp "/proc/$sim/smaps" "$out/sim.smaps.$m" 2>/dev/null || true ;;
    esac
    m=$((m + 1))
  fi
done
status=0
wait "$exp" || status=$?
cleanup
trap - EXIT
echo "soak: ${soak} s real time across hosts (experiment exit $status), params $(basename "$params"), ${loss_pct} % loss on the vehicle's link, CPU hogs ${hogs:-none} (N:on s:off s), kinematics ${SOAK_KINEMATICS:-jacobian}, output in $out"
lost="$(grep -h "samples lost in real time" "$out/experiment.txt" || true)"
echo "reliable ~/truth: ${lost:-no sample lost}"
grep -h "loop period over the run\|inputs over the run" "$out/controller.log" | sed 's/^\[[^]]*\] */controller: /' || true
python3 "$here/soak_report.py" "$out"
exit "$status"
