"""/tf from gimbal_controller: rclpy subscribes raw (type support built by
tfbuild.py, as no wheel carries tf2_msgs) and rosbags decodes the bytes with
its own tf2_msgs/msg/TFMessage definition. At a known pose the five frames
of urdf/gimbal.urdf (plus the reference frame) and their rotations must be
exactly the joint rotations: Rz(azimuth), Rx(roll), Ry(pitch), identity."""

from __future__ import annotations

import math

from sensor_msgs.msg import Imu, JointState

import tfbuild
from interop_support import JOINTS, Feeder, best_effort, imu_maker, reliable

POSE = (0.3, -0.2, 0.5)


def joints_at(m, t):
    m.name = list(JOINTS)
    m.position = list(POSE)
    m.velocity = [0.0, 0.0, 0.0]


def axis_quat(axis, angle):
    s, c = math.sin(angle / 2), math.cos(angle / 2)
    return tuple(s * a for a in axis) + (c,)


def test_tf_has_the_urdf_frames_and_the_joint_rotations(launch, peer):
    ctl = launch('gimbal_controller', '-p', 'attitude.source:=gyro', '-p', 'yaw_mode:=lock')
    tf = peer.record(tfbuild.tf_message_type(), '/tf', reliable(100), raw=True)
    Feeder(peer, JointState, '/joint_states', best_effort(), 0.005, joints_at)
    Feeder(peer, Imu, '/imu', best_effort(), 0.005, imu_maker((0.0, 0.0, 0.0)))
    got = tf.wait_count(5, 15.0, f'/tf; {ctl.describe()}')
    msg = tfbuild.decode(got[-1])
    pairs = [(t.header.frame_id, t.child_frame_id) for t in msg.transforms]
    assert pairs == [('gimbal_reference', 'base_link'), ('base_link', 'azimuth_link'),
                     ('azimuth_link', 'roll_link'), ('roll_link', 'pitch_link'), ('pitch_link', 'camera_link')], pairs
    want = [(0.0, 0.0, 0.0, 1.0), axis_quat((0, 0, 1), POSE[0]), axis_quat((1, 0, 0), POSE[1]),
            axis_quat((0, 1, 0), POSE[2]), (0.0, 0.0, 0.0, 1.0)]
    for t, w in zip(msg.transforms, want):
        r = t.transform.rotation
        have = (r.x, r.y, r.z, r.w)
        # q and -q are the same rotation.
        err = min(max(abs(a - b) for a, b in zip(have, w)), max(abs(a + b) for a, b in zip(have, w)))
        assert err < 1e-9, f'{t.header.frame_id} -> {t.child_frame_id}: {have}, want {w}'
        tr = t.transform.translation
        assert (tr.x, tr.y, tr.z) == (0.0, 0.0, 0.0)
    stamps = {(t.header.stamp.sec, t.header.stamp.nanosec) for t in msg.transforms}
    assert len(stamps) == 1, f'one stamp per message: {stamps}'
