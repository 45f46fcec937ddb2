"""The simulator's controller in lockstep, on another DDS stack: answers
every `imu` sample of gimbal_sim (mode lockstep) exactly once with a zero
`effort` (reliable, stamped as the sample), and reads the simulator's
reliable keep-all `~/truth/payload_rate`. A lost reliable effort stalls the
simulator (it never steps twice and is not answered again), so a run that
reaches its last sample proves every effort arrived; the truth's stamps,
1 ms apart, show whether any reliable truth sample was lost.

A sample is answered only once the effort writer has matched the
simulator's reader: an effort written before that (volatile) is never
delivered, and the sample would stay unanswered for good. The simulator
publishes an unanswered sample again every `resend_period_s`, so the
first one matched is answered then.

    lockstep_peer.py cyclone|rclpy N [TIMEOUT_S]

Prints one JSON line: answered, truth (count), gaps (missing stamps after
the first received), last_ns, wall_s. ROS_DOMAIN_ID from the environment.
"""

import json
import sys
import time

JOINTS = ['azimuth_joint', 'roll_joint', 'pitch_joint']
TRUTH = '/gimbal_sim/truth/payload_rate'


def run_cyclone(n: int, timeout: float) -> dict:
    from cyclonedds.core import Policy, Qos
    from cyclonedds.pub import DataWriter
    from cyclonedds.sub import DataReader, InvalidSample
    from cyclonedds.topic import Topic
    from cyclonedds.util import duration

    from cyclone_types import Header, Imu, JointState, Vector3Stamped, dds_topic, participant
    dp = participant()
    rel = Qos(Policy.Reliability.Reliable(duration(seconds=1)), Policy.History.KeepAll)
    truth = DataReader(dp, Topic(dp, dds_topic(TRUTH), Vector3Stamped), qos=rel)
    imu = DataReader(dp, Topic(dp, dds_topic('/imu'), Imu),
                     qos=Qos(Policy.Reliability.BestEffort, Policy.History.KeepLast(100)))
    eff = DataWriter(dp, Topic(dp, dds_topic('/effort'), JointState),
                     qos=Qos(Policy.Reliability.Reliable(duration(seconds=1)), Policy.History.KeepLast(10)))

    matched = []

    def step(answered, stamps):
        if not matched and eff.get_matched_subscriptions():
            matched.append(True)
        for s in imu.take(N=100):
            if isinstance(s, InvalidSample) or not matched:
                continue
            st = s.header.stamp.sec * 10**9 + s.header.stamp.nanosec
            if st not in answered:
                answered.add(st)
                eff.write(JointState(header=Header(stamp=s.header.stamp), name=JOINTS, effort=[0.0, 0.0, 0.0]))
        for s in truth.take(N=1000):
            if isinstance(s, InvalidSample):
                continue
            stamps.append(s.header.stamp.sec * 10**9 + s.header.stamp.nanosec)
        time.sleep(0.0002)
    return loop(n, timeout, step)


def run_rclpy(n: int, timeout: float) -> dict:
    import rclpy
    from geometry_msgs.msg import Vector3Stamped
    from rclpy.event_handler import PublisherEventCallbacks
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import Imu, JointState
    rclpy.init()
    node = rclpy.create_node('lockstep_peer')
    answered, stamps, matched = set(), [], []
    eff = node.create_publisher(
        JointState, '/effort', QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE),
        event_callbacks=PublisherEventCallbacks(
            matched=lambda info: matched.append(True) if info.current_count > 0 else None))

    def on_imu(m):
        st = m.header.stamp.sec * 10**9 + m.header.stamp.nanosec
        if matched and st not in answered:
            answered.add(st)
            e = JointState()
            e.header.stamp = m.header.stamp
            e.name = JOINTS
            e.effort = [0.0, 0.0, 0.0]
            eff.publish(e)
    node.create_subscription(Imu, '/imu', on_imu,
                             QoSProfile(depth=100, reliability=ReliabilityPolicy.BEST_EFFORT))
    node.create_subscription(
        Vector3Stamped, TRUTH, lambda m: stamps.append(m.header.stamp.sec * 10**9 + m.header.stamp.nanosec),
        QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_ALL))

    def step(a, s):
        rclpy.spin_once(node, timeout_sec=0.01)
    out = loop(n, timeout, step, answered, stamps)
    node.destroy_node()
    rclpy.shutdown()
    return out


def loop(n, timeout, step, answered=None, stamps=None) -> dict:
    answered = set() if answered is None else answered
    stamps = [] if stamps is None else stamps
    t0 = time.time()
    last = (n - 1) * 1_000_000
    while time.time() - t0 < timeout and not (stamps and stamps[-1] >= last):
        step(answered, stamps)
    wall = time.time() - t0
    # The last sample's truth can come before its IMU sample is answered,
    # and a reliable effort lost on the wire is repaired only after the
    # writer's next heartbeat (Fast DDS: 3 s): keep answering, and keep the
    # writer alive, for 5 s more, or the simulator waits for that effort
    # for good (a loaded run once ended with 2 999 of 3 000 answered).
    linger = time.time() + 5.0
    while time.time() < linger and time.time() - t0 < timeout:
        step(answered, stamps)
    gaps = sum((b - a) // 1_000_000 - 1 for a, b in zip(stamps, stamps[1:]) if b - a != 1_000_000)
    return {'answered': len(answered), 'truth': len(stamps), 'gaps': gaps,
            'first_ns': stamps[0] if stamps else None, 'last_ns': stamps[-1] if stamps else None,
            'wall_s': round(wall, 2)}


def main(argv: list[str]) -> int:
    vendor, n = argv[0], int(argv[1])
    timeout = float(argv[2]) if len(argv) > 2 else 120.0
    out = {'cyclone': run_cyclone, 'rclpy': run_rclpy}[vendor](n, timeout)
    print(json.dumps(out), flush=True)
    return 0


if __name__ == '__main__':
    sys.exit(main(sys.argv[1:]))
