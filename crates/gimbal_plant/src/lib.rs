//! # gimbal_plant
//!
//! The platform the controller stabilizes, as the simulator integrates it:
//! the full nonlinear three-frame gimbal dynamics (RK4), the base motion,
//! the sensors, the [`Simulator`] that steps them, and [`sim_runtime`],
//! what the `gimbal_sim` node does with its inputs without ROS.
//!
//! Nothing here reads a clock or touches I/O: time is always an argument.
//! Joint order everywhere is (azimuth, roll, pitch), the order of the chain
//! base → A → R → E.

pub mod plant;
pub mod sensors;
pub mod signal;
pub mod sim_runtime;
pub mod simulator;

/// The simulator node's runtime under its short name.
pub use sim_runtime as runtime;

pub use plant::{JointSinCos, Plant, PlantError, PlantParams, PlantState};
pub use sensors::{SensorParams, Sensors};
pub use signal::{BaseMotion, Signal, SignalError};
pub use sim_runtime::{Scenario, SimNodeParams, SimRuntime};
pub use simulator::{Sample, Simulator, SimulatorError};
