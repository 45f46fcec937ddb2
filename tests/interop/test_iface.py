"""Check 8b: the interface package, really built, decodes ~/state in rclpy.

interfaces/gimbal_fsmc is configured, built and installed with cmake and the
ament_cmake/rosidl wheels from PyPI (msgbuild.build_package; run.sh builds it
before the suite enters its network namespace). rclpy subscribes
/gimbal_controller/state twice on one node: with the generated class
`gimbal_fsmc.msg.ControllerState` (rclpy's own deserialization through the
generated Python/C type support), and raw. The raw bytes of the same step are
decoded independently with rosbags from the .msg text (as in test_wire.py), and
every field must agree; rclpy re-serializing its message must give back the
bytes our node sent (up to CDR padding, which Fast DDS leaves uninitialized);
and rosidl's type hash from the package build must be rosbags'.
"""

from __future__ import annotations

import json
import math
from collections import Counter

import numpy as np
from rclpy.serialization import serialize_message
from sensor_msgs.msg import Imu, JointState

from interop_support import JOINTS, Feeder, all_finite, best_effort, imu_maker, reliable, stamp_ns, wait_for
from msgbuild import (PKG, TYPE, controller_state_class, decode_state, package_prefix, state_stamp_ns,
                      typestore)

IMU_PERIOD = 0.004
ROS_TYPE = f'{PKG}/msg/{TYPE}'


def _plain(v):
    """A field value of either decoder as plain Python (lists for arrays)."""
    if isinstance(v, np.ndarray):
        return v.tolist()
    if isinstance(v, (list, tuple)):
        return [_plain(x) for x in v]
    if isinstance(v, (np.generic,)):
        return v.item()
    return v


def _assert_same(m, r, fields, what: str):
    for name in fields:
        if name == 'header':
            got = (m.header.stamp.sec, m.header.stamp.nanosec, m.header.frame_id)
            want = (r.header.stamp.sec, r.header.stamp.nanosec, r.header.frame_id)
        else:
            got, want = _plain(getattr(m, name)), _plain(getattr(r, name))
        assert got == want, f'{what}: {name}: {got!r} != {want!r}'


