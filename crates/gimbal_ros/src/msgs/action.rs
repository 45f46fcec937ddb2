//! The action `gimbal_fsmc/action/PointAt` (`action/PointAt.action`) and
//! the `action_msgs` / `unique_identifier_msgs` types every ROS 2 action
//! is carried by: three services (send_goal, cancel_goal, get_result) and
//! two topics (feedback, status) under `<action>/_action/`, as rcl_action
//! lays them out.

use super::*;
use crate::msgs::nav_msgs::Point;

/// `geometry_msgs/msg/PointStamped`: a place, m, in `header.frame_id`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PointStamped {
    /// Stamp and frame of `point`.
    pub header: Header,
    /// The place, m.
    pub point: Point,
}
ros_message!(
    PointStamped,
    "geometry_msgs",
    "PointStamped",
    [("header", "std_msgs/Header"), ("point", "geometry_msgs/Point"),]
);

/// `unique_identifier_msgs/msg/UUID`: a goal's id.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct Uuid {
    /// The 16 bytes.
    pub uuid: [u8; 16],
}
ros_message!(Uuid, "unique_identifier_msgs", "UUID", [("uuid", "uint8[16]"),]);

/// `action_msgs/msg/GoalInfo`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct GoalInfo {
    /// The goal.
    pub goal_id: Uuid,
    /// When it was accepted.
    pub stamp: Time,
}
ros_message!(
    GoalInfo,
    "action_msgs",
    "GoalInfo",
    [("goal_id", "unique_identifier_msgs/UUID"), ("stamp", "builtin_interfaces/Time"),]
);

/// `action_msgs/msg/GoalStatus` values.
pub mod goal_status {
    /// Not known (a result request for a goal never seen).
    pub const UNKNOWN: i8 = 0;
    /// Accepted, not yet executing.
    pub const ACCEPTED: i8 = 1;
    /// Executing.
    pub const EXECUTING: i8 = 2;
    /// Asked to cancel, not yet ended.
    pub const CANCELING: i8 = 3;
    /// Ended as asked.
    pub const SUCCEEDED: i8 = 4;
    /// Ended by a cancel request.
    pub const CANCELED: i8 = 5;
    /// Ended by the server (another goal or setpoint took over, or it failed).
    pub const ABORTED: i8 = 6;
}

/// `action_msgs/msg/GoalStatus`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct GoalStatus {
    /// The goal.
    pub goal_info: GoalInfo,
    /// One of [`goal_status`].
    pub status: i8,
}
ros_message!(GoalStatus, "action_msgs", "GoalStatus", [("goal_info", "action_msgs/GoalInfo"), ("status", "int8"),]);

/// `action_msgs/msg/GoalStatusArray`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct GoalStatusArray {
    /// The goals the server knows.
    pub status_list: Vec<GoalStatus>,
}
ros_message!(GoalStatusArray, "action_msgs", "GoalStatusArray", [("status_list", "action_msgs/GoalStatus[]"),]);

/// `action_msgs/srv/CancelGoal` request: a zero id cancels every goal, a
/// non-zero stamp those accepted at or before it too.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct CancelGoalRequest {
    /// Which goals.
    pub goal_info: GoalInfo,
}
impl Message for CancelGoalRequest {}

/// `action_msgs/srv/CancelGoal` response codes.
pub mod cancel_code {
    /// One or more goals are canceling.
    pub const NONE: i8 = 0;
    /// Refused.
    pub const REJECTED: i8 = 1;
    /// No such goal.
    pub const UNKNOWN_GOAL: i8 = 2;
    /// The goal has ended already.
    pub const GOAL_TERMINATED: i8 = 3;
}

/// `action_msgs/srv/CancelGoal` response.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct CancelGoalResponse {
    /// One of [`cancel_code`].
    pub return_code: i8,
    /// The goals now canceling.
    pub goals_canceling: Vec<GoalInfo>,
}
impl Message for CancelGoalResponse {}

/// `gimbal_fsmc/action/PointAt` goal: the camera axis at `target`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PointAtGoal {
    /// The place, in the world frame of `vehicle/odometry`.
    pub target: PointStamped,
    /// Above 0: the goal succeeds once the camera axis is within this of
    /// the target (the pointing stays in force); 0: it runs until canceled
    /// or replaced, rad.
    pub tolerance_rad: f64,
}

/// `gimbal_fsmc/action/PointAt` result.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PointAtResult {
    /// The angle between the camera axis and the target when it ended, rad.
    pub final_error_rad: f64,
    /// How it ended.
    pub message: String,
}

/// `gimbal_fsmc/action/PointAt` feedback.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PointAtFeedback {
    /// The angle between the camera axis (attitude estimate) and the
    /// target, rad.
    pub error_rad: f64,
}

/// `PointAt_SendGoal_Request`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PointAtSendGoalRequest {
    /// The id the client chose.
    pub goal_id: Uuid,
    /// The goal.
    pub goal: PointAtGoal,
}
impl Message for PointAtSendGoalRequest {}

/// `PointAt_SendGoal_Response`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PointAtSendGoalResponse {
    /// Accepted (else refused: the reason is logged and in the result).
    pub accepted: bool,
    /// When.
    pub stamp: Time,
}
impl Message for PointAtSendGoalResponse {}

/// `PointAt_GetResult_Request`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PointAtGetResultRequest {
    /// The goal.
    pub goal_id: Uuid,
}
impl Message for PointAtGetResultRequest {}

/// `PointAt_GetResult_Response`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PointAtGetResultResponse {
    /// One of [`goal_status`].
    pub status: i8,
    /// The result.
    pub result: PointAtResult,
}
impl Message for PointAtGetResultResponse {}

/// `PointAt_FeedbackMessage`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PointAtFeedbackMessage {
    /// The goal.
    pub goal_id: Uuid,
    /// Its feedback.
    pub feedback: PointAtFeedback,
}
ros_message!(
    PointAtFeedbackMessage,
    "gimbal_fsmc",
    "PointAt_FeedbackMessage",
    [("goal_id", "unique_identifier_msgs/UUID"), ("feedback", "gimbal_fsmc/PointAt_Feedback"),]
);

/// The DDS type names of the action `gimbal_fsmc/action/PointAt`'s parts.
pub mod point_at_types {
    /// send_goal request.
    pub const SEND_GOAL_REQUEST: &str = "gimbal_fsmc::action::dds_::PointAt_SendGoal_Request_";
    /// send_goal response.
    pub const SEND_GOAL_RESPONSE: &str = "gimbal_fsmc::action::dds_::PointAt_SendGoal_Response_";
    /// get_result request.
    pub const GET_RESULT_REQUEST: &str = "gimbal_fsmc::action::dds_::PointAt_GetResult_Request_";
    /// get_result response.
    pub const GET_RESULT_RESPONSE: &str = "gimbal_fsmc::action::dds_::PointAt_GetResult_Response_";
    /// cancel_goal request.
    pub const CANCEL_REQUEST: &str = "action_msgs::srv::dds_::CancelGoal_Request_";
    /// cancel_goal response.
    pub const CANCEL_RESPONSE: &str = "action_msgs::srv::dds_::CancelGoal_Response_";
}
