"""Pointing: rclpy sends setpoint/attitude (geometry_msgs/QuaternionStamped) and
reads ~/attitude; the Jacobian mapping (the node default) needs joint states."""

from __future__ import annotations

import math

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import QuaternionStamped
from nav_msgs.msg import Odometry
from sensor_msgs.msg import Imu, JointState

from interop_support import JOINTS, STALE, Feeder, best_effort, imu_maker, level_of, reliable, wait_for

PITCH = math.radians(-60.0)


def joints_at(pitch):
    def make(m, t):
        m.name = list(JOINTS)
        m.position = [0.0, 0.0, pitch]
        m.velocity = [0.0, 0.0, 0.0]
    return make


def quat_pitch(pitch, scale=1.0):
    def make(m, t):
        m.quaternion.x, m.quaternion.y, m.quaternion.z = 0.0, scale * math.sin(pitch / 2), 0.0
        m.quaternion.w = scale * math.cos(pitch / 2)
    return make


def controller_values(rec):
    for arr in reversed(rec.msgs()):
        for s in arr.status:
            if 'gimbal_controller' in s.name:
                return s, {kv.key: kv.value for kv in s.values}
    return None, {}


def test_attitude_setpoint_in_attitude_estimate_out(launch, peer):
    ctl = launch('gimbal_controller', '-p', 'attitude.source:=gyro', '-p', 'yaw_mode:=lock')
    attitude = peer.record(QuaternionStamped, '/gimbal_controller/attitude', reliable(100))
    effort = peer.record(JointState, '/effort', reliable(2000))
    Feeder(peer, JointState, '/joint_states', best_effort(), 0.005, joints_at(PITCH))
    Feeder(peer, Imu, '/imu', best_effort(), 0.005, imu_maker((0.0, 0.0, 0.0)))
    # Command pitch −50° while the payload sits at −60°: it must pitch up
    # (positive effort on the pitch joint), and the estimate starts from the
    # joint angles (vehicle level): pitch −60°.
    Feeder(peer, QuaternionStamped, '/setpoint/attitude', reliable(), 0.05, quat_pitch(math.radians(-50.0), 1.02))
    got = attitude.wait_count(5, 10.0, f'~/attitude; {ctl.describe()}')
    q = got[-1]
    assert q.header.frame_id == 'gimbal_reference'
    want = (0.0, math.sin(PITCH / 2), 0.0, math.cos(PITCH / 2))
    have = (q.quaternion.x, q.quaternion.y, q.quaternion.z, q.quaternion.w)
    assert all(abs(a - b) < 1e-6 for a, b in zip(have, want)), f'~/attitude {have}, want {want}'
    wait_for(lambda: effort.count() > 50 and effort.last().effort[2] > 0.01, 10.0,
             'a positive pitch effort towards the commanded -50 deg',
             lambda: f'last effort {effort.last().effort if effort.count() else None}')


def test_a_non_unit_attitude_setpoint_is_refused_and_counted(launch, peer):
    launch('gimbal_controller')
    diags = peer.record(DiagnosticArray, '/diagnostics', reliable(10))
    Feeder(peer, JointState, '/joint_states', best_effort(), 0.005, joints_at(0.0))
    Feeder(peer, Imu, '/imu', best_effort(), 0.005, imu_maker((0.0, 0.0, 0.0)))
    Feeder(peer, QuaternionStamped, '/setpoint/attitude', reliable(), 0.05, quat_pitch(0.3, 2.0))
    wait_for(lambda: int(controller_values(diags)[1].get('rejected_setpoints', '0')) >= 3, 10.0,
             'rejected_setpoints counting the norm-2 quaternions', lambda: str(controller_values(diags)[1]))


def test_without_joint_states_the_jacobian_mapping_gives_zero_effort_and_stale(launch, peer):
    launch('gimbal_controller')
    diags = peer.record(DiagnosticArray, '/diagnostics', reliable(10))
    effort = peer.record(JointState, '/effort', reliable(2000))
    Feeder(peer, Imu, '/imu', best_effort(), 0.005, imu_maker((0.05, 0.0, 0.0)))
    wait_for(lambda: controller_values(diags)[0] is not None and level_of(controller_values(diags)[0]) == STALE,
             10.0, 'STALE diagnostics without joint states', lambda: str(controller_values(diags)))
    assert 'joint states' in controller_values(diags)[0].message
    effort.wait_count(20, 5.0, '/effort')
    assert all(e == 0.0 for m in effort.msgs() for e in m.effort)


def vehicle_yawed(yaw):
    def make(m, t):
        m.header.frame_id = 'base'
        m.orientation.x, m.orientation.y = 0.0, 0.0
        m.orientation.z, m.orientation.w = math.sin(yaw / 2), math.cos(yaw / 2)
        m.linear_acceleration.z = 9.80665
    return make


