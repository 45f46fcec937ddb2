//! `std_msgs`: the header and the multi-array messages.

use super::*;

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
