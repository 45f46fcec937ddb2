//! ROS 2 message and service types used by the gimbal nodes, as serde structs
//! laid out field for field as their ROS 2 (Kilted/Jazzy) definitions, so
//! ros2-client's CDR (de)serializer produces exactly the bytes rclcpp/rclpy do.
//!
//! Rules kept here (checked by `tests/msg_layout.rs`):
//! - field order and names are the `.msg` ones (CDR has no field names: order
//!   *is* the layout);
//! - fixed-size arrays `T[N]` are Rust arrays `[T; N]` (CDR: no length
//!   prefix), unbounded `T[]` are `Vec<T>` (CDR: u32 length prefix);
//! - `byte`/`uint8` are `u8`, `float64` is `f64`, `string` is `String`;
//! - an empty ROS request/message carries the `uint8
//!   structure_needs_at_least_one_member` field rosidl adds;
//! - each message type implements [`RosMessage`], which names the ROS type for
//!   ros2-client (`MessageTypeName::new(PACKAGE, NAME)` gives the DDS name
//!   `pkg::msg::dds_::Name_`) and lists its fields (`FIELDS`, `.msg` syntax
//!   with package-qualified nested types).
//!
//! `builtin_interfaces/Time` is our own [`Time`] (public `sec`/`nanosec`,
//! `Default`), wire-identical to `ros2_client::builtin_interfaces::Time`, with
//! conversions both ways and from/to `ros2_client::ROSTime`.

use ros2_client::{Message, MessageTypeName, ServiceTypeName};
use serde::{Deserialize, Serialize};

/// A ROS 2 message type: its ROS name and its field list.
pub trait RosMessage: Message + Clone + 'static {
    /// ROS package, e.g. `"sensor_msgs"`.
    const PACKAGE: &'static str;
    /// Type name within the package, e.g. `"Imu"`.
    const NAME: &'static str;
    /// `(name, type)` per field in `.msg` order; types in `.msg` syntax with
    /// nested types qualified by package (`std_msgs/Header`, `float64[9]`,
    /// `string[]`).
    const FIELDS: &'static [(&'static str, &'static str)];

    /// The name ros2-client wants for `Node::create_topic`.
    fn type_name() -> MessageTypeName {
        MessageTypeName::new(Self::PACKAGE, Self::NAME)
    }

    /// `"pkg/msg/Name"`, as `ros2 topic info` prints it.
    fn ros_type_string() -> String {
        format!("{}/msg/{}", Self::PACKAGE, Self::NAME)
    }
}

/// A ROS 2 service type: request and response messages and the ROS name.
pub trait RosService {
    /// Request message.
    type Request: Message + Clone + 'static;
    /// Response message.
    type Response: Message + 'static;
    /// ROS package, e.g. `"std_srvs"`.
    const PACKAGE: &'static str;
    /// Service name within the package, e.g. `"SetBool"`.
    const NAME: &'static str;
    /// `(name, type)` of the request fields, as [`RosMessage::FIELDS`].
    const REQUEST_FIELDS: &'static [(&'static str, &'static str)];
    /// `(name, type)` of the response fields.
    const RESPONSE_FIELDS: &'static [(&'static str, &'static str)];

    /// The name ros2-client wants for `Node::create_server`/`create_client`
    /// (DDS types `pkg::srv::dds_::Name_Request_` / `Name_Response_`).
    fn type_name() -> ServiceTypeName {
        ServiceTypeName::new(Self::PACKAGE, Self::NAME)
    }
}

macro_rules! ros_message {
    ($t:ty, $pkg:literal, $name:literal, [$(($f:literal, $ft:literal)),* $(,)?]) => {
        impl Message for $t {}
        impl RosMessage for $t {
            const PACKAGE: &'static str = $pkg;
            const NAME: &'static str = $name;
            const FIELDS: &'static [(&'static str, &'static str)] = &[$(($f, $ft)),*];
        }
    };
}

// ---------------------------------------------------------------------------
// builtin_interfaces

/// `builtin_interfaces/msg/Time`: `sec` may be negative; `nanosec` is always
/// in `0..1_000_000_000`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
pub struct Time {
    /// Seconds (of the clock's epoch).
    pub sec: i32,
    /// Nanoseconds within the second, `0..1e9`.
    pub nanosec: u32,
}
ros_message!(Time, "builtin_interfaces", "Time", [("sec", "int32"), ("nanosec", "uint32")]);

impl Time {
    /// Time zero.
    pub const ZERO: Time = Time { sec: 0, nanosec: 0 };

