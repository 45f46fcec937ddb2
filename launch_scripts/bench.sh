#!/usr/bin/env bash
# gimbal_fsmc's performance figures in one run (docs/performance.md): builds
# the release binaries, then runs gimbal_bench inside a private network
# namespace (launch_scripts/netns-run: loopback only, no DDS packet leaves
# the machine). Takes about 3 minutes.
#
#   launch_scripts/bench.sh [OUT.json [gimbal_bench options...]]
#   launch_scripts/bench.sh target/bench.json --only compute,sim
#   launch_scripts/bench.sh target/bench.json --rt-seconds 60 --strict
#
# OUT.json defaults to target/bench.json; the table goes to stdout, progress
# to stderr, the nodes' logs to a directory named at the end.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
root="$(dirname "$here")"
out="${1:-$root/target/bench.json}"
[ $# -gt 0 ] && shift
(cd "$root" && cargo build --release --quiet --bins)
if [ ! -x "$root/.venv/bin/python" ]; then
  echo "bench: no $root/.venv (rclpy) for the relay figure; create it as docs/ros2-notes.md §0 says, or pass --only compute,sim,lockstep,realtime,latency" >&2
fi
export ROS_DISTRO="${ROS_DISTRO:-kilted}"
cd "$root"
exec "$here/netns-run" "$root/target/release/gimbal_bench" --json "$out" "$@"
