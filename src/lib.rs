//! # gimbal_fsmc
//!
//! MIMO fuzzy sliding-mode stabilization of a three-axis gimbal (Zhou,
//! Zhang, Mao 2019), with the paper's PI baseline, as two ROS 2 nodes
//! (`gimbal_controller`, `gimbal_sim`) on ros2-client/RustDDS, and an
//! experiment runner (`gimbal_experiment`) that reproduces the paper's
//! tables in process or over ROS 2.
//!
//! ## Layout
//!
//! - [`model`]: the plant (three-axis gimbal dynamics, RK4), its
//!   kinematics and attitude helpers, the sensors, the base motion.
//! - [`control`]: the fuzzy inference, the FSMC and PI controllers behind
//!   one [`control::Controller`] trait; each step takes dt in seconds and
//!   returns what it did ([`control::StepReport`]).
//! - [`runtime`]: what each node does with its inputs, without ROS:
//!   validation, staleness, stamps, the step
//!   ([`runtime::ControllerRuntime`], [`runtime::SimRuntime`]).
//! - [`experiment`]: the paper's protocol, metrics (IAE, ISE), tables and plots.
//! - [`gimbal_device`]: the MAVLink gimbal protocol v2 device logic (frames,
//!   flags, status) behind `gimbal_mavlink`.
//! - [`params`]: typed parameter tables and the ROS 2 parameter YAML reader.
//! - [`ros`]: the only place that uses `ros2_client`: messages, node
//!   wiring, parameters over ROS.
//! - [`rt`]: real-time helpers of the control thread (absolute-deadline
//!   timer, `SCHED_FIFO`, `mlockall`).
//!
//! Units are SI and in the names (`_rad`, `_rad_s`, `_nm`, `_s`, `_hz`);
//! frames follow REP-103. Arrays of three in joint terms are in the order
//! azimuth, roll, pitch.
//!
//! ## A closed loop, as the two nodes run it in lockstep
//!
//! The simulator's samples go to the controller runtime; its effort drives
//! the plant for one period. The payload stays far stiller than with the
//! motors off:
//!
//! ```
//! use gimbal_fsmc::runtime::{ControllerNodeParams, ControllerRuntime, SimNodeParams, SimRuntime, Trigger};
//!
//! /// Peak |payload rate| over 0.2–0.5 s, rad/s, with or without the controller.
//! fn peak_rad_s(closed_loop: bool) -> Result<f64, Box<dyn std::error::Error>> {
//!     let mut sim = SimRuntime::new(SimNodeParams::default())?;
//!     let p = ControllerNodeParams { trigger: Trigger::Sample, ..ControllerNodeParams::default() };
//!     let mut ctl = ControllerRuntime::new(p)?;
//!     let mut peak = 0.0_f64;
//!     for _ in 0..500 {
//!         let s = *sim.sample();
//!         let m = &s.measurement;
//!         ctl.on_joint_arrays(s.stamp_ns, m.joint_position_rad, m.joint_velocity_rad_s, s.stamp_ns)?;
//!         ctl.on_imu(s.stamp_ns, m.gyro_rad_s, s.stamp_ns)?;
//!         let out = ctl.step_sample().ok_or("one step per new sample")?;
//!         if s.truth.t_s >= 0.2 {
//!             peak = s.truth.payload_rate_rad_s.iter().fold(peak, |m, w| m.max(w.abs()));
//!         }
//!         sim.advance(if closed_loop { out.effort_nm } else { [0.0; 3] })?;
//!     }
//!     Ok(peak)
//! }
//!
//! let (open, closed) = (peak_rad_s(false)?, peak_rad_s(true)?);
//! assert!(closed < 0.2 * open, "closed loop {closed} rad/s vs motors off {open} rad/s");
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! The same runtimes run inside the nodes ([`ros::controller_node`],
//! [`ros::sim_node`]), which only translate messages; that is why the
//! in-process experiment and lockstep over ROS 2 give the same numbers.

pub mod bench;
pub mod control;
pub mod experiment;
pub mod gimbal_device;
pub mod model;
pub mod params;
pub mod ros;
pub mod rt;
pub mod runtime;
