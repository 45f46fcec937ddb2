//! Faults `gimbal_sim` injects (`faults.*`, settable live).

use gimbal_core::params::{NamedIndex, Rule};

/// Injected faults. Times are simulation time since the run started; a
/// negative start means never.
#[derive(Debug, Clone, PartialEq)]
pub struct Faults {
    /// Start of a sensor dropout (no `imu` or `joint_states` published), s.
    pub dropout_start_s: f64,
    /// Length of the sensor dropout, s.
    pub dropout_duration_s: f64,
    /// Start of a burst of extra gyro white noise, s.
    pub noise_burst_start_s: f64,
    /// Length of the noise burst, s.
    pub noise_burst_duration_s: f64,
    /// RMS of the extra noise, rad/s.
    pub noise_burst_rad_s: f64,
    /// Gyro axis (0 x, 1 y, 2 z) that freezes at its value from `stuck_gyro_start_s` on.
    pub stuck_gyro_axis: Option<usize>,
    /// Time the gyro axis freezes, s.
    pub stuck_gyro_start_s: f64,
    /// Joint (0 azimuth, 1 roll, 2 pitch) whose motor produces no torque from `dead_motor_start_s` on.
    pub dead_motor: Option<usize>,
    /// Time the motor dies, s.
    pub dead_motor_start_s: f64,
}

fn gyro_axis(index: &mut Option<usize>) -> NamedIndex<'_> {
    NamedIndex { index, names: &["x", "y", "z"] }
}

fn joint(index: &mut Option<usize>) -> NamedIndex<'_> {
    NamedIndex { index, names: &["azimuth", "roll", "pitch"] }
}

gimbal_core::param_table! {
    Faults {
        dropout_start_s = -1.0 => (
            "faults.dropout_start_s", "s", Rule::Finite, "fault: no imu or joint_states from this time (< 0: never)"
        ),
        dropout_duration_s = 0.0 => ("faults.dropout_duration_s", "s", Rule::NonNegative, "fault: sensor dropout length"),
        noise_burst_start_s = -1.0 => (
            "faults.noise_burst_start_s", "s", Rule::Finite, "fault: extra gyro noise from this time (< 0: never)"
        ),
        noise_burst_duration_s = 0.0 => (
            "faults.noise_burst_duration_s", "s", Rule::NonNegative, "fault: noise burst length"
        ),
        noise_burst_rad_s = 0.0 => ("faults.noise_burst_rad_s", "rad/s", Rule::NonNegative, "fault: noise burst RMS"),
        stuck_gyro_axis = None => (
            "faults.stuck_gyro_axis", "", Rule::None, "fault: gyro axis that freezes: none | x | y | z",
            slot = gyro_axis
        ),
        stuck_gyro_start_s = -1.0 => (
            "faults.stuck_gyro_start_s", "s", Rule::Finite, "fault: the gyro axis freezes from this time (< 0: never)"
        ),
        dead_motor = None => (
            "faults.dead_motor", "", Rule::None, "fault: motor without torque: none | azimuth | roll | pitch",
            slot = joint
        ),
        dead_motor_start_s = -1.0 => (
            "faults.dead_motor_start_s", "s", Rule::Finite, "fault: the motor dies at this time (< 0: never)"
        ),
    }
}

pub(super) fn in_window(t: f64, start: f64, duration: f64) -> bool {
    start >= 0.0 && t >= start && t < start + duration
}

pub(super) fn active_from(t: f64, start: f64) -> bool {
    start >= 0.0 && t >= start
}
