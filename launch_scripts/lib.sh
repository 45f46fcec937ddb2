# Sourced by the launch scripts: build the release binaries, then re-run the
# calling script inside a private network namespace (netns-run) so DDS never
# leaves the machine, or, where no namespace can be made, confine DDS to
# loopback (ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST, honoured by our nodes).
#
#   . "$(dirname "$0")/lib.sh"; gimbal_enter_private_network "$0" "$@"
gimbal_here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
gimbal_root="$(dirname "$gimbal_here")"
gimbal_bin="$gimbal_root/target/release"

gimbal_enter_private_network() {
  local script="$1"
  shift
  if [ "${GIMBAL_DEMO_INSIDE:-}" != 1 ]; then
    (cd "$gimbal_root" && cargo build --release --quiet --bins)
    export GIMBAL_DEMO_INSIDE=1
    if "$gimbal_here/netns-run" true 2>/dev/null; then
      exec "$gimbal_here/netns-run" "$script" "$@"
    fi
    echo "$(basename "$script"): no network namespace available; confining DDS to loopback" >&2
    export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
  fi
  export ROS_DISTRO="${ROS_DISTRO:-kilted}"
}

# Prints the tail of each log given, for a failed run.
gimbal_show_logs() {
  local f
  for f in "$@"; do
    echo "--- $(basename "$f")" >&2
    tail -n 20 "$f" >&2
  done
}
