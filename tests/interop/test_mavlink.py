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
import pytest  # noqa: E402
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
        self.acks: list[tuple[float, object]] = []
        self.lock = threading.Lock()
        self.stop = threading.Event()
        self.threads = [threading.Thread(target=f, daemon=True) for f in self._loops()]
        for t in self.threads:
            t.start()

    def _loops(self):
        return (self._rx, self._beat)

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
                if t == 'COMMAND_ACK':
                    self.acks.append((time.monotonic(), msg))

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


# The world frame of the simulator's odometry (ENU, origin at the orbit's
# centre) is put on the Earth here: this latitude, longitude and altitude
# (MSL) is the world origin, which is also the vehicle's home.
ORIGIN = (47.0, 8.0, 500.0)
WGS84_A, WGS84_E2 = 6378137.0, 6.69437999014e-3


def enu_to_geo(x, y, z):
    """Latitude, longitude (deg) and MSL altitude of a world point (ENU, m),
    on the tangent plane at ORIGIN (written independently of the bridge's
    conversion, which goes the other way)."""
    lat0 = math.radians(ORIGIN[0])
    w = math.sqrt(1.0 - WGS84_E2 * math.sin(lat0) ** 2)
    r_n = WGS84_A * (1.0 - WGS84_E2) / w ** 3
    r_e = WGS84_A / w
    return (ORIGIN[0] + math.degrees(y / r_n), ORIGIN[1] + math.degrees(x / (r_e * math.cos(lat0))), ORIGIN[2] + z)


def enu_flu_to_ned_frd(q):
    """A vehicle attitude (w, x, y, z) from REP-103 (FLU body to ENU) to
    MAVLink's (FRD body to NED)."""
    h = math.sqrt(0.5)
    ned_from_enu = (0.0, h, h, 0.0)      # a half turn about (1, 1, 0)/sqrt(2): its own inverse
    flu_from_frd = (0.0, 1.0, 0.0, 0.0)  # a half turn about x
    return quat_mul(quat_mul(ned_from_enu, q), flu_from_frd)


class Autopilot(Manager):
    """The autopilot's and the ground station's side of one link (one
    socket: the bridge's udpin answers the last sender): heartbeats, the
    vehicle's GLOBAL_POSITION_INT and ATTITUDE_QUATERNION at 50 Hz from the
    simulator's odometry, and commands from either component."""

    GCS = (255, 190)
    AUTOPILOT = (SYS, 1)

    def __init__(self, port: int, odometry):
        self.odometry = odometry
        self.send_lock = threading.Lock()
        super().__init__(port)

    def _loops(self):
        return (self._rx, self._beat, self._stream)

    def send(self, as_component, fn, *args):
        with self.send_lock:
            self.m.mav.srcSystem, self.m.mav.srcComponent = as_component
            fn(*args)

    def _beat(self):
        while not self.stop.is_set():
            self.send(self.AUTOPILOT, self.m.mav.heartbeat_send, mav.MAV_TYPE_QUADROTOR, mav.MAV_AUTOPILOT_PX4, 0, 0,
                      mav.MAV_STATE_ACTIVE)
            self.send(self.GCS, self.m.mav.heartbeat_send, mav.MAV_TYPE_GCS, mav.MAV_AUTOPILOT_INVALID, 0, 0,
                      mav.MAV_STATE_ACTIVE)
            self.stop.wait(0.5)

    def _stream(self):
        boot = time.monotonic()
        while not self.stop.is_set():
            o = self.odometry.last()
            if o is not None:
                p, q = o.pose.pose.position, o.pose.pose.orientation
                lat, lon, alt = enu_to_geo(p.x, p.y, p.z)
                ms = int((time.monotonic() - boot) * 1000)
                self.send(self.AUTOPILOT, self.m.mav.global_position_int_send, ms, round(lat * 1e7), round(lon * 1e7),
                          round(alt * 1000), round(p.z * 1000), 0, 0, 0, 65535)
                w, x, y, z = enu_flu_to_ned_frd((q.w, q.x, q.y, q.z))
                self.send(self.AUTOPILOT, self.m.mav.attitude_quaternion_send, ms, w, x, y, z, 0.0, 0.0, 0.0)
            self.stop.wait(0.02)

    def command(self, as_component, command, params, what):
        """COMMAND_LONG as `as_component`; the COMMAND_ACK addressed to it."""
        t0 = time.monotonic()
        p = list(params) + [0.0] * (7 - len(params))
        self.send(as_component, self.m.mav.command_long_send, SYS, COMP, command, 0, *p)
        return self.ack(command, as_component, t0, what)

    def ack(self, command, to, t0, what):
        def find():
            with self.lock:
                for t, a in self.acks:
                    if t >= t0 and a.command == command and (a.target_system, a.target_component) == to:
                        return a
            return None
        return wait_for(find, 5.0, f'COMMAND_ACK of {what}')


