//! ROS 2 adapters: the only place `ros2_client` is used.

pub mod args;
pub mod common;
pub mod msgs;
