"""Check 7: QoS compatibility both ways, exactly as the ROS 2 / DDS rules say.

Rule (request vs offer): a BEST_EFFORT reader matches any writer; a RELIABLE
reader matches only a RELIABLE writer. gimbal_controller subscribes `imu`
best effort and `setpoint/rate` reliable, and publishes `effort` reliable;
gimbal_sim publishes `imu` best effort.
"""

from __future__ import annotations

from geometry_msgs.msg import Vector3Stamped
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.qos import QoSPolicyKind
from sensor_msgs.msg import Imu, JointState

from interop_support import Feeder, best_effort, imu_maker, reliable, stamp_ns, vector_maker, wait_for

IMU_PERIOD = 0.005


def test_reliable_and_best_effort_imu_publishers_both_drive_the_controller(launch, peer):
    launch('gimbal_controller', '-p', 'kinematics:=paper')
    effort = peer.record(JointState, '/effort', reliable(5000))
    for name, qos in (('reliable', reliable()), ('best effort', best_effort())):
        imu = Feeder(peer, Imu, '/imu', qos, IMU_PERIOD, imu_maker((0.05, 0.0, 0.0)))
        wait_for(lambda: imu.pub.get_subscription_count() >= 1, 10.0,
                 f'the controller\'s imu reader to match a {name} rclpy publisher')
        m = effort.wait_match(lambda m: stamp_ns(m.header.stamp) in imu.stamps() and m.effort[1] < 0.0, 5.0,
                              f'a roll effort computed from the {name} publisher\'s samples')
        assert m.effort[1] < 0.0
        imu.destroy()
        # Stale again (zero effort) before trying the next publisher.
        effort.wait_match(lambda m: all(e == 0.0 for e in m.effort), 3.0, 'zero effort after the publisher went away',
                          t0=imu.last_sent()[1] + 0.06)
    peer.check_errors()


def test_effort_reaches_reliable_and_best_effort_subscribers(launch, peer):
    launch('gimbal_controller', '-p', 'kinematics:=paper')
    rel = peer.record(JointState, '/effort', reliable(1000))
    be = peer.record(JointState, '/effort', best_effort(1000))
    rel.wait_count(200, 10.0, '200 efforts on a reliable rclpy subscriber')
    be.wait_count(200, 5.0, '200 efforts on a best-effort rclpy subscriber')


def test_sim_best_effort_imu_reaches_only_best_effort_subscribers(launch, peer):
    launch('gimbal_sim', '-p', 'mode:=realtime')
    incompatible = []
    events = SubscriptionEventCallbacks(incompatible_qos=lambda e: incompatible.append(e))
    rel = peer.record(Imu, '/imu', reliable(10), event_callbacks=events)
    be = peer.record(Imu, '/imu', best_effort(10))
    be.wait_count(500, 10.0, '500 IMU samples from gimbal_sim on a best-effort rclpy subscriber')
    assert rel.count() == 0, (
        f'a RELIABLE rclpy subscriber received {rel.count()} samples from gimbal_sim\'s BEST_EFFORT /imu '
        '(DDS must not match them)')
    ev = wait_for(lambda: incompatible, 3.0, 'an incompatible-QoS event on the reliable subscriber')[-1]
    assert ev.last_policy_kind == QoSPolicyKind.RELIABILITY, ev


def test_reliable_setpoint_subscription_ignores_best_effort_publishers(launch, peer):
    launch('gimbal_controller', '-p', 'kinematics:=paper')
    effort = peer.record(JointState, '/effort', reliable(5000))
    imu = Feeder(peer, Imu, '/imu', best_effort(), IMU_PERIOD, imu_maker((0.0, 0.0, 0.0)))
    # A roll-rate setpoint of 0.05 rad/s with the payload still: a positive roll effort, if it arrives.
    sp_be = Feeder(peer, Vector3Stamped, '/setpoint/rate', best_effort(), 0.01, vector_maker((0.05, 0.0, 0.0)))
    wait_for(lambda: imu.pub.get_subscription_count() >= 1, 10.0, 'the controller to match our IMU publisher')
    fed = lambda: [m for m in effort.msgs() if stamp_ns(m.header.stamp) in imu.stamps()]  # noqa: E731
    wait_for(lambda: len(fed()) >= 300, 5.0, '300 efforts from our IMU samples')
    assert sp_be.pub.get_subscription_count() == 0, 'a best-effort publisher matched the reliable setpoint reader'
    moved = [list(m.effort) for m in fed() if any(e != 0.0 for e in m.effort)]
    assert not moved, f'a best-effort setpoint reached the reliable setpoint/rate reader: efforts {moved[:3]}'
    sp_be.destroy()
    sp_rel = Feeder(peer, Vector3Stamped, '/setpoint/rate', reliable(), 0.01, vector_maker((0.05, 0.0, 0.0)))
    wait_for(lambda: sp_rel.pub.get_subscription_count() >= 1, 5.0, 'the reliable setpoint publisher to match')
    effort.wait_match(lambda m: m.effort[1] > 0.0, 3.0, 'a positive roll effort from the reliable setpoint')
    peer.check_errors()
