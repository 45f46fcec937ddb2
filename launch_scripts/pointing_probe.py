"""Real-time pointing probe (rclpy): against a running gimbal_sim (mode
realtime) and gimbal_controller, for each controller, ramps the angle
setpoint to each pose, lets it settle, and measures the RMS of the
payload's true inertial rate from ~/truth/payload_rate.

    python3 pointing_probe.py [--settle 3] [--measure 8] [--json out.json]
"""

from __future__ import annotations

import argparse
import json
import math
import threading
import time

import rclpy
from geometry_msgs.msg import Vector3Stamped
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

POSES = [('level', 0.0, 0.0), ('pitch -45', 0.0, -45.0), ('pitch -90 (nadir)', 0.0, -90.0),
         ('pitch +30', 0.0, 30.0), ('roll +30', 30.0, 0.0)]
RAMP_DPS = 30.0


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument('--settle', type=float, default=3.0)
    ap.add_argument('--measure', type=float, default=8.0)
    ap.add_argument('--controllers', default='fsmc,pi')
    ap.add_argument('--json')
    args = ap.parse_args()
    rclpy.init()
    node = rclpy.create_node('pointing_probe')
    ex = SingleThreadedExecutor()
    ex.add_node(node)
    stop = threading.Event()
    threading.Thread(target=lambda: [ex.spin_once(timeout_sec=0.05) for _ in iter(stop.is_set, True)],
                     daemon=True).start()
    lock = threading.Lock()
    samples: list[tuple[float, float, float, float]] = []

    def on_truth(m):
        with lock:
            samples.append((time.monotonic(), m.vector.x, m.vector.y, m.vector.z))

    node.create_subscription(Vector3Stamped, '/gimbal_sim/truth/payload_rate', on_truth,
                             QoSProfile(depth=2000, reliability=ReliabilityPolicy.RELIABLE,
                                        history=HistoryPolicy.KEEP_LAST))
    sp = node.create_publisher(Vector3Stamped, '/setpoint/angle', QoSProfile(depth=10,
                               reliability=ReliabilityPolicy.RELIABLE))
    setp = node.create_client(SetParameters, '/gimbal_controller/set_parameters')
    if not setp.wait_for_service(timeout_sec=20.0):
        raise SystemExit('gimbal_controller/set_parameters not available')
    t_wait = time.monotonic()
    while time.monotonic() - t_wait < 20.0:
        with lock:
            if samples:
                break
        time.sleep(0.1)
    else:
        raise SystemExit('no ~/truth/payload_rate from gimbal_sim')

    current = [0.0, 0.0]

    def send(roll, pitch):
        m = Vector3Stamped()
        m.header.stamp = node.get_clock().now().to_msg()
        m.vector.x, m.vector.y, m.vector.z = math.radians(roll), math.radians(pitch), 0.0
        sp.publish(m)

    def ramp_to(roll, pitch):
        r0, p0 = current
        n = max(1, int(max(abs(roll - r0), abs(pitch - p0)) / RAMP_DPS / 0.02))
        for k in range(1, n + 1):
            send(r0 + (roll - r0) * k / n, p0 + (pitch - p0) * k / n)
            time.sleep(0.02)
        current[:] = [roll, pitch]

    def hold(seconds):
        t_end = time.monotonic() + seconds
        while time.monotonic() < t_end:
            send(*current)
            time.sleep(0.05)

    def set_controller(kind):
        req = SetParameters.Request()
        req.parameters = [Parameter(name='controller', value=ParameterValue(type=ParameterType.PARAMETER_STRING,
                                                                           string_value=kind))]
        fut = setp.call_async(req)
        t0 = time.monotonic()
        while not fut.done() and time.monotonic() - t0 < 5.0:
            time.sleep(0.02)
        res = fut.result() if fut.done() else None
        if res is None or not res.results[0].successful:
            raise SystemExit(f'set controller:={kind} failed: {res}')

    results = []
    for kind in args.controllers.split(','):
        set_controller(kind)
        ramp_to(0.0, 0.0)
        hold(2.0)
        for name, roll, pitch in POSES:
            ramp_to(roll, pitch)
            hold(args.settle)
            t0 = time.monotonic()
            hold(args.measure)
            t1 = time.monotonic()
            with lock:
                win = [s for s in samples if t0 <= s[0] <= t1]
                samples.clear()
            rms = [math.degrees(math.sqrt(sum(s[i] ** 2 for s in win) / max(1, len(win)))) for i in (1, 2, 3)]
            results.append({'controller': kind, 'pose': name, 'roll_deg': roll, 'pitch_deg': pitch,
                            'rate_rms_dps': rms, 'samples': len(win)})
            print(f'{kind:5} {name:18} payload-rate RMS x {rms[0]:.3f} y {rms[1]:.3f} z {rms[2]:.3f} deg/s '
                  f'(worst {max(rms):.3f}, {len(win)} samples)', flush=True)
        ramp_to(0.0, 0.0)
    print()
    print(f'{"pose":18} {"FSMC worst":>11} {"x level":>8} {"PI worst":>10} {"x level":>8}  FSMC<PI')
    by = {(r['controller'], r['pose']): max(r['rate_rms_dps']) for r in results}
    for name, _, _ in POSES:
        f, p = by.get(('fsmc', name)), by.get(('pi', name))
        fl, pl = by.get(('fsmc', 'level')), by.get(('pi', 'level'))
        if None in (f, p, fl, pl):
            continue
        print(f'{name:18} {f:11.3f} {f / fl:8.2f} {p:10.3f} {p / pl:8.2f}  {"yes" if f < p else "NO"}')
    if args.json:
        with open(args.json, 'w') as fh:
            json.dump({'pointing_realtime': results, 'settle_s': args.settle, 'measure_s': args.measure}, fh, indent=1)
    stop.set()
    node.destroy_node()
    rclpy.shutdown()


if __name__ == '__main__':
    main()
