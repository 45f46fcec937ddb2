//! Tests of the controller runtime, by topic; the shared helpers are here.

use super::*;
use gimbal_core::control::axes;
use gimbal_core::control::estimator::AttitudeSource;
use gimbal_core::edges::{CalibrationState, EnableRefused};
use gimbal_core::geometry::attitude;

mod edges;
mod estimate;
mod feedforward;
mod inputs;
mod kinematics;
mod retune;
mod setpoints;
mod step;
mod vehicle;

const MS: i64 = 1_000_000;

/// The paper's pairing, so that these IMU-only tests need no joint
/// states (the Jacobian mapping has tests of its own in `kinematics`).
fn paper() -> ControllerParams {
    ControllerParams { kinematics: Kinematics::Paper, ..ControllerParams::default() }
}

fn runtime(trigger: Trigger, sync: bool) -> ControllerRuntime {
    ControllerRuntime::new(ControllerParams { trigger, setpoint_sync: sync, ..paper() }).unwrap()
}

fn names() -> Vec<String> {
    ["azimuth_joint", "roll_joint", "pitch_joint"].map(String::from).to_vec()
}
