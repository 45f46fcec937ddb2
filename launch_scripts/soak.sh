#!/usr/bin/env bash
# Soak: gimbal_sim (real time) and gimbal_controller (1 kHz timer) for
# SOAK_S seconds (default 600) under the paper's base disturbance with the
# azimuth tracking command, driven by gimbal_experiment --realtime. Prints
# RSS at start and end of each node, the controller's loop-period summary
# (p50/p99/max, deadline misses), late/dropped samples, and the tracking
# IAE per 10 s window over time. Not part of the default test run.
set -euo pipefail
. "$(dirname "$0")/lib.sh"
gimbal_enter_private_network "$0" "$@"
root="$gimbal_root"
export ROS_DOMAIN_ID="${ROS_DOMAIN_ID:-19}"
soak="${SOAK_S:-600}"
bin="$gimbal_bin"
params="${GIMBAL_PARAMS:-$root/params/realtime.yaml}"
logs="$(mktemp -d)"
rss() { awk '/VmRSS/ {print $2}' "/proc/$1/status" 2>/dev/null || echo "?"; }
"$bin/gimbal_sim" --ros-args --params-file "$params" -p mode:=realtime > "$logs/sim.log" 2>&1 &
sim=$!
"$bin/gimbal_controller" --ros-args --params-file "$params" > "$logs/controller.log" 2>&1 &
ctl=$!
trap 'kill -INT $sim $ctl 2>/dev/null || true; wait $sim $ctl 2>/dev/null || true' EXIT
sleep 5
rss_sim0=$(rss $sim); rss_ctl0=$(rss $ctl)
"$bin/gimbal_experiment" --transport ros --realtime --params "$params" --controller fsmc --adaptation bounded \
  --axes azimuth --duration "$soak" --json "$logs/soak.json" > "$logs/experiment.txt" 2>&1
rss_sim1=$(rss $sim); rss_ctl1=$(rss $ctl)
kill -INT $ctl; wait $ctl 2>/dev/null || true
kill -INT $sim; wait $sim 2>/dev/null || true
trap - EXIT
echo "soak: ${soak} s real time at 1 kHz (params $(basename "$params"))"
echo "RSS gimbal_controller: ${rss_ctl0} kB at start, ${rss_ctl1} kB at end"
echo "RSS gimbal_sim:        ${rss_sim0} kB at start, ${rss_sim1} kB at end"
grep -h "loop period over the run\|inputs over the run" "$logs/controller.log" | sed 's/^\[[^]]*\] */controller: /'
python3 - "$logs/soak.json" <<'PY'
import json, sys
d = json.load(open(sys.argv[1]))
e = d["runs"][0]["experiments"]["azimuth"]
w = e["tracking_iae_windows"]
print(f"tracking IAE (°/s·s) per 10 s window: first {w[0]:.3f}, median {sorted(w)[len(w)//2]:.3f}, max {max(w):.3f}, last {w[-1]:.3f} over {len(w)} windows")
print("  every 60 s:", " ".join(f"{x:.3f}" for x in w[::6]))
print(f"final max |f| = {max(abs(x) for x in e['final_f']):.3g} N·m, max sigma = {max(e['final_sigma']):.3g}")
PY
echo "logs in $logs"