def test_generated_class_decodes_state_like_rosbags(launch, peer):
    cls = controller_state_class()
    assert cls.__module__.startswith(f'{PKG}.msg'), cls.__module__

    # The generated class has exactly the .msg's fields, in order (rosbags
    # parses the same text independently).
    fields = list(cls.get_fields_and_field_types())
    msg_fields = [name for name, _ in typestore().fielddefs[ROS_TYPE][1]]
    assert fields == msg_fields, f'generated fields {fields} != msg/ControllerState.msg {msg_fields}'

    launch('gimbal_controller', '-p', 'kinematics:=paper', '-p', 'trigger:=sample')
    typed = peer.record(cls, '/gimbal_controller/state', reliable(2000))
    raw = peer.record(cls, '/gimbal_controller/state', reliable(2000), raw=True)
    effort = peer.record(JointState, '/effort', reliable(2000))
    imu = Feeder(peer, Imu, '/imu', best_effort(), IMU_PERIOD,
                 imu_maker(lambda t: (0.01 * math.sin(2 * math.pi * t), -0.004, 0.002)))

    # Until our IMU samples arrive, the controller publishes stale-IMU steps.
    def sample_steps():
        ours = imu.stamps()
        return (sum(stamp_ns(m.header.stamp) in ours for m in typed.msgs()),
                sum(state_stamp_ns(r) in ours for r in raw.msgs()))
    wait_for(lambda: min(sample_steps()) >= 100, 20.0, '100 steps of our IMU samples on both ~/state subscriptions',
             lambda: f'(typed, raw) {sample_steps()} of {typed.count()}, {raw.count()} messages')
    imu.stop()

    msgs = typed.msgs()
    raw_msgs = raw.msgs()
    efforts = {stamp_ns(m.header.stamp): m for m in effort.msgs()}
    assert all(isinstance(m, cls) for m in msgs), {type(m).__name__ for m in msgs}

    # One step per IMU sample (trigger:=sample), stamped with it: those steps'
    # stamps advance. (Between samples, a stale-IMU check may add a step of
    # its own, e.g. when a loaded machine delays the feeder.)
    ours = imu.stamps()
    stamps = [stamp_ns(m.header.stamp) for m in msgs]
    steps = [t for t in stamps if t in ours]
    assert len(steps) >= 100, f'only {len(steps)} of {len(msgs)} ~/state messages carry our IMU stamps'
    assert all(b > a for a, b in zip(steps, steps[1:])), 'header.stamp of the IMU steps does not advance'

    # Physical sanity of what rclpy decoded.
    for m in msgs:
        assert m.controller == 'fsmc', m.controller
        assert list(m.joint_names) == JOINTS, list(m.joint_names)
        assert m.kinematics == 'paper', m.kinematics
        for name, n in (('e', 3), ('e_dot', 3), ('s', 3), ('sigma', 3), ('f', 9), ('u_f', 3), ('u_o', 3), ('u_c', 3),
                        ('pi_integral', 3), ('effort_unsaturated', 3), ('effort', 3), ('attitude', 4),
                        ('attitude_rpy', 3), ('gyro_bias', 3)):
            v = getattr(m, name)
            assert len(v) == n, f'{name}: length {len(v)}, expected {n}'
            assert all_finite(v), f'{name} not finite: {list(v)}'
        assert len(m.saturated) == 3
        assert all(-1.0 <= u <= 1.0 for u in m.u_f), list(m.u_f)
        assert abs(float(np.linalg.norm(m.attitude)) - 1.0) < 1e-6, list(m.attitude)
        assert math.isfinite(m.loop_period_s) and m.loop_period_s >= 0.0, m.loop_period_s

    # Field by field against rosbags' decoding of the raw bytes of the same step,
    # and rclpy's serialization of its message against those bytes.
    compared = 0
    with_effort = 0
    # Steps are paired by stamp; a stamp seen more than once on either
    # subscription is left out, so that a pair is surely one message.
    typed_count = Counter(stamps)
    raws = {}
    for r in raw_msgs:
        raws.setdefault(state_stamp_ns(r), []).append(r)
    for m in msgs:
        t = stamp_ns(m.header.stamp)
        if typed_count[t] != 1 or len(raws.get(t, ())) != 1:
            continue
        b = raws[t][0]
        r = decode_state(b)
        _assert_same(m, r, fields, f'step {t}, rclpy vs rosbags')
        # Fast DDS leaves CDR alignment padding uninitialized (ours is zeros),
        # so the bytes are compared by length and by what they decode to: in
        # CDR every byte that is not padding is part of some field's value.
        again = bytes(serialize_message(m))
        assert len(again) == len(b), f'step {t}: rclpy re-serializes to {len(again)} bytes, received {len(b)}'
        diff = [i for i in range(len(b)) if again[i] != b[i]]
        assert all(b[i] == 0 for i in diff), f'step {t}: non-padding bytes differ at {diff[:10]}'
        _assert_same(decode_state(again), r, fields, f'step {t}, rclpy re-serialized vs received')
        if t in efforts:
            assert list(m.effort) == list(efforts[t].effort), f'step {t}: ~/state effort != /effort'
            with_effort += 1
        compared += 1
    assert compared >= 80, f'only {compared} of {len(msgs)} typed messages had raw bytes of the same step'
    assert with_effort >= 40, f'only {with_effort} typed messages matched an /effort of the same step'
    assert any(any(x != 0.0 for x in m.sigma) for m in msgs), 'sigma never adapted: the comparison saw only zeros'

    # Type hash: rosidl's (package build) = rosbags' = what our node advertises, if anything.
    desc = json.loads((package_prefix() / 'share' / PKG / 'msg' / f'{TYPE}.json').read_text())
    rosidl_hash = desc['type_hashes'][0]['hash_string']
    assert rosidl_hash == typestore().hash_rihs01(ROS_TYPE), 'rosidl and rosbags compute different RIHS01 hashes'
    infos = [i for i in peer.node.get_publishers_info_by_topic('/gimbal_controller/state')
             if i.node_name == 'gimbal_controller']
    assert infos, 'gimbal_controller not in the graph as a publisher of ~/state'
    advertised = str(infos[0].topic_type_hash)
    # ros2-client advertises no type hash (docs/ros2-notes.md, section 8), so
    # the graph shows INVALID; a hash it does advertise must be rosidl's.
    assert advertised in ('INVALID', rosidl_hash), f'advertised type hash {advertised} != rosidl {rosidl_hash}'
    peer.check_errors()
