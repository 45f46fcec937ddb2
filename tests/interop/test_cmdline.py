"""Check 9: bad command lines fail fast with a message naming the argument; SIGINT exits cleanly."""

from __future__ import annotations

import time

import pytest

from interop_support import wait_graph

EXIT_TIMEOUT_S = 5.0
BINARIES = ['gimbal_controller', 'gimbal_sim']

BAD_YAML = 'gimbal_controller:\n  ros__parameters:\n    rate_hz: [1000.0\n    fsmc: {c: [1, 2\n'


def bad_cases(tmp_path):
    bad = tmp_path / 'bad params.yaml'
    bad.write_text(BAD_YAML)
    return {
        'unknown-flag': (['--ros-args', '--bogus'], ['--bogus']),
        'malformed-p': (['--ros-args', '-p', 'x'], ['x', '-p']),
        'malformed-params-file': (['--ros-args', '--params-file', str(bad)], [str(bad)]),
        'missing-params-file': (['--ros-args', '--params-file', str(tmp_path / 'nope.yaml')],
                                [str(tmp_path / 'nope.yaml')]),
        'missing-value': (['--ros-args', '-r'], ['-r']),
        'malformed-remap': (['--ros-args', '-r', 'imu'], ['imu']),
    }


CASES = ['unknown-flag', 'malformed-p', 'malformed-params-file', 'missing-params-file', 'missing-value',
         'malformed-remap']


@pytest.mark.parametrize('case', CASES)
@pytest.mark.parametrize('binary', BINARIES)
def test_bad_command_line_exits_non_zero_naming_the_argument(launch, tmp_path, binary, case):
    args, must_name = bad_cases(tmp_path)[case]
    p = launch(binary, raw_args=args)
    rc = p.wait_exit(EXIT_TIMEOUT_S)
    assert rc is not None, f'{binary} {" ".join(args)} still running after {EXIT_TIMEOUT_S} s:\n{p.tail()}'
    assert rc != 0, f'{binary} {" ".join(args)} exited with 0:\n{p.tail()}'
    out = p.output()
    for token in must_name:
        assert token in out, f'{binary} {" ".join(args)}: message does not name {token!r}:\n{out[-2000:]}'
    assert time.monotonic() - p.started < EXIT_TIMEOUT_S


@pytest.mark.parametrize('binary,param,value', [
    ('gimbal_controller', 'fsmc.c', '[1.0, -1.0, 1.0]'),
    ('gimbal_controller', 'rate_hz', '-5.0'),
    ('gimbal_sim', 'physics_substeps', '0'),
])
def test_invalid_parameter_value_at_start_is_refused_by_name(launch, binary, param, value):
    p = launch(binary, '-p', f'{param}:={value}')
    rc = p.wait_exit(EXIT_TIMEOUT_S)
    assert rc is not None and rc != 0, f'{binary} -p {param}:={value}: rc {rc}\n{p.tail()}'
    assert param in p.output(), f'message does not name {param!r}:\n{p.tail()}'


@pytest.mark.parametrize('binary', BINARIES)
def test_sigint_exits_cleanly(launch, peer, binary):
    p = launch(binary, *(['-p', 'autostart:=false'] if binary == 'gimbal_sim' else []))
    wait_graph(peer, 10.0, f'{binary} in the graph', lambda pr: (binary, '/') in pr.nodes(),
               lambda pr: f'nodes {sorted(pr.nodes())}; {p.describe()}')
    # Past its start-up discovery burst: a node stopped within about 0.2 s
    # of start can stay in a Fast DDS peer's graph until its lease expires
    # (about 1 in 6 runs here; see docs/limits.md).
    time.sleep(1.0)
    t0 = time.monotonic()
    rc = p.stop(timeout=EXIT_TIMEOUT_S)
    assert rc == 0, f'{binary} after SIGINT: exit {rc} (None = killed after {EXIT_TIMEOUT_S} s)\n{p.tail()}'
    assert time.monotonic() - t0 < 3.0, f'{binary} took {time.monotonic() - t0:.1f} s to exit on SIGINT'
    errors = [line for line in p.output().splitlines() if line.startswith('[ERROR]')]
    assert not errors, f'{binary} logged errors during a clean run + shutdown: {errors[:5]}'
    # Gone from the graph soon after (participant removal announced).
    wait_graph(peer, 5.0, f'{binary} to leave the graph', lambda pr: (binary, '/') not in pr.nodes(),
               lambda pr: f'nodes {sorted(pr.nodes())}')
