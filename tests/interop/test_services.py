"""Check 5: ~/enable and ~/reset called from rclpy; ~/state decoded with rosbags from msg/ControllerState.msg."""

from __future__ import annotations

import time

from diagnostic_msgs.msg import DiagnosticArray
from sensor_msgs.msg import Imu, JointState
from std_srvs.srv import SetBool, Trigger

from interop_support import Feeder, best_effort, imu_maker, reliable, stamp_ns, wait_for
from msgbuild import controller_state_type, decode_state, state_stamp_ns

IMU_PERIOD = 0.005


def controller_status(arr):
    return next((s for s in arr.status if 'gimbal_controller' in s.name), None)


def test_enable_and_reset(launch, peer):
    ctl = launch('gimbal_controller', '-p', 'kinematics:=paper')
    effort = peer.record(JointState, '/effort', reliable(5000))
    state = peer.record(controller_state_type(), '/gimbal_controller/state', reliable(5000), raw=True)
    diags = peer.record(DiagnosticArray, '/diagnostics', reliable(10))
    enable = peer.node.create_client(SetBool, '/gimbal_controller/enable')
    reset = peer.node.create_client(Trigger, '/gimbal_controller/reset')
    # A small constant roll rate: s > 0, so sigma and f adapt away from zero.
    imu = Feeder(peer, Imu, '/imu', best_effort(), IMU_PERIOD, imu_maker((0.01, 0.0, 0.0)))
    wait_for(lambda: any(m.effort[1] != 0.0 for m in effort.msgs()), 10.0, 'a non-zero roll effort',
             lambda: ctl.describe())

    def adapted():
        raw = state.last()
        return raw is not None and any(x != 0.0 for x in decode_state(raw).sigma)
    wait_for(adapted, 3.0, 'sigma to adapt away from zero in ~/state',
             lambda: f'sigma {list(decode_state(state.last()).sigma) if state.last() else None}')

    # Steps are identified by the stamp of the IMU sample they used: a sample
    # sent after a service call returned reaches the controller after the
    # call's effect (queued to the control thread before the response).
    def sent_after(t):
        with imu.lock:
            return {st for st, ts in imu.sent if ts > t}

    def efforts_after(t):
        after = sent_after(t)
        return [m for m in effort.msgs() if stamp_ns(m.header.stamp) in after]

    def states_after(t):
        after = sent_after(t)
        return [decode_state(r) for r in state.msgs() if state_stamp_ns(r) in after]

    # Disable: exactly zero effort while the IMU keeps coming; diagnostics say so.
    r = peer.call(enable, SetBool.Request(data=False), what='~/enable(false)')
    assert r.success, r
    t_off = time.monotonic()
    wait_for(lambda: len(efforts_after(t_off)) >= 200, 3.0, '200 efforts of IMU samples sent while disabled')
    nonzero = [list(m.effort) for m in efforts_after(t_off) if any(e != 0.0 for e in m.effort)]
    assert not nonzero, f'non-zero efforts while disabled: {nonzero[:3]}'
    arr = diags.wait_match(lambda a: (s := controller_status(a)) is not None and 'disabled' in s.message,
                           3.0, 'diagnostics saying disabled', t0=t_off)
    kv = {k.key: k.value for k in controller_status(arr).values}
    assert kv.get('enabled') == 'false', kv

    # While disabled, adaptation is frozen: sigma and f stay where they were (non-zero).
    frozen = states_after(t_off)
    assert len(frozen) >= 100, len(frozen)
    assert not any(s.enabled for s in frozen)
    assert any(x != 0.0 for x in frozen[0].sigma), f'sigma {list(frozen[0].sigma)}'
    assert all(list(s.sigma) == list(frozen[0].sigma) and list(s.f) == list(frozen[0].f) for s in frozen), (
        f'sigma/f moved while disabled: {list(frozen[0].sigma)} -> {list(frozen[-1].sigma)}')

    # Reset: f and sigma back to zero (their initial values).
    r = peer.call(reset, Trigger.Request(), what='~/reset')
    assert r.success, r
    t_reset = time.monotonic()
    wait_for(lambda: len(states_after(t_reset)) >= 20, 3.0, '~/state of IMU samples sent after ~/reset')
    for s in states_after(t_reset):
        assert list(s.f) == [0.0] * 9, f'f after reset: {list(s.f)}'
        assert list(s.sigma) == [0.0] * 3, f'sigma after reset: {list(s.sigma)}'

    # Enable again: non-zero effort.
    r = peer.call(enable, SetBool.Request(data=True), what='~/enable(true)')
    assert r.success, r
    t_on = time.monotonic()
    wait_for(lambda: any(m.effort[1] != 0.0 for m in efforts_after(t_on)), 3.0,
             'a non-zero roll effort after ~/enable(true)')
    peer.check_errors()
