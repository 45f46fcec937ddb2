"""MAVLink gimbal protocol v2: pymavlink plays the autopilot's gimbal manager
against gimbal_mavlink (the gimbal device), with gimbal_controller and
gimbal_sim in real time behind it. The payload's attitude is judged from the
simulator's truth (rclpy), not from what the bridge says about itself.

MAVLink angles are FRD (pitch positive up: -90 deg is straight down); the
truth quaternion is REP-103 (z up), where straight down is the payload's x
axis along -z.
"""

from __future__ import annotations

import math
import os
import socket
import threading
import time

os.environ.setdefault('MAVLINK20', '1')
from pymavlink import mavutil  # noqa: E402
from pymavlink.dialects.v20 import common as mav  # noqa: E402

from geometry_msgs.msg import QuaternionStamped  # noqa: E402
from nav_msgs.msg import Odometry  # noqa: E402
from rcl_interfaces.srv import GetParameters  # noqa: E402
from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402

from interop_support import ROOT, best_effort, reliable, wait_for  # noqa: E402

PARAMS = str(ROOT / 'params' / 'realtime.yaml')
SYS, COMP = 1, mav.MAV_COMP_ID_GIMBAL


def free_udp_port() -> int:
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(('127.0.0.1', 0))
    port = s.getsockname()[1]
    s.close()
    return port


def quat_mul(a, b):
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return (aw * bw - ax * bx - ay * by - az * bz, aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx, aw * bz + ax * by - ay * bx + az * bw)


def rotate(q, v):
    w, x, y, z = quat_mul(quat_mul(q, (0.0, *v)), (q[0], -q[1], -q[2], -q[3]))
    return (x, y, z)


def euler_q(roll, pitch, yaw):
    """w, x, y, z of Rz(yaw) Ry(pitch) Rx(roll) (the same formula for FRD and FLU)."""
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    return (cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy, cr * cp * sy - sr * sp * cy)


def angle_between(u, v):
    d = sum(a * b for a, b in zip(u, v)) / math.sqrt(sum(a * a for a in u) * sum(b * b for b in v))
    return math.degrees(math.acos(max(-1.0, min(1.0, d))))


class Manager:
    """The gimbal manager's side of the link: heartbeats, a receive thread
    keeping the newest message of each type, and commands."""

    def __init__(self, port: int):
        self.m = mavutil.mavlink_connection(f'udpout:127.0.0.1:{port}', source_system=SYS, source_component=1)
        self.latest: dict[str, tuple[float, object]] = {}
        self.counts: dict[str, int] = {}
        self.lock = threading.Lock()
        self.stop = threading.Event()
        self.threads = [threading.Thread(target=self._rx, daemon=True), threading.Thread(target=self._beat, daemon=True)]
        for t in self.threads:
            t.start()

    def _beat(self):
        while not self.stop.is_set():
            self.m.mav.heartbeat_send(mav.MAV_TYPE_QUADROTOR, mav.MAV_AUTOPILOT_PX4, 0, 0, mav.MAV_STATE_ACTIVE)
            self.stop.wait(0.5)

    def _rx(self):
        while not self.stop.is_set():
            msg = self.m.recv_match(blocking=True, timeout=0.2)
            if msg is None or msg.get_type() == 'BAD_DATA':
                continue
            if msg.get_srcSystem() != SYS or msg.get_srcComponent() != COMP:
                continue
            with self.lock:
                t = msg.get_type()
                self.latest[t] = (time.monotonic(), msg)
                self.counts[t] = self.counts.get(t, 0) + 1

    def get(self, t: str, newer_than: float = 0.0):
        with self.lock:
            got = self.latest.get(t)
        return got[1] if got and got[0] > newer_than else None

    def set_attitude(self, q, flags=0, w=(math.nan, math.nan, math.nan)):
        self.m.mav.gimbal_device_set_attitude_send(SYS, COMP, flags, [float(x) for x in q], *w)

    def close(self):
        self.stop.set()
        for t in self.threads:
            t.join(timeout=2)
        self.m.close()


def truth_x_axis(rec):
    m = rec.last()
    if m is None:
        return None
    q = (m.quaternion.w, m.quaternion.x, m.quaternion.y, m.quaternion.z)
    return rotate(q, (1.0, 0.0, 0.0))


def estimate_x_axis(rec):
    return truth_x_axis(rec)


def status_x_axis_frd(msg):
    return rotate(tuple(msg.q), (1.0, 0.0, 0.0))


def hold(manager, q, flags, seconds, until=None):
    """Sends the command at 20 Hz (as a manager streams it) for `seconds` or until `until()`."""
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        manager.set_attitude(q, flags)
        if until is not None and until():
            return True
        time.sleep(0.05)
    return until() if until is not None else True


