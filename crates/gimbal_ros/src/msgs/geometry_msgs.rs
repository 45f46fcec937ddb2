//! `geometry_msgs` vectors, quaternions and transforms, and `tf2_msgs/TFMessage`.

use super::*;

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

// tf2_msgs

/// `tf2_msgs/msg/TFMessage`: what `/tf` and `/tf_static` carry.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TFMessage {
    /// The transforms.
    pub transforms: Vec<TransformStamped>,
}
ros_message!(TFMessage, "tf2_msgs", "TFMessage", [("transforms", "geometry_msgs/TransformStamped[]"),]);
