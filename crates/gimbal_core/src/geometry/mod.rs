//! Geometry of the gimbal: the frames and their rotations, the kinematics
//! and Jacobian of the chain base → azimuth → roll → pitch, attitude
//! quaternion helpers, and a sine/cosine pair helper.
//!
//! Joint order is (azimuth, roll, pitch).

#[allow(unused_imports)]
use crate::prelude::*;

pub mod attitude;
pub mod frames;
pub mod kinematics;
pub mod look_at;
pub mod trig;

pub use kinematics::{r_ar, r_ba, r_re};
