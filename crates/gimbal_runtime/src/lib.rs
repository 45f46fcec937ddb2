//! # gimbal_runtime
//!
//! What `gimbal_controller` does with its inputs, without the middleware:
//! plain structs driven by explicit time stamps. The ROS 2 adapter
//! (`gimbal_ros`) only translates messages to these calls and back; the
//! in-process experiment drives the very same structs, which is why
//! lockstep over ROS 2 gives the in-process numbers by construction.
//!
//! - [`controller`]: the controller runtime (parameters, input validation,
//!   staleness, setpoints, the attitude estimate, yaw handling, soft limits,
//!   the step).
//! - [`lifecycle`]: the managed-node state machine.
//! - [`bringup`]: the bring-up sequencer that turns torque pulses into edge
//!   parameters.
//! - [`mavlink_device`]: the MAVLink gimbal protocol v2 device logic.
//! - [`realtime`]: the control thread's deadline timer, `SCHED_FIFO`,
//!   `mlockall`.
//!
//! Times are ROS times in integer nanoseconds.

pub mod alloc_count;
pub mod bringup;
pub mod controller;

pub mod lifecycle;
pub mod mavlink_device;
pub mod realtime;

pub use controller::{ControllerParams, ControllerRuntime, InputError, Status, StepOutput, Trigger};
