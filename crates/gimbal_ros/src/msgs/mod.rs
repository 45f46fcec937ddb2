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

mod action;
mod diagnostic_msgs;
mod geometry_msgs;
mod gimbal_fsmc;
mod lifecycle_msgs;
mod nav_msgs;
mod sensor_msgs;
mod std_msgs;
mod std_srvs;
mod time;

pub use action::*;
pub use diagnostic_msgs::*;
pub use geometry_msgs::*;
pub use gimbal_fsmc::*;
pub use lifecycle_msgs::*;
pub use nav_msgs::*;
pub use sensor_msgs::*;
pub use std_msgs::*;
pub use std_srvs::*;
pub use time::*;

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
