//! # gimbal_core
//!
//! The pure core of `gimbal_fsmc`: what the controller computes, with no
//! I/O, no clock and no middleware, so the same verified code runs in the
//! ROS 2 node, in the in-process experiment and on a gimbal board's
//! microcontroller.
//!
//! - [`params`]: typed parameter tables (one entry per parameter: name,
//!   default, unit, rule, description), values, validation; the ROS 2
//!   parameter YAML reader (`params::yaml`, needs `std`).
//! - [`geometry`]: frames, the gimbal's kinematics and Jacobian, attitude
//!   quaternion helpers.
//! - [`control`]: the fuzzy inference, the MIMO fuzzy sliding-mode
//!   controller (paper Eqs. 19-30) and the PI baseline behind one
//!   [`control::Controller`] trait, the gyro filters, the attitude
//!   estimator and the payload-to-joint torque mapping.
//! - [`edges`]: the edges to the hardware (IMU mounting, joint directions
//!   and zero offsets, the start-up gyro calibration).
//! - [`Axis`] and the [`time`] helpers.
//!
//! ## Without the standard library
//!
//! With `default-features = false` the crate is `#![no_std]` and needs only
//! `alloc`; the maths goes through `libm`. Everything but the YAML reader
//! (`params::yaml`, `params::load_ros_params_file`) is available then.
//!
//! ## A closed loop on one axis
//!
//! ```
//! use gimbal_core::control::{Controller, ControlInput, Fsmc, FsmcParams};
//!
//! // A pitch frame of 0.02 kg·m² with viscous friction, at rest on a base
//! // that turns at 0.1 rad/s: the controller holds the payload still.
//! let mut fsmc = Fsmc::new(FsmcParams::default(), [1.0; 3]);
//! let (j, b, dt) = (0.02, 0.02, 1e-3);
//! let mut w = [0.0_f64; 3];
//! for _ in 0..2000 {
//!     let input = ControlInput { rate_rad_s: w, ..ControlInput::default() };
//!     let torque = fsmc.step(&input, dt)?.effort_nm;
//!     for i in 0..3 {
//!         // The base drags each frame through friction at 0.1 rad/s.
//!         w[i] += dt * (torque[i] - b * (w[i] - 0.1)) / j;
//!     }
//! }
//! assert!(w.iter().all(|x| x.abs() < 0.01), "payload rate {w:?} rad/s");
//! # Ok::<(), gimbal_core::control::ControlError>(())
//! ```

#![cfg_attr(not(feature = "std"), no_std)]

#[doc(hidden)]
pub extern crate alloc;

mod axis;
pub mod control;
pub mod edges;
pub mod geometry;
pub mod params;
mod prelude;
pub mod time;

pub use axis::Axis;
