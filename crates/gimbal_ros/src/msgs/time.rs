//! `builtin_interfaces/Time` and `rosgraph_msgs/Clock`: time on the wire.

use super::*;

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
