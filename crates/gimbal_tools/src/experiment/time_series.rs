//! Time series recorded during one experiment run.

/// One run's time series, sampled at the control rate.
///
/// Every vector has one entry per control sample. Rates are payload rates
/// about the payload's x (roll), y (pitch), z (yaw) axes, in °/s (the paper's
/// plotting unit); efforts are in joint order (azimuth, roll, pitch), N·m.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct TimeSeries {
    /// Sample times, s.
    pub t_s: Vec<f64>,
    /// Commanded payload rate ω_d (x, y, z), °/s.
    pub command_dps: Vec<[f64; 3]>,
    /// True payload inertial rate ω_E (x, y, z), °/s.
    pub rate_dps: Vec<[f64; 3]>,
    /// Applied drive torque (azimuth, roll, pitch), N·m.
    pub effort_nm: Vec<[f64; 3]>,
}
