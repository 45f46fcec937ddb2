//! ROS 2 adapters: the only place `ros2_client` is used.

pub mod args;
pub mod common;
pub mod controller_node;
pub mod convert;
pub mod experiment_client;
pub mod mavlink_bridge;
pub mod msgs;
pub mod param_server;
pub mod record;
pub mod service;
pub mod sim_node;
