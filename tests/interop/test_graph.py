"""Check 1: what rclpy's graph API sees of our nodes (names, topics + types, services), with remaps."""

from __future__ import annotations

import pytest

import time

from interop_support import PARAM_SERVICES, Peer, wait_for, wait_graph

# How long rclpy's graph may take to show our nodes, their topics and
# services. The controller's action ~/point_at added 14 endpoints (three
# servers in two request formats, feedback and status); a loaded run of the
# suite once saw the node and 6 of its topics still missing after 10 s.
GRAPH_TIMEOUT = 20.0

V3 = 'geometry_msgs/msg/Vector3Stamped'
JS = 'sensor_msgs/msg/JointState'
QS = 'geometry_msgs/msg/QuaternionStamped'


def controller_topics(ns: str = '', node: str = 'gimbal_controller', effort: str | None = None) -> dict:
    rel = lambda n: f'{ns}/{n}'  # noqa: E731
    priv = lambda n: f'{ns}/{node}/{n}'  # noqa: E731
    return {
        rel('imu'): 'sensor_msgs/msg/Imu',
        rel('joint_states'): JS,
        rel('setpoint/rate'): V3,
        rel('setpoint/angle'): V3,
        rel('setpoint/attitude'): QS,
        rel('vehicle/imu'): 'sensor_msgs/msg/Imu',
        rel('vehicle/odometry'): 'nav_msgs/msg/Odometry',
        effort or rel('effort'): JS,
        rel('effort_commands'): 'std_msgs/msg/Float64MultiArray',
        priv('state'): 'gimbal_fsmc/msg/ControllerState',
        priv('sliding_surface'): V3,
        priv('sigma'): V3,
        priv('attitude'): QS,
        '/diagnostics': 'diagnostic_msgs/msg/DiagnosticArray',
        '/clock': 'rosgraph_msgs/msg/Clock',
        '/parameter_events': 'rcl_interfaces/msg/ParameterEvent',
        '/rosout': 'rcl_interfaces/msg/Log',
    }


def sim_topics(ns: str = '', node: str = 'gimbal_sim', effort: str | None = None) -> dict:
    rel = lambda n: f'{ns}/{n}'  # noqa: E731
    priv = lambda n: f'{ns}/{node}/{n}'  # noqa: E731
    return {
        rel('imu'): 'sensor_msgs/msg/Imu',
        rel('joint_states'): JS,
        rel('setpoint/rate'): V3,
        rel('vehicle/imu'): 'sensor_msgs/msg/Imu',
        rel('vehicle/odometry'): 'nav_msgs/msg/Odometry',
        effort or rel('effort'): JS,
        priv('truth'): 'gimbal_fsmc/msg/SimTruth',
        priv('truth/payload_rate'): V3,
        priv('truth/base_rate'): V3,
        priv('truth/joint_states'): JS,
        priv('truth/payload_attitude'): QS,
        priv('truth/base_attitude'): QS,
        '/clock': 'rosgraph_msgs/msg/Clock',
    }


def node_services(fqn: str, own: dict) -> dict:
    s = {f'{fqn}/{k}': v for k, v in own.items()}
    for p in PARAM_SERVICES:
        camel = ''.join(w.capitalize() for w in p.split('_'))
        s[f'{fqn}/{p}'] = f'rcl_interfaces/srv/{camel}'
    return s


def controller_services(fqn: str) -> dict:
    return node_services(fqn, {'enable': 'std_srvs/srv/SetBool', 'reset': 'std_srvs/srv/Trigger'})


def sim_services(fqn: str) -> dict:
    return node_services(fqn, {'run': 'std_srvs/srv/Trigger', 'reset': 'std_srvs/srv/Trigger'})


def missing_entries(actual: dict, expected: dict) -> list:
    return [f'{n} [{t}]' + (f' (seen with {actual[n]})' if n in actual else '')
            for n, t in expected.items() if t not in actual.get(n, [])]


def wait_for_graph(peer, nodes: set, topics: dict, services: dict):
    def cond(p):
        return (nodes <= p.nodes() and not missing_entries(p.topics(), topics)
                and not missing_entries(p.services(), services))

    def detail(p):
        return (f'missing nodes {sorted(nodes - p.nodes())} (seen {sorted(p.nodes())}); '
                f'missing topics {missing_entries(p.topics(), topics)}; '
                f'missing services {missing_entries(p.services(), services)}')

    wait_graph(peer, GRAPH_TIMEOUT, 'our nodes, topics and services in the rclpy graph', cond, detail)


def test_default_names_topics_types_and_services(launch, peer):
    launch('gimbal_controller')
    launch('gimbal_sim', '-p', 'autostart:=false')
    topics = {**controller_topics(), **sim_topics()}
    services = {**controller_services('/gimbal_controller'), **sim_services('/gimbal_sim')}
    wait_for_graph(peer, {('gimbal_controller', '/'), ('gimbal_sim', '/')}, topics, services)