    /// From the two wire fields.
    pub const fn new(sec: i32, nanosec: u32) -> Self {
        Time { sec, nanosec }
    }

    /// From nanoseconds (since the epoch of whatever clock), flooring, so
    /// `nanosec` stays non-negative. Saturates at the i32 seconds range.
    pub fn from_nanos(nanos: i64) -> Self {
        let sec = nanos.div_euclid(1_000_000_000);
        let nanosec = nanos.rem_euclid(1_000_000_000) as u32;
        if sec > i32::MAX as i64 {
            Time { sec: i32::MAX, nanosec: 999_999_999 }
        } else if sec < i32::MIN as i64 {
            Time { sec: i32::MIN, nanosec: 0 }
        } else {
            Time { sec: sec as i32, nanosec }
        }
    }

    /// Nanoseconds since the epoch.
    pub fn to_nanos(&self) -> i64 {
        self.sec as i64 * 1_000_000_000 + self.nanosec as i64
    }

    /// From seconds (rounded to the nanosecond).
    pub fn from_secs_f64(secs: f64) -> Self {
        Self::from_nanos((secs * 1e9).round() as i64)
    }

    /// As seconds.
    pub fn as_secs_f64(&self) -> f64 {
        self.sec as f64 + self.nanosec as f64 * 1e-9
    }
}

impl From<ros2_client::ROSTime> for Time {
    fn from(t: ros2_client::ROSTime) -> Self {
        Time::from_nanos(t.to_nanos())
    }
}

impl From<Time> for ros2_client::ROSTime {
    fn from(t: Time) -> Self {
        ros2_client::ROSTime::from_nanos(t.to_nanos())
    }
}

impl From<ros2_client::builtin_interfaces::Time> for Time {
    fn from(t: ros2_client::builtin_interfaces::Time) -> Self {
        Time::from_nanos(t.to_nanos())
    }
}

impl From<Time> for ros2_client::builtin_interfaces::Time {
    fn from(t: Time) -> Self {
        ros2_client::builtin_interfaces::Time::from_nanos(t.to_nanos())
    }
}

// ---------------------------------------------------------------------------
// std_msgs

/// `std_msgs/msg/Header`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Header {
    /// Time of the data (acquisition time for sensors).
    pub stamp: Time,
    /// Coordinate frame of the data.
    pub frame_id: String,
}
ros_message!(Header, "std_msgs", "Header", [("stamp", "builtin_interfaces/Time"), ("frame_id", "string"),]);

/// `std_msgs/msg/MultiArrayDimension`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct MultiArrayDimension {
    /// Name of the dimension.
    pub label: String,
    /// Size of the dimension, in elements.
    pub size: u32,
    /// Stride of the dimension, in elements.
    pub stride: u32,
}
ros_message!(
    MultiArrayDimension,
    "std_msgs",
    "MultiArrayDimension",
    [("label", "string"), ("size", "uint32"), ("stride", "uint32"),]
);

/// `std_msgs/msg/MultiArrayLayout`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct MultiArrayLayout {
    /// Dimensions, outermost first (may be empty for a flat vector).
    pub dim: Vec<MultiArrayDimension>,
    /// Padding elements at the front of `data`.
    pub data_offset: u32,
}
ros_message!(
    MultiArrayLayout,
    "std_msgs",
    "MultiArrayLayout",
    [("dim", "std_msgs/MultiArrayDimension[]"), ("data_offset", "uint32"),]
);

/// `std_msgs/msg/Float64MultiArray`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Float64MultiArray {
    /// Layout of `data`.
    pub layout: MultiArrayLayout,
    /// The values.
    pub data: Vec<f64>,
}
ros_message!(
    Float64MultiArray,
    "std_msgs",
    "Float64MultiArray",
    [("layout", "std_msgs/MultiArrayLayout"), ("data", "float64[]"),]
);

impl Float64MultiArray {
    /// A flat vector with an empty layout (what ros2_control's
    /// JointGroup*Controller `~/commands` expects).
    pub fn from_vec(data: Vec<f64>) -> Self {
        Float64MultiArray { layout: MultiArrayLayout::default(), data }
    }
}

// ---------------------------------------------------------------------------
// geometry_msgs

/// `geometry_msgs/msg/Vector3`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Vector3 {
    /// x component.
    pub x: f64,
    /// y component.
    pub y: f64,
    /// z component.
    pub z: f64,
}
ros_message!(Vector3, "geometry_msgs", "Vector3", [("x", "float64"), ("y", "float64"), ("z", "float64"),]);

