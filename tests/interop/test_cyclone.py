"""A second DDS vendor: Eclipse Cyclone DDS (the `cyclonedds` Python binding,
no ROS), beside rclpy on Fast DDS, as our nodes' peer.

1. The closed loop through a Cyclone relay (gimbal_sim's imu and
   joint_states to the controller, its effort back: Cyclone reads what
   RustDDS writes and writes what RustDDS reads, with ROS 2 wire names and
   types) stabilizes like the same loop through the rclpy relay, measured
   in the same test: payload-rate RMS within 1.2x.
2. Reliable both ways under 5 % packet loss (nftables on `lo`), with
   Cyclone and with rclpy as the peer: gimbal_sim in lockstep, the peer
   answering each IMU sample once with a reliable effort (a lost one stalls
   the run) and reading the reliable keep-all truth (none may be missing).
   The repairs run through the vendored RustDDS's ACKNACK and HEARTBEAT
   handling with both vendors.
3. Services in rmw_cyclonedds's request/reply format, answered by our
   servers beside rmw_fastrtps's, with our own clients on the same services.
"""

import json
import math
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest
from rclpy.serialization import deserialize_message
from geometry_msgs.msg import Vector3Stamped
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger

from interop_support import ROOT, RT_PRIORITY, FileRecord, wait_for

HERE = Path(__file__).resolve().parent
RELAY = HERE / 'relay.py'
CYCLONE_RELAY = HERE / 'cyclone_relay.py'
PEER = HERE / 'lockstep_peer.py'
ROUTES = [
    'sensor_msgs/msg/Imu:/sim/imu:/imu:best_effort',
    'sensor_msgs/msg/JointState:/sim/joint_states:/joint_states:best_effort',
    'sensor_msgs/msg/JointState:/effort:/sim/effort:reliable:lat',
]
SETTLE_S, WINDOW_S = 1.0, 6.0


def rms_after_reset(launch, peer, tmp_path, relay_program, tag):
    """Payload-rate RMS (x, y, z), °/s, over [SETTLE_S, SETTLE_S + WINDOW_S]
    of a run started with /gimbal_sim/reset under control, the loop closed
    through the relay `relay_program`; the nodes are stopped after."""
    truth_file, effort_file = tmp_path / f'truth_{tag}.rec', tmp_path / f'effort_{tag}.rec'
    recorder = launch(f'recorder_{tag}', raw_args=[
        f'record=geometry_msgs/msg/Vector3Stamped:/gimbal_sim/truth/payload_rate:reliable:{truth_file}',
        # The controller's own effort (RustDDS to rclpy): the loop is closed
        # once it is non-zero; the relay's counts show it went through.
        f'record=sensor_msgs/msg/JointState:/effort:reliable:{effort_file}',
    ], program=[sys.executable, str(RELAY)], realtime=max(1, RT_PRIORITY - 5))
    relay = launch(f'relay_{tag}', raw_args=ROUTES, program=[sys.executable, str(relay_program)], realtime=True)
    for p in (recorder, relay):
        wait_for(lambda: 'ready' in p.output(), 15.0, f'{p.binary} to start', lambda: p.describe())
    sim = launch('gimbal_sim', '-p', 'mode:=realtime', '-r', 'imu:=/sim/imu', '-r', 'joint_states:=/sim/joint_states',
                 '-r', 'effort:=/sim/effort', realtime=True)
    ctl = launch('gimbal_controller', '--params-file', str(ROOT / 'params/realtime.yaml'), realtime=True)
    truth, efforts = FileRecord(truth_file), FileRecord(effort_file)
    wait_for(lambda: any(any(deserialize_message(r, JointState).effort) for r in efforts.msgs()[-50:]), 20.0,
             f'non-zero efforts from the controller ({tag} relay)', lambda: f'{ctl.describe()}; {relay.describe()}')
    # Truth from before the reset (the recorder matched): the reset then
    # shows as the stamps starting again.
    wait_for(lambda: truth.count() >= 500, 20.0, f'truth from gimbal_sim ({tag})', lambda: f'{recorder.describe()}')
    for node in ('gimbal_controller', 'gimbal_sim'):
        r = peer.call(peer.node.create_client(Trigger, f'/{node}/reset'), Trigger.Request(), what=f'/{node}/reset')
        assert r.success, r
    runs = [[]]

    def update():
        for raw in truth.msgs()[sum(map(len, runs)):]:
            m = deserialize_message(raw, Vector3Stamped)
            t = m.header.stamp.sec + m.header.stamp.nanosec * 1e-9
            if runs[-1] and t < runs[-1][-1][0]:
                runs.append([])
            runs[-1].append((t, (m.vector.x, m.vector.y, m.vector.z)))
        return runs
    wait_for(lambda: len(update()) >= 2 and runs[-1][-1][0] >= SETTLE_S + WINDOW_S, 40.0,
             f'{SETTLE_S + WINDOW_S} s of truth after /gimbal_sim/reset ({tag})', lambda: f'{relay.describe()}')
    sel = [w for t, w in runs[-1] if SETTLE_S <= t <= SETTLE_S + WINDOW_S]
    assert len(sel) >= 0.75 * WINDOW_S * 1000, f'{tag}: only {len(sel)} truth samples in {WINDOW_S} s'
    rms = [math.degrees(math.sqrt(sum(w[i] ** 2 for w in sel) / len(sel))) for i in range(3)]
    for p in (ctl, sim, relay, recorder):
        p.stop(timeout=5.0)
    lat = [ln for ln in relay.output().splitlines() if ln.startswith('latency ')]
    print(f'{tag} relay: {lat[0] if lat else "no latency figures"} (IMU stamp to effort through the relay, p50 p99 max ms)')
    return rms, len(sel)


