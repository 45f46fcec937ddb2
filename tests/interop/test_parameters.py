"""Check 3: gimbal_controller's parameters through rclpy's AsyncParameterClient."""

from __future__ import annotations

import pytest
from rcl_interfaces.msg import ParameterEvent, ParameterType
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient

import time

from interop_support import JOINTS, reliable, wait_for

NODE = '/gimbal_controller'
T = 5.0


@pytest.fixture
def client(launch, peer):
    launch('gimbal_controller')
    pc = AsyncParameterClient(peer.node, NODE)
    assert pc.wait_for_services(timeout_sec=10.0), f'parameter services of {NODE} not available'
    return pc


def py_value(v):
    """rcl_interfaces/ParameterValue -> (type, python value)."""
    t = v.type
    field = {
        ParameterType.PARAMETER_BOOL: 'bool_value',
        ParameterType.PARAMETER_INTEGER: 'integer_value',
        ParameterType.PARAMETER_DOUBLE: 'double_value',
        ParameterType.PARAMETER_STRING: 'string_value',
        ParameterType.PARAMETER_BOOL_ARRAY: 'bool_array_value',
        ParameterType.PARAMETER_INTEGER_ARRAY: 'integer_array_value',
        ParameterType.PARAMETER_DOUBLE_ARRAY: 'double_array_value',
        ParameterType.PARAMETER_STRING_ARRAY: 'string_array_value',
    }.get(t)
    if field is None:
        return t, None
    val = getattr(v, field)
    if t in (ParameterType.PARAMETER_BOOL_ARRAY, ParameterType.PARAMETER_INTEGER_ARRAY,
             ParameterType.PARAMETER_DOUBLE_ARRAY, ParameterType.PARAMETER_STRING_ARRAY):
        val = list(val)
    return t, val


def get(peer, pc, *names):
    resp = peer.result(pc.get_parameters(list(names)), T, f'get_parameters{names}')
    assert len(resp.values) == len(names), resp
    return {n: py_value(v) for n, v in zip(names, resp.values)}


def set_one(peer, pc, name, ptype, value):
    resp = peer.result(pc.set_parameters([Parameter(name, Parameter.Type(ptype), value)]), T, f'set_parameters({name})')
    assert len(resp.results) == 1, resp
    return resp.results[0]


D = ParameterType.PARAMETER_DOUBLE
DA = ParameterType.PARAMETER_DOUBLE_ARRAY


def test_list_get_describe(peer, client):
    resp = peer.result(client.list_parameters(), T, 'list_parameters')
    names = set(resp.result.names)
    for n in ('rate_hz', 'fsmc.c', 'fsmc.gamma', 'pi.kp', 'use_sim_time', 'imu_timeout_s', 'joints', 'controller'):
        assert n in names, f'{n!r} not listed; got {sorted(names)}'
    got = get(peer, client, 'rate_hz', 'fsmc.c', 'fsmc.gamma', 'joints', 'use_sim_time', 'controller')
    assert got['rate_hz'] == (D, 1000.0)
    assert got['fsmc.c'] == (DA, [10.0, 10.0, 10.0])
    assert got['fsmc.gamma'] == (DA, [10.0, 1.0, 1.0, 1.0, 10.0, 1.0, 1.0, 1.0, 10.0])
    assert got['joints'] == (ParameterType.PARAMETER_STRING_ARRAY, JOINTS)
    assert got['use_sim_time'] == (ParameterType.PARAMETER_BOOL, False)
    assert got['controller'] == (ParameterType.PARAMETER_STRING, 'fsmc')
    desc = peer.result(client.describe_parameters(['rate_hz', 'fsmc.c', 'joints']), T, 'describe_parameters')
    assert [(d.name, d.type) for d in desc.descriptors] == [
        ('rate_hz', D), ('fsmc.c', DA), ('joints', ParameterType.PARAMETER_STRING_ARRAY)], desc
    types = peer.result(client.get_parameter_types(['rate_hz', 'pi.kp']), T, 'get_parameter_types')
    assert list(types.types) == [D, DA], types


def test_set_integer_for_double_is_accepted_and_stored_as_double(peer, client):
    r = set_one(peer, client, 'imu_timeout_s', ParameterType.PARAMETER_INTEGER, 1)
    assert r.successful, f'imu_timeout_s := 1 (INTEGER) refused: {r.reason!r}'
    wait_for(lambda: get(peer, client, 'imu_timeout_s')['imu_timeout_s'] == (D, 1.0), 2.0,
             'get imu_timeout_s to return DOUBLE 1.0', lambda: get(peer, client, 'imu_timeout_s'))
    # Same for an integer array given for a double array (what `ros2 param set ... "[2, 2, 2]"` sends).
    r = set_one(peer, client, 'fsmc.a', ParameterType.PARAMETER_INTEGER_ARRAY, [2, 2, 2])
    assert r.successful, f'fsmc.a := [2, 2, 2] (INTEGER_ARRAY) refused: {r.reason!r}'
    wait_for(lambda: get(peer, client, 'fsmc.a')['fsmc.a'] == (DA, [2.0, 2.0, 2.0]), 2.0,
             'get fsmc.a to return DOUBLE_ARRAY [2.0, 2.0, 2.0]', lambda: get(peer, client, 'fsmc.a'))


