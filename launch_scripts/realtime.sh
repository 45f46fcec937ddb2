#!/usr/bin/env bash
# The paper's experiment over ROS 2 in REAL TIME: gimbal_sim at wall-clock
# pace (mode:=realtime) and gimbal_controller on its own 1 kHz timer
# (trigger:=timer), driven by gimbal_experiment --transport ros --realtime.
# Takes about 6 x (duration + 1) s. Extra arguments go to gimbal_experiment.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
root="$(dirname "$here")"
if [ "${GIMBAL_DEMO_INSIDE:-}" != 1 ]; then
  (cd "$root" && cargo build --release --quiet --bins)
  export GIMBAL_DEMO_INSIDE=1
  if "$here/netns-run" true 2>/dev/null; then
    exec "$here/netns-run" "$0" "$@"
  fi
  echo "realtime: no network namespace available; confining DDS to loopback" >&2
  export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
fi
export ROS_DOMAIN_ID="${ROS_DOMAIN_ID:-18}" ROS_DISTRO="${ROS_DISTRO:-kilted}"
bin="$root/target/release"
params="${GIMBAL_PARAMS:-$root/params/realtime.yaml}"
logs="$(mktemp -d)"
"$bin/gimbal_sim" --ros-args --params-file "$params" -p mode:=realtime > "$logs/sim.log" 2>&1 &
sim=$!
"$bin/gimbal_controller" --ros-args --params-file "$params" > "$logs/controller.log" 2>&1 &
ctl=$!
cleanup() {
  kill -INT "$sim" "$ctl" 2>/dev/null || true
  wait "$sim" "$ctl" 2>/dev/null || true
}
trap cleanup EXIT
status=0
"$bin/gimbal_experiment" --transport ros --realtime --params "$params" "$@" || status=$?
if [ "$status" != 0 ]; then
  echo "--- gimbal_sim log" >&2; tail -n 20 "$logs/sim.log" >&2
  echo "--- gimbal_controller log" >&2; tail -n 20 "$logs/controller.log" >&2
fi
exit "$status"
