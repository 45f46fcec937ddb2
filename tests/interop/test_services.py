"""Check 5: ~/enable and ~/reset called from rclpy; ~/state decoded with rosbags from msg/ControllerState.msg."""

from __future__ import annotations

import time

from diagnostic_msgs.msg import DiagnosticArray
from sensor_msgs.msg import Imu, JointState
from std_srvs.srv import SetBool, Trigger

from interop_support import Feeder, best_effort, imu_maker, reliable, wait_for
from msgbuild import controller_state_type, decode_state

IMU_PERIOD = 0.005


def controller_status(arr):
    return next((s for s in arr.status if 'gimbal_controller' in s.name), None)


def test_enable_and_reset(launch, peer):
    ctl = launch('gimbal_controller')
    effort = peer.record(JointState, '/effort', reliable(5000))
    state = peer.record(controller_state_type(), '/gimbal_controller/state', reliable(5000), raw=True)
    diags = peer.record(DiagnosticArray, '/diagnostics', reliable(10))
    enable = peer.node.create_client(SetBool, '/gimbal_controller/enable')
    reset = peer.node.create_client(Trigger, '/gimbal_controller/reset')
    # A small constant roll rate: s > 0, so sigma and f adapt away from zero.
    Feeder(peer, Imu, '/imu', best_effort(), IMU_PERIOD, imu_maker((0.01, 0.0, 0.0)))
    wait_for(lambda: any(m.effort[1] != 0.0 for m in effort.msgs()), 10.0, 'a non-zero roll effort',
             lambda: ctl.describe())

    def adapted():
        raw = state.last()
        return raw is not None and any(x != 0.0 for x in decode_state(raw).sigma)
    wait_for(adapted, 3.0, 'sigma to adapt away from zero in ~/state',
             lambda: f'sigma {list(decode_state(state.last()).sigma) if state.last() else None}')

    # Disable: exactly zero effort while the IMU keeps coming; diagnostics say so.
    r = peer.call(enable, SetBool.Request(data=False), what='~/enable(false)')
    assert r.success, r
    t_off = time.monotonic()
    # From the first zero effort after the call on (earlier ones were in flight), every effort is zero.
    first_zero = wait_for(lambda: next((t for t, m in effort.snapshot() if t >= t_off
                                        and all(e == 0.0 for e in m.effort)), None),
                          2.0, 'a zero effort after ~/enable(false)')
    wait_for(lambda: len(effort.since(first_zero)) >= 200, 2.0, '200 efforts while disabled')
    t_check = first_zero
    nonzero = [list(m.effort) for m in effort.since(t_check) if any(e != 0.0 for e in m.effort)]
    assert not nonzero, f'non-zero efforts while disabled: {nonzero[:3]}'
    arr = diags.wait_match(lambda a: (s := controller_status(a)) is not None and 'disabled' in s.message,
                           3.0, 'diagnostics saying disabled', t0=t_check)
    kv = {k.key: k.value for k in controller_status(arr).values}
    assert kv.get('enabled') == 'false', kv

    # While disabled, adaptation is frozen: sigma and f stay where they were (non-zero).
    frozen = decode_state(state.last())
    assert any(x != 0.0 for x in frozen.sigma) and not frozen.enabled, (list(frozen.sigma), frozen.enabled)

    # Reset: f and sigma back to zero (their initial values).
    r = peer.call(reset, Trigger.Request(), what='~/reset')
    assert r.success, r
    t_reset = time.monotonic()

    def zeroed():
        msgs = state.since(t_reset)
        return len(msgs) >= 20 and all(x == 0.0 for x in decode_state(msgs[-1]).sigma)
    wait_for(zeroed, 2.0, 'sigma back to zero in ~/state after ~/reset',
             lambda: f'sigma {list(decode_state(state.last()).sigma)}')
    after = decode_state(state.last())
    assert list(after.f) == [0.0] * 9, f'f after reset: {list(after.f)}'
    assert list(after.sigma) == [0.0] * 3, f'sigma after reset: {list(after.sigma)}'

    # Enable again: non-zero effort.
    r = peer.call(enable, SetBool.Request(data=True), what='~/enable(true)')
    assert r.success, r
    t_on = time.monotonic()
    effort.wait_match(lambda m: m.effort[1] != 0.0, 2.0, 'a non-zero roll effort after ~/enable(true)', t0=t_on)
    peer.check_errors()
