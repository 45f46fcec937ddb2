//! The bring-up check: small torque pulses on each joint, one at a time,
//! and what the encoders, the gyro and the accelerometer make of them,
//! turned into the controller's edge parameters (`imu.mounting_rpy_deg`,
//! `joints.direction`, `joints.zero_offset_rad`).
//!
//! No I/O: [`Sequencer`] is fed the samples (IMU in its own axes, joint
//! states in the drivers' sense) and answers the efforts to send; the
//! runners (in process against the simulator, `gimbal_tools::bringup_sim::run_sim`, and over ROS 2 in
//! `gimbal_tools::bringup_client`) only move data.
//!
//! What can be told apart (see `docs/bringup.md`): a pulse on joint j
//! turns the payload about d_j·a_j (its axis a_j in payload axes, d_j its
//! driver's sense); the IMU sees Rᵀ d_j a_j. Gravity fixes the IMU's up.
//! Flipping the sense of two joints at once is the same as turning the base
//! by 180° about the third joint's axis (Rot(a, q) = Rot(−a, −q)): for
//! azimuth + pitch and azimuth + roll that turns the world upside down,
//! which gravity rules out; for roll + pitch it is a gimbal mounted facing
//! backwards, which no sensor on the gimbal can see. That one ambiguity is
//! resolved by `forward`, the IMU axis that points roughly where the camera
//! looks; without it the check reports both and refuses to choose.

mod analysis;
mod params;
mod report;
mod sequencer;

pub use analysis::analyze;
pub use params::{BringUpError, BringUpParams, SignedAxis};
pub use report::{Candidate, Report};
pub use sequencer::{Input, Response, Sequencer};
