"""Check 6: the full loop with rclpy in the middle.

gimbal_sim (real time) <-> rclpy relay <-> gimbal_controller (timer, 1 kHz):
/sim/imu -> /imu, /sim/joint_states -> /joint_states, /effort -> /sim/effort,
same types and QoS, copied as serialized bytes. The payload must stay
stabilized against the default base disturbance (2π·cos(2πt) °/s on every
axis), and must not be without the controller.
"""

from __future__ import annotations

import math
import os
import pathlib
import sys

import pytest
from geometry_msgs.msg import Vector3Stamped
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger

from interop_support import ROOT, RT_PRIORITY, FileRecord, wait_for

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


def max_abs(samples, t0, t1):
    sel = [w for t, w in samples if t0 <= t <= t1]
    return len(sel), [max((abs(w[i]) for w in sel), default=float('nan')) for i in range(3)]


class Runs:
    """The truth samples, decoded incrementally and split into runs (sim time restarts at 0 on ~/reset)."""

    def __init__(self, truth):
        self.truth = truth
        self.done = 0
        self.runs = [[]]

    def update(self) -> list:
        msgs = self.truth.msgs()
        for raw in msgs[self.done:]:
            m = deserialize_message(raw, Vector3Stamped)
            t = m.header.stamp.sec + m.header.stamp.nanosec * 1e-9
            if self.runs[-1] and t < self.runs[-1][-1][0]:
                self.runs.append([])
            self.runs[-1].append((t, (m.vector.x / DEG, m.vector.y / DEG, m.vector.z / DEG)))
        self.done = len(msgs)
        return self.runs

    def last_t(self) -> float:
        r = self.update()[-1]
        return r[-1][0] if r else 0.0


# Only the real-time set: with a relay in the loop the latency is one to two
# periods and more, under which the reference set's narrow boundary layer
# (phi = 0.5 deg/s, paper law) chatters on pitch (README "Real time"); that
# is a property of the gains, not of interoperability, and made this check
# fail under load.
@pytest.mark.parametrize('params_file,window_s', [('params/realtime.yaml', 6.0)], ids=['realtime.yaml-7s'])
def test_payload_stabilized_through_an_rclpy_relay(launch, peer, tmp_path, params_file, window_s):
    """Timing comes from the data (truth stamps = simulation time since the
    run started), never from when a Python process happens to see a message:

    1. run 1, no controller: the baseline (max over t >= 0.3 s, at least 1 s);
    2. start the controller, wait until non-zero efforts reach /sim/effort;
    3. `/gimbal_controller/reset` (adaptive gains and integrators to their
       initial values) and `/gimbal_sim/reset` (back to t = 0, payload still)
       with the loop closed: run 2, a fresh start of both, must stay within
       the limit over [SETTLE_S, SETTLE_S + window_s].

    The relay and a recorder (truth, /sim/effort to files) are separate rclpy
    processes (relay.py): recording 1 kHz topics in this interpreter made the
    relay's latency jitter by 5-15 ms and, on a loaded machine, fell seconds
    behind. The recorder runs below the loop's real-time priority.
    """
    truth_file, effort_file = tmp_path / 'truth.rec', tmp_path / 'sim_effort.rec'
    recorder = launch('recorder', raw_args=[
        f'record=geometry_msgs/msg/Vector3Stamped:/gimbal_sim/truth/payload_rate:reliable:{truth_file}',
        f'record=sensor_msgs/msg/JointState:/sim/effort:reliable:{effort_file}',
    ], program=[sys.executable, str(RELAY)], realtime=max(1, RT_PRIORITY - 5))
    relay = launch('relay', raw_args=ROUTES, program=[sys.executable, str(RELAY)], realtime=True)
    for p in (recorder, relay):
        wait_for(lambda: 'ready' in p.output(), 10.0, f'{p.binary} to start', lambda: p.describe())
    sim = launch('gimbal_sim', '-p', 'mode:=realtime', '-r', 'imu:=/sim/imu', '-r', 'joint_states:=/sim/joint_states',
                 '-r', 'effort:=/sim/effort', realtime=True)
    runs = Runs(FileRecord(truth_file))
    efforts = FileRecord(effort_file)
    engaged_from = [0]

    def engaged():
        msgs = efforts.msgs()
        for raw in msgs[engaged_from[0]:]:
            if any(deserialize_message(raw, JointState).effort):
                return True
        engaged_from[0] = len(msgs)
        return False

    def where():
        rs = runs.update()
        return (f'{sum(map(len, rs))} truth samples in {len(rs)} runs, last stamp {runs.last_t():.3f} s; '
                f'{sim.describe()}; {relay.describe()}; {recorder.describe()}')

    # 1. Baseline: the plant alone, the payload dragged along by the base.
    def baseline_ready():
        r = runs.update()[0]
        return r and r[-1][0] >= 1.3 and r[-1][0] - max(r[0][0], 0.3) >= 1.0
    wait_for(baseline_ready, 15.0, '1 s of truth from gimbal_sim (run 1)', where)
    n_base, base_max = max_abs(runs.update()[0], 0.3, 1e9)
    assert n_base >= 500, f'only {n_base} truth samples in the baseline'

    # 2. Close the loop.
    ctl_args = ['--params-file', str(ROOT / params_file)] if params_file else []
    ctl = launch('gimbal_controller', *ctl_args, realtime=True)
    wait_for(engaged, 10.0, 'non-zero efforts relayed to /sim/effort', lambda: f'{ctl.describe()}; {where()}')

    # 3. Restart both under control.
    for node in ('gimbal_controller', 'gimbal_sim'):
        reset = peer.node.create_client(Trigger, f'/{node}/reset')
        r = peer.call(reset, Trigger.Request(), what=f'/{node}/reset')
        assert r.success, r

    def run2_done():
        rs = runs.update()
        return len(rs) >= 2 and rs[-1][-1][0] >= SETTLE_S + window_s
    wait_for(run2_done, 20.0 + 2 * window_s, f'{SETTLE_S + window_s} s of truth after /gimbal_sim/reset', where)
    n, ctl_max = max_abs(runs.update()[-1], SETTLE_S, SETTLE_S + window_s)
    assert n >= 0.75 * window_s * 1000, f'only {n} truth samples in the {window_s} s window (1 kHz expected)'
    relay.stop()
    counts = relay_counts(relay)
    for src in ('/sim/imu', '/sim/joint_states', '/effort'):
        assert counts.get(src, 0) >= 0.75 * (SETTLE_S + window_s) * 1000, f'relay counts {counts}: {relay.tail()}'
    print(f'loop: baseline max {base_max} °/s, controlled max {ctl_max} °/s; relay {relay_latency(relay)}')
    assert all(m < LIMIT_DEG_S for m in ctl_max), (
        f'payload not stabilized: max |ω| (x, y, z) = {[round(m, 3) for m in ctl_max]} °/s over '
        f'[{SETTLE_S}, {SETTLE_S + window_s}] s of a run under control (limit {LIMIT_DEG_S} °/s); '
        f'without it {[round(m, 3) for m in base_max]} °/s; relay latency: {relay_latency(relay)}; '
        f'load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores')
    assert max(base_max) > 3 * LIMIT_DEG_S, (
        f'without the controller the payload is already still ({base_max} °/s): the check proves nothing')
