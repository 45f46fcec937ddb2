"""lifecycle: true: rclpy's lifecycle_msgs clients drive gimbal_controller as
rclcpp_lifecycle nodes are driven (`ros2 lifecycle set`): states, labels,
available transitions, transition events, and effort only when active."""

from __future__ import annotations

import time

from lifecycle_msgs.msg import State, Transition, TransitionEvent
from lifecycle_msgs.srv import ChangeState, GetAvailableTransitions, GetState
from sensor_msgs.msg import Imu, JointState
from std_srvs.srv import SetBool

from interop_support import JOINTS, Feeder, best_effort, imu_maker, reliable, wait_for

NODE = '/gimbal_controller'


def joints(m, t):
    m.name = list(JOINTS)
    m.position = [0.0, 0.0, 0.0]
    m.velocity = [0.0, 0.0, 0.0]


def test_lifecycle_transitions_gate_the_effort(launch, peer):
    ctl = launch('gimbal_controller', '-p', 'lifecycle:=true')
    effort = peer.record(JointState, '/effort', reliable(2000))
    events = peer.record(TransitionEvent, f'{NODE}/transition_event', reliable(50))
    Feeder(peer, JointState, '/joint_states', best_effort(), 0.005, joints)
    # The payload turns at 0.2 rad/s about every axis: an active controller answers with torque.
    Feeder(peer, Imu, '/imu', best_effort(), 0.005, imu_maker((0.2, 0.2, 0.2)))
    get = peer.node.create_client(GetState, f'{NODE}/get_state')
    change = peer.node.create_client(ChangeState, f'{NODE}/change_state')
    avail = peer.node.create_client(GetAvailableTransitions, f'{NODE}/get_available_transitions')
    enable = peer.node.create_client(SetBool, f'{NODE}/enable')

    def state():
        s = peer.call(get, GetState.Request(), 5.0, 'get_state').current_state
        return s.id, s.label

    def set_state(tid=0, label=''):
        req = ChangeState.Request()
        req.transition.id, req.transition.label = tid, label
        return peer.call(change, req, 5.0, 'change_state').success

    def recent_effort(window_s=0.3):
        time.sleep(window_s)
        msgs = effort.msgs()[-20:]
        return max((abs(e) for m in msgs for e in m.effort), default=None)

    assert state() == (State.PRIMARY_STATE_UNCONFIGURED, 'unconfigured'), ctl.describe()
    effort.wait_count(50, 10.0, f'effort while unconfigured; {ctl.describe()}')
    assert recent_effort() == 0.0, 'effort must be zero while unconfigured'

    assert set_state(Transition.TRANSITION_CONFIGURE)
    assert state() == (State.PRIMARY_STATE_INACTIVE, 'inactive')
    ev = events.wait_count(2, 5.0, 'transition events of configure')
    assert [(e.transition.id, e.start_state.label, e.goal_state.label) for e in ev[:2]] == [
        (Transition.TRANSITION_CONFIGURE, 'unconfigured', 'configuring'),
        (Transition.TRANSITION_ON_CONFIGURE_SUCCESS, 'configuring', 'inactive')]
    assert ev[1].transition.label == 'transition_success'
    got = peer.call(avail, GetAvailableTransitions.Request(), 5.0, 'get_available_transitions')
    table = sorted((d.transition.id, d.transition.label, d.goal_state.label) for d in got.available_transitions)
    assert table == [(2, 'cleanup', 'cleaningup'), (3, 'activate', 'activating'), (6, 'shutdown', 'shuttingdown')], table
    assert recent_effort() == 0.0, 'effort must be zero while inactive'
    r = SetBool.Request()
    r.data = True
    resp = peer.call(enable, r, 5.0, '~/enable')
    assert not resp.success and 'not active' in resp.message, resp

    assert set_state(label='activate'), 'activate by label'
    assert state() == (State.PRIMARY_STATE_ACTIVE, 'active')
    wait_for(lambda: (recent_effort(0.1) or 0.0) > 1e-3, 5.0, 'effort once active',
             lambda: f'last effort {effort.last().effort if effort.count() else None}')

    assert set_state(Transition.TRANSITION_DEACTIVATE)
    assert state() == (State.PRIMARY_STATE_INACTIVE, 'inactive')
    wait_for(lambda: recent_effort(0.1) == 0.0, 5.0, 'zero effort after deactivate')

    # Not a transition of `inactive`: refused, nothing changes.
    assert not set_state(Transition.TRANSITION_DEACTIVATE)
    assert state() == (State.PRIMARY_STATE_INACTIVE, 'inactive')

    assert set_state(Transition.TRANSITION_CLEANUP)
    assert state() == (State.PRIMARY_STATE_UNCONFIGURED, 'unconfigured')
    assert set_state(label='shutdown')
    assert state() == (State.PRIMARY_STATE_FINALIZED, 'finalized')
    assert recent_effort() == 0.0
    labels = [e.goal_state.label for e in events.msgs()]
    assert labels[-2:] == ['shuttingdown', 'finalized'], labels