impl Vector3 {
    /// From components.
    pub const fn new(x: f64, y: f64, z: f64) -> Self {
        Vector3 { x, y, z }
    }
}

/// `geometry_msgs/msg/Quaternion`. `Default` is the identity (w = 1), as the
/// `.msg` default values say.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Quaternion {
    /// x component.
    pub x: f64,
    /// y component.
    pub y: f64,
    /// z component.
    pub z: f64,
    /// w (scalar) component.
    pub w: f64,
}
ros_message!(
    Quaternion,
    "geometry_msgs",
    "Quaternion",
    [("x", "float64"), ("y", "float64"), ("z", "float64"), ("w", "float64"),]
);

impl Default for Quaternion {
    fn default() -> Self {
        Quaternion { x: 0.0, y: 0.0, z: 0.0, w: 1.0 }
    }
}

/// `geometry_msgs/msg/Vector3Stamped`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Vector3Stamped {
    /// Stamp and frame of `vector`.
    pub header: Header,
    /// The vector.
    pub vector: Vector3,
}
ros_message!(
    Vector3Stamped,
    "geometry_msgs",
    "Vector3Stamped",
    [("header", "std_msgs/Header"), ("vector", "geometry_msgs/Vector3"),]
);

/// `geometry_msgs/msg/QuaternionStamped`: an attitude (active, child →
/// `header.frame_id`), x, y, z, w.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct QuaternionStamped {
    /// Stamp and reference frame of `quaternion`.
    pub header: Header,
    /// The attitude.
    pub quaternion: Quaternion,
}
ros_message!(
    QuaternionStamped,
    "geometry_msgs",
    "QuaternionStamped",
    [("header", "std_msgs/Header"), ("quaternion", "geometry_msgs/Quaternion"),]
);

/// `geometry_msgs/msg/Transform`: a pose (translation m, rotation).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Transform {
    /// Translation, m.
    pub translation: Vector3,
    /// Rotation.
    pub rotation: Quaternion,
}
ros_message!(
    Transform,
    "geometry_msgs",
    "Transform",
    [("translation", "geometry_msgs/Vector3"), ("rotation", "geometry_msgs/Quaternion"),]
);

/// `geometry_msgs/msg/TransformStamped`: `child_frame_id`'s pose in `header.frame_id`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TransformStamped {
    /// Stamp and parent frame.
    pub header: Header,
    /// The child frame.
    pub child_frame_id: String,
    /// The child's pose in the parent.
    pub transform: Transform,
}
ros_message!(
    TransformStamped,
    "geometry_msgs",
    "TransformStamped",
    [("header", "std_msgs/Header"), ("child_frame_id", "string"), ("transform", "geometry_msgs/Transform"),]
);

// ---------------------------------------------------------------------------
// tf2_msgs

/// `tf2_msgs/msg/TFMessage`: what `/tf` and `/tf_static` carry.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TFMessage {
    /// The transforms.
    pub transforms: Vec<TransformStamped>,
}
ros_message!(TFMessage, "tf2_msgs", "TFMessage", [("transforms", "geometry_msgs/TransformStamped[]"),]);

// ---------------------------------------------------------------------------
// sensor_msgs

/// `sensor_msgs/msg/Imu`. Covariances are row-major 3x3; element 0 = -1 means
/// "not provided" (ROS convention), all zeros means "unknown".
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Imu {
    /// Acquisition stamp and sensor frame.
    pub header: Header,
    /// Orientation estimate (identity if not provided).
    pub orientation: Quaternion,
    /// Row-major 3x3 about x, y, z; `[0] = -1` means no orientation.
    pub orientation_covariance: [f64; 9],
    /// Angular velocity, rad/s, in the sensor frame.
    pub angular_velocity: Vector3,
    /// Row-major 3x3 about x, y, z.
    pub angular_velocity_covariance: [f64; 9],
    /// Linear acceleration, m/s^2.
    pub linear_acceleration: Vector3,
    /// Row-major 3x3 about x, y, z.
    pub linear_acceleration_covariance: [f64; 9],
}
ros_message!(
    Imu,
    "sensor_msgs",
    "Imu",
    [
        ("header", "std_msgs/Header"),
        ("orientation", "geometry_msgs/Quaternion"),
        ("orientation_covariance", "float64[9]"),
        ("angular_velocity", "geometry_msgs/Vector3"),
        ("angular_velocity_covariance", "float64[9]"),
        ("linear_acceleration", "geometry_msgs/Vector3"),
        ("linear_acceleration_covariance", "float64[9]"),
    ]
);

