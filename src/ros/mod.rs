//! ROS 2 adapters: the only place `ros2_client` is used.

pub mod args;
pub mod common;
pub mod controller_node;
pub mod experiment_client;
pub mod msgs;
pub mod sim_node;
