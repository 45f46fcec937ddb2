//! # gimbal_fsmc
//!
//! MIMO fuzzy sliding-mode stabilization of a three-axis gimbal (Zhou,
//! Zhang, Mao 2019), with the paper's PI baseline, as ROS 2 nodes
//! (`gimbal_controller`, `gimbal_sim`, `gimbal_mavlink`) on
//! ros2-client/RustDDS, and the tools around them (`gimbal_experiment`
//! reproduces the paper's tables in process or over ROS 2; `gimbal_tune`,
//! `gimbal_bringup`, `gimbal_bench`).
//!
//! This root package is the ROS 2 node package: its `src/bin` holds the
//! binaries' thin mains. The code lives in the workspace's crates, each one
//! layer, every dependency pointing down (docs/architecture.md):
//!
//! - [`gimbal_core`]: parameter tables, geometry, the controllers,
//!   filters and the attitude estimator; no I/O, `no_std` capable.
//! - [`gimbal_plant`]: the plant dynamics, sensors, base motion,
//!   the simulator and the simulator node's runtime.
//! - [`gimbal_runtime`]: the controller runtime without ROS,
//!   the hardware edges, lifecycle, bring-up, MAVLink device logic,
//!   real-time helpers.
//! - [`gimbal_ros`]: the only user of `ros2_client`: messages,
//!   `--ros-args`, QoS, parameter services, the nodes.
//! - [`gimbal_tools`]: experiment, tuning, bench, plots, MCAP
//!   recorder, clients over ROS 2.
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
//! use gimbal_fsmc::gimbal_plant::{SimNodeParams, SimRuntime};
//! use gimbal_fsmc::gimbal_runtime::{ControllerParams, ControllerRuntime, Trigger};
//!
//! /// Peak |payload rate| over 0.2–0.5 s, rad/s, with or without the controller.
//! fn peak_rad_s(closed_loop: bool) -> Result<f64, Box<dyn std::error::Error>> {
//!     let mut sim = SimRuntime::new(SimNodeParams::default())?;
//!     let p = ControllerParams { trigger: Trigger::Sample, ..ControllerParams::default() };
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
//! The same runtimes run inside the nodes (`gimbal_ros::controller_node`,
//! `gimbal_ros::sim_node`), which only translate messages; that is why the
//! in-process experiment and lockstep over ROS 2 give the same numbers.

pub use gimbal_core;
pub use gimbal_plant;
pub use gimbal_ros;
pub use gimbal_runtime;
pub use gimbal_tools;
