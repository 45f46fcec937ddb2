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
here="$(cd "$(dirname "$0")" && pwd)"
root="$(dirname "$here")"
if [ "${GIMBAL_DEMO_INSIDE:-}" != 1 ]; then
  (cd "$root" && cargo build --release --quiet --bins)
  export GIMBAL_DEMO_INSIDE=1
  if "$here/netns-run" true 2>/dev/null; then
    exec "$here/netns-run" "$0" "$@"
  fi
  echo "demo: no network namespace available; confining DDS to loopback" >&2
  export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
fi
export ROS_DOMAIN_ID="${ROS_DOMAIN_ID:-17}" ROS_DISTRO="${ROS_DISTRO:-kilted}"
bin="$root/target/release"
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
  echo "--- gimbal_sim log" >&2; tail -n 20 "$logs/sim.log" >&2
  echo "--- gimbal_controller log" >&2; tail -n 20 "$logs/controller.log" >&2
fi
exit "$status"