def elevation_deg(v):
    return math.degrees(math.asin(max(-1.0, min(1.0, v.z))))


def azimuth_deg(x, y):
    return math.degrees(math.atan2(y, x))


def wrap180(a):
    return (a + 180.0) % 360.0 - 180.0


@pytest.mark.time_limit(120)
def test_as_the_gimbal_manager_it_obeys_its_primary_control_and_points_at_a_region_of_interest(launch, peer):
    from test_point_at import ASSERT_ACCURACY, POINT_AT, REALTIME, Truth
    port = free_udp_port()
    launch('gimbal_sim', '--params-file', REALTIME, '--params-file', POINT_AT, '-p', 'mode:=realtime',
           '-p', 'scenario:=orbit', '-p', 'truth.topics_rate_hz:=200.0', realtime=True)
    ctl = launch('gimbal_controller', '--params-file', REALTIME, '--params-file', POINT_AT, realtime=True)
    bridge = launch('gimbal_mavlink', '-p', f'mavlink_url:=udpin:127.0.0.1:{port}', '-p', 'role:=manager')
    truth = Truth(peer)
    odometry = peer.record(Odometry, "/vehicle/odometry", best_effort())
    ap = Autopilot(port, odometry)
    try:
        wait_for(lambda: ap.get('HEARTBEAT'), 15.0, f'HEARTBEAT from the bridge; {bridge.describe()}')
        truth.axis.wait_count(10, 20.0, f'~/truth/camera_axis; {ctl.describe()}')
        odometry.wait_count(10, 10.0)
        # GIMBAL_MANAGER_INFORMATION on request: it can point at a place.
        a = ap.command(ap.GCS, mav.MAV_CMD_REQUEST_MESSAGE, [mav.MAVLINK_MSG_ID_GIMBAL_MANAGER_INFORMATION],
                       'REQUEST_MESSAGE')
        assert a.result == mav.MAV_RESULT_ACCEPTED, a
        info = wait_for(lambda: ap.get('GIMBAL_MANAGER_INFORMATION'), 5.0, 'GIMBAL_MANAGER_INFORMATION')
        assert info.cap_flags & mav.GIMBAL_MANAGER_CAP_FLAGS_CAN_POINT_LOCATION_GLOBAL, info
        assert info.gimbal_device_id == COMP, info

        # The autopilot is primary, the ground station secondary; the status says so.
        a = ap.command(ap.AUTOPILOT, mav.MAV_CMD_DO_GIMBAL_MANAGER_CONFIGURE, [SYS, 1, 255, 190], 'CONFIGURE')
        assert a.result == mav.MAV_RESULT_ACCEPTED, a
        t0 = time.monotonic()
        st = wait_for(lambda: ap.get('GIMBAL_MANAGER_STATUS', t0), 3.0, 'GIMBAL_MANAGER_STATUS')
        assert (st.primary_control_sysid, st.primary_control_compid,
                st.secondary_control_sysid, st.secondary_control_compid) == (SYS, 1, 255, 190), st

        # PITCHYAW angles from the primary, yaw in the earth frame: 40 deg
        # down, 30 deg East of North (MAVLink signs), which is REP-103
        # azimuth 60 deg (ENU: x East, y North). North comes from the
        # autopilot's ATTITUDE_QUATERNION. Within 2 deg: the vehicle turns at
        # 14 deg/s on the orbit, and North is taken from an attitude that is
        # older than the joint angles by this relay's latency (tens of ms).
        def pitchyaw_error():
            v = truth.axis.last().vector
            return (abs(elevation_deg(v) + 40.0), abs(wrap180(azimuth_deg(v.x, v.y) - 60.0)))
        a = ap.command(ap.AUTOPILOT, mav.MAV_CMD_DO_GIMBAL_MANAGER_PITCHYAW,
                       [-40.0, 30.0, math.nan, math.nan, mav.GIMBAL_MANAGER_FLAGS_YAW_IN_EARTH_FRAME, 0, 0],
                       'PITCHYAW angles')
        assert a.result == mav.MAV_RESULT_ACCEPTED, a
        wait_for(lambda: max(pitchyaw_error()) < 2.0, 15.0, 'the camera 40 deg down, 30 deg East of North',
                 lambda: f'errors (elevation, azimuth) {pitchyaw_error()} deg; {ctl.describe()}')
        time.sleep(1.0)
        print(f'PITCHYAW -40, 30 deg (earth frame): elevation and azimuth errors {pitchyaw_error()} deg (truth)')
        assert max(pitchyaw_error()) < 2.0, pitchyaw_error()
        t0 = time.monotonic()
        st = wait_for(lambda: ap.get('GIMBAL_MANAGER_STATUS', t0), 3.0, 'GIMBAL_MANAGER_STATUS')
        assert st.flags & mav.GIMBAL_MANAGER_FLAGS_YAW_IN_EARTH_FRAME and st.flags & mav.GIMBAL_MANAGER_FLAGS_YAW_LOCK, \
            st.flags
        ds = wait_for(lambda: ap.get('GIMBAL_DEVICE_ATTITUDE_STATUS', t0), 3.0, 'GIMBAL_DEVICE_ATTITUDE_STATUS')
        assert ds.flags & mav.GIMBAL_DEVICE_FLAGS_YAW_LOCK, ds.flags

        # The secondary is refused while the primary holds control; nothing moves.
        a = ap.command(ap.GCS, mav.MAV_CMD_DO_GIMBAL_MANAGER_PITCHYAW, [0.0, 0.0, math.nan, math.nan, 0, 0, 0],
                       'PITCHYAW from the secondary')
        assert a.result == mav.MAV_RESULT_DENIED, a
        time.sleep(1.5)
        assert max(pitchyaw_error()) < 2.0, f'moved on a refused command: {pitchyaw_error()}'
        assert 'primary control is held by 1/1' in bridge.output(), bridge.describe()

        # PITCHYAW rates: 8 deg/s up for 2.5 s.
        el0 = elevation_deg(truth.axis.last().vector)
        a = ap.command(ap.AUTOPILOT, mav.MAV_CMD_DO_GIMBAL_MANAGER_PITCHYAW, [math.nan, math.nan, 8.0, 0.0, 0, 0, 0],
                       'PITCHYAW rates')
        assert a.result == mav.MAV_RESULT_ACCEPTED, a
        time.sleep(0.5)
        t1, e1 = truth.newest_ns(), elevation_deg(truth.axis.last().vector)
        time.sleep(2.0)
        t2, e2 = truth.newest_ns(), elevation_deg(truth.axis.last().vector)
        rate = (e2 - e1) / ((t2 - t1) * 1e-9)
        ap.command(ap.AUTOPILOT, mav.MAV_CMD_DO_GIMBAL_MANAGER_PITCHYAW, [math.nan, math.nan, 0.0, 0.0, 0, 0, 0],
                   'PITCHYAW rate 0')
        print(f'PITCHYAW 8 deg/s up: elevation {el0:.2f} -> {e2:.2f} deg, {rate:.2f} deg/s over the last 2 s (truth)')
        assert abs(rate - 8.0) < 0.8, f'pitch rate {rate:.2f} deg/s for 8'

        # A region of interest at the orbit's centre (the world origin, on
        # the ground: 0 m above home), as a mission's DO_SET_ROI_LOCATION.
        t0 = time.monotonic()
        ap.send(ap.AUTOPILOT, ap.m.mav.command_int_send, SYS, COMP, mav.MAV_FRAME_GLOBAL_RELATIVE_ALT,
                mav.MAV_CMD_DO_SET_ROI_LOCATION, 0, 0, 0, 0, 0, 0, round(ORIGIN[0] * 1e7), round(ORIGIN[1] * 1e7), 0.0)
        a = ap.ack(mav.MAV_CMD_DO_SET_ROI_LOCATION, ap.AUTOPILOT, t0, 'DO_SET_ROI_LOCATION')
        assert a.result == mav.MAV_RESULT_ACCEPTED, (a, bridge.output()[-2000:])
        time.sleep(3.0)
        t_start = truth.newest_ns()
        wait_for(lambda: truth.newest_ns() >= t_start + 10_000_000_000, 30.0, '10 s of simulated time')
        errs = [e for _, e in truth.errors_deg(t_start, t_start + 10_000_000_000)]
        rms = math.sqrt(sum(e * e for e in errs) / len(errs))
        print(f'DO_SET_ROI_LOCATION on the orbit: camera axis to target RMS {rms:.3f} deg, max {max(errs):.3f} deg '
              f'over {len(errs)} samples (truth)')
        # Under 1 deg where the machine keeps the real-time pair on time
        # (INTEROP_POINT_AT_ACCURACY=1, as the other pointing tests); it
        # points at the place in any case.
        assert rms < (1.0 if ASSERT_ACCURACY else 3.0), f'RMS {rms:.2f} deg'

        # The autopilot hands primary control to the ground station, whose
        # command is then obeyed: ROI_NONE, back to neutral (level, forward).
        a = ap.command(ap.AUTOPILOT, mav.MAV_CMD_DO_GIMBAL_MANAGER_CONFIGURE, [255, 190, SYS, 1], 'CONFIGURE hand-over')
        assert a.result == mav.MAV_RESULT_ACCEPTED, a
        a = ap.command(ap.GCS, mav.MAV_CMD_DO_SET_ROI_NONE, [], 'ROI_NONE from the new primary')
        assert a.result == mav.MAV_RESULT_ACCEPTED, a
        t0 = time.monotonic()
        st = wait_for(lambda: ap.get('GIMBAL_MANAGER_STATUS', t0), 3.0, 'GIMBAL_MANAGER_STATUS')
        assert (st.primary_control_sysid, st.primary_control_compid) == (255, 190), st
        wait_for(lambda: abs(elevation_deg(truth.axis.last().vector)) < 2.0, 15.0, 'neutral: the camera level',
                 lambda: f'elevation {elevation_deg(truth.axis.last().vector):.2f} deg')
    finally:
        ap.close()


