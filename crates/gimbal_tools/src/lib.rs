//! # gimbal_tools
//!
//! The tools around the nodes: the paper's experiment ([`experiment`]:
//! protocol, metrics, tables, plots, CSV), automatic tuning ([`tune`]), the
//! performance bench ([`bench`](mod@bench)), the MCAP recorder ([`mcap_recorder`]),
//! and the clients that run them over ROS 2 against the nodes
//! ([`experiment_client`], [`tune_client`], [`bringup_client`]). The
//! binaries `gimbal_experiment`, `gimbal_tune`, `gimbal_bench` and
//! `gimbal_bringup` are thin mains over [`cli`].

pub mod bench;
pub mod bringup_client;
pub mod bringup_sim;
pub mod cli;
pub mod experiment;
pub mod experiment_client;
pub mod mcap_recorder;
pub mod policy;
pub mod tune;
pub mod tune_client;