def check_vehicle_heading(launch, peer, yaw, extra, feed):
    """With attitude.heading_source vehicle, the controller's estimate takes
    the vehicle's heading (joints at zero: payload yaw = vehicle yaw);
    `feed()` starts the vehicle topic."""
    launch('gimbal_controller', '-p', 'attitude.source:=complementary', '-p', 'attitude.heading_source:=vehicle',
           *extra)
    diags = peer.record(DiagnosticArray, '/diagnostics', reliable(10))
    attitude = peer.record(QuaternionStamped, '/gimbal_controller/attitude', reliable(100))
    Feeder(peer, JointState, '/joint_states', best_effort(), 0.005, joints_at(0.0))
    feed()

    def imu(m, t):
        imu_maker((0.0, 0.0, 0.0))(m, t)
        m.linear_acceleration.z = 9.80665
    Feeder(peer, Imu, '/imu', best_effort(), 0.005, imu)
    wait_for(lambda: int(controller_values(diags)[1].get('vehicle_attitude_steps', '0')) > 100, 10.0,
             'vehicle_attitude_steps counting the corrected updates', lambda: str(controller_values(diags)[1]))

    def heading():
        q = attitude.last().quaternion
        return math.atan2(2 * (q.w * q.z + q.x * q.y), 1 - 2 * (q.y * q.y + q.z * q.z))
    wait_for(lambda: attitude.count() > 0 and abs(heading() - yaw) < math.radians(0.5), 10.0,
             f"~/attitude's yaw at the vehicle's {math.degrees(yaw):.0f} deg",
             lambda: f'{math.degrees(heading()):.2f} deg')


def test_the_vehicle_attitude_from_rclpy_sets_the_heading(launch, peer):
    # rclpy as the autopilot: vehicle/imu with an orientation, the vehicle yawed 40 deg.
    yaw = math.radians(40.0)
    check_vehicle_heading(launch, peer, yaw, [],
                          lambda: Feeder(peer, Imu, '/vehicle/imu', best_effort(), 0.02, vehicle_yawed(yaw)))


def test_a_vehicle_imu_without_orientation_is_refused_and_counted(launch, peer):
    launch('gimbal_controller', '-p', 'attitude.source:=complementary', '-p', 'attitude.heading_source:=vehicle')
    diags = peer.record(DiagnosticArray, '/diagnostics', reliable(10))
    Feeder(peer, JointState, '/joint_states', best_effort(), 0.005, joints_at(0.0))
    Feeder(peer, Imu, '/vehicle/imu', best_effort(), 0.02, imu_maker((0.0, 0.0, 0.0)))
    Feeder(peer, Imu, '/imu', best_effort(), 0.005, imu_maker((0.0, 0.0, 0.0)))
    wait_for(lambda: int(controller_values(diags)[1].get('rejected_vehicle', '0')) >= 5
             and 'vehicle' in (controller_values(diags)[0].message if controller_values(diags)[0] else ''), 10.0,
             'rejected_vehicle counting, and a WARN about the missing vehicle attitude',
             lambda: str(controller_values(diags)))


def odometry_yawed(yaw, frame='odom', child='base_link'):
    def make(m, t):
        m.header.frame_id = frame
        m.child_frame_id = child
        o = m.pose.pose.orientation
        o.x, o.y, o.z, o.w = 0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2)
    return make


def test_the_vehicle_odometry_from_rclpy_sets_the_heading(launch, peer):
    # rclpy as an autopilot bridge: nav_msgs/Odometry (odom -> base_link,
    # REP-103) with the vehicle yawed -70 deg; vehicle.source odometry.
    yaw = math.radians(-70.0)
    check_vehicle_heading(launch, peer, yaw, ['-p', 'vehicle.source:=odometry'],
                          lambda: Feeder(peer, Odometry, '/vehicle/odometry', best_effort(), 0.02, odometry_yawed(yaw)))


def test_a_vehicle_odometry_in_ned_frames_is_refused_and_counted(launch, peer):
    # mavros' odom_ned / base_link_frd are not REP-103: refused, never guessed.
    launch('gimbal_controller', '-p', 'attitude.source:=complementary', '-p', 'attitude.heading_source:=vehicle',
           '-p', 'vehicle.source:=odometry')
    diags = peer.record(DiagnosticArray, '/diagnostics', reliable(10))
    Feeder(peer, JointState, '/joint_states', best_effort(), 0.005, joints_at(0.0))
    Feeder(peer, Odometry, '/vehicle/odometry', best_effort(), 0.02, odometry_yawed(0.3, frame='odom_ned'))
    Feeder(peer, Imu, '/imu', best_effort(), 0.005, imu_maker((0.0, 0.0, 0.0)))
    wait_for(lambda: int(controller_values(diags)[1].get('rejected_vehicle', '0')) >= 5
             and int(controller_values(diags)[1].get('vehicle_attitude_steps', '0')) == 0, 10.0,
             'rejected_vehicle counting the NED odometry, and no vehicle attitude used',
             lambda: str(controller_values(diags)))