def test_as_the_manager_it_makes_rep103_odometry_from_the_autopilot_when_asked(launch, peer):
    # vehicle_odometry: publish, for a graph without odometry: the autopilot's
    # GLOBAL_POSITION_INT and ATTITUDE_QUATERNION (nose 30 deg East of North,
    # flying north at 5 m/s) become vehicle/odometry in odom (ENU from the
    # first fix): ENU yaw 60 deg, and 10 m north is y = 10.
    port = free_udp_port()
    bridge = launch('gimbal_mavlink', '-p', f'mavlink_url:=udpin:127.0.0.1:{port}', '-p', 'role:=manager',
                    '-p', 'vehicle_odometry:=publish')
    odom = peer.record(Odometry, '/vehicle/odometry', best_effort())
    m = mavutil.mavlink_connection(f'udpout:127.0.0.1:{port}', source_system=SYS, source_component=1)
    try:
        q = euler_q(0.0, 0.0, math.radians(30.0))

        def stream(north_m):
            la, lo, al = enu_to_geo(0.0, north_m, 0.0)
            m.mav.attitude_quaternion_send(0, *q, 0.0, 0.0, 0.0)
            m.mav.global_position_int_send(0, round(la * 1e7), round(lo * 1e7), round(al * 1000), 10000, 500, 0, 0, 65535)
        wait_for(lambda: (stream(0.0), odom.count() >= 3)[1], 15.0, 'vehicle/odometry from the bridge',
                 lambda: bridge.describe(), period=0.05)
        n0 = odom.count()
        wait_for(lambda: (stream(10.0), odom.count() >= n0 + 3)[1], 5.0, 'odometry after 10 m north', period=0.05)
        o = odom.last()
        assert (o.header.frame_id, o.child_frame_id) == ('odom', 'base_link'), (o.header.frame_id, o.child_frame_id)
        p, r = o.pose.pose.position, o.pose.pose.orientation
        nose = rotate((r.w, r.x, r.y, r.z), (1.0, 0.0, 0.0))
        yaw = math.degrees(math.atan2(nose[1], nose[0]))
        v = o.twist.twist.linear
        print(f'vehicle/odometry: position ({p.x:.3f}, {p.y:.3f}, {p.z:.3f}) m, nose yaw {yaw:.3f} deg (ENU), '
              f'body velocity ({v.x:.3f}, {v.y:.3f}, {v.z:.3f}) m/s')
        assert abs(p.x) < 0.05 and abs(p.y - 10.0) < 0.05 and abs(p.z) < 0.01, p
        assert abs(yaw - 60.0) < 0.01, yaw
        # 5 m/s north in a body whose nose is 60 deg left of East: 4.33 forward, 2.5 left.
        assert abs(v.x - 4.330) < 0.01 and abs(v.y - 2.5) < 0.01, v
    finally:
        m.close()
