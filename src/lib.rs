//! gimbal_fsmc: MIMO fuzzy sliding-mode stabilization of a three-axis gimbal.
#![doc = "(crate docs to come)"]

pub mod control;
pub mod experiment;
pub mod model;
pub mod params;
pub mod ros;
pub mod rt;
pub mod runtime;
