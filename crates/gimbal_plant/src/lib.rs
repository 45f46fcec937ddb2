//! # gimbal_plant
//!
//! The platform the controller stabilizes, as the simulator integrates it:
//! the full nonlinear three-frame gimbal dynamics (RK4), the base motion,
//! the sensors, the [`Simulator`] that steps them, and [`runtime`], what
//! the `gimbal_sim` node does with its inputs without ROS.
//!
//! Nothing here reads a clock or touches I/O: time is always an argument.
//! Joint order everywhere is (azimuth, roll, pitch), the order of the chain
//! base → A → R → E.

pub mod plant;
pub mod runtime;
pub mod sensors;
pub mod signal;
pub mod simulator;

pub use plant::{JointSinCos, Plant, PlantError, PlantParams, PlantState};
pub use runtime::{Scenario, SimNodeParams, SimRuntime};
pub use sensors::{SensorParams, Sensors};
pub use signal::{BaseMotion, Signal, SignalError};
pub use simulator::{Sample, Simulator, SimulatorError};
