#!/usr/bin/env bash
# Pointing in REAL TIME over ROS 2: gimbal_sim (mode:=realtime) and
# gimbal_controller (params/realtime.yaml: Jacobian mapping, 1 kHz timer),
# and an rclpy probe that ramps angle setpoints (setpoint/angle) to level,
# pitch -45, -90 (nadir), +30 and roll +30 for FSMC then PI, and measures the
# payload's true rate RMS from ~/truth/payload_rate. About 2 x 5 x 14 s.
# Needs the Python peer (.venv, see tests/interop/requirements.txt).
# Extra arguments go to the probe (--settle S, --measure S, --json FILE).
set -euo pipefail
. "$(dirname "$0")/lib.sh"
gimbal_enter_private_network "$0" "$@"
root="$gimbal_root"
export ROS_DOMAIN_ID="${ROS_DOMAIN_ID:-19}"
bin="$gimbal_bin"
params="${GIMBAL_PARAMS:-$root/params/realtime.yaml}"
py="${GIMBAL_PYTHON:-$root/.venv/bin/python}"
logs="$(mktemp -d)"
"$bin/gimbal_sim" --ros-args --params-file "$params" -p mode:=realtime -p publish_setpoints:=false > "$logs/sim.log" 2>&1 &
sim=$!
"$bin/gimbal_controller" --ros-args --params-file "$params" > "$logs/controller.log" 2>&1 &
ctl=$!
cleanup() {
  kill -INT "$sim" "$ctl" 2>/dev/null || true
  wait "$sim" "$ctl" 2>/dev/null || true
}
trap cleanup EXIT
status=0
RMW_IMPLEMENTATION=rmw_fastrtps_cpp "$py" "$gimbal_here/pointing_probe.py" "$@" || status=$?
cleanup
trap - EXIT
if [ "$status" != 0 ]; then
  gimbal_show_logs "$logs/sim.log" "$logs/controller.log"
fi
grep -h "loop period over the run\|inputs over the run" "$logs/controller.log" | sed 's/^\[[^]]*\] */gimbal_controller: /' || true
exit "$status"
