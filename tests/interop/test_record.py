"""`gimbal_experiment --record FILE.mcap`: the recording is a ROS 2 MCAP bag.

Runs one in-process FSMC experiment set (no DDS) with `--record`, then reads
the file with three independent readers:

- `mcap` (summary, header, channel metadata, the `rosbag2` metadata record),
- `mcap_ros2` (decodes every message from the schemas stored in the file),
- `rosbags` (`AnyReader` on a bag directory: the `.mcap` plus the
  `metadata.yaml` taken from the file's `rosbag2` record),

and checks counts per topic, schema names and texts (byte for byte against
what rosbag2's LocalMessageDefinitionSource would write, rebuilt here from the
Kilted `.msg` files in `.venv/share`), type hashes, and values.

What the recording must hold (N = duration x 1000 Hz x 3 experiments, since
`--controller fsmc` runs the azimuth, pitch and roll experiments):
- exactly N messages on each per-sample topic (PER_SAMPLE below);
- 1..N on the decimated debug topics (DECIMATED);
- per topic, log times (in file order) and header stamps strictly
  increasing over the whole file, `/clock` too: the experiments laid end to
  end in time, as one continuous bag (a bag whose clock jumps back confuses
  `ros2 bag play --clock`, Foxglove and PlotJuggler).

Skips (with the reason) while `target/release/gimbal_experiment` is missing or
has no `--record` option. Run: `.venv/bin/python -m pytest -q tests/interop/test_record.py`.
"""

from __future__ import annotations

import json
import math
import re
import subprocess
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
BIN = REPO / 'target' / 'release' / 'gimbal_experiment'
SHARE = REPO / '.venv' / 'share'
DURATION_S = 0.5
RATE_HZ = 1000
EXPERIMENTS = 3  # azimuth, pitch, roll
N = round(DURATION_S * RATE_HZ) * EXPERIMENTS
JOINTS = ['azimuth_joint', 'roll_joint', 'pitch_joint']
EFFORT_LIMIT_NM = 1.0
MAX_COMMAND_RAD_S = math.radians(10.0)  # 10 sin(2 pi 0.5 t) deg/s

PER_SAMPLE = {
    '/imu': 'sensor_msgs/msg/Imu',
    '/joint_states': 'sensor_msgs/msg/JointState',
    '/setpoint/rate': 'geometry_msgs/msg/Vector3Stamped',
    '/effort': 'sensor_msgs/msg/JointState',
    '/effort_commands': 'std_msgs/msg/Float64MultiArray',
    '/gimbal_controller/state': 'gimbal_fsmc/msg/ControllerState',
    '/gimbal_sim/truth/payload_rate': 'geometry_msgs/msg/Vector3Stamped',
    '/gimbal_sim/truth/base_rate': 'geometry_msgs/msg/Vector3Stamped',
    '/clock': 'rosgraph_msgs/msg/Clock',
}
DECIMATED = {
    '/gimbal_controller/sliding_surface': 'geometry_msgs/msg/Vector3Stamped',
    '/gimbal_controller/sigma': 'geometry_msgs/msg/Vector3Stamped',
}
EXPECTED = {**PER_SAMPLE, **DECIMATED}

pytestmark = [
    # mcap_ros2.reader warns at import that it is deprecated (still the documented reader API);
    # rosidl's parser (lark) imports sre_parse.
    pytest.mark.filterwarnings('ignore::DeprecationWarning:mcap_ros2.reader'),
    pytest.mark.filterwarnings('ignore::DeprecationWarning:lark.utils'),
]


def _record_flag_missing() -> str | None:
    """Why the recording cannot be made, or None."""
    if not BIN.exists():
        return f'{BIN} not built (cargo build --release)'
    try:
        out = subprocess.run([str(BIN), '--help'], capture_output=True, text=True, timeout=30)
    except (OSError, subprocess.TimeoutExpired) as exc:
        return f'{BIN} --help failed: {exc}'
    if '--record' not in out.stdout + out.stderr:
        return 'gimbal_experiment has no --record option yet (the recorder is not wired in)'
    return None


