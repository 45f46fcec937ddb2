#!/usr/bin/env bash
# The simulated stabilization demo over ROS 2: starts gimbal_sim (lockstep)
# and gimbal_controller (one step per sample), runs the paper's experiment
# through them with gimbal_experiment --transport ros, prints Tables 1 and 2,
# then stops the nodes. Extra arguments go to gimbal_experiment
# (e.g. --json out.json --plots plots --duration 5).
#
# DDS stays on this machine: inside a private network namespace when
# possible (launch_scripts/netns-run), else confined to loopback.
set -euo pipefail
. "$(dirname "$0")/lib.sh"
gimbal_enter_private_network "$0" "$@"
root="$gimbal_root"
export ROS_DOMAIN_ID="${ROS_DOMAIN_ID:-17}"
bin="$gimbal_bin"
params="${GIMBAL_PARAMS:-$root/params/default.yaml}"
logs="$(mktemp -d)"
"$bin/gimbal_sim" --ros-args --params-file "$params" -p autostart:=false > "$logs/sim.log" 2>&1 &
sim=$!
"$bin/gimbal_controller" --ros-args --params-file "$params" -p trigger:=sample -p setpoint_sync:=true > "$logs/controller.log" 2>&1 &
ctl=$!
cleanup() {
  kill -INT "$sim" "$ctl" 2>/dev/null || true
  wait "$sim" "$ctl" 2>/dev/null || true
}
trap cleanup EXIT
status=0
"$bin/gimbal_experiment" --transport ros --params "$params" "$@" || status=$?
if [ "$status" != 0 ]; then
  gimbal_show_logs "$logs/sim.log" "$logs/controller.log"
fi
exit "$status"
