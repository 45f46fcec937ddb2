"""Check 6: the full loop with rclpy in the middle.

gimbal_sim (real time) <-> rclpy relay <-> gimbal_controller (timer, 1 kHz):
/sim/imu -> /imu, /sim/joint_states -> /joint_states, /effort -> /sim/effort,
same types and QoS, copied as serialized bytes. The payload must stay
stabilized against the default base disturbance (2π·cos(2πt) °/s on every
axis), and must not be without the controller.
"""

from __future__ import annotations

import math
import pathlib
import sys

from geometry_msgs.msg import Vector3Stamped
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState

from interop_support import reliable, wait_for

DEG = math.pi / 180.0
SETTLE_S = 1.0
WINDOW_S = 2.0
LIMIT_DEG_S = 1.0


RELAY = pathlib.Path(__file__).resolve().parent / 'relay.py'
ROUTES = [
    'sensor_msgs/msg/Imu:/sim/imu:/imu:best_effort',
    'sensor_msgs/msg/JointState:/sim/joint_states:/joint_states:best_effort',
    'sensor_msgs/msg/JointState:/effort:/sim/effort:reliable:lat',
]


def relay_counts(proc) -> dict:
    """Message counts the relay printed when it stopped."""
    out = {}
    for line in proc.output().splitlines():
        parts = line.split()
        if len(parts) == 2 and parts[0].startswith('/') and parts[1].isdigit():
            out[parts[0]] = int(parts[1])
    return out


def relay_latency(proc) -> str:
    """The relay's 'latency SRC p50 p99 max' lines (ms): IMU stamp -> effort through the relay."""
    lines = [ln.split() for ln in proc.output().splitlines() if ln.startswith('latency ')]
    return '; '.join(f'{p[1]} sim->controller->relay p50 {p[2]} p99 {p[3]} max {p[4]} ms' for p in lines) or 'n/a'


def payload_rates(truth):
    """[(stamp s, (wx, wy, wz) °/s)] from the raw truth messages received so far."""
    out = []
    for raw in truth.msgs():
        m = deserialize_message(raw, Vector3Stamped)
        t = m.header.stamp.sec + m.header.stamp.nanosec * 1e-9
        out.append((t, (m.vector.x / DEG, m.vector.y / DEG, m.vector.z / DEG)))
    return out


def last_stamp(truth) -> float:
    raw = truth.last()
    if raw is None:
        return 0.0
    m = deserialize_message(raw, Vector3Stamped)
    return m.header.stamp.sec + m.header.stamp.nanosec * 1e-9


def max_abs(samples, t0, t1):
    sel = [w for t, w in samples if t0 <= t <= t1]
    return len(sel), [max((abs(w[i]) for w in sel), default=float('nan')) for i in range(3)]


def test_payload_stabilized_through_an_rclpy_relay(launch, peer):
    sim = launch('gimbal_sim', '-p', 'mode:=realtime', '-r', 'imu:=/sim/imu', '-r', 'joint_states:=/sim/joint_states',
                 '-r', 'effort:=/sim/effort', realtime=True)
    truth = peer.record(Vector3Stamped, '/gimbal_sim/truth/payload_rate', reliable(20000), raw=True)
    # The relay is a separate rclpy process (see relay.py): sharing this
    # interpreter with the 1 kHz truth recording adds 5-15 ms of jitter.
    relay = launch('relay', raw_args=ROUTES, program=[sys.executable, str(RELAY)], realtime=True)
    # The truth sample current when the first non-zero effort reaches the
    # simulator's topic (both callbacks run in the same spin thread): control
    # starts there (before it, the controller answers with zero efforts).
    control_start = {}

    def on_sim_effort(raw):
        if 'truth' not in control_start and any(deserialize_message(raw, JointState).effort):
            control_start['truth'] = truth.last()
    peer.node.create_subscription(JointState, '/sim/effort', on_sim_effort, reliable(10), raw=True)

    # Baseline: the plant alone (no controller yet), the payload dragged by the base.
    wait_for(lambda: truth.count() >= 1300, 10.0, '1.3 s of truth from gimbal_sim',
             lambda: f'{truth.count()} truth samples; {sim.describe()}; {relay.describe()}')
    base = payload_rates(truth)
    t_first = base[0][0]
    n_base, base_max = max_abs(base, t_first + 0.3, t_first + 1.3)
    assert n_base >= 500, f'only {n_base} truth samples in the baseline second'

    ctl = launch('gimbal_controller', realtime=True)
    wait_for(lambda: control_start.get('truth') is not None, 10.0, 'the first non-zero effort relayed to /sim/effort',
             lambda: f'{ctl.describe()}; {relay.describe()}')
    raw = control_start['truth']
    m = deserialize_message(raw, Vector3Stamped)
    t_on = m.header.stamp.sec + m.header.stamp.nanosec * 1e-9  # truth time when control started
    wait_for(lambda: last_stamp(truth) >= t_on + SETTLE_S + WINDOW_S, 10.0,
             f'{SETTLE_S + WINDOW_S} s of truth after the controller started',
             lambda: f'{truth.count()} truth samples; {relay.describe()}')
    rates = payload_rates(truth)
    n, ctl_max = max_abs(rates, t_on + SETTLE_S, t_on + SETTLE_S + WINDOW_S)
    assert n >= 0.75 * WINDOW_S * 1000, f'only {n} truth samples in the {WINDOW_S} s window (1 kHz expected)'
    relay.stop()
    counts = relay_counts(relay)
    for src in ('/sim/imu', '/sim/joint_states', '/effort'):
        assert counts.get(src, 0) >= 0.75 * (SETTLE_S + WINDOW_S) * 1000, f'relay counts {counts}: {relay.tail()}'
    print(f'loop: baseline max {base_max} °/s, controlled max {ctl_max} °/s; relay {relay_latency(relay)}')
    assert all(m < LIMIT_DEG_S for m in ctl_max), (
        f'payload not stabilized: max |ω| (x, y, z) = {[round(m, 3) for m in ctl_max]} °/s over '
        f'[{SETTLE_S}, {SETTLE_S + WINDOW_S}] s after the controller started (limit {LIMIT_DEG_S} °/s); '
        f'without it {[round(m, 3) for m in base_max]} °/s; relay latency: {relay_latency(relay)}')
    assert max(base_max) > 3 * LIMIT_DEG_S, (
        f'without the controller the payload is already still ({base_max} °/s): the check proves nothing')
    peer.check_errors()
