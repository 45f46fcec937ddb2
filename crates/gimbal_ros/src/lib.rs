//! # gimbal_ros
//!
//! The ROS 2 adapter of `gimbal_fsmc`: the only crate that uses
//! `ros2_client` and RustDDS. It translates messages to the runtimes'
//! calls and back, and holds what only a node needs: the command line
//! (`--ros-args`), QoS, `/tf` frames, the real-time settings of the control
//! thread, the lifecycle switch and the debug-topic rate
//! ([`controller_node::ControllerNodeParams`]).
//!
//! - [`msgs`]: the standard message types we use, as ros2-client types.
//! - [`args`]: `--ros-args` parsing, remapping, parameter files.
//! - [`common`]: node start-up, QoS, discovery confinement.
//! - [`param_server`], [`service`]: parameter services and services that
//!   answer rclpy, rclcpp and the `ros2` CLI.
//! - [`controller_node`], [`sim_node`], [`mavlink_bridge`]: the nodes.

pub mod args;
pub mod common;
pub mod console;
pub mod controller_node;
pub mod convert;
pub mod mavlink_bridge;
pub mod msgs;
pub mod param_server;
pub mod qos;
pub mod security;
pub mod service;
pub mod sim_node;
