"""Check 5: ~/enable and ~/reset called from rclpy; ~/state decoded with rosbags from msg/ControllerState.msg."""

from __future__ import annotations

import time

from diagnostic_msgs.msg import DiagnosticArray
from sensor_msgs.msg import Imu, JointState
from std_srvs.srv import SetBool, Trigger

from interop_support import Feeder, Peer, best_effort, imu_maker, reliable, stamp_ns, wait_for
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


# --- Replies to clients created just before their call (issue: no lost replies) ---

CALLS = 100
# A request that reaches our reader before RustDDS has matched the new
# client's request writer is dropped; the vendored RustDDS gets it again at
# once (vendor/rustdds/VENDORED.md) instead of at Fast DDS's next periodic
# heartbeat 3 s later, so 1 s per call is a wide margin (measured max ~60 ms
# on 2 loaded cores).
CALL_TIMEOUT_S = 1.0


def fresh_calls(peer, calls, timeout_s=CALL_TIMEOUT_S):
    """`calls` is a list of (service type, name, request); each is made from a
    client created just before the call, in the long-lived peer node (its graph
    already knows the server, so wait_for_service returns at once). Returns
    (unanswered labels, latencies in s of the answered ones)."""
    unanswered, latencies = [], []
    for i, (srv_type, name, request) in enumerate(calls):
        client = peer.node.create_client(srv_type, name)
        try:
            assert client.wait_for_service(timeout_sec=5.0), f'{name} not available'
            t0 = time.monotonic()
            fut = client.call_async(request)
            while not fut.done() and time.monotonic() - t0 < timeout_s:
                time.sleep(0.0005)
            if fut.done() and fut.exception() is None:
                latencies.append(time.monotonic() - t0)
            else:
                unanswered.append(f'{i}: {name}')
        finally:
            peer.node.destroy_client(client)
    return unanswered, latencies


def percentile(xs, q):
    xs = sorted(xs)
    return xs[min(len(xs) - 1, max(0, int(round(q * (len(xs) - 1)))))] if xs else float('nan')


def report(what, lat):
    return f'{what}: p50 {percentile(lat, 0.5) * 1e3:.1f} ms, max {max(lat) * 1e3:.1f} ms over {len(lat)}'


def reference_server(domain_id):
    """An rclpy Trigger server in a node (and participant) of its own."""
    ref = Peer(domain_id, name='interop_reference_server')
    ref.node.create_service(Trigger, '/reference/trigger',
                            lambda req, resp: (setattr(resp, 'success', True), resp)[1])
    return ref


def test_fresh_clients_always_get_a_reply_from_gimbal_controller(launch, peer, domain_id):
    from rcl_interfaces.srv import GetParameters, SetParameters
    from rcl_interfaces.msg import Parameter as RosParameter, ParameterValue
    ctl = launch('gimbal_controller')
    ref = reference_server(domain_id)
    try:
        node = '/gimbal_controller'
        # The peer has been up a while and knows every server (the case that lost replies).
        for name in (f'{node}/get_parameters', f'{node}/set_parameters', f'{node}/enable', f'{node}/reset',
                     '/reference/trigger'):
            wait_for(lambda n=name: n in peer.services(), 10.0, f'{name} in the graph')
        time.sleep(1.0)
        set_req = SetParameters.Request(parameters=[RosParameter(
            name='imu_timeout_s', value=ParameterValue(type=3, double_value=0.05))])
        kinds = [
            (GetParameters, f'{node}/get_parameters', GetParameters.Request(names=['rate_hz'])),
            (SetParameters, f'{node}/set_parameters', set_req),
            (SetBool, f'{node}/enable', SetBool.Request(data=True)),
            (Trigger, f'{node}/reset', Trigger.Request()),
        ]
        ours_missed, ours = fresh_calls(peer, [kinds[i % 4] for i in range(CALLS)])
        ref_missed, theirs = fresh_calls(peer, [(Trigger, '/reference/trigger', Trigger.Request())] * (CALLS // 2))
        print(f'\n{report("gimbal_controller", ours)}; {report("rclpy server", theirs)}')
        print('over 1 s:', [(i, round(x, 3)) for i, x in enumerate(ours) if x > 1.0])
        assert not ours_missed, f'{len(ours_missed)} of {CALLS} calls unanswered in {CALL_TIMEOUT_S} s: {ours_missed[:10]}\n{ctl.output()[:5000]}'
        assert not ref_missed, f'the rclpy reference server missed {ref_missed}'
    finally:
        ref.close()
    peer.check_errors()


def test_fresh_clients_always_get_a_reply_from_gimbal_sim(launch, peer, domain_id):
    # Real time, runs of 20 ms: ~/run answers when the run has ended.
    launch('gimbal_sim', '-p', 'mode:=realtime', '-p', 'scenario.duration_s:=0.02', '-p', 'autostart:=false')
    ref = reference_server(domain_id)
    try:
        for name in ('/gimbal_sim/run', '/gimbal_sim/reset', '/reference/trigger'):
            wait_for(lambda n=name: n in peer.services(), 10.0, f'{name} in the graph')
        time.sleep(1.0)
        calls = [(Trigger, '/gimbal_sim/run' if i % 2 == 0 else '/gimbal_sim/reset', Trigger.Request())
                 for i in range(CALLS)]
        missed, ours = fresh_calls(peer, calls)
        ref_missed, theirs = fresh_calls(peer, [(Trigger, '/reference/trigger', Trigger.Request())] * (CALLS // 2))
        print(f'\n{report("gimbal_sim", ours)}; {report("rclpy server", theirs)}')
        print('over 1 s:', [(i, round(x, 3)) for i, x in enumerate(ours) if x > 1.0])
        assert not missed, f'{len(missed)} of {CALLS} calls unanswered in {CALL_TIMEOUT_S} s: {missed[:10]}'
        assert not ref_missed, f'the rclpy reference server missed {ref_missed}'
    finally:
        ref.close()
