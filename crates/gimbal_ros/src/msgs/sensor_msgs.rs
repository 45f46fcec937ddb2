//! `sensor_msgs`: the IMU and joint-state messages.

use super::*;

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

/// `sensor_msgs/msg/Joy`: a joystick's axes (−1..1) and buttons.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Joy {
    /// Stamp of the reading.
    pub header: Header,
    /// The axes, each −1..1.
    pub axes: Vec<f32>,
    /// The buttons, 0 or 1.
    pub buttons: Vec<i32>,
}
ros_message!(Joy, "sensor_msgs", "Joy", [("header", "std_msgs/Header"), ("axes", "float32[]"), ("buttons", "int32[]")]);