@pytest.mark.time_limit(150)
def test_the_loop_through_cyclone_stabilizes_like_the_loop_through_rclpy(launch, peer, tmp_path):
    fast, n_fast = rms_after_reset(launch, peer, tmp_path, RELAY, 'rclpy')
    cyc, n_cyc = rms_after_reset(launch, peer, tmp_path, CYCLONE_RELAY, 'cyclone')
    total = lambda r: math.sqrt(sum(x * x for x in r))  # noqa: E731
    print(f'payload-rate RMS x/y/z °/s: through rclpy {[round(x, 4) for x in fast]} ({n_fast} samples), '
          f'through Cyclone {[round(x, 4) for x in cyc]} ({n_cyc}); ratio {total(cyc) / total(fast):.2f}')
    assert all(x < 1.0 for x in cyc), f'not stabilized through Cyclone: {cyc} °/s'
    assert total(cyc) <= 1.2 * total(fast), f'through Cyclone {cyc} °/s, through rclpy {fast} °/s: over 1.2x'


LOSS_TABLE = 'gimbal_interop_loss'


def set_loss(pct: int):
    subprocess.run(['nft', 'delete', 'table', 'inet', LOSS_TABLE], capture_output=True)
    if pct:
        rule = f'oifname "lo" meta l4proto udp numgen random mod 100 < {pct} counter drop'
        subprocess.run(['nft', '-f', '-'], check=True, text=True, input=(
            f'table inet {LOSS_TABLE} {{ chain out {{ type filter hook output priority 0; policy accept; {rule}; }}; }}'))


def dropped() -> int:
    out = subprocess.run(['nft', 'list', 'table', 'inet', LOSS_TABLE], capture_output=True, text=True).stdout
    return sum(int(w.split()[1]) for w in out.split('counter')[1:] if w.split()[0] == 'packets')