@pytest.fixture(scope='module')
def recording(tmp_path_factory) -> Path:
    """Path of the MCAP file written by one in-process fsmc run."""
    if reason := _record_flag_missing():
        pytest.skip(reason)
    path = tmp_path_factory.mktemp('record') / 'x.mcap'
    cmd = [str(BIN), '--transport', 'inprocess', '--duration', str(DURATION_S),
           '--controller', 'fsmc', '--record', str(path)]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=600, cwd=REPO)
    assert proc.returncode == 0, f'{" ".join(cmd)} failed ({proc.returncode}):\n{proc.stderr}'
    assert path.is_file() and path.stat().st_size > 0, f'{path} not written'
    return path


# ---------------------------------------------------------------------------
# helpers

def _summary(path: Path):
    from mcap.reader import make_reader
    with path.open('rb') as f:
        reader = make_reader(f)
        header = reader.get_header()
        summary = reader.get_summary()
        metadata = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
    assert summary is not None, f'{path}: no summary section'
    return header, summary, metadata


def _channels(summary) -> dict:
    """topic -> (channel, schema, count)."""
    counts = summary.statistics.channel_message_counts
    return {
        ch.topic: (ch, summary.schemas[ch.schema_id], counts.get(ch.id, 0))
        for ch in summary.channels.values()
    }


# rosbag2_cpp LocalMessageDefinitionSource, rebuilt in Python.
_MSG_FIELD_TYPE = re.compile(r'(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+')
_ROSBAG2_PRIMITIVES = {'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16', 'uint16',
                       'int32', 'uint32', 'int64', 'uint64', 'string'}


def _msg_file(ros_type: str) -> Path:
    parts = ros_type.split('/')
    pkg, name = parts[0], parts[-1]
    if pkg == 'gimbal_fsmc':
        return REPO / 'msg' / f'{name}.msg'
    return SHARE / pkg / 'msg' / f'{name}.msg'


def rosbag2_full_text(root: str) -> str:
    """The `ros2msg` definition rosbag2 stores for `root` (`pkg/msg/Name`)."""
    seen: set[str] = set()

    def append(ros_type: str) -> str:
        text = _msg_file(ros_type).read_text(encoding='utf-8')
        pkg = ros_type.split('/')[0]
        deps = set()
        for m in _MSG_FIELD_TYPE.finditer(text):
            t = m.group(1)
            if t in _ROSBAG2_PRIMITIVES:
                continue
            deps.add(t if '/' in t else f'{pkg}/{t}')
        result = text
        for dep in sorted(deps):
            if dep not in seen:
                seen.add(dep)
                result += '\n' + '=' * 80 + '\nMSG: ' + dep + '\n' + append(dep)
        return result

    return append(root)


def _rosidl_hash_of_controller_state(tmp: Path) -> str | None:
    """RIHS01 hash of msg/ControllerState.msg computed by rosidl (None if unavailable)."""
    try:
        from rosidl_adapter.msg import convert_msg_to_idl
        from rosidl_generator_type_description import generate_type_hash
    except ImportError:
        return None
    pkg = tmp / 'pkg'
    (pkg / 'msg').mkdir(parents=True)
    (pkg / 'msg' / 'ControllerState.msg').write_bytes((REPO / 'msg' / 'ControllerState.msg').read_bytes())
    convert_msg_to_idl(pkg, 'gimbal_fsmc', Path('msg/ControllerState.msg'), tmp / 'idl' / 'msg')
    args = {
        'package_name': 'gimbal_fsmc',
        'output_dir': str(tmp / 'out'),
        'idl_tuples': [f'{tmp / "idl"}:msg/ControllerState.idl'],
        'include_paths': [f'{p}:{SHARE / p}' for p in ('std_msgs', 'builtin_interfaces')],
    }
    (tmp / 'args.json').write_text(json.dumps(args))
    (out,) = generate_type_hash(str(tmp / 'args.json'))
    return json.loads(Path(out).read_text())['type_hashes'][0]['hash_string']


def _finite(values) -> bool:
    return all(math.isfinite(v) for v in values)


# ---------------------------------------------------------------------------
# tests

