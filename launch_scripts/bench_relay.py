#!/usr/bin/env python3
"""The rclpy reference point of gimbal_bench's latency figure.

Stands in for gimbal_controller in the sample-triggered latency test: for
every sensor_msgs/Imu on /imu (sensor-data QoS: best effort, keep last 5) it
publishes a sensor_msgs/JointState on /effort carrying the same header stamp
and zero efforts, with the QoS our controller uses for `effort` (reliable,
volatile, keep last 10). One callback, single-threaded executor: the least
work an rclpy node can do per sample, so the difference to gimbal_controller
is the client library and middleware, not the control law.

Run it with the venv's interpreter (rclpy Kilted wheels, Fast DDS):

    ROS_DOMAIN_ID=83 .venv/bin/python launch_scripts/bench_relay.py

Prints "ready" on stdout once its entities exist; stops on SIGINT/SIGTERM
and then prints "relayed N" (the number of samples answered).
"""

from __future__ import annotations

import sys

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from rclpy.signals import SignalHandlerOptions
from sensor_msgs.msg import Imu, JointState

JOINTS = ['azimuth_joint', 'roll_joint', 'pitch_joint']


class Relay(Node):
    def __init__(self) -> None:
        super().__init__('bench_relay')
        effort_qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                                history=HistoryPolicy.KEEP_LAST, durability=DurabilityPolicy.VOLATILE)
        self.pub = self.create_publisher(JointState, 'effort', effort_qos)
        self.sub = self.create_subscription(Imu, 'imu', self.on_imu, qos_profile_sensor_data)
        self.count = 0

    def on_imu(self, msg: Imu) -> None:
        out = JointState()
        out.header.stamp = msg.header.stamp
        out.name = JOINTS
        out.effort = [0.0, 0.0, 0.0]
        self.pub.publish(out)
        self.count += 1


def main() -> int:
    # rclpy's own handlers (SIGINT, SIGTERM) wake the executor's wait set; a
    # Python-level handler would only run once spin() returns to Python.
    rclpy.init(signal_handler_options=SignalHandlerOptions.ALL)
    node = Relay()
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    print('ready', flush=True)
    try:
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    print(f'relayed {node.count}', flush=True)
    try:
        node.destroy_node()
    except Exception:  # already torn down by the shutdown
        pass
    rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