@pytest.mark.time_limit(150)
@pytest.mark.parametrize('vendor', ['cyclone', 'rclpy'])
def test_reliable_topics_lose_nothing_both_ways_under_5_percent_loss(launch, domain_id, vendor):
    if subprocess.run(['nft', 'list', 'tables'], capture_output=True).returncode != 0:
        pytest.skip('nft (nftables) not available here: no packet loss')
    n = 3000
    set_loss(5)
    try:
        peer_proc = subprocess.Popen([sys.executable, str(PEER), vendor, str(n), '150'],
                                     env=dict(os.environ, ROS_DOMAIN_ID=str(domain_id)),
                                     stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=HERE)
        sim = launch('gimbal_sim', '--params-file', str(ROOT / 'params/default.yaml'), '-p', 'mode:=lockstep',
                     '-p', f'scenario.duration_s:={n / 1000}', '-p', 'publish_setpoints:=false',
                     # The peer's start-up (its interpreter, its discovery) may
                     # take seconds on a loaded machine; a lost effort is never
                     # answered again, so it still stalls the run for good.
                     '-p', 'effort_timeout_s:=100.0')
        out, err = peer_proc.communicate(timeout=200)
        lost = dropped()
    finally:
        set_loss(0)
    assert peer_proc.returncode == 0, err[-3000:]
    r = json.loads(out.strip().splitlines()[-1])
    print(f'{vendor}, 5 % loss ({lost} packets dropped): {r}')
    assert lost > 50, f'the loss rule dropped only {lost} packets'
    # The simulator logs the end of the run just after its last truth sample,
    # which the peer may have read already: allow it a moment (a loaded
    # machine once read the log before the line was there).
    finished = 'run finished: ' + str(n) + ' samples'
    until = time.monotonic() + 10.0
    log = sim.output()
    while finished not in log and time.monotonic() < until and sim.alive():
        time.sleep(0.2)
        log = sim.output()
    assert finished in log, (
        f'the lockstep run did not finish: an effort from {vendor} was lost? {r}; sim log tail: {log[-2000:]}')
    assert r['answered'] == n, r
    assert r['gaps'] == 0 and r['last_ns'] == (n - 1) * 1_000_000, f'reliable truth samples lost to {vendor}: {r}'


def cyclone_safe_call(client, request, timeout):
    """`client.call`, where a reply this client cannot decode (another
    format's, for another client) is skipped like one for another call."""
    try:
        return client.call(request, timeout)
    except Exception as e:  # noqa: BLE001 - the binding raises plain exceptions on a bad sample
        client.others += 1
        print(f'undecodable reply skipped: {e!r}')
        return None


