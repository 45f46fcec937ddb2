"""Fixtures: our binaries as subprocesses, an rclpy peer, one ROS_DOMAIN_ID per test.

Run inside launch_scripts/netns-run (tests/interop/run.sh does): DDS must not
leave the machine. Outside a namespace the suite refuses to start unless
INTEROP_ALLOW_HOST_NETWORK=1 (then everything is confined to loopback).
"""

from __future__ import annotations

import itertools
import os
import signal
import warnings

import pytest

from interop_support import BIN, NodeProcess, Peer

DOMAIN_BASE = int(os.environ.get('INTEROP_DOMAIN_BASE', '50'))
TEST_TIME_LIMIT_S = float(os.environ.get('INTEROP_TEST_TIME_LIMIT_S', '60'))
_domains = itertools.count(DOMAIN_BASE)


def pytest_configure(config):
    if os.environ.get('NETNS_RUN_INSIDE') != '1':
        if os.environ.get('INTEROP_ALLOW_HOST_NETWORK') != '1':
            raise pytest.UsageError(
                'run the interop suite inside launch_scripts/netns-run (tests/interop/run.sh does), '
                'or set INTEROP_ALLOW_HOST_NETWORK=1 to confine DDS to loopback instead')
        os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    missing = [b for b in ('gimbal_controller', 'gimbal_sim') if not (BIN / b).exists()]
    if missing:
        raise pytest.UsageError(f'missing release binaries {missing} in {BIN}: run cargo build --release --bins')


@pytest.fixture
def domain_id():
    d = next(_domains)
    assert d <= 232, 'out of ROS domain ids'
    return d


@pytest.fixture
def launch(request, domain_id):
    """`launch(binary, *ros_args, env=None)` starts one of our nodes on this test's domain."""
    procs: list[NodeProcess] = []
    request.node._interop_procs = procs

    def start(binary: str, *ros_args: str, env=None, raw_args=None, program=None, realtime=False) -> NodeProcess:
        p = NodeProcess(binary, list(ros_args), domain_id, env, raw_args, program, realtime)
        procs.append(p)
        return p

    yield start
    for p in procs:
        was_alive = p.alive()
        rc = p.stop(timeout=5.0)
        if was_alive and rc is None:
            warnings.warn(f'{p.binary} did not exit within 5 s of SIGINT; killed')
        p.close()


@pytest.fixture
def peer(domain_id):
    p = Peer(domain_id)
    yield p
    p.close()


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    outcome = yield
    rep = outcome.get_result()
    if rep.failed and call.when in ('call', 'setup'):
        for p in getattr(item, '_interop_procs', []):
            rep.sections.append((f'{p.describe()} -- output tail', p.tail(30)))


class _TimeLimit(Exception):
    pass


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_call(item):
    """A hard per-test time limit, so a hang fails one test instead of the run."""
    # `@pytest.mark.time_limit(S)` raises the limit for a test whose length
    # is its subject (100 fresh-client calls, each allowed 5 s).
    marker = item.get_closest_marker('time_limit')
    limit = max(TEST_TIME_LIMIT_S, float(marker.args[0])) if marker else TEST_TIME_LIMIT_S

    def on_alarm(signum, frame):
        raise _TimeLimit(f'test exceeded {limit:.0f} s')
    old = signal.signal(signal.SIGALRM, on_alarm)
    signal.setitimer(signal.ITIMER_REAL, limit)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)
