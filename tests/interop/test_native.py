"""The native baselines of gimbal_bench's latency phase build and run, so
they cannot rot: `crates/gimbal_tools/native/build.sh` builds the C relay
and pinger on rcl with Fast DDS from this venv's ROS 2 wheels, and the raw
UDP ping-pong; a smoke run of a few hundred samples each: the native
pinger through the native relay and through gimbal_controller, and the
UDP floor. The latencies themselves are the bench's (a CI machine is no
place to time them), and the IMU is best effort, so a loaded machine may
drop some: at least half of the pings must come back."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from interop_support import ROOT

BUILD = ROOT / 'crates/gimbal_tools/native/build.sh'
VENV = Path(sys.executable).parent.parent


@pytest.fixture(scope='module')
def native(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp('native')
    r = subprocess.run(['bash', str(BUILD), str(VENV), str(out)], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, f'native/build.sh failed:\n{r.stderr[-3000:]}'
    return out


def ping(native: Path, domain_id: int, n: int = 300) -> dict:
    r = subprocess.run([str(native / 'gimbal_native_pinger'), '500', str(n), '100'], capture_output=True, text=True,
                       timeout=120, env=dict(os.environ, ROS_DOMAIN_ID=str(domain_id)))
    assert r.returncode == 0, f'native pinger failed ({r.returncode}):\n{r.stderr[-2000:]}'
    out = json.loads(r.stdout.strip().splitlines()[-1])
    print(out)
    return out


@pytest.mark.time_limit(120)
def test_the_native_pinger_runs_through_the_native_relay(native, launch, domain_id):
    relay = launch('native_relay', program=[str(native / 'gimbal_native_relay')], raw_args=[])
    r = ping(native, domain_id)
    assert r['sent'] == 300 and r['received'] >= 150, r
    assert 0 < r['p50_us'] <= r['p99_us'], r
    assert relay.alive()


@pytest.mark.time_limit(120)
def test_the_native_pinger_runs_through_gimbal_controller(native, launch, domain_id):
    launch('gimbal_controller', '-p', 'trigger:=sample')
    r = ping(native, domain_id)
    assert r['sent'] == 300 and r['received'] >= 150, r


@pytest.mark.time_limit(60)
def test_the_raw_udp_floor_runs(native, domain_id):
    port = str(41000 + domain_id)
    echo = subprocess.Popen([str(native / 'gimbal_native_udp'), 'echo', port], stdout=subprocess.PIPE, text=True)
    try:
        assert echo.stdout.readline().strip() == 'ready'
        r = subprocess.run([str(native / 'gimbal_native_udp'), 'ping', port, '1000', '300'], capture_output=True,
                           text=True, timeout=30)
        assert r.returncode == 0, r.stderr
        out = json.loads(r.stdout)
        print(out)
        assert out['received'] == 300 and 0 < out['p50_us'] <= out['p99_us'], out
    finally:
        echo.kill()
        echo.wait()
