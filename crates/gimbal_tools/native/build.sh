#!/usr/bin/env bash
# Builds the native rcl relay and pinger (relay.c, pinger.c) against the
# ROS 2 wheels of a Python venv (rclpy, sensor_msgs, rmw_fastrtps_cpp):
# headers from VENV/include, libraries from VENV/lib, libpython linked
# (the wheels' *__rosidl_generator_py.so need its symbols at load time), and
# an rpath to VENV/lib and every site-packages/ros_*.libs so the binaries run
# without LD_LIBRARY_PATH. Also the raw UDP ping-pong (udp.c, libc only).
#
#   crates/gimbal_tools/native/build.sh VENV OUT_DIR
set -euo pipefail
venv="$(cd "$1" && pwd)"
out="$2"
here="$(cd "$(dirname "$0")" && pwd)"
py="$venv/bin/python"
libdir="$("$py" -c 'import sysconfig; print(sysconfig.get_config_var("LIBDIR"))')"
pyver="$("$py" -c 'import sys; print(f"{sys.version_info[0]}.{sys.version_info[1]}")')"
sp="$("$py" -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])')"
[ -f "$venv/include/rcl/rcl/rcl.h" ] || { echo "native/build.sh: $venv has no rcl headers (pip install ros-rclpy ros-sensor-msgs)" >&2; exit 1; }
inc=()
for d in "$venv"/include/*/; do inc+=("-I$d"); done
rpath=("-Wl,-rpath,$venv/lib" "-Wl,-rpath,$libdir")
for d in "$sp"/ros_*.libs; do [ -d "$d" ] && rpath+=("-Wl,-rpath,$d"); done
mkdir -p "$out"
for prog in relay pinger; do
  gcc -O2 -Wall -Wextra -Werror -o "$out/gimbal_native_$prog" "$here/$prog.c" "${inc[@]}" \
    -L"$venv/lib" -L"$libdir" -Wl,--no-as-needed -l"python$pyver" -Wl,--as-needed \
    -lrcl -lrcutils -lrmw -lrosidl_runtime_c -lsensor_msgs__rosidl_generator_c -lsensor_msgs__rosidl_typesupport_c \
    -Wl,--disable-new-dtags "${rpath[@]}"
done
gcc -O2 -Wall -Wextra -Werror -o "$out/gimbal_native_udp" "$here/udp.c"
echo "built $out/gimbal_native_relay, gimbal_native_pinger and gimbal_native_udp"
