//! `lifecycle_msgs`: the managed-node messages and services, as rclcpp_lifecycle serves them.

use super::*;

/// `lifecycle_msgs/msg/State`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct LifecycleState {
    /// State id (`PRIMARY_STATE_*`, `TRANSITION_STATE_*`).
    pub id: u8,
    /// Its label (`unconfigured`, `active`, ...).
    pub label: String,
}
ros_message!(LifecycleState, "lifecycle_msgs", "State", [("id", "uint8"), ("label", "string"),]);

/// `lifecycle_msgs/msg/Transition`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct LifecycleTransition {
    /// Transition id (`TRANSITION_*`).
    pub id: u8,
    /// Its label (`configure`, `activate`, ...).
    pub label: String,
}
ros_message!(LifecycleTransition, "lifecycle_msgs", "Transition", [("id", "uint8"), ("label", "string"),]);

/// `lifecycle_msgs/msg/TransitionDescription`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TransitionDescription {
    /// The transition.
    pub transition: LifecycleTransition,
    /// Where it starts.
    pub start_state: LifecycleState,
    /// Where it goes.
    pub goal_state: LifecycleState,
}
ros_message!(
    TransitionDescription,
    "lifecycle_msgs",
    "TransitionDescription",
    [
        ("transition", "lifecycle_msgs/Transition"),
        ("start_state", "lifecycle_msgs/State"),
        ("goal_state", "lifecycle_msgs/State"),
    ]
);

/// `lifecycle_msgs/msg/TransitionEvent`, published on `~/transition_event`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TransitionEvent {
    /// Wall time of the step, ns since the epoch (rcl's steady stamp is ns too).
    pub timestamp: u64,
    /// The transition.
    pub transition: LifecycleTransition,
    /// Where it started.
    pub start_state: LifecycleState,
    /// Where it went.
    pub goal_state: LifecycleState,
}
ros_message!(
    TransitionEvent,
    "lifecycle_msgs",
    "TransitionEvent",
    [
        ("timestamp", "uint64"),
        ("transition", "lifecycle_msgs/Transition"),
        ("start_state", "lifecycle_msgs/State"),
        ("goal_state", "lifecycle_msgs/State"),
    ]
);

/// `lifecycle_msgs/srv/ChangeState` request.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ChangeStateRequest {
    /// The transition (by id, or by label with id 0).
    pub transition: LifecycleTransition,
}
impl Message for ChangeStateRequest {}

/// `lifecycle_msgs/srv/ChangeState` response.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ChangeStateResponse {
    /// Whether the goal state was reached.
    pub success: bool,
}
impl Message for ChangeStateResponse {}

/// `lifecycle_msgs/srv/ChangeState`.
pub struct ChangeState;
impl RosService for ChangeState {
    type Request = ChangeStateRequest;
    type Response = ChangeStateResponse;
    const PACKAGE: &'static str = "lifecycle_msgs";
    const NAME: &'static str = "ChangeState";
    const REQUEST_FIELDS: &'static [(&'static str, &'static str)] = &[("transition", "lifecycle_msgs/Transition")];
    const RESPONSE_FIELDS: &'static [(&'static str, &'static str)] = &[("success", "bool")];
}

/// The empty request of the lifecycle queries (rosidl's one-byte placeholder).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct EmptyRequest {
    /// rosidl's placeholder member of an empty structure; always 0.
    pub structure_needs_at_least_one_member: u8,
}
impl Message for EmptyRequest {}

/// `lifecycle_msgs/srv/GetState` response.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct GetStateResponse {
    /// The current state.
    pub current_state: LifecycleState,
}
impl Message for GetStateResponse {}

/// `lifecycle_msgs/srv/GetState`.
pub struct GetState;
impl RosService for GetState {
    type Request = EmptyRequest;
    type Response = GetStateResponse;
    const PACKAGE: &'static str = "lifecycle_msgs";
    const NAME: &'static str = "GetState";
    const REQUEST_FIELDS: &'static [(&'static str, &'static str)] = &[("structure_needs_at_least_one_member", "uint8")];
    const RESPONSE_FIELDS: &'static [(&'static str, &'static str)] = &[("current_state", "lifecycle_msgs/State")];
}

/// `lifecycle_msgs/srv/GetAvailableStates` response.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct GetAvailableStatesResponse {
    /// Every state of the machine.
    pub available_states: Vec<LifecycleState>,
}
impl Message for GetAvailableStatesResponse {}

/// `lifecycle_msgs/srv/GetAvailableStates`.
pub struct GetAvailableStates;
impl RosService for GetAvailableStates {
    type Request = EmptyRequest;
    type Response = GetAvailableStatesResponse;
    const PACKAGE: &'static str = "lifecycle_msgs";
    const NAME: &'static str = "GetAvailableStates";
    const REQUEST_FIELDS: &'static [(&'static str, &'static str)] = &[("structure_needs_at_least_one_member", "uint8")];
    const RESPONSE_FIELDS: &'static [(&'static str, &'static str)] = &[("available_states", "lifecycle_msgs/State[]")];
}

/// `lifecycle_msgs/srv/GetAvailableTransitions` response (also the
/// response of `~/get_transition_graph`).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct GetAvailableTransitionsResponse {
    /// The transitions.
    pub available_transitions: Vec<TransitionDescription>,
}
impl Message for GetAvailableTransitionsResponse {}

/// `lifecycle_msgs/srv/GetAvailableTransitions`.
pub struct GetAvailableTransitions;
impl RosService for GetAvailableTransitions {
    type Request = EmptyRequest;
    type Response = GetAvailableTransitionsResponse;
    const PACKAGE: &'static str = "lifecycle_msgs";
    const NAME: &'static str = "GetAvailableTransitions";
    const REQUEST_FIELDS: &'static [(&'static str, &'static str)] = &[("structure_needs_at_least_one_member", "uint8")];
    const RESPONSE_FIELDS: &'static [(&'static str, &'static str)] =
        &[("available_transitions", "lifecycle_msgs/TransitionDescription[]")];
}
