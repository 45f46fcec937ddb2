//! The platform: nonlinear three-frame gimbal dynamics, base motion, sensors.
//!
//! Nothing here reads a clock or touches I/O: time is always an argument.
//! Joint order everywhere in this module is (azimuth, roll, pitch), the
//! order of the chain base → A → R → E.

pub mod attitude;
pub mod frames;
pub mod kinematics;
pub mod plant;
pub mod sensors;
pub mod signal;
pub mod sim;
pub mod trig;

pub use kinematics::{r_ar, r_ba, r_re};
pub use plant::{JointSinCos, Plant, PlantError, PlantParams, PlantState};
pub use sensors::{SensorParams, Sensors};
pub use signal::{BaseMotion, Signal, SignalError};
pub use sim::{Sample, Simulator, SimulatorError};
