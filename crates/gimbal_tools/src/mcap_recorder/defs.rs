//! The `.msg` definitions of every type our nodes publish, verbatim
//! (comments included: rosbag2 stores the files as they are): the standard
//! ones copied from ROS 2 Kilted's `share/<pkg>/msg/*.msg` (identical in
//! Jazzy for these types), ours from `msg/ControllerState.msg`.

/// `gimbal_fsmc/msg/ControllerState.msg` (ours).
pub const GIMBAL_FSMC_CONTROLLER_STATE: &str = include_str!("../../../../msg/ControllerState.msg");

/// `builtin_interfaces/msg/Time.msg`.
pub const BUILTIN_INTERFACES_TIME: &str = r#"# This message communicates ROS Time defined here:
# https://design.ros2.org/articles/clock_and_time.html

# The seconds component, valid over all int32 values.
int32 sec

# The nanoseconds component, valid in the range [0, 1e9).
uint32 nanosec
"#;

/// `std_msgs/msg/Header.msg`.
pub const STD_MSGS_HEADER: &str = r#"# Standard metadata for higher-level stamped data types.
# This is generally used to communicate timestamped data
# in a particular coordinate frame.

# Two-integer timestamp that is expressed as seconds and nanoseconds.
builtin_interfaces/Time stamp

# Transform frame with which this data is associated.
string frame_id
"#;

/// `std_msgs/msg/MultiArrayDimension.msg`.
pub const STD_MSGS_MULTI_ARRAY_DIMENSION: &str = r#"# This was originally provided as an example message.
# It is deprecated as of Foxy
# It is recommended to create your own semantically meaningful message.
# However if you would like to continue using this please use the equivalent in example_msgs.

string label   # label of given dimension
uint32 size    # size of given dimension (in type units)
uint32 stride  # stride of given dimension
"#;

/// `std_msgs/msg/MultiArrayLayout.msg`.
pub const STD_MSGS_MULTI_ARRAY_LAYOUT: &str = r#"# This was originally provided as an example message.
# It is deprecated as of Foxy
# It is recommended to create your own semantically meaningful message.
# However if you would like to continue using this please use the equivalent in example_msgs.

# The multiarray declares a generic multi-dimensional array of a
# particular data type.  Dimensions are ordered from outer most
# to inner most.
#
# Accessors should ALWAYS be written in terms of dimension stride
# and specified outer-most dimension first.
#
# multiarray(i,j,k) = data[data_offset + dim_stride[1]*i + dim_stride[2]*j + k]
#
# A standard, 3-channel 640x480 image with interleaved color channels
# would be specified as:
#
# dim[0].label  = "height"
# dim[0].size   = 480
# dim[0].stride = 3*640*480 = 921600  (note dim[0] stride is just size of image)
# dim[1].label  = "width"
# dim[1].size   = 640
# dim[1].stride = 3*640 = 1920
# dim[2].label  = "channel"
# dim[2].size   = 3
# dim[2].stride = 3
#
# multiarray(i,j,k) refers to the ith row, jth column, and kth channel.

MultiArrayDimension[] dim # Array of dimension properties
uint32 data_offset        # padding bytes at front of data
"#;

/// `std_msgs/msg/Float64MultiArray.msg`.
pub const STD_MSGS_FLOAT64_MULTI_ARRAY: &str = r#"# This was originally provided as an example message.
# It is deprecated as of Foxy
# It is recommended to create your own semantically meaningful message.
# However if you would like to continue using this please use the equivalent in example_msgs.

# Please look at the MultiArrayLayout message definition for
# documentation on all multiarrays.

MultiArrayLayout  layout        # specification of data layout
float64[]         data          # array of data
"#;

/// `geometry_msgs/msg/Vector3.msg`.
pub const GEOMETRY_MSGS_VECTOR3: &str = r#"# This represents a vector in free space.

# This is semantically different than a point.
# A vector is always anchored at the origin.
# When a transform is applied to a vector, only the rotational component is applied.

float64 x
float64 y
float64 z
"#;

/// `geometry_msgs/msg/Quaternion.msg`.
pub const GEOMETRY_MSGS_QUATERNION: &str = r#"# This represents an orientation in free space in quaternion form.

float64 x 0
float64 y 0
float64 z 0
float64 w 1
"#;

/// `geometry_msgs/msg/Vector3Stamped.msg`.
pub const GEOMETRY_MSGS_VECTOR3_STAMPED: &str = r#"# This represents a Vector3 with reference coordinate frame and timestamp

# Note that this follows vector semantics with it always anchored at the origin,
# so the rotational elements of a transform are the only parts applied when transforming.

std_msgs/Header header
Vector3 vector
"#;