/// `sensor_msgs/msg/JointState`. Arrays are either empty or as long as `name`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct JointState {
    /// Stamp of the sample.
    pub header: Header,
    /// Joint names.
    pub name: Vec<String>,
    /// Positions, rad (empty or one per name).
    pub position: Vec<f64>,
    /// Velocities, rad/s (empty or one per name).
    pub velocity: Vec<f64>,
    /// Efforts, N·m (empty or one per name).
    pub effort: Vec<f64>,
}
ros_message!(
    JointState,
    "sensor_msgs",
    "JointState",
    [
        ("header", "std_msgs/Header"),
        ("name", "string[]"),
        ("position", "float64[]"),
        ("velocity", "float64[]"),
        ("effort", "float64[]"),
    ]
);

// ---------------------------------------------------------------------------
// diagnostic_msgs

/// `diagnostic_msgs/msg/KeyValue`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct KeyValue {
    /// What the value is.
    pub key: String,
    /// The value, as text.
    pub value: String,
}
ros_message!(KeyValue, "diagnostic_msgs", "KeyValue", [("key", "string"), ("value", "string")]);

impl KeyValue {
    /// A key with a value formatted by `ToString`.
    pub fn new(key: impl Into<String>, value: impl ToString) -> Self {
        KeyValue { key: key.into(), value: value.to_string() }
    }
}

/// `diagnostic_msgs/msg/DiagnosticStatus`. `level` is one of the `byte`
/// constants [`DiagnosticStatus::OK`], `WARN`, `ERROR`, `STALE`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct DiagnosticStatus {
    /// One of `OK`, `WARN`, `ERROR`, `STALE`.
    pub level: u8,
    /// Component name.
    pub name: String,
    /// Short description of the status.
    pub message: String,
    /// Hardware identifier.
    pub hardware_id: String,
    /// Key values describing the status.
    pub values: Vec<KeyValue>,
}
ros_message!(
    DiagnosticStatus,
    "diagnostic_msgs",
    "DiagnosticStatus",
    [
        ("level", "byte"),
        ("name", "string"),
        ("message", "string"),
        ("hardware_id", "string"),
        ("values", "diagnostic_msgs/KeyValue[]"),
    ]
);

impl DiagnosticStatus {
    /// Level: all is well.
    pub const OK: u8 = 0;
    /// Level: degraded.
    pub const WARN: u8 = 1;
    /// Level: failed.
    pub const ERROR: u8 = 2;
    /// Level: no recent data.
    pub const STALE: u8 = 3;
}

/// `diagnostic_msgs/msg/DiagnosticArray` (published on `/diagnostics`).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct DiagnosticArray {
    /// Stamp of the report.
    pub header: Header,
    /// One status per component.
    pub status: Vec<DiagnosticStatus>,
}
ros_message!(
    DiagnosticArray,
    "diagnostic_msgs",
    "DiagnosticArray",
    [("header", "std_msgs/Header"), ("status", "diagnostic_msgs/DiagnosticStatus[]"),]
);

// ---------------------------------------------------------------------------
// rosgraph_msgs

/// `rosgraph_msgs/msg/Clock` (topic `/clock`; what Gazebo and rclpy use).
/// Note: ros2-client's own sim-time reader subscribes `/clock` as
/// `builtin_interfaces/Time`, a different DDS type name.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Clock {
    /// The current simulated time.
    pub clock: Time,
}
ros_message!(Clock, "rosgraph_msgs", "Clock", [("clock", "builtin_interfaces/Time")]);

// ---------------------------------------------------------------------------
// std_srvs

/// `std_srvs/srv/SetBool` request.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct SetBoolRequest {
    /// The requested state (e.g. enable).
    pub data: bool,
}
impl Message for SetBoolRequest {}

/// `std_srvs/srv/SetBool` response.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct SetBoolResponse {
    /// Whether the request was carried out.
    pub success: bool,
    /// Informational, e.g. the error.
    pub message: String,
}
impl Message for SetBoolResponse {}

/// `std_srvs/srv/SetBool`.
pub struct SetBool;
impl RosService for SetBool {
    type Request = SetBoolRequest;
    type Response = SetBoolResponse;
    const PACKAGE: &'static str = "std_srvs";
    const NAME: &'static str = "SetBool";
    const REQUEST_FIELDS: &'static [(&'static str, &'static str)] = &[("data", "bool")];
    const RESPONSE_FIELDS: &'static [(&'static str, &'static str)] = &[("success", "bool"), ("message", "string")];
}