def test_topics_counts_and_schemas(recording: Path):
    header, summary, _ = _summary(recording)
    assert header.profile == 'ros2'
    chans = _channels(summary)
    missing = sorted(set(EXPECTED) - set(chans))
    assert not missing, f'topics not recorded: {missing}; recorded: {sorted(chans)}'
    for topic, ros_type in EXPECTED.items():
        ch, schema, count = chans[topic]
        assert schema.name == ros_type, topic
        assert schema.encoding == 'ros2msg', topic
        assert ch.message_encoding == 'cdr', topic
        assert 'offered_qos_profiles' in ch.metadata, topic
        if topic in PER_SAMPLE:
            assert count == N, f'{topic}: {count} messages, expected {N}'
        else:
            assert 1 <= count <= N, f'{topic}: {count} messages, expected 1..{N}'
    assert summary.statistics.message_count >= len(PER_SAMPLE) * N
    assert summary.statistics.message_count == sum(c for _, _, c in chans.values())


def test_schema_text_is_what_rosbag2_writes(recording: Path):
    if not SHARE.is_dir():
        pytest.skip(f'no {SHARE} (the Kilted wheels venv) to compare with')
    _, summary, _ = _summary(recording)
    for topic, (_, schema, _) in _channels(summary).items():
        expected = rosbag2_full_text(schema.name)
        assert schema.data.decode('utf-8') == expected, f'{topic}: schema {schema.name} differs from rosbag2'


def test_type_hashes(recording: Path, tmp_path: Path):
    if not SHARE.is_dir():
        pytest.skip(f'no {SHARE} to compare with')
    _, summary, _ = _summary(recording)
    ours = _rosidl_hash_of_controller_state(tmp_path)
    for topic, (ch, schema, _) in _channels(summary).items():
        got = ch.metadata.get('topic_type_hash')
        assert got and got.startswith('RIHS01_'), f'{topic}: topic_type_hash {got!r}'
        if schema.name.startswith('gimbal_fsmc/'):
            if ours is not None:
                assert got == ours, f'{topic}: {got} != rosidl {ours}'
        else:
            pkg, _, name = schema.name.split('/')
            desc = json.loads((SHARE / pkg / 'msg' / f'{name}.json').read_text())
            assert got == desc['type_hashes'][0]['hash_string'], topic


def test_payloads_have_the_cdr_le_header(recording: Path):
    from mcap.reader import make_reader
    with recording.open('rb') as f:
        for i, (_, _, message) in enumerate(make_reader(f).iter_messages(log_time_order=False)):
            assert message.data[:4] == b'\x00\x01\x00\x00'
            if i > 2000:
                break


