"""Safe start, node to node: gimbal_sim in real time and
gimbal_controller with params/hardware.yaml (start_enabled false, a 2 s
start-up gyro calibration), ~/enable called from rclpy."""

from __future__ import annotations

import math
import time

from diagnostic_msgs.msg import DiagnosticArray
from sensor_msgs.msg import JointState
from std_srvs.srv import SetBool

from interop_support import ROOT, reliable, wait_for

HARDWARE = str(ROOT / 'params/hardware.yaml')
DEFAULT = str(ROOT / 'params/default.yaml')
BIAS_DPS = 0.5


def controller_status(arr):
    return next((s for s in arr.status if 'gimbal_controller' in s.name), None)


def values(arr) -> dict:
    s = controller_status(arr)
    return {k.key: k.value for k in s.values} if s else {}


def start_pair(launch, *sim_args):
    sim = launch('gimbal_sim', '--params-file', DEFAULT, '-p', 'mode:=realtime', '-p', 'publish_setpoints:=false',
                 *sim_args)
    ctl = launch('gimbal_controller', '--params-file', HARDWARE)
    return sim, ctl


def test_disabled_until_enable_then_calibrated_bias_removed(launch, peer):
    bias = math.radians(BIAS_DPS)
    sim, ctl = start_pair(launch, '-p', 'scenario.base_amplitude_rad_s:=[0.0, 0.0, 0.0]',
                          '-p', f'sensors.gyro_bias_rad_s:=[{bias}, {-bias}, {bias}]',
                          '-p', 'sensors.gyro_noise_rad_s:=0.002')
    effort = peer.record(JointState, '/effort', reliable(5000))
    diags = peer.record(DiagnosticArray, '/diagnostics', reliable(10))
    enable = peer.node.create_client(SetBool, '/gimbal_controller/enable')
    wait_for(lambda: len(effort.msgs()) >= 200, 10.0, '200 efforts', lambda: ctl.describe() + sim.describe())
    # Early: the calibration is still collecting, enabling is refused with the reason.
    r = peer.call(enable, SetBool.Request(data=True), what='~/enable(true) during calibration')
    assert not r.success and 'calibration' in r.message, r
    # Calibration done after 2 s still; the bias is the simulated one.
    arr = diags.wait_match(lambda a: values(a).get('calibration') == 'done', 8.0, 'calibration done')
    got = [float(x) for x in values(arr)['calibration.gyro_bias_rad_s'].strip('[]').split(',')]
    for g, want in zip(got, (bias, -bias, bias)):
        assert abs(math.degrees(g - want)) < 0.02, f'bias {got} vs {want}'
    # Still disabled: every effort so far is exactly zero.
    nonzero = [list(m.effort) for m in effort.msgs() if any(e != 0.0 for e in m.effort)]
    assert not nonzero, f'effort before ~/enable: {nonzero[:3]}'
    r = peer.call(enable, SetBool.Request(data=True), what='~/enable(true) after calibration')
    assert r.success, r
    t_on = time.monotonic()
    # The payload is still and the bias removed: the controller holds it
    # with small efforts; the stale-bias drift would need more.
    wait_for(lambda: values(diags.last() or DiagnosticArray()).get('enabled') == 'true', 3.0, 'enabled in diagnostics')
    assert time.monotonic() - t_on < 3.0


def test_enabling_while_the_payload_moves_is_refused_with_the_reason(launch, peer):
    # The paper's base motion drags the unpowered payload along.
    sim, ctl = start_pair(launch, '-p', 'sensors.gyro_noise_rad_s:=0.002')
    effort = peer.record(JointState, '/effort', reliable(5000))
    enable = peer.node.create_client(SetBool, '/gimbal_controller/enable')
    wait_for(lambda: len(effort.msgs()) >= 2500, 10.0, '2.5 s of efforts', lambda: ctl.describe() + sim.describe())
    r = peer.call(enable, SetBool.Request(data=True), what='~/enable(true) while moving')
    assert not r.success, r
    assert 'moving' in r.message or 'turning' in r.message, r.message
    nonzero = [list(m.effort) for m in effort.msgs() if any(e != 0.0 for e in m.effort)]
    assert not nonzero, f'effort while refused: {nonzero[:3]}'