/// `sensor_msgs/msg/Imu.msg`.
pub const SENSOR_MSGS_IMU: &str = r#"# This is a message to hold data from an IMU (Inertial Measurement Unit)
#
# Accelerations should be in m/s^2 (not in g's), and rotational velocity should be in rad/sec
#
# If the covariance of the measurement is known, it should be filled in (if all you know is the
# variance of each measurement, e.g. from the datasheet, just put those along the diagonal)
# A covariance matrix of all zeros will be interpreted as "covariance unknown", and to use the
# data a covariance will have to be assumed or gotten from some other source
#
# If you have no estimate for one of the data elements (e.g. your IMU doesn't produce an
# orientation estimate), please set element 0 of the associated covariance matrix to -1
# If you are interpreting this message, please check for a value of -1 in the first element of each
# covariance matrix, and disregard the associated estimate.

std_msgs/Header header

geometry_msgs/Quaternion orientation
float64[9] orientation_covariance # Row major about x, y, z axes

geometry_msgs/Vector3 angular_velocity
float64[9] angular_velocity_covariance # Row major about x, y, z axes

geometry_msgs/Vector3 linear_acceleration
float64[9] linear_acceleration_covariance # Row major x, y z
"#;

/// `sensor_msgs/msg/JointState.msg`.
pub const SENSOR_MSGS_JOINT_STATE: &str = r#"# This is a message that holds data to describe the state of a set of torque controlled joints.
#
# The state of each joint (revolute or prismatic) is defined by:
#  * the position of the joint (rad or m),
#  * the velocity of the joint (rad/s or m/s) and
#  * the effort that is applied in the joint (Nm or N).
#
# Each joint is uniquely identified by its name
# The header specifies the time at which the joint states were recorded. All the joint states
# in one message have to be recorded at the same time.
#
# This message consists of a multiple arrays, one for each part of the joint state.
# The goal is to make each of the fields optional. When e.g. your joints have no
# effort associated with them, you can leave the effort array empty.
#
# All arrays in this message should have the same size, or be empty.
# This is the only way to uniquely associate the joint name with the correct
# states.

std_msgs/Header header

string[] name
float64[] position
float64[] velocity
float64[] effort
"#;

/// `diagnostic_msgs/msg/KeyValue.msg`.
pub const DIAGNOSTIC_MSGS_KEY_VALUE: &str = r#"# What to label this value when viewing.
string key
# A value to track over time.
string value
"#;

/// `diagnostic_msgs/msg/DiagnosticStatus.msg`.
pub const DIAGNOSTIC_MSGS_DIAGNOSTIC_STATUS: &str = r#"# This message holds the status of an individual component of the robot.

# Possible levels of operations.
byte OK=0
byte WARN=1
byte ERROR=2
byte STALE=3

# Level of operation enumerated above.
byte level
# A description of the test/component reporting.
string name
# A description of the status.
string message
# A hardware unique string.
string hardware_id
# An array of values associated with the status.
KeyValue[] values

"#;

/// `diagnostic_msgs/msg/DiagnosticArray.msg`.
pub const DIAGNOSTIC_MSGS_DIAGNOSTIC_ARRAY: &str = r#"# This message is used to send diagnostic information about the state of the robot.
std_msgs/Header header # for timestamp
DiagnosticStatus[] status # an array of components being reported on
"#;

/// `rosgraph_msgs/msg/Clock.msg`.
pub const ROSGRAPH_MSGS_CLOCK: &str = r#"# This message communicates the current time.
#
# For more information, see https://design.ros2.org/articles/clock_and_time.html.
builtin_interfaces/Time clock
"#;

/// `(type as "pkg/Name", .msg text)` of every embedded definition.
pub const DEFINITIONS: &[(&str, &str)] = &[
    ("builtin_interfaces/Time", BUILTIN_INTERFACES_TIME),
    ("std_msgs/Header", STD_MSGS_HEADER),
    ("std_msgs/MultiArrayDimension", STD_MSGS_MULTI_ARRAY_DIMENSION),
    ("std_msgs/MultiArrayLayout", STD_MSGS_MULTI_ARRAY_LAYOUT),
    ("std_msgs/Float64MultiArray", STD_MSGS_FLOAT64_MULTI_ARRAY),
    ("geometry_msgs/Vector3", GEOMETRY_MSGS_VECTOR3),
    ("geometry_msgs/Quaternion", GEOMETRY_MSGS_QUATERNION),
    ("geometry_msgs/Vector3Stamped", GEOMETRY_MSGS_VECTOR3_STAMPED),
    ("sensor_msgs/Imu", SENSOR_MSGS_IMU),
    ("sensor_msgs/JointState", SENSOR_MSGS_JOINT_STATE),
    ("diagnostic_msgs/KeyValue", DIAGNOSTIC_MSGS_KEY_VALUE),
    ("diagnostic_msgs/DiagnosticStatus", DIAGNOSTIC_MSGS_DIAGNOSTIC_STATUS),
    ("diagnostic_msgs/DiagnosticArray", DIAGNOSTIC_MSGS_DIAGNOSTIC_ARRAY),
    ("rosgraph_msgs/Clock", ROSGRAPH_MSGS_CLOCK),
    ("gimbal_fsmc/ControllerState", GIMBAL_FSMC_CONTROLLER_STATE),
];