@pytest.mark.time_limit(150)
def test_services_answer_every_call_in_rmw_cyclonedds_format(launch, domain_id, peer):
    """rmw_cyclonedds's service format (the call's header inside the body,
    no related sample identity): every call of a Cyclone client is answered
    with its header, by the controller's and the simulator's servers, while
    an rclpy client on the same service is answered too; then a lockstep
    experiment (our own ros2-client clients) runs while Cyclone clients
    call the same services, whose replies reach the experiment's reply
    readers too: it must finish."""
    from rcl_interfaces.srv import GetParameters

    from cyclone_types import (GetParametersRequestCyclone, GetParametersResponseCyclone, SetBoolRequestCyclone,
                               SetBoolResponseCyclone, TriggerRequestCyclone, TriggerResponseCyclone,
                               CycloneServiceClient, participant)
    params = str(ROOT / 'params/default.yaml')
    sim = launch('gimbal_sim', '--params-file', params, '-p', 'autostart:=false')
    ctl = launch('gimbal_controller', '--params-file', params, '-p', 'trigger:=sample', '-p', 'setpoint_sync:=true')
    dp = participant(domain_id)
    enable = CycloneServiceClient(dp, 'gimbal_controller/enable', SetBoolRequestCyclone, SetBoolResponseCyclone,
                                  0x1111_2222_3333_4444)
    ctl_get = CycloneServiceClient(dp, 'gimbal_controller/get_parameters', GetParametersRequestCyclone,
                                   GetParametersResponseCyclone, 0x5555_6666_7777_8888)
    sim_reset = CycloneServiceClient(dp, 'gimbal_sim/reset', TriggerRequestCyclone, TriggerResponseCyclone,
                                     0x0123_4567_89ab_cdef)
    sim_get = CycloneServiceClient(dp, 'gimbal_sim/get_parameters', GetParametersRequestCyclone,
                                   GetParametersResponseCyclone, 0x7edc_ba98_7654_3210)
    clients = [enable, ctl_get, sim_reset, sim_get]
    wait_for(lambda: all(c.matched() for c in clients), 30.0, 'the Cyclone clients to match both servers',
             lambda: sim.describe() + ctl.describe())
    fast_get = peer.node.create_client(GetParameters, '/gimbal_controller/get_parameters')
    calls = 15
    for k in range(calls):
        # No IMU yet: enabling is refused, and says why (read as `false`,
        # the request would have disabled the controller, successfully).
        r = cyclone_safe_call(enable, SetBoolRequestCyclone(data=True), 5.0)
        assert r is not None, f'call {k}: ~/enable in Cyclone format not answered'
        assert not r.success and 'no fresh IMU data' in r.message, f'call {k}: {r}'
        r = cyclone_safe_call(ctl_get, GetParametersRequestCyclone(names=['trigger', 'rate_hz']), 5.0)
        assert r is not None, f'call {k}: controller ~/get_parameters in Cyclone format not answered'
        assert [v.type for v in r.values] == [4, 3] and r.values[0].string_value == 'sample', r
        r = cyclone_safe_call(sim_reset, TriggerRequestCyclone(), 5.0)
        assert r is not None and r.success, f'call {k}: simulator ~/reset in Cyclone format not answered: {r}'
        r = cyclone_safe_call(sim_get, GetParametersRequestCyclone(names=['mode']), 5.0)
        assert r is not None and r.values[0].string_value == 'lockstep', f'call {k}: {r}'
        # rmw_fastrtps's client on the same service skips the Cyclone
        # replies and gets its own.
        rq = GetParameters.Request()
        rq.names = ['trigger']
        assert peer.call(fast_get, rq, 5.0, 'rclpy get_parameters').values[0].string_value == 'sample'
    print(f'{4 * calls} Cyclone-format calls answered; replies for others seen by the Cyclone clients: '
          f'{[c.others for c in clients]}')

    # Our own clients, beside Cyclone ones on the same services: the
    # experiment sets parameters on both nodes before each of its runs; an
    # empty set (answered with no results) changes nothing.
    import threading

    from cyclone_types import SetParametersRequestCyclone, SetParametersResponseCyclone
    setters = [CycloneServiceClient(dp, f'{n}/set_parameters', SetParametersRequestCyclone,
                                    SetParametersResponseCyclone, 0x4242_0000_0000_0000 + i)
               for i, n in enumerate(['gimbal_controller', 'gimbal_sim'])]
    wait_for(lambda: all(c.matched() for c in setters), 30.0, 'the Cyclone set_parameters clients to match')
    stop = threading.Event()
    hammered = []

    def hammer():
        while not stop.is_set():
            for c in setters:
                r = cyclone_safe_call(c, SetParametersRequestCyclone(), 2.0)
                hammered.append(r is not None and r.results == [])
            stop.wait(0.005)
    t = threading.Thread(target=hammer)
    t.start()
    try:
        exp = subprocess.run([str(ROOT / 'target/release/gimbal_experiment'), '--transport', 'ros', '--params', params,
                              '--duration', '3'], capture_output=True, text=True, timeout=120,
                             env=dict(os.environ, ROS_DOMAIN_ID=str(domain_id), RUST_LOG='gimbal_ros::service=debug'), cwd=ROOT)
    finally:
        stop.set()
        t.join()
    skipped = exp.stderr.count('a reply for another client')
    assert exp.returncode == 0, f'the experiment failed beside Cyclone clients:\n{exp.stderr[-3000:]}'
    print(f'experiment finished beside {len(hammered)} Cyclone-format calls, {sum(hammered)} answered; '
          f'it skipped {skipped} replies it could not read (for the Cyclone clients)')
    assert len(hammered) > 50 and all(hammered), f'{len(hammered) - sum(hammered)} Cyclone calls unanswered'
    assert skipped > 0, 'no Cyclone-format reply reached the experiment: the test did not test the crossing'
