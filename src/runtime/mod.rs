//! Node logic without the middleware: what `gimbal_controller` and
//! `gimbal_sim` do with their inputs, as plain structs driven by explicit
//! time stamps. The ROS 2 adapters in [`crate::ros`] only translate
//! messages to these calls and back; the in-process experiment drives the
//! very same structs, which is why lockstep over ROS 2 gives the in-process
//! numbers by construction.
//!
//! Times are ROS times in integer nanoseconds.

pub mod controller;
pub mod lifecycle;
pub mod sim;

pub use controller::{ControllerNodeParams, ControllerRuntime, InputError, Status, StepOutput, Trigger};
pub use sim::{Scenario, SimNodeParams, SimRuntime};

/// Nanoseconds per second.
pub const NS_PER_S: f64 = 1e9;

/// Seconds → integer nanoseconds (rounded).
#[must_use]
pub fn s_to_ns(s: f64) -> i64 {
    (s * NS_PER_S).round() as i64
}

/// Integer nanoseconds → seconds.
#[must_use]
pub fn ns_to_s(ns: i64) -> f64 {
    ns as f64 / NS_PER_S
}
