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
pids=()
cleanup() {
  for p in "${pids[@]}"; do kill -INT "$p" 2>/dev/null || true; done
  for p in "${pids[@]}"; do wait "$p" 2>/dev/null || true; done
  "$h" down
}
trap cleanup EXIT
"$h" exec platform "$bin/gimbal_sim" --ros-args --params-file "$params" -p mode:=realtime > "$out/sim.log" 2>&1 &
sim=$!
pids+=("$sim")
"$h" exec vehicle "$bin/gimbal_controller" --ros-args --params-file "$params" > "$out/controller.log" 2>&1 &
ctl=$!
pids+=("$ctl")
if [ -x "$py" ]; then
  "$h" exec ground "$py" "$here/ground_monitor.py" "$out/ground.csv" > "$out/ground.log" 2>&1 &
  pids+=("$!")
else
  echo "hosts_soak.sh: no $py (python3 -m venv .venv && .venv/bin/pip install -r tests/interop/requirements.txt): no per-minute diagnostics" >&2
fi
sample() { # minute: wall s, VmRSS and RssAnon (kB) of both nodes
  local p
  printf '%s,%s' "$1" "$(date +%s.%N)"
  for p in "$ctl" "$sim"; do
    printf ',%s,%s' "$(awk '/^VmRSS/ {print $2}' "/proc/$p/status" 2>/dev/null || echo nan)" \
      "$(awk '/^RssAnon/ {print $2}' "/proc/$p/status" 2>/dev/null || echo nan)"
  done
  echo
}
sleep 5
echo "minute,wall_s,ctl_rss_kb,ctl_anon_kb,sim_rss_kb,sim_anon_kb" > "$out/rss.csv"
"$h" exec ground "$bin/gimbal_experiment" --transport ros --realtime --params "$params" --controller fsmc \
  --adaptation bounded --axes azimuth --duration "$soak" --json "$out/soak.json" > "$out/experiment.txt" 2>&1 &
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
echo "soak: ${soak} s real time across hosts (experiment exit $status), params $(basename "$params"), output in $out"
grep -h "loop period over the run\|inputs over the run" "$out/controller.log" | sed 's/^\[[^]]*\] */controller: /' || true
python3 "$here/soak_report.py" "$out"
exit "$status"
