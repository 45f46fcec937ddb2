"""Check 3: gimbal_controller's parameters through rclpy's AsyncParameterClient."""

from __future__ import annotations

import pytest
from rcl_interfaces.msg import ParameterEvent, ParameterType
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient

from interop_support import JOINTS, KnownIssue, expect, reliable, wait_for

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


@pytest.mark.xfail(strict=True, raises=KnownIssue, reason=(
    'ros2-client 0.12.1 limit: describe_parameters answers read_only=false and the description '
    '"(description missing, not implemented)" for every parameter (parameters.rs); our read-only '
    'parameters are refused on set but not described as read-only'))
def test_describe_reports_read_only_and_description(peer, client):
    desc = peer.result(client.describe_parameters(['rate_hz', 'imu_timeout_s']), T, 'describe_parameters')
    rate, timeout = desc.descriptors
    expect(rate.read_only and not timeout.read_only,
           f'read_only: rate_hz {rate.read_only}, imu_timeout_s {timeout.read_only}')
    expect('not implemented' not in timeout.description, f'description {timeout.description!r}')
