//! The paper's section 4 protocol: three tracking experiments under base
//! disturbance, IAE/ISE metrics (Eqs. 48, 49), tables, JSON, plots.

pub mod config;
pub mod csv;
pub mod envelope;
pub mod isolation;
pub mod metrics;
pub mod plots;
pub mod point_at;
pub mod protocol;
pub mod report;
pub mod time_series;
pub mod vibration;

pub use metrics::{Accumulator, ExperimentResult, Metrics, RunResult};
pub use protocol::{Protocol, ProtocolError, run_inprocess};
pub use time_series::TimeSeries;