/// `std_srvs/srv/Trigger` request: empty in the `.srv`, but rosidl gives
/// every empty structure one `uint8` member, which is on the wire (1 byte).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TriggerRequest {
    /// rosidl's placeholder member of an empty structure; always 0.
    pub structure_needs_at_least_one_member: u8,
}
impl Message for TriggerRequest {}

/// `std_srvs/srv/Trigger` response.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TriggerResponse {
    /// Whether the trigger succeeded.
    pub success: bool,
    /// Informational, e.g. the error.
    pub message: String,
}
impl Message for TriggerResponse {}

/// `std_srvs/srv/Trigger`.
pub struct Trigger;
impl RosService for Trigger {
    type Request = TriggerRequest;
    type Response = TriggerResponse;
    const PACKAGE: &'static str = "std_srvs";
    const NAME: &'static str = "Trigger";
    const REQUEST_FIELDS: &'static [(&'static str, &'static str)] = &[("structure_needs_at_least_one_member", "uint8")];
    const RESPONSE_FIELDS: &'static [(&'static str, &'static str)] = &[("success", "bool"), ("message", "string")];
}

// ---------------------------------------------------------------------------
// lifecycle_msgs (managed nodes, as rclcpp_lifecycle serves them)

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

// ---------------------------------------------------------------------------
// gimbal_fsmc (msg/ControllerState.msg)

/// `gimbal_fsmc/msg/ControllerState`, published on `~/state`. See
/// `msg/ControllerState.msg` for the meaning of each field. Arrays of 3 are
/// in `joint_names` order; `f` is 3x3 row-major (row i: surface s_i, column
/// j: fuzzy output u_f_j).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ControllerState {
    /// Stamp of the sensor sample used.
    pub header: Header,
    /// `"fsmc"` or `"pi"`.
    pub controller: String,
    /// Whether the controller outputs effort.
    pub enabled: bool,
    /// Joint order of the arrays below.
    pub joint_names: Vec<String>,
    /// Integrated rate error ψ − ψ_d, rad.
    pub e: [f64; 3],
    /// Rate error ω − ω_d, rad/s.
    pub e_dot: [f64; 3],
    /// Sliding surface, rad/s.
    pub s: [f64; 3],
    /// Adaptive gain σ, N·m·s/rad (u_o = (a + σ) s).
    pub sigma: [f64; 3],
    /// Adaptive coupling matrix f, N·m, 3x3 row-major (row: s_i, column: u_f_j).
    pub f: [f64; 9],
    /// Fuzzy outputs, dimensionless, in [−1, 1].
    pub u_f: [f64; 3],
    /// Equivalent/ordinary control part, N·m.
    pub u_o: [f64; 3],
    /// Coupling compensation, N·m.
    pub u_c: [f64; 3],
    /// PI integrator, rad (zero under fsmc).
    pub pi_integral: [f64; 3],
    /// Effort before the limit, N·m.
    pub effort_unsaturated: [f64; 3],
    /// Effort as published, N·m.
    pub effort: [f64; 3],
    /// Whether each effort hit its limit.
    pub saturated: [bool; 3],
    /// Whether adaptation is frozen.
    pub adaptation_frozen: bool,
    /// Last measured control period, s.
    pub loop_period_s: f64,
    /// Median control period, s.
    pub loop_period_p50_s: f64,
    /// 99th percentile control period, s.
    pub loop_period_p99_s: f64,
    /// Longest control period, s.
    pub loop_period_max_s: f64,
    /// Control steps that missed their deadline.
    pub deadline_misses: u64,
    /// Input messages rejected (bad size, NaN, stale).
    pub rejected_inputs: u64,
    /// Payload → joint torque mapping in force: "jacobian" or "paper".
    pub kinematics: String,
    /// Attitude estimate (x, y, z, w): payload → reference frame.
    pub attitude: [f64; 4],
    /// REP-103 roll, pitch, yaw of the attitude estimate, rad.
    pub attitude_rpy: [f64; 3],
    /// Gyro-bias estimate (payload x, y, z), rad/s.
    pub gyro_bias: [f64; 3],
    /// Condition number of J(q); 0 when not computed (paper mapping).
    pub jacobian_condition: f64,
    /// The Jacobian mapping is damped (near the roll singularity).
    pub jacobian_damped: bool,
    /// Input messages dropped because the control thread's queue was full.
    pub dropped_inputs: u64,
    /// Steps not published because the publisher's queue was full.
    pub dropped_outputs: u64,
}
ros_message!(
    ControllerState,
    "gimbal_fsmc",
    "ControllerState",
    [
        ("header", "std_msgs/Header"),
        ("controller", "string"),
        ("enabled", "bool"),
        ("joint_names", "string[]"),
        ("e", "float64[3]"),
        ("e_dot", "float64[3]"),
        ("s", "float64[3]"),
        ("sigma", "float64[3]"),
        ("f", "float64[9]"),
        ("u_f", "float64[3]"),
        ("u_o", "float64[3]"),
        ("u_c", "float64[3]"),
        ("pi_integral", "float64[3]"),
        ("effort_unsaturated", "float64[3]"),
        ("effort", "float64[3]"),
        ("saturated", "bool[3]"),
        ("adaptation_frozen", "bool"),
        ("loop_period_s", "float64"),
        ("loop_period_p50_s", "float64"),
        ("loop_period_p99_s", "float64"),
        ("loop_period_max_s", "float64"),
        ("deadline_misses", "uint64"),
        ("rejected_inputs", "uint64"),
        ("kinematics", "string"),
        ("attitude", "float64[4]"),
        ("attitude_rpy", "float64[3]"),
        ("gyro_bias", "float64[3]"),
        ("jacobian_condition", "float64"),
        ("jacobian_damped", "bool"),
        ("dropped_inputs", "uint64"),
        ("dropped_outputs", "uint64"),
    ]
);