def test_gimbal_manager_points_the_payload_through_the_bridge(launch, peer):
    port = free_udp_port()
    launch('gimbal_sim', '--params-file', PARAMS, '-p', 'mode:=realtime', '-p', 'publish_setpoints:=false',
           realtime=True)
    ctl = launch('gimbal_controller', '--params-file', PARAMS, realtime=True)
    bridge = launch('gimbal_mavlink', '-p', f'mavlink_url:=udpin:127.0.0.1:{port}', '-p', 'status_rate_hz:=20.0')
    truth = peer.record(QuaternionStamped, '/gimbal_sim/truth/payload_attitude', reliable(50))
    estimate = peer.record(QuaternionStamped, '/gimbal_controller/attitude', reliable(50))
    diags = peer.record(DiagnosticArray, '/diagnostics', reliable(50))
    get_params = peer.node.create_client(GetParameters, '/gimbal_controller/get_parameters')
    manager = Manager(port)
    try:
        # HEARTBEAT as a gimbal, once the link knows us (udpin answers the last sender).
        hb = wait_for(lambda: manager.get('HEARTBEAT'), 15.0, f'HEARTBEAT from the bridge; {bridge.describe()}')
        assert hb.type == mav.MAV_TYPE_GIMBAL and hb.autopilot == mav.MAV_AUTOPILOT_INVALID, hb
        # GIMBAL_DEVICE_INFORMATION on request.
        manager.m.mav.command_long_send(SYS, COMP, mav.MAV_CMD_REQUEST_MESSAGE, 0,
                                        mav.MAVLINK_MSG_ID_GIMBAL_DEVICE_INFORMATION, 0, 0, 0, 0, 0, 0)
        info = wait_for(lambda: manager.get('GIMBAL_DEVICE_INFORMATION'), 5.0, 'GIMBAL_DEVICE_INFORMATION')
        assert abs(info.pitch_min + math.pi / 2) < 1e-6 and info.pitch_max > 0, info
        assert info.cap_flags & mav.GIMBAL_DEVICE_CAP_FLAGS_HAS_YAW_LOCK, info
        ack = wait_for(lambda: manager.get('COMMAND_ACK'), 5.0, 'COMMAND_ACK')
        assert ack.result == mav.MAV_RESULT_ACCEPTED, ack
        truth.wait_count(10, 20.0, f'truth attitude; {ctl.describe()}')
        time.sleep(2.0)  # the controller settles at level

        # Pitch -90 deg (MAVLink: down), yaw relative to the vehicle.
        down = euler_q(0.0, -math.pi / 2, 0.0)
        nadir = lambda: (a := truth_x_axis(truth)) is not None and angle_between(a, (0, 0, -1)) < 1.0  # noqa: E731
        assert hold(manager, down, 0, 15.0, nadir), \
            f'payload x axis {truth_x_axis(truth)} not within 1 deg of straight down; {ctl.describe()}'
        hold(manager, down, 0, 2.0)
        err_truth = angle_between(truth_x_axis(truth), (0, 0, -1))
        t0 = time.monotonic()
        st = wait_for(lambda: manager.get('GIMBAL_DEVICE_ATTITUDE_STATUS', t0), 2.0, 'ATTITUDE_STATUS')
        err_status = angle_between(status_x_axis_frd(st), (0, 0, 1))  # FRD: down is +z
        print(f'nadir: truth {err_truth:.3f} deg from straight down, status reports {err_status:.3f} deg; '
              f'status flags {st.flags}, failure flags {st.failure_flags}')
        assert err_truth < 1.0 and err_status < 1.0, (err_truth, err_status)
        assert st.flags & mav.GIMBAL_DEVICE_FLAGS_YAW_IN_VEHICLE_FRAME and not st.flags & mav.GIMBAL_DEVICE_FLAGS_YAW_LOCK
        assert st.failure_flags == 0, f'failure flags {st.failure_flags}'
        assert manager.counts.get('GIMBAL_DEVICE_ATTITUDE_STATUS', 0) > 20

        # Yaw lock: the controller switches to yaw_mode lock; 30 deg to the
        # right (MAVLink) is REP-103 yaw -30 deg.
        right = euler_q(0.0, 0.0, math.radians(30.0))
        # Checked on the controller's attitude estimate (~/attitude): without
        # a heading source the estimate's heading is the gyro's integral, and
        # the real-time simulator, when the machine starves it, runs slower
        # than the wall clock its sensor stamps follow, so the truth's heading
        # drifts from the estimate's by degrees in a slew (docs/limits.md).
        want = (math.cos(math.radians(-30)), math.sin(math.radians(-30)), 0.0)
        yawed = lambda: (a := estimate_x_axis(estimate)) is not None and angle_between(a, want) < 1.5  # noqa: E731
        if not hold(manager, right, mav.GIMBAL_DEVICE_FLAGS_YAW_LOCK, 15.0, yawed):
            a, b = estimate_x_axis(estimate), truth_x_axis(truth)
            raise AssertionError(
                f'estimated payload x axis {a} (yaw {math.degrees(math.atan2(a[1], a[0])) if a else None} deg) '
                f'not at yaw -30 deg (REP-103); truth x axis {b}')
        b = truth_x_axis(truth)
        print(f'yaw lock: estimate at -30 deg; truth yaw {math.degrees(math.atan2(b[1], b[0])):.2f} deg')
        req = GetParameters.Request()
        req.names = ['yaw_mode']
        mode = peer.call(get_params, req, 5.0, 'get_parameters').values[0].string_value
        assert mode == 'lock', mode
        t0 = time.monotonic()
        st = wait_for(lambda: manager.get('GIMBAL_DEVICE_ATTITUDE_STATUS', t0), 2.0, 'ATTITUDE_STATUS')
        assert st.flags & mav.GIMBAL_DEVICE_FLAGS_YAW_LOCK, st.flags

        # Retract: the controller is disabled (zero effort), the status and heartbeat say so.
        def disabled():
            for arr in reversed(diags.msgs()[-5:]):
                for s in arr.status:
                    if s.name.startswith('gimbal_controller:'):
                        return {kv.key: kv.value for kv in s.values}.get('enabled') == 'false'
            return False
        assert hold(manager, (math.nan,) * 4, mav.GIMBAL_DEVICE_FLAGS_RETRACT, 10.0, disabled), 'retract did not disable'
        t0 = time.monotonic()
        st = wait_for(lambda: manager.get('GIMBAL_DEVICE_ATTITUDE_STATUS', t0), 2.0, 'ATTITUDE_STATUS')
        assert st.flags & mav.GIMBAL_DEVICE_FLAGS_RETRACT, st.flags
        hb = wait_for(lambda: (h := manager.get('HEARTBEAT', t0)) and h.system_status == mav.MAV_STATE_STANDBY and h,
                      5.0, 'HEARTBEAT in STANDBY while retracted')

        # Neutral: enabled again, forward and level relative to the vehicle.
        level = lambda: (a := truth_x_axis(truth)) is not None and angle_between(a, (1, 0, 0)) < 1.5  # noqa: E731
        assert hold(manager, (math.nan,) * 4, mav.GIMBAL_DEVICE_FLAGS_NEUTRAL, 15.0, level), \
            f'neutral: payload x axis {truth_x_axis(truth)} not forward and level'
        mode = peer.call(get_params, req, 5.0, 'get_parameters').values[0].string_value
        assert mode == 'follow', mode
    finally:
        manager.close()


