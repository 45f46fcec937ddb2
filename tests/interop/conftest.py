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


# Stolen CPU time over a test above which its failure says nothing about the
# code, %: the hypervisor then takes one of the two vCPUs for itself (seen:
# 40-50 % for minutes), and no 1 kHz loop keeps its rate. As the Rust
# real-time tests do (tests/common/hosts.rs, `unless_stolen`), such a
# failure is reported as INCONCLUSIVE (a skip naming the failure and the
# steal), not as a pass; any other failure fails. Unloaded: 0-2 %.
STOLEN_INCONCLUSIVE_PCT = 20.0


def _steal() -> tuple[int, int]:
    """(stolen, total) jiffies of all CPUs so far."""
    with open('/proc/stat') as f:
        v = [int(x) for x in f.readline().split()[1:9]]
    return v[7], sum(v)


@pytest.hookimpl(tryfirst=True)
def pytest_runtest_setup(item):
    item._interop_steal0 = _steal()


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    outcome = yield
    rep = outcome.get_result()
    if rep.failed and call.when in ('call', 'setup'):
        for p in getattr(item, '_interop_procs', []):
            rep.sections.append((f'{p.describe()} -- output tail', p.tail(30)))
    s0 = getattr(item, '_interop_steal0', None)
    if rep.failed and call.when == 'call' and s0 is not None:
        s1 = _steal()
        pct = 100.0 * (s1[0] - s0[0]) / max(1, s1[1] - s0[1])
        if pct > STOLEN_INCONCLUSIVE_PCT:
            why = str(call.excinfo.value).splitlines()[0] if call.excinfo else 'failed'
            msg = (f'INCONCLUSIVE, not a pass: {item.nodeid} failed ({why}) while the hypervisor stole '
                   f'{pct:.0f} % of the CPU time (over {STOLEN_INCONCLUSIVE_PCT:.0f} %): no verdict on the code')
            rep.outcome = 'skipped'
            rep.longrepr = (str(item.path), item.location[1] or 0, msg)
            tr = item.config.pluginmanager.get_plugin('terminalreporter')
            if tr is not None:
                tr.write_line('\n' + msg)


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