// ---------------------------------------------------------------------------
// gimbal_fsmc (msg/SimTruth.msg)

/// `gimbal_fsmc/msg/SimTruth`, published by `gimbal_sim` on `~/truth`: the
/// whole ground truth of one sample in one message. See `msg/SimTruth.msg`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct SimTruth {
    /// Simulation time of the sample; frame `world`.
    pub header: Header,
    /// True payload inertial rate ω_E (payload x, y, z), rad/s.
    pub payload_rate: [f64; 3],
    /// Base rate ω_B (base x, y, z), rad/s.
    pub base_rate: [f64; 3],
    /// Exact joint angles (azimuth, roll, pitch), rad.
    pub joint_position: [f64; 3],
    /// Exact joint rates, rad/s.
    pub joint_velocity: [f64; 3],
    /// True payload attitude x, y, z, w (active, payload → world).
    pub payload_attitude: [f64; 4],
    /// Base attitude x, y, z, w (active, base → world).
    pub base_attitude: [f64; 4],
    /// Drive torque held over the period from this sample on, after the limits, N·m.
    pub effort: [f64; 3],
    /// In real time: the age, when applied, of the sensor sample `effort`
    /// was computed from, s; −1 when there is none (zero torque, lockstep).
    pub effort_sample_age: f64,
}

ros_message!(
    SimTruth,
    "gimbal_fsmc",
    "SimTruth",
    [
        ("header", "std_msgs/Header"),
        ("payload_rate", "float64[3]"),
        ("base_rate", "float64[3]"),
        ("joint_position", "float64[3]"),
        ("joint_velocity", "float64[3]"),
        ("payload_attitude", "float64[4]"),
        ("base_attitude", "float64[4]"),
        ("effort", "float64[3]"),
        ("effort_sample_age", "float64"),
    ]
);

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn time_conversions() {
        assert_eq!(Time::from_nanos(-1), Time::new(-1, 999_999_999));
        assert_eq!(Time::from_nanos(1_500_000_000), Time::new(1, 500_000_000));
        assert_eq!(Time::new(-1, 999_999_999).to_nanos(), -1);
        let rt = ros2_client::ROSTime::from_nanos(123_456_789_012);
        let t: Time = rt.into();
        assert_eq!(t, Time::new(123, 456_789_012));
        assert_eq!(ros2_client::ROSTime::from(t).to_nanos(), rt.to_nanos());
        let bt: ros2_client::builtin_interfaces::Time = t.into();
        assert_eq!(Time::from(bt), t);
    }

    #[test]
    fn type_names() {
        assert_eq!(Imu::type_name().dds_msg_type(), "sensor_msgs::msg::dds_::Imu_");
        assert_eq!(ControllerState::ros_type_string(), "gimbal_fsmc/msg/ControllerState");
        assert_eq!(Quaternion::default().w, 1.0);
        assert_eq!(SetBool::type_name().type_name(), "SetBool");
    }
}