def test_namespace_remap_moves_relative_and_private_names(launch, peer):
    launch('gimbal_controller', '-r', '__ns:=/robot')
    launch('gimbal_sim', '-r', '__ns:=/robot', '-p', 'autostart:=false')
    topics = {**controller_topics('/robot'), **sim_topics('/robot')}
    services = {**controller_services('/robot/gimbal_controller'), **sim_services('/robot/gimbal_sim')}
    wait_for_graph(peer, {('gimbal_controller', '/robot'), ('gimbal_sim', '/robot')}, topics, services)
    t = peer.topics()
    stray = [n for n in ('/imu', '/effort', '/gimbal_controller/state', '/gimbal_sim/truth/payload_rate') if n in t]
    assert not stray, f'names outside the namespace still present: {stray}'
    assert ('gimbal_controller', '/') not in peer.nodes()


def test_node_name_remap_moves_private_names(launch, peer):
    launch('gimbal_controller', '-r', '__node:=other')
    launch('gimbal_sim', '-r', '__node:=other_sim', '-p', 'autostart:=false')
    topics = {**controller_topics(node='other'), **sim_topics(node='other_sim')}
    services = {**controller_services('/other'), **sim_services('/other_sim')}
    wait_for_graph(peer, {('other', '/'), ('other_sim', '/')}, topics, services)
    names = {n for n, _ in peer.nodes()}
    assert not names & {'gimbal_controller', 'gimbal_sim'}, f'old node names still present: {sorted(names)}'
    assert '/gimbal_controller/state' not in peer.topics()
    assert '/gimbal_controller/enable' not in peer.services()


def test_topic_remap_moves_effort(launch, peer):
    launch('gimbal_controller', '-r', 'effort:=/my_effort')
    launch('gimbal_sim', '-r', 'effort:=/my_effort', '-p', 'autostart:=false')
    topics = {**controller_topics(effort='/my_effort'), **sim_topics(effort='/my_effort')}
    wait_for_graph(peer, {('gimbal_controller', '/'), ('gimbal_sim', '/')}, topics,
                   controller_services('/gimbal_controller'))
    assert '/effort' not in peer.topics(), f'/effort still present: {peer.topics().get("/effort")}'
    # Both ends use the remapped name: publisher and subscriber on /my_effort.
    info_pub = peer.node.get_publishers_info_by_topic('/my_effort')
    info_sub = peer.node.get_subscriptions_info_by_topic('/my_effort')
    assert [i.node_name for i in info_pub] == ['gimbal_controller'], info_pub
    assert [i.node_name for i in info_sub] == ['gimbal_sim'], info_sub


def test_clock_has_a_single_type(launch, peer):
    launch('gimbal_controller')
    wait_for_graph(peer, {('gimbal_controller', '/')}, {'/clock': 'rosgraph_msgs/msg/Clock'}, {})
    time.sleep(1.0)  # a second type would have been announced by now
    types = peer.topics()['/clock']
    assert types == ['rosgraph_msgs/msg/Clock'], f'/clock types {types}'


def test_clock_has_a_single_type_with_sim_time(launch, peer):
    launch('gimbal_controller', '-p', 'use_sim_time:=true')
    launch('gimbal_sim')
    wait_for_graph(peer, {('gimbal_controller', '/'), ('gimbal_sim', '/')}, {'/clock': 'rosgraph_msgs/msg/Clock'}, {})
    time.sleep(1.0)
    types = peer.topics()['/clock']
    assert types == ['rosgraph_msgs/msg/Clock'], f'/clock types {types}'
    readers = peer.node.get_subscriptions_info_by_topic('/clock')
    assert [(i.node_name, i.topic_type) for i in readers] == [('gimbal_controller', 'rosgraph_msgs/msg/Clock')], readers


# Start-ups of the controller and the simulator at the same moment as a new
# rclpy node. Each must appear in rclpy's graph within STARTUP_LIMIT_S.
# Without the vendored RustDDS's announcements to a newly discovered
# participant (vendor/rustdds/VENDORED.md, change 13), Fast DDS missed at least
# one of the two nodes in 1 start-up in 4 (a script starting the pair with a
# fresh rclpy node each time: 28 of 105) to 1 in 18 (this test: 2 of 36): it
# acknowledged their SEDP samples but never matched the endpoints. With it:
# 0 of 30 and 0 of 36, a few nodes seen after about 1.1 s instead of 0.2 s.
STARTUPS = 20
STARTUP_LIMIT_S = 5.0


def test_nodes_started_together_are_all_seen(launch, domain_id):
    times = []
    for i in range(STARTUPS):
        peer = Peer(domain_id, name=f'interop_peer_{i}')
        try:
            c = launch('gimbal_controller', '-r', f'__node:=c{i}')
            s = launch('gimbal_sim', '-r', f'__node:=s{i}', '-p', 'autostart:=false')
            t0 = time.monotonic()
            want = {(f'c{i}', '/'), (f's{i}', '/')}
            seen = {}
            while time.monotonic() - t0 < STARTUP_LIMIT_S and len(seen) < 2:
                for n in want & peer.nodes():
                    seen.setdefault(n, time.monotonic() - t0)
                time.sleep(0.02)
            missing = sorted(want - set(seen))
            assert not missing, (f'start-up {i + 1} of {STARTUPS}: {missing} not in the rclpy graph after '
                                 f'{STARTUP_LIMIT_S} s (seen {sorted(peer.nodes())}); earlier start-ups: {times} s')
            times.append(round(max(seen.values()), 2))
            c.stop()
            s.stop()
        finally:
            peer.close()
    print(f'{STARTUPS} start-ups, both nodes seen after (s): {times}')
