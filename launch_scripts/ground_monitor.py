#!/usr/bin/env python3
"""The ground station of the multi-host harness: an rclpy node (ROS 2 Kilted,
Fast DDS) that watches /diagnostics and the controller's ~/sliding_surface
and writes what arrived, as CSV lines, to OUT (flushed per line):

    diag,<wall s>,<level>,<name>,<key>=<value>;...   one line per status (commas in values become spaces)
    surface,<wall s>,<count>,<max |s|>                 every 100 ms: samples since the last line

    ground_monitor.py OUT [--controller /gimbal_controller] [--seconds S]

Run it with the interop venv's python on the ground host:
    launch_scripts/hosts.sh exec ground .venv/bin/python launch_scripts/ground_monitor.py /tmp/ground.csv
It exits on SIGINT/SIGTERM or after --seconds.
"""

from __future__ import annotations

import argparse
import math
import signal
import sys
import time


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('out')
    ap.add_argument('--controller', default='/gimbal_controller')
    ap.add_argument('--seconds', type=float, default=0.0, help='stop after S s (0: run until a signal)')
    a = ap.parse_args()

    import rclpy
    from rclpy.qos import QoSProfile, ReliabilityPolicy, HistoryPolicy
    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import Vector3Stamped

    rclpy.init()
    node = rclpy.create_node('ground_monitor')
    out = open(a.out, 'w', buffering=1)
    surface = {'n': 0, 'max': 0.0}

    def on_diag(msg):
        now = time.time()
        for s in msg.status:
            kv = ';'.join(f'{k.key}={k.value.replace(",", " ")}' for k in s.values)
            level = s.level if isinstance(s.level, int) else int.from_bytes(s.level, 'little')
            out.write(f'diag,{now:.3f},{level},{s.name.replace(",", " ")},{kv}\n')

    def on_surface(msg):
        surface['n'] += 1
        m = max(abs(msg.vector.x), abs(msg.vector.y), abs(msg.vector.z))
        if math.isfinite(m):
            surface['max'] = max(surface['max'], m)
        else:
            surface['max'] = math.inf

    def flush_surface():
        out.write(f'surface,{time.time():.3f},{surface["n"]},{surface["max"]:.6g}\n')
        surface['n'], surface['max'] = 0, 0.0

    reliable = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST)
    # A ground station over a radio link asks for no repairs of the 1 kHz surface.
    best_effort = QoSProfile(depth=50, reliability=ReliabilityPolicy.BEST_EFFORT, history=HistoryPolicy.KEEP_LAST)
    node.create_subscription(DiagnosticArray, '/diagnostics', on_diag, reliable)
    node.create_subscription(Vector3Stamped, f'{a.controller}/sliding_surface', on_surface, best_effort)
    node.create_timer(0.1, flush_surface)

    stop = {'now': False}

    def on_signal(*_):
        stop['now'] = True

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    t_end = time.monotonic() + a.seconds if a.seconds > 0 else math.inf
    out.write(f'start,{time.time():.3f}\n')
    while not stop['now'] and time.monotonic() < t_end:
        rclpy.spin_once(node, timeout_sec=0.05)
    out.close()
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
