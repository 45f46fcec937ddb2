"""Check 2: data both ways between rclpy and gimbal_controller (default timer trigger, 1 kHz)."""

from __future__ import annotations

import math
import time

import pytest
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import Vector3Stamped
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import Float64MultiArray

from interop_support import (JOINTS, OK, STALE, Feeder, align, all_finite, best_effort, imu_maker,
                             joint_state_maker, level_of, reliable, stamp_ns, vector_maker, wait_for)

IMU_PERIOD = 0.005  # 200 Hz; the controller steps at 1 kHz on its own timer
IMU_TIMEOUT_S = 0.05  # imu_timeout_s default
CONTROL_PERIOD = 0.001


def controller_status(arr):
    for s in arr.status:
        if 'gimbal_controller' in s.name:
            return s
    return None


def values(status) -> dict:
    return {kv.key: kv.value for kv in status.values}


def fed_efforts(rec, imu_stamps: set):
    """Efforts from the first one computed from one of our IMU samples on."""
    msgs = rec.msgs()
    for i, m in enumerate(msgs):
        if stamp_ns(m.header.stamp) in imu_stamps:
            return msgs[i:]
    return []


def test_imu_joint_states_setpoint_in_effort_commands_diagnostics_surface_out(launch, peer):
    ctl = launch('gimbal_controller')
    effort = peer.record(JointState, '/effort', reliable(2000))
    commands = peer.record(Float64MultiArray, '/effort_commands', reliable(2000))
    diags = peer.record(DiagnosticArray, '/diagnostics', reliable(10))
    surface = peer.record(Vector3Stamped, '/gimbal_controller/sliding_surface', reliable(100))
    Feeder(peer, JointState, '/joint_states', best_effort(), IMU_PERIOD, joint_state_maker())
    Feeder(peer, Vector3Stamped, '/setpoint/rate', reliable(), 0.02, vector_maker())
    # A small, varying roll rate: efforts change every step (so sequences can be
    # aligned exactly) and stay well inside the 1 N·m limit (level OK, not WARN).
    imu = Feeder(peer, Imu, '/imu', best_effort(), IMU_PERIOD,
                 imu_maker(lambda t: (0.002 * math.sin(2 * math.pi * 2 * t), 0.0, 0.0)))

    wait_for(lambda: len(fed_efforts(effort, imu.stamps())) >= 600, 10.0,
             'efforts computed from our IMU samples on /effort',
             lambda: f'{effort.count()} efforts, {len(imu.stamps())} IMU sent; {ctl.describe()}')
    fed = fed_efforts(effort, imu.stamps())
    stamps = imu.stamps()
    for m in fed:
        assert list(m.name) == JOINTS, f'effort names {list(m.name)} != joints {JOINTS}'
        assert len(m.effort) == 3 and all_finite(m.effort), f'bad effort {list(m.effort)}'
        assert max(abs(e) for e in m.effort) <= 1.0, f'effort beyond 1 N·m: {list(m.effort)}'
        assert stamp_ns(m.header.stamp) in stamps, (
            f'effort stamp {stamp_ns(m.header.stamp)} is not the stamp of any IMU sample we sent')
    assert any(m.effort[1] != 0.0 for m in fed), 'roll effort never moved'

    # effort_commands: the same efforts, same steps, joints order.
    a = align([tuple(m.effort) for m in effort.msgs()], [tuple(c.data) for c in commands.msgs()],
              max_shift=300, min_overlap=200)
    assert a is not None, (
        'no alignment makes /effort_commands equal /effort step for step: '
        f'{[tuple(m.effort) for m in effort.msgs()[-3:]]} vs {[tuple(c.data) for c in commands.msgs()[-3:]]}')
    assert all(len(c.data) == 3 for c in commands.msgs())

    # /diagnostics: our status, OK while fed, with key values.
    t_fed = time.monotonic()
    arr = diags.wait_match(lambda a: (s := controller_status(a)) is not None and level_of(s) == OK
                           and s.message == 'running', 4.0, 'an OK "running" diagnostics status', t0=t_fed - 0.5)
    st = controller_status(arr)
    kv = values(st)
    for key in ('rate_hz', 'controller', 'enabled', 'imu_age_s', 'steps', 'stale_steps', 'loop_period_p50_s',
                'deadline_misses', 'steps_published', 'publish_failures'):
        assert key in kv, f'diagnostics key {key!r} missing; have {sorted(kv)}'
    assert kv['controller'] == 'fsmc' and kv['enabled'] == 'true', kv
    assert float(kv['imu_age_s']) < IMU_TIMEOUT_S, kv
    assert 'gimbal_controller' in st.name, st.name

    # ~/sliding_surface (decimated, payload x, y, z): only x moves.
    surface.wait_count(10, 3.0)
    s_fed = [m for m in surface.msgs() if stamp_ns(m.header.stamp) in stamps]
    assert len(s_fed) >= 5, f'only {len(s_fed)} sliding_surface messages carry our IMU stamps'
    for m in s_fed:
        v = (m.vector.x, m.vector.y, m.vector.z)
        assert all_finite(v) and v[1] == 0.0 and v[2] == 0.0, f'sliding surface {v} (only x should move)'
    assert any(m.vector.x != 0.0 for m in s_fed)
    peer.check_errors()


