"""Manual control over ROS 2 in real time: rclpy publishes sensor_msgs/Joy
(as joy_node does: reliable, 50 Hz) to gimbal_controller, which drives
gimbal_sim's payload (a still base); the payload's true rate
(~/truth/payload_rate) answers the stick. A joystick at rest commands
nothing, a bad reading is refused (and moves nothing), and the axes' modes
switch live through the parameter services."""

from __future__ import annotations

import math
import statistics
import time

import pytest
from geometry_msgs.msg import Vector3Stamped
from rcl_interfaces.msg import ParameterType
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from sensor_msgs.msg import Joy

from interop_support import ROOT, reliable, wait_for

REALTIME = str(ROOT / 'params' / 'realtime.yaml')
MAX_RATE = 0.5


def stamp_s(h) -> float:
    return h.stamp.sec + h.stamp.nanosec * 1e-9


@pytest.mark.time_limit(120)
def test_a_joystick_drives_the_payload_and_modes_switch_live(launch, peer):
    sim = launch('gimbal_sim', '--params-file', REALTIME, '-p', 'mode:=realtime',
                 '-p', 'scenario.base_amplitude_rad_s:=[0.0, 0.0, 0.0]', '-p', 'truth.topics_rate_hz:=200.0',
                 realtime=True)
    ctl = launch('gimbal_controller', '--params-file', REALTIME,
                 '-p', 'manual.axis:=[-1, -1, 2]', '-p', f'manual.max_rate_rad_s:=[{MAX_RATE}, {MAX_RATE}, {MAX_RATE}]',
                 '-p', 'manual.deadband:=[0.1, 0.1, 0.1]',
                 # This process may stall for a few hundred ms on a loaded VM:
                 # the stick must not count as let go then.
                 '-p', 'manual.timeout_s:=2.0', realtime=True)
    rate = peer.record(Vector3Stamped, '/gimbal_sim/truth/payload_rate', reliable(2000))
    rate.wait_count(200, 20.0, f'the truth payload rate; {sim.describe()}')
    pub = peer.publisher(Joy, '/joy', reliable(10))
    stick = {'x': 0.0}

    def send():
        m = Joy()
        m.header.stamp = peer.now_msg()
        m.axes = [0.0, 0.0, stick['x'], 0.0]
        m.buttons = [0, 0]
        pub.publish(m)

    timer = peer.every(0.02, send)
    wait_for(lambda: pub.get_subscription_count() > 0, 10.0, 'gimbal_controller subscribed to /joy')

    def phase(x, seconds):
        """Holds the stick at x; the mean payload yaw rate (truth, payload z)
        over the second half of the hold (simulation time)."""
        stick['x'] = x
        t0 = stamp_s(rate.last().header)
        wait_for(lambda: stamp_s(rate.last().header) >= t0 + seconds, 4.0 * seconds + 10.0,
                 f'{seconds} s of simulated time')
        z = [m.vector.z for m in rate.msgs() if t0 + 0.5 * seconds <= stamp_s(m.header) < t0 + seconds]
        return statistics.fmean(z), len(z)

    try:
        rest, n0 = phase(0.05, 2.0)
        full, n1 = phase(1.0, 3.0)
        back, n2 = phase(-1.0, 3.0)
        # A reading the mapping cannot use (NaN on the mapped axis): refused,
        # and nothing moves (the last good reading is the stick at rest).
        stick['x'] = 0.0
        time.sleep(0.5)
        stick['x'] = float('nan')
        bad, n3 = phase(float('nan'), 2.0)
        print(f'payload yaw rate (truth): at rest {math.degrees(rest):.3f} deg/s ({n0} samples), full stick '
              f'{math.degrees(full):.3f} deg/s, full back {math.degrees(back):.3f} deg/s (expected +-'
              f'{math.degrees(MAX_RATE):.3f}), NaN readings {math.degrees(bad):.3f} deg/s; {ctl.describe()}')
        assert abs(rest) < 0.05 * MAX_RATE, rest
        assert abs(full - MAX_RATE) <= 0.05 * MAX_RATE, full
        assert abs(back + MAX_RATE) <= 0.05 * MAX_RATE, back
        assert abs(bad) < 0.05 * MAX_RATE, bad
        assert n0 > 100 and n1 > 100 and n2 > 100 and n3 > 100, (n0, n1, n2, n3)
    finally:
        timer.cancel()
    # The modes switch live; a mode that does not exist is refused by name.
    pc = AsyncParameterClient(peer.node, '/gimbal_controller')
    assert pc.wait_for_services(timeout_sec=10.0)
    for name, value in [('roll_mode', 'fpv'), ('pitch_mode', 'follow'), ('yaw_mode', 'lock'), ('yaw_mode', 'fpv')]:
        r = peer.result(pc.set_parameters([Parameter(name, Parameter.Type.STRING, value)]), 5.0, name)
        assert r.results[0].successful, (name, value, r.results[0].reason)
    r = peer.result(pc.set_parameters([Parameter('roll_mode', Parameter.Type.STRING, 'sideways')]), 5.0, 'roll_mode')
    assert not r.results[0].successful and 'sideways' in r.results[0].reason, r.results[0].reason
    got = peer.result(pc.get_parameters(['roll_mode', 'pitch_mode', 'yaw_mode']), 5.0, 'get_parameters')
    assert [v.string_value for v in got.values] == ['fpv', 'follow', 'fpv'], got
    assert all(v.type == ParameterType.PARAMETER_STRING for v in got.values)
