//! `nav_msgs/Odometry` and the `geometry_msgs` it is built of: the
//! vehicle's pose and twist as an autopilot bridge publishes them.

use serde_big_array::BigArray;

use super::*;

/// `geometry_msgs/msg/Point`, m.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Point {
    /// x, m.
    pub x: f64,
    /// y, m.
    pub y: f64,
    /// z, m.
    pub z: f64,
}
ros_message!(Point, "geometry_msgs", "Point", [("x", "float64"), ("y", "float64"), ("z", "float64"),]);

/// `geometry_msgs/msg/Pose`: position and orientation (child → parent frame).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Pose {
    /// Position, m.
    pub position: Point,
    /// Orientation (x, y, z, w).
    pub orientation: Quaternion,
}
ros_message!(
    Pose,
    "geometry_msgs",
    "Pose",
    [("position", "geometry_msgs/Point"), ("orientation", "geometry_msgs/Quaternion"),]
);

/// `geometry_msgs/msg/PoseWithCovariance`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PoseWithCovariance {
    /// The pose.
    pub pose: Pose,
    /// Row-major 6×6 covariance of (x, y, z, rotation about x, y, z).
    #[serde(with = "BigArray")]
    pub covariance: [f64; 36],
}
ros_message!(
    PoseWithCovariance,
    "geometry_msgs",
    "PoseWithCovariance",
    [("pose", "geometry_msgs/Pose"), ("covariance", "float64[36]"),]
);

impl Default for PoseWithCovariance {
    fn default() -> Self {
        Self { pose: Pose::default(), covariance: [0.0; 36] }
    }
}

/// `geometry_msgs/msg/Twist`: linear (m/s) and angular (rad/s) velocity.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Twist {
    /// Linear velocity, m/s.
    pub linear: Vector3,
    /// Angular velocity, rad/s.
    pub angular: Vector3,
}
ros_message!(
    Twist,
    "geometry_msgs",
    "Twist",
    [("linear", "geometry_msgs/Vector3"), ("angular", "geometry_msgs/Vector3"),]
);

/// `geometry_msgs/msg/TwistWithCovariance`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct TwistWithCovariance {
    /// The twist.
    pub twist: Twist,
    /// Row-major 6×6 covariance of (vx, vy, vz, ωx, ωy, ωz).
    #[serde(with = "BigArray")]
    pub covariance: [f64; 36],
}
ros_message!(
    TwistWithCovariance,
    "geometry_msgs",
    "TwistWithCovariance",
    [("twist", "geometry_msgs/Twist"), ("covariance", "float64[36]"),]
);

impl Default for TwistWithCovariance {
    fn default() -> Self {
        Self { twist: Twist::default(), covariance: [0.0; 36] }
    }
}

/// `nav_msgs/msg/Odometry`: the pose of `child_frame_id` in
/// `header.frame_id`, the twist in `child_frame_id`'s axes (REP-103:
/// ENU/FLU).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Odometry {
    /// Stamp and the frame of the pose (the world: `odom`, `map`).
    pub header: Header,
    /// The frame whose pose this is and in whose axes the twist is (the vehicle body).
    pub child_frame_id: String,
    /// The pose.
    pub pose: PoseWithCovariance,
    /// The twist.
    pub twist: TwistWithCovariance,
}
ros_message!(
    Odometry,
    "nav_msgs",
    "Odometry",
    [
        ("header", "std_msgs/Header"),
        ("child_frame_id", "string"),
        ("pose", "geometry_msgs/PoseWithCovariance"),
        ("twist", "geometry_msgs/TwistWithCovariance"),
    ]
);