def test_values_decode_with_mcap_ros2(recording: Path):
    from mcap_ros2.reader import read_ros2_messages
    by_topic: dict[str, list] = {t: [] for t in EXPECTED}
    log_times: dict[str, list[int]] = {t: [] for t in EXPECTED}
    for m in read_ros2_messages(str(recording), log_time_order=False):
        if m.channel.topic in by_topic:
            by_topic[m.channel.topic].append(m.ros_msg)
            log_times[m.channel.topic].append(m.log_time_ns)
    for topic in PER_SAMPLE:
        assert len(by_topic[topic]) == N, topic
        assert all(b > a for a, b in zip(log_times[topic], log_times[topic][1:])), f'{topic}: log times not increasing'

    def stamp(h):
        return h.stamp.sec * 1_000_000_000 + h.stamp.nanosec

    clock = [c.clock.sec * 1_000_000_000 + c.clock.nanosec for c in by_topic['/clock']]
    assert all(b > a for a, b in zip(clock, clock[1:])), '/clock not strictly increasing'

    imu_stamps = [stamp(m.header) for m in by_topic['/imu']]
    assert all(b > a for a, b in zip(imu_stamps, imu_stamps[1:])), '/imu stamps not increasing'
    for m in by_topic['/imu']:
        w = m.angular_velocity
        assert _finite([w.x, w.y, w.z])

    for m in by_topic['/joint_states']:
        assert list(m.name)[:3] == JOINTS or set(JOINTS) <= set(m.name)
        assert _finite(m.position) and _finite(m.velocity)

    for m in by_topic['/setpoint/rate']:
        v = m.vector
        assert _finite([v.x, v.y, v.z])
        assert max(abs(v.x), abs(v.y), abs(v.z)) <= MAX_COMMAND_RAD_S * (1 + 1e-9)

    imu_stamp_set = set(imu_stamps)
    for m in by_topic['/effort']:
        assert list(m.name) == JOINTS
        assert len(m.effort) == 3 and _finite(m.effort)
        assert max(abs(e) for e in m.effort) <= EFFORT_LIMIT_NM + 1e-12
        assert stamp(m.header) in imu_stamp_set, 'effort stamp is not the stamp of a sensor sample'
    for m in by_topic['/effort_commands']:
        assert len(m.data) == 3 and _finite(m.data)
        assert max(abs(e) for e in m.data) <= EFFORT_LIMIT_NM + 1e-12
    for a, b in zip(by_topic['/effort'], by_topic['/effort_commands']):
        assert list(a.effort) == list(b.data)

    for m in by_topic['/gimbal_controller/state']:
        assert m.controller == 'fsmc'
        assert list(m.joint_names) == JOINTS
        assert _finite(m.effort) and max(abs(e) for e in m.effort) <= EFFORT_LIMIT_NM + 1e-12
        assert _finite(list(m.s) + list(m.sigma) + list(m.f) + list(m.e) + list(m.e_dot))
        assert len(m.f) == 9 and len(m.saturated) == 3
    for a, b in zip(by_topic['/gimbal_controller/state'], by_topic['/effort']):
        assert list(a.effort) == list(b.effort)

    for topic in ('/gimbal_sim/truth/payload_rate', '/gimbal_sim/truth/base_rate',
                  '/gimbal_controller/sliding_surface', '/gimbal_controller/sigma'):
        for m in by_topic[topic]:
            v = m.vector
            assert _finite([v.x, v.y, v.z]), topic
    # The base disturbance is 2 pi cos(2 pi t) deg/s on each axis.
    base_max = max(max(abs(m.vector.x), abs(m.vector.y), abs(m.vector.z))
                   for m in by_topic['/gimbal_sim/truth/base_rate'])
    assert base_max <= math.radians(2 * math.pi) * (1 + 1e-6)


def test_rosbags_reads_it_as_a_rosbag2_bag(recording: Path, tmp_path: Path):
    """rosbags: a bag directory = the .mcap + the metadata.yaml from its rosbag2 record."""
    from rosbags.highlevel import AnyReader
    _, summary, metadata = _summary(recording)
    assert 'rosbag2' in metadata, 'no rosbag2 metadata record (rosbag2 writes one on close)'
    inner = metadata['rosbag2']['serialized_metadata']
    bag = tmp_path / 'bag'
    bag.mkdir()
    (bag / recording.name).symlink_to(recording)
    yaml_text = 'rosbag2_bagfile_information:\n' + ''.join('  ' + line + '\n' for line in inner.splitlines())
    (bag / 'metadata.yaml').write_text(yaml_text)

    mcap_counts = {t: c for t, (_, _, c) in _channels(summary).items()}
    with AnyReader([bag]) as reader:
        assert {c.topic: c.msgcount for c in reader.connections} == mcap_counts
        assert reader.message_count == summary.statistics.message_count
        for c in reader.connections:
            assert c.msgtype == _channels(summary)[c.topic][1].name
        # Every message decodes with the definitions stored in the bag
        # (ControllerState included: rosbags parses our ros2msg text).
        efforts = []
        n = 0
        for conn, _, raw in reader.messages():
            msg = reader.deserialize(raw, conn.msgtype)
            n += 1
            if conn.topic == '/gimbal_controller/state':
                assert msg.controller == 'fsmc'
                efforts.append(list(msg.effort))
        assert n == summary.statistics.message_count
    from mcap_ros2.reader import read_ros2_messages
    ref = [list(m.ros_msg.effort) for m in read_ros2_messages(str(recording), topics=['/gimbal_controller/state'])]
    assert efforts == ref