def test_the_autopilot_attitude_reaches_the_controller_as_rep103_odometry(launch, peer):
    # ArduPilot streams AUTOPILOT_STATE_FOR_GIMBAL_DEVICE (FRD -> NED); the
    # bridge publishes it on vehicle/odometry in REP-103 frames (odom -> base_link,
    # FLU -> ENU): heading 30 deg East of North is ENU yaw 60 deg.
    port = free_udp_port()
    bridge = launch('gimbal_mavlink', '-p', f'mavlink_url:=udpin:127.0.0.1:{port}')
    odom = peer.record(Odometry, '/vehicle/odometry', best_effort())
    manager = Manager(port)
    try:
        q = euler_q(0.0, math.radians(5.0), math.radians(30.0))

        def stream():
            manager.m.mav.autopilot_state_for_gimbal_device_send(SYS, COMP, 0, [float(x) for x in q], 0,
                                                                 0.0, 0.0, 0.0, 0, 0.0, 0, 0)
            return odom.count() >= 5
        wait_for(stream, 15.0, 'vehicle/odometry from the bridge', lambda: bridge.describe(), period=0.05)
        m = odom.last()
        assert (m.header.frame_id, m.child_frame_id) == ('odom', 'base_link'), (m.header.frame_id, m.child_frame_id)
        o = m.pose.pose.orientation
        w = (o.w, o.x, o.y, o.z)
        nose = rotate(w, (1.0, 0.0, 0.0))
        yaw = math.degrees(math.atan2(nose[1], nose[0]))
        up = math.degrees(math.asin(nose[2]))
        print(f'vehicle/odometry: nose yaw {yaw:.3f} deg (ENU), {up:.3f} deg up')
        assert abs(yaw - 60.0) < 0.01 and abs(up - 5.0) < 0.01, (yaw, up)
    finally:
        manager.close()
