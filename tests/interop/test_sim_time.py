"""Check 4: use_sim_time with an rclpy /clock (rosgraph_msgs/msg/Clock) publisher."""

from __future__ import annotations

import threading
import time

import pytest
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, JointState

from interop_support import KnownIssue, best_effort, expect, imu_maker, reliable, stamp_ns, wait_for

SIM_START_NS = 1000 * 1_000_000_000
TICK_S = 0.005  # 200 Hz of simulated time, advancing as fast as wall time


class SimClock:
    """Publishes /clock and an IMU sample stamped with the same simulated time, every tick."""

    def __init__(self, peer):
        self.peer = peer
        self.clock_pub = peer.publisher(Clock, '/clock', reliable(10))
        self.imu_pub = peer.publisher(Imu, '/imu', best_effort())
        self.make_imu = imu_maker((0.01, 0.0, 0.0))
        self.lock = threading.Lock()
        self.now_ns = SIM_START_NS
        self.wall_at_start = time.time_ns()
        self.imu_stamps: set[int] = set()
        self.timer = peer.every(TICK_S, self._tick)

    def _tick(self):
        with self.lock:
            self.now_ns += int(TICK_S * 1e9)
            t = self.now_ns
        stamp = Time(sec=t // 1_000_000_000, nanosec=t % 1_000_000_000)
        self.clock_pub.publish(Clock(clock=stamp))
        m = Imu()
        m.header.stamp = stamp
        self.make_imu(m, 0.0)
        self.imu_pub.publish(m)
        with self.lock:
            self.imu_stamps.add(t)

    def now(self) -> int:
        with self.lock:
            return self.now_ns

    def stamps(self) -> set:
        with self.lock:
            return set(self.imu_stamps)


def test_controller_follows_sim_clock(launch, peer):
    ctl = launch('gimbal_controller', '-p', 'kinematics:=paper', '-p', 'use_sim_time:=true')
    diags = peer.record(DiagnosticArray, '/diagnostics', reliable(10))
    effort = peer.record(JointState, '/effort', reliable(2000))
    clock = SimClock(peer)
    # Diagnostics published after /clock started must carry sim time (about 1000 s), not wall time.
    wait_for(lambda: sum(1 for m in diags.msgs() if stamp_ns(m.header.stamp) > SIM_START_NS) >= 2, 6.0,
             'two /diagnostics messages stamped with the simulated clock',
             lambda: f'stamps {[stamp_ns(m.header.stamp) / 1e9 for m in diags.msgs()]}; {ctl.describe()}')
    wall_ns = time.time_ns()
    for m in diags.msgs():
        s = stamp_ns(m.header.stamp)
        if s <= SIM_START_NS:
            continue  # before the first /clock: sim time 0
        # Within 0.5 s of the sim clock we published around then (1 Hz diagnostics, snapshot lag).
        assert s <= clock.now() and s >= SIM_START_NS, f'diagnostics stamp {s / 1e9} s is not sim time'
        assert abs(s - wall_ns) > 1e17, f'diagnostics stamp {s / 1e9} s is wall time'
    latest = max(stamp_ns(m.header.stamp) for m in diags.msgs())
    assert clock.now() - latest < 1.6e9, (
        f'latest diagnostics stamp {latest / 1e9:.3f} s lags the sim clock {clock.now() / 1e9:.3f} s by > 1.6 s')

    wait_for(lambda: len([m for m in effort.msgs() if stamp_ns(m.header.stamp) in clock.stamps()]) >= 200, 5.0,
             'efforts stamped with our sim-time IMU stamps',
             lambda: f'last effort stamps {[stamp_ns(m.header.stamp) for m in effort.msgs()[-3:]]}')
    fed = [m for m in effort.msgs() if stamp_ns(m.header.stamp) > SIM_START_NS]
    stamps = clock.stamps()
    bad = [stamp_ns(m.header.stamp) for m in fed if stamp_ns(m.header.stamp) not in stamps]
    assert not bad, f'effort stamps that are no IMU stamp: {bad[:5]}'
    assert any(m.effort[1] != 0.0 for m in fed), 'controller never produced a roll effort under sim time'
    peer.check_errors()


# Was a bug (sim_next did not resynchronize after a forward jump of /clock); fixed.
def test_sim_time_steps_once_per_period_of_sim_time(launch, peer):
    launch('gimbal_controller', '-p', 'kinematics:=paper', '-p', 'use_sim_time:=true')
    diags = peer.record(DiagnosticArray, '/diagnostics', reliable(10))
    SimClock(peer)

    def sim_stamped():
        out = []
        for m in diags.msgs():
            s = stamp_ns(m.header.stamp)
            kv = {k.key: k.value for k in m.status[0].values} if m.status else {}
            if s > SIM_START_NS and 'steps' in kv:
                out.append((s, int(kv['steps'])))
        return out

    wait_for(lambda: len(sim_stamped()) >= 3, 6.0, 'three sim-time diagnostics with a step count')
    (s0, n0), (s1, n1) = sim_stamped()[0], sim_stamped()[-1]
    steps_per_sim_s = (n1 - n0) / ((s1 - s0) / 1e9)
    expect(700 <= steps_per_sim_s <= 1300, (
        f'{steps_per_sim_s:.0f} control steps per simulated second (rate_hz = 1000); /clock started at '
        f'{SIM_START_NS / 1e9:.0f} s'))


# Was a bug (the ticker period was fixed at start); fixed.
def test_use_sim_time_switched_off_at_run_time_steps_at_rate_hz(launch, peer):
    from rclpy.parameter import Parameter
    from rclpy.parameter_client import AsyncParameterClient
    launch('gimbal_controller', '-p', 'kinematics:=paper', '-p', 'use_sim_time:=true')
    diags = peer.record(DiagnosticArray, '/diagnostics', reliable(10))
    pc = AsyncParameterClient(peer.node, '/gimbal_controller')
    assert pc.wait_for_services(timeout_sec=10.0)
    r = peer.result(pc.set_parameters([Parameter('use_sim_time', Parameter.Type.BOOL, False)]), 5.0, 'set')
    assert r.results[0].successful, r
    t_set = time.monotonic()

    def wall_stamped():
        out = []
        for t, m in diags.snapshot():
            kv = {k.key: k.value for k in m.status[0].values} if m.status else {}
            if t > t_set + 0.6 and stamp_ns(m.header.stamp) > 1e18 and 'steps' in kv:
                out.append((stamp_ns(m.header.stamp), int(kv['steps'])))
        return out

    wait_for(lambda: len(wall_stamped()) >= 3, 6.0, 'three wall-time diagnostics after use_sim_time := false')
    (s0, n0), (s1, n1) = wall_stamped()[0], wall_stamped()[-1]
    steps_per_s = (n1 - n0) / ((s1 - s0) / 1e9)
    expect(700 <= steps_per_s <= 1300, f'{steps_per_s:.0f} control steps per second after use_sim_time := false')
