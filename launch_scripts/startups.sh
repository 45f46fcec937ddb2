#!/usr/bin/env bash
# Discovery at start-up, measured: N fresh start-ups of the lockstep pair
# (gimbal_sim + gimbal_controller, each run on its own ROS_DOMAIN_ID) with a
# 1 s lockstep experiment right after. Prints, per run, how long after its
# readers were created gimbal_experiment had matched every writer and
# service of both nodes, then the distribution and the failures.
#
#   launch_scripts/startups.sh [N]     (default 200; runs inside a private
#                                       network namespace like demo.sh)
set -euo pipefail
. "$(dirname "$0")/lib.sh"
gimbal_enter_private_network "$0" "$@"
root="$gimbal_root"
bin="$gimbal_bin"
n="${1:-200}"
params="$root/params/default.yaml"
logs="$(mktemp -d)"
times="$logs/discovery_ms.txt"
: > "$times"
failures=0
reruns=0
for i in $(seq 1 "$n"); do
  export ROS_DOMAIN_ID=$(( 20 + i % 200 ))
  "$bin/gimbal_sim" --ros-args --params-file "$params" -p autostart:=false > "$logs/sim.log" 2>&1 &
  sim=$!
  "$bin/gimbal_controller" --ros-args --params-file "$params" -p trigger:=sample -p setpoint_sync:=true \
    > "$logs/controller.log" 2>&1 &
  ctl=$!
  t0=$(date +%s%N)
  if "$bin/gimbal_experiment" --transport ros --params "$params" --duration 1 --axes pitch --controller fsmc \
      > "$logs/exp.log" 2>&1; then
    ms=$(grep -o 'matched [0-9]* ms' "$logs/exp.log" | grep -o '[0-9]*' | tail -1)
    # A lockstep run that lost samples is run again by the experiment.
    reruns=$((reruns + $(grep -c 'running it again' "$logs/exp.log" || true)))
    echo "${ms:-nan}" >> "$times"
    printf 'run %3d (domain %3d): matched after %s ms, run took %d ms\n' "$i" "$ROS_DOMAIN_ID" "${ms:-?}" \
      $(( ($(date +%s%N) - t0) / 1000000 ))
  else
    failures=$((failures + 1))
    echo "run $i (domain $ROS_DOMAIN_ID): FAILED"
    tail -5 "$logs/exp.log"
    cp "$logs/exp.log" "$logs/failed_$i.log"
  fi
  kill -INT "$sim" "$ctl" 2>/dev/null || true
  wait "$sim" "$ctl" 2>/dev/null || true
done
echo "lockstep runs the experiment ran again (samples lost): $reruns"
python3 - "$times" "$n" "$failures" <<'EOF'
import sys
v = sorted(float(x) for x in open(sys.argv[1]) if x.strip() and x.strip() != 'nan')
n, failures = int(sys.argv[2]), int(sys.argv[3])
q = lambda p: v[min(len(v) - 1, int(p * len(v)))] if v else float('nan')
print(f"{len(v)} of {n} start-ups matched every writer and service ({failures} failed); "
      f"discovery ms: min {q(0):.0f}, median {q(0.5):.0f}, p90 {q(0.9):.0f}, p99 {q(0.99):.0f}, max {v[-1] if v else float('nan'):.0f}; "
      f"over 5000 ms: {sum(x > 5000 for x in v)}")
EOF
echo "logs: $logs"
