"""Latency of service calls from rclpy clients created just before their call.

Starts gimbal_controller (or gimbal_sim), then makes N calls, each from a new
client in one long-lived rclpy node (alternating get_parameters,
set_parameters, ~/enable, ~/reset; for gimbal_sim ~/run of a 20 ms real-time
run and ~/reset), and prints a latency histogram and the calls over 1 s. Not a test
(pytest does not collect it): the measurement behind the service servers'
wait for a new client's reply reader (docs/ros2-notes.md), run inside
launch_scripts/netns-run:

    launch_scripts/netns-run .venv/bin/python tests/interop/fresh_clients.py \
        --calls 400 --domain 61 [--node sim] [--bin-dir target/release]
"""

from __future__ import annotations

import argparse
import os
import pathlib
import sys
import time

HERE = pathlib.Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

import interop_support  # noqa: E402
from interop_support import NodeProcess, Peer, wait_for  # noqa: E402

BUCKETS_MS = [5, 10, 20, 50, 100, 200, 500, 1000, 2000, 3000, 4000, 5000]


def positive_int(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f'--calls: not an integer: {text!r}')
    if v < 1:
        raise argparse.ArgumentTypeError(f'--calls must be >= 1, got {v}')
    return v


def domain(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f'--domain: not an integer: {text!r}')
    if not 0 <= v <= 232:
        raise argparse.ArgumentTypeError(f'--domain must be in 0..=232, got {v}')
    return v


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--calls', type=positive_int, default=400)
    ap.add_argument('--domain', type=domain, default=61)
    ap.add_argument('--node', choices=['controller', 'sim'], default='controller')
    ap.add_argument('--bin-dir', type=pathlib.Path, default=interop_support.BIN,
                    help='directory holding gimbal_controller / gimbal_sim (default target/release)')
    ap.add_argument('--verbose', action='store_true', help='print the send time of each call over 1 s')
    ap.add_argument('--timeout', type=float, default=10.0, help='per-call limit in s (default 10)')
    a = ap.parse_args()
    if os.environ.get('NETNS_RUN_INSIDE') != '1':
        print('run inside launch_scripts/netns-run', file=sys.stderr)
        return 2
    binary = a.bin_dir / f'gimbal_{a.node}'
    if not binary.exists():
        print(f'--bin-dir: {binary} does not exist', file=sys.stderr)
        return 2
    if not a.timeout > 0:
        print(f'--timeout must be > 0, got {a.timeout}', file=sys.stderr)
        return 2

    from rcl_interfaces.msg import Parameter as RosParameter, ParameterValue
    from rcl_interfaces.srv import GetParameters, SetParameters
    from std_srvs.srv import SetBool, Trigger

    if a.node == 'controller':
        ros_args = []
        node = '/gimbal_controller'
        kinds = [
            (GetParameters, f'{node}/get_parameters', GetParameters.Request(names=['rate_hz'])),
            (SetParameters, f'{node}/set_parameters', SetParameters.Request(parameters=[RosParameter(
                name='imu_timeout_s', value=ParameterValue(type=3, double_value=0.05))])),
            (SetBool, f'{node}/enable', SetBool.Request(data=True)),
            (Trigger, f'{node}/reset', Trigger.Request()),
        ]
    else:
        ros_args = ['-p', 'mode:=realtime', '-p', 'scenario.duration_s:=0.02', '-p', 'autostart:=false']
        kinds = [(Trigger, '/gimbal_sim/run', Trigger.Request()), (Trigger, '/gimbal_sim/reset', Trigger.Request())]
    ctl = NodeProcess(binary.name, ros_args, a.domain, program=[str(binary)])
    peer = Peer(a.domain, name='fresh_clients')
    try:
        for _, name, _ in kinds:
            wait_for(lambda n=name: n in peer.services(), 20.0, f'{name} in the graph')
        time.sleep(1.0)
        lat, missed = [], []
        for i in range(a.calls):
            srv_type, name, req = kinds[i % len(kinds)]
            client = peer.node.create_client(srv_type, name)
            try:
                if not client.wait_for_service(timeout_sec=5.0):
                    missed.append((i, name, 'not available'))
                    continue
                t0, wall0 = time.monotonic(), time.time()
                fut = client.call_async(req)
                while not fut.done() and time.monotonic() - t0 < a.timeout:
                    time.sleep(0.0005)
                if fut.done() and fut.exception() is None:
                    lat.append((time.monotonic() - t0, i, name, wall0))
                else:
                    missed.append((i, name, 'no reply'))
            finally:
                peer.node.destroy_client(client)
        xs = sorted(x for x, _, _, _ in lat)
        if xs:
            print(f'{len(xs)} answered of {a.calls}; p50 {xs[len(xs) // 2] * 1e3:.1f} ms, '
                  f'p99 {xs[min(len(xs) - 1, int(0.99 * len(xs)))] * 1e3:.1f} ms, max {xs[-1] * 1e3:.1f} ms')
        lo = 0
        for hi in BUCKETS_MS + [float('inf')]:
            n = sum(1 for x in xs if lo <= x * 1e3 < hi)
            print(f'  [{lo:>5} ms, {hi:>5} ms): {n}')
            lo = hi
        slow = [(i, name.rsplit('/', 1)[-1], round(x, 3)) for x, i, name, _ in lat if x > 1.0]
        print(f'over 1 s: {len(slow)} {slow}')
        print(f'unanswered: {len(missed)} {missed[:10]}')
        if a.verbose:
            for x, i, name, wall in lat:
                if x > 1.0:
                    print(f'  call {i} {name}: sent at {wall:.6f} (epoch s), {x * 1e3:.1f} ms')
        try:
            print(f'load average {os.getloadavg()[0]:.1f}')
        except OSError:
            pass
        return 0 if not missed else 1
    finally:
        peer.close()
        ctl.stop(timeout=5.0)
        ctl.close()


if __name__ == '__main__':
    sys.exit(main())
