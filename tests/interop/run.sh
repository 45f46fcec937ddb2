#!/usr/bin/env bash
# The interop suite: the real rclpy (ROS 2 Kilted, Fast DDS) as the peer of
# gimbal_controller and gimbal_sim. See tests/interop/README.md.
#
#   tests/interop/run.sh [PYTEST ARGS...]      e.g. tests/interop/run.sh -k qos -x
#
# Outside the namespace (network allowed): create .venv if missing and install
# tests/interop/requirements.txt, build the release binaries if missing, build
# the interface package interfaces/gimbal_fsmc with cmake and the PyPI ament/
# rosidl wheels (msgbuild.py; cached in tests/interop/.build by content hash).
# Inside launch_scripts/netns-run (no network; multicast loopback only, so DDS
# never leaves the machine): pytest.
#
# Environment: INTEROP_REBUILD=1 rebuilds the binaries even if present;
# INTEROP_DOMAIN_BASE (default 50) is the first ROS_DOMAIN_ID (one per test).
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
root="$(cd "$here/../.." && pwd)"
cd "$root"

venv="$root/.venv"
if [ ! -x "$venv/bin/python" ]; then
  echo "interop: creating $venv" >&2
  python3 -m venv "$venv"
fi
if ! "$venv/bin/python" -m pip install -q --disable-pip-version-check -r "$here/requirements.txt"; then
  echo "interop: pip install -r tests/interop/requirements.txt failed (network needed the first time)" >&2
  exit 1
fi

bins=(gimbal_controller gimbal_sim gimbal_mavlink)
need_build=${INTEROP_REBUILD:-0}
for b in "${bins[@]}"; do
  [ -x "$root/target/release/$b" ] || need_build=1
done
if [ "$need_build" = 1 ]; then
  echo "interop: cargo build --release --bins" >&2
  cargo build --release --bins
fi
for b in "${bins[@]}"; do
  if [ ! -x "$root/target/release/$b" ]; then
    echo "interop: target/release/$b missing after the build" >&2
    exit 1
  fi
done

# The interface package (gimbal_fsmc.msg.ControllerState for rclpy; gcc/g++
# needed). About 30 s the first time, nothing when cached.
"$venv/bin/python" "$here/msgbuild.py" >/dev/null

exec "$root/launch_scripts/netns-run" "$venv/bin/python" -m pytest -q "$here" "$@"