def test_set_array_publishes_parameter_event(peer, client):
    events = peer.record(ParameterEvent, '/parameter_events', reliable(1000))
    wait_for(lambda: any(i.node_name == 'gimbal_controller'
                         for i in peer.node.get_publishers_info_by_topic('/parameter_events'))
             and events.sub.get_publisher_count() >= 1, T,
             'our subscription to match gimbal_controller\'s /parameter_events writer')
    r = set_one(peer, client, 'fsmc.c', DA, [5.0, 6.0, 7.0])
    assert r.successful, f'fsmc.c := [5, 6, 7] refused: {r.reason!r}'
    assert get(peer, client, 'fsmc.c')['fsmc.c'] == (DA, [5.0, 6.0, 7.0])

    def is_ours(e):
        return e.node == NODE and any(p.name == 'fsmc.c' and list(p.value.double_array_value) == [5.0, 6.0, 7.0]
                                      for p in list(e.changed_parameters) + list(e.new_parameters))
    ev = events.wait_match(is_ours, T, f'a ParameterEvent from {NODE} for fsmc.c')
    assert ev.node == NODE


@pytest.mark.parametrize('value,why', [([5.0, -1.0, 7.0], 'negative entry'), ([1.0, 2.0], 'wrong length')],
                         ids=['negative', 'length'])
def test_invalid_array_is_refused_naming_the_field_and_changes_nothing(peer, client, value, why):
    before = get(peer, client, 'fsmc.c')['fsmc.c']
    r = set_one(peer, client, 'fsmc.c', DA, value)
    assert not r.successful, f'fsmc.c := {value} ({why}) was accepted'
    assert 'fsmc.c' in r.reason, f'reason does not name the field: {r.reason!r}'
    assert get(peer, client, 'fsmc.c')['fsmc.c'] == before


def test_wrong_type_and_unknown_names_are_refused(peer, client):
    r = set_one(peer, client, 'fsmc.c', ParameterType.PARAMETER_STRING, 'fast')
    assert not r.successful and 'fsmc.c' in r.reason, r
    assert get(peer, client, 'fsmc.c')['fsmc.c'] == (DA, [10.0, 10.0, 10.0])
    r = set_one(peer, client, 'no_such_parameter', D, 1.0)
    assert not r.successful and 'no_such_parameter' in r.reason, r
    resp = peer.result(client.list_parameters(), T, 'list_parameters')
    assert 'no_such_parameter' not in resp.result.names


def test_read_only_rate_hz_is_refused(peer, client):
    r = set_one(peer, client, 'rate_hz', D, 500.0)
    assert not r.successful, 'rate_hz := 500.0 accepted at run time (read-only)'
    assert 'rate_hz' in r.reason and 'read-only' in r.reason, r.reason
    assert get(peer, client, 'rate_hz')['rate_hz'] == (D, 1000.0)


def test_describe_reports_read_only_and_description(peer, client):
    names = ['rate_hz', 'joints', 'trigger', 'qos.sensor.depth', 'realtime.fifo_priority',  # start-up only
             'imu_timeout_s', 'fsmc.c', 'fsmc.adaptation', 'jacobian.min_singular_value', 'pi.kp', 'use_sim_time']
    desc = peer.result(client.describe_parameters(names), T, 'describe_parameters')
    d = {x.name: x for x in desc.descriptors}
    assert list(d) == names, list(d)
    for n in names[:5]:
        assert d[n].read_only, f'{n}: read_only {d[n].read_only}'
    for n in names[5:]:
        assert not d[n].read_only, f'{n}: read_only {d[n].read_only}'
    for n, x in d.items():
        assert x.description and 'not implemented' not in x.description, f'{n}: {x.description!r}'
    # Units: in the description and the constraints.
    for n, unit in [('rate_hz', 'Hz'), ('imu_timeout_s', 's'), ('fsmc.c', '1/s'), ('pi.kp', 'N·m·s/rad')]:
        assert f'[{unit}]' in d[n].description and f'unit: {unit}' in d[n].additional_constraints, (
            n, d[n].description, d[n].additional_constraints)
    # Ranges where the rule has one (step 0), none for strings and bools.
    assert [(r.from_value, r.to_value, r.step) for r in d['rate_hz'].floating_point_range] == [(0.0, 20000.0, 0.0)]
    assert 'in (0, 20000]' in d['rate_hz'].additional_constraints
    assert [(r.from_value, r.to_value) for r in d['jacobian.min_singular_value'].floating_point_range] == [(0.0, 1.0)]
    assert [(r.from_value, r.to_value, r.step) for r in d['realtime.fifo_priority'].integer_range] == [(0, 99, 0)]
    assert [(r.from_value, r.to_value) for r in d['qos.sensor.depth'].integer_range] == [(1, 10000)]
    assert d['imu_timeout_s'].floating_point_range[0].from_value == 0.0 and '> 0' in d['imu_timeout_s'].additional_constraints
    assert 'each element > 0' in d['fsmc.c'].additional_constraints
    assert not d['fsmc.adaptation'].floating_point_range and not d['use_sim_time'].floating_point_range
    assert d['fsmc.adaptation'].type == ParameterType.PARAMETER_STRING and 'bounded' in d['fsmc.adaptation'].description