@pytest.mark.parametrize('axis,joint', [(0, 'roll_joint'), (1, 'pitch_joint'), (2, 'azimuth_joint')],
                         ids=['x-roll', 'y-pitch', 'z-azimuth'])
def test_positive_payload_rate_gives_negative_effort_on_its_joint_only(launch, peer, axis, joint):
    launch('gimbal_controller')
    effort = peer.record(JointState, '/effort', reliable(2000))
    Feeder(peer, Vector3Stamped, '/setpoint/rate', reliable(), 0.02, vector_maker())
    # Zero joint angles: the Jacobian mapping (the default) is the paper's pairing there.
    Feeder(peer, JointState, '/joint_states', best_effort(), IMU_PERIOD, joint_state_maker())
    rate = [0.0, 0.0, 0.0]
    rate[axis] = 0.05
    imu = Feeder(peer, Imu, '/imu', best_effort(), IMU_PERIOD, imu_maker(tuple(rate)))
    wait_for(lambda: len(fed_efforts(effort, imu.stamps())) >= 100, 10.0, 'efforts from our IMU samples')
    k = JOINTS.index(joint)
    first = fed_efforts(effort, imu.stamps())[:100]
    for m in first:
        e = list(m.effort)
        others = [e[i] for i in range(3) if i != k]
        # <= 0: a step may be exactly zero (the bumpless ramp after an IMU
        # outage starts from zero, e.g. when this process stalls under load).
        assert e[k] <= 0.0 and all(abs(o) < 1e-12 for o in others), (
            f'payload rate {rate} rad/s (x, y, z) with zero setpoint gave effort {dict(zip(JOINTS, e))}: '
            f'expected {joint} < 0 and the others 0')
    negative = sum(1 for m in first if m.effort[k] < 0.0)
    assert negative >= 50, f'only {negative} of {len(first)} efforts had {joint} < 0'


def test_imu_stops_effort_zero_within_timeout_and_diagnostics_stale(launch, peer):
    launch('gimbal_controller')
    effort = peer.record(JointState, '/effort', reliable(5000))
    diags = peer.record(DiagnosticArray, '/diagnostics', reliable(10))
    Feeder(peer, JointState, '/joint_states', best_effort(), IMU_PERIOD, joint_state_maker())
    imu = Feeder(peer, Imu, '/imu', best_effort(), IMU_PERIOD, imu_maker((0.05, 0.0, 0.0)))
    wait_for(lambda: len(fed_efforts(effort, imu.stamps())) >= 300, 10.0, 'efforts from our IMU samples')
    last_stamp, t_last = imu.stop()

    def of_last():
        return [m for m in effort.msgs() if stamp_ns(m.header.stamp) == last_stamp]

    def zero_from(tail):
        """Index from which every effort is zero (None if the last one is not)."""
        i = len(tail)
        while i > 0 and all(e == 0.0 for e in tail[i - 1].effort):
            i -= 1
        return i if i < len(tail) else None

    def zero_for_50_steps():
        tail = of_last()
        i = zero_from(tail)
        return i is not None and len(tail) >= i + 50
    wait_for(zero_for_50_steps, 3.0, 'zero efforts for 50 steps after the IMU stopped',
             lambda: f'{len(of_last())} efforts of the last sample, last {list(effort.last().effort)}')
    # Every step after the last sample arrived carries its stamp (one effort per
    # 1 ms timer step, in order): count them up to where the effort is zero for
    # good. This is measured in the controller's own steps, so the latency of
    # this (non-real-time) Python receiver does not enter.
    tail = of_last()
    first_zero = zero_from(tail)
    # (Only efforts of the last sample: zero ones of an earlier outage may be
    # processed here after t_last when this process lags.)
    t_zero = [t for t, m in effort.snapshot() if stamp_ns(m.header.stamp) == last_stamp][first_zero] - t_last
    steps = IMU_TIMEOUT_S / CONTROL_PERIOD
    where = (f'zero for good {first_zero} steps after the last IMU sample arrived (imu_timeout_s = {IMU_TIMEOUT_S} s = '
             f'{steps:.0f} steps); first zero effort received {t_zero * 1000:.1f} ms after that sample was sent')
    # Upper bound in controller steps (skipped timer deadlines only lower the
    # count); lower bound in wall time (receive delays only make it later).
    assert first_zero <= steps + 5, f'effort not zero within imu_timeout_s + 5 periods: {where}'
    assert t_zero >= IMU_TIMEOUT_S - 5 * CONTROL_PERIOD, f'effort went to zero before imu_timeout_s: {where}'
    arr = diags.wait_match(lambda a: (s := controller_status(a)) is not None and level_of(s) == STALE, 3.0,
                           'a STALE diagnostics status after the IMU stopped', t0=t_last + 0.05)
    st = controller_status(arr)
    assert 'IMU' in st.message, st.message
    kv = values(st)
    assert float(kv['stale_steps']) > 0, kv
    peer.check_errors()
