//! ROS times as integer nanoseconds, and seconds.

#[allow(unused_imports)]
use crate::prelude::*;

/// Nanoseconds per second.
pub const NS_PER_S: f64 = 1e9;

/// Seconds → integer nanoseconds (rounded).
#[must_use]
pub fn s_to_ns(s: f64) -> i64 {
    libm::round(s * NS_PER_S) as i64
}

/// Integer nanoseconds → seconds.
#[must_use]
pub fn ns_to_s(ns: i64) -> f64 {
    ns as f64 / NS_PER_S
}