def events_of(peer):
    events = peer.record(ParameterEvent, '/parameter_events', reliable(1000))
    wait_for(lambda: events.sub.get_publisher_count() >= 1 and any(
        i.node_name == 'gimbal_controller' for i in peer.node.get_publishers_info_by_topic('/parameter_events')),
        T, "our subscription to match gimbal_controller's /parameter_events writer")
    return events


def changes(events, name):
    return [p for e in events.msgs() if e.node == NODE for p in e.changed_parameters if p.name == name]


def test_integer_for_double_reads_back_double_with_one_event(peer, client):
    events = events_of(peer)
    r = set_one(peer, client, 'imu_timeout_s', ParameterType.PARAMETER_INTEGER, 1)
    assert r.successful, r
    # At once, not after a second internal set.
    assert get(peer, client, 'imu_timeout_s')['imu_timeout_s'] == (D, 1.0)
    wait_for(lambda: changes(events, 'imu_timeout_s'), T, 'a ParameterEvent for imu_timeout_s')
    time.sleep(0.5)
    got = changes(events, 'imu_timeout_s')
    assert len(got) == 1, f'{len(got)} events for one set: {got}'
    assert got[0].value.type == D and got[0].value.double_value == 1.0, got[0]


def test_set_atomically_with_one_bad_value_changes_nothing_and_says_which(peer, client):
    events = events_of(peer)
    before = get(peer, client, 'imu_timeout_s', 'fsmc.c', 'debug_rate_hz')
    params = [Parameter('imu_timeout_s', Parameter.Type.DOUBLE, 0.2),
              Parameter('fsmc.c', Parameter.Type.DOUBLE_ARRAY, [5.0, -1.0, 5.0]),
              Parameter('debug_rate_hz', Parameter.Type.DOUBLE, 20.0)]
    resp = peer.result(client.set_parameters_atomically(params), T, 'set_parameters_atomically')
    assert not resp.result.successful, resp
    assert 'fsmc.c[1]' in resp.result.reason and '-1.0' in resp.result.reason, resp.result.reason
    assert get(peer, client, 'imu_timeout_s', 'fsmc.c', 'debug_rate_hz') == before
    time.sleep(0.3)
    assert not [e for e in events.msgs() if e.node == NODE and e.changed_parameters], 'an event for a refused set'
    # The same without the bad value: all three at once, one event.
    params[1] = Parameter('fsmc.c', Parameter.Type.DOUBLE_ARRAY, [5.0, 6.0, 7.0])
    resp = peer.result(client.set_parameters_atomically(params), T, 'set_parameters_atomically')
    assert resp.result.successful, resp
    assert get(peer, client, 'imu_timeout_s', 'fsmc.c', 'debug_rate_hz') == {
        'imu_timeout_s': (D, 0.2), 'fsmc.c': (DA, [5.0, 6.0, 7.0]), 'debug_rate_hz': (D, 20.0)}
    wait_for(lambda: [e for e in events.msgs() if e.node == NODE and e.changed_parameters], T, 'the event')
    ev = [e for e in events.msgs() if e.node == NODE and e.changed_parameters]
    assert len(ev) == 1 and sorted(p.name for p in ev[0].changed_parameters) == [
        'debug_rate_hz', 'fsmc.c', 'imu_timeout_s'], ev


def test_list_parameters_prefixes_and_depth(peer, client):
    resp = peer.result(client.list_parameters(prefixes=['qos'], depth=0), T, 'list_parameters(qos)')
    assert sorted(resp.result.names) == ['qos.command.depth', 'qos.command.reliability',
                                         'qos.sensor.depth', 'qos.sensor.reliability'], resp
    assert sorted(resp.result.prefixes) == ['qos.command', 'qos.sensor'], resp
    resp = peer.result(client.list_parameters(depth=1), T, 'list_parameters(depth 1)')
    assert 'rate_hz' in resp.result.names and 'use_sim_time' in resp.result.names
    assert not [n for n in resp.result.names if '.' in n], resp.result.names
