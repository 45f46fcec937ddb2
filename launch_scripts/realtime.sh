#!/usr/bin/env bash
# The paper's experiment over ROS 2 in REAL TIME: gimbal_sim at wall-clock
# pace (mode:=realtime) and gimbal_controller stepping once per IMU sample
# the moment it arrives (trigger:=sample, the choice when the IMU comes at the
# control rate; GIMBAL_TRIGGER=timer runs it on its own 1 kHz timer instead),
# driven by gimbal_experiment --transport ros --realtime, which prints the
# loop delay distribution of each run. Takes about 6 x (duration + 1) s.
# Extra arguments go to gimbal_experiment.
set -euo pipefail
. "$(dirname "$0")/lib.sh"
gimbal_enter_private_network "$0" "$@"
root="$gimbal_root"
export ROS_DOMAIN_ID="${ROS_DOMAIN_ID:-18}"
bin="$gimbal_bin"
params="${GIMBAL_PARAMS:-$root/params/realtime.yaml}"
logs="$(mktemp -d)"
"$bin/gimbal_sim" --ros-args --params-file "$params" -p mode:=realtime > "$logs/sim.log" 2>&1 &
sim=$!
"$bin/gimbal_controller" --ros-args --params-file "$params" -p "trigger:=${GIMBAL_TRIGGER:-sample}" > "$logs/controller.log" 2>&1 &
ctl=$!
cleanup() {
  kill -INT "$sim" "$ctl" 2>/dev/null || true
  wait "$sim" "$ctl" 2>/dev/null || true
}
trap cleanup EXIT
status=0
"$bin/gimbal_experiment" --transport ros --realtime --params "$params" "$@" || status=$?
cleanup
trap - EXIT
if [ "$status" != 0 ]; then
  gimbal_show_logs "$logs/sim.log" "$logs/controller.log"
fi
# The controller's own account of its loop over the whole run.
grep -h "loop period over the run\|inputs over the run" "$logs/controller.log" | sed 's/^\[[^]]*\] */gimbal_controller: /' || true
exit "$status"
