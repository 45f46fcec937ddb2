"""Check 8: the wire format of ~/state, independently of our Rust types.

rclpy receives /gimbal_controller/state as serialized bytes (`raw=True`); they
are decoded with rosbags from the text of msg/ControllerState.msg and compared
with /effort (decoded by rclpy's own typesupport) of the same step. With
`trigger:=sample` each IMU sample gives exactly one step, so the IMU stamp
identifies the step on both topics.
"""

from __future__ import annotations

import math

from sensor_msgs.msg import Imu, JointState

from interop_support import JOINTS, Feeder, all_finite, best_effort, imu_maker, reliable, stamp_ns, wait_for
from msgbuild import controller_state_type, decode_state, state_stamp_ns

IMU_PERIOD = 0.004


def test_state_bytes_decode_with_rosbags_and_match_effort(launch, peer):
    launch('gimbal_controller', '-p', 'kinematics:=paper', '-p', 'trigger:=sample')
    state = peer.record(controller_state_type(), '/gimbal_controller/state', reliable(2000), raw=True)
    effort = peer.record(JointState, '/effort', reliable(2000))
    imu = Feeder(peer, Imu, '/imu', best_effort(), IMU_PERIOD,
                 imu_maker(lambda t: (0.01 * math.sin(2 * math.pi * t), -0.004, 0.002)))
    wait_for(lambda: len({stamp_ns(m.header.stamp) for m in effort.msgs()} & imu.stamps()) >= 200, 10.0,
             '200 steps (efforts of our IMU samples)')
    wait_for(lambda: state.count() >= 200, 5.0, '200 ~/state messages')
    efforts = {stamp_ns(m.header.stamp): m for m in effort.msgs()}
    raws = state.msgs()
    assert all(isinstance(r, bytes) for r in raws), 'raw subscription did not deliver bytes'
    matched = 0
    for raw in raws:
        s = decode_state(raw)
        t = stamp_ns(s.header.stamp)
        assert state_stamp_ns(raw) == t, 'header.stamp is not the first 8 bytes of the CDR body'
        assert s.controller == 'fsmc', s.controller
        assert list(s.joint_names) == JOINTS, list(s.joint_names)
        assert len(s.f) == 9 and len(s.sigma) == 3 and len(s.e) == 3 and len(s.saturated) == 3
        for name in ('e', 'e_dot', 's', 'sigma', 'f', 'u_f', 'u_o', 'u_c', 'pi_integral', 'effort_unsaturated',
                     'effort'):
            assert all_finite(getattr(s, name)), f'{name} not finite: {list(getattr(s, name))}'
        assert math.isfinite(s.loop_period_s)
        if t in efforts and t in imu.stamps():
            e = efforts[t]
            assert list(s.effort) == list(e.effort), (
                f'step {t}: ~/state effort {list(s.effort)} != /effort {list(e.effort)}')
            assert list(s.joint_names) == list(e.name)
            assert s.enabled
            matched += 1
    assert matched >= 150, f'only {matched} ~/state messages matched an /effort of the same step'
    # The encoding round-trips: rosbags re-encodes the decoded message to the same CDR body.
    from msgbuild import typestore
    s = decode_state(raws[-1])
    again = bytes(typestore().serialize_cdr(s, 'gimbal_fsmc/msg/ControllerState'))
    assert again == raws[-1][:len(again)] and len(raws[-1]) - len(again) < 4, (
        f'rosbags re-encoding differs: {len(again)} vs {len(raws[-1])} bytes')
    peer.check_errors()
