//! The scenario `gimbal_sim` plays (`scenario.*`): the base motion and,
//! for experiments, the command profile.

use gimbal_core::Axis;
use gimbal_core::params::Rule;

use crate::{BaseMotion, Signal};

/// The base motion and command profile.
#[derive(Debug, Clone, PartialEq)]
pub struct Scenario {
    /// Base rate sinusoid amplitude per base axis (x, y, z): a + b·sin(2π f t + φ), rad/s.
    pub base_amplitude_rad_s: [f64; 3],
    /// Base sinusoid frequencies, Hz.
    pub base_frequency_hz: [f64; 3],
    /// Base sinusoid phases (π/2 = cosine), rad.
    pub base_phase_rad: [f64; 3],
    /// Base rate offsets, rad/s.
    pub base_offset_rad_s: [f64; 3],
    /// Which frame tracks the experiment command, or none (publish no setpoint).
    pub command_axis: Option<Axis>,
    /// Command amplitude, rad/s.
    pub command_amplitude_rad_s: f64,
    /// Command frequency, Hz.
    pub command_frequency_hz: f64,
    /// Length of a run (0 = until stopped), s.
    pub duration_s: f64,
    /// Fault injection: time from which the base rate is stepped by `base_step_rad_s` (negative: never), s.
    pub base_step_time_s: f64,
    /// Size of the base-rate step (x, y, z), rad/s.
    pub base_step_rad_s: [f64; 3],
    /// Base-yaw manoeuvre (the UAV turning): rate added to the base z rate during the turn, rad/s.
    pub yaw_turn_rate_rad_s: f64,
    /// Start of the turn, s.
    pub yaw_turn_start_s: f64,
    /// Length of the turn (0 = off), s.
    pub yaw_turn_duration_s: f64,
    /// Frame vibration (a UAV's rotors, typically 80-200 Hz) frequency per base axis (x, y, z), Hz.
    pub vibration_hz: [f64; 3],
    /// Amplitude of the vibration per base axis (x, y, z), rad/s.
    pub vibration_rad_s: [f64; 3],
}

gimbal_core::param_table! {
    Scenario {
        // The paper's disturbance, 2π·cos(2πt) °/s on every axis.
        base_amplitude_rad_s = [std::f64::consts::TAU.to_radians(); 3] => (
            "scenario.base_amplitude_rad_s", "rad/s", Rule::Finite, "base rate sinusoid amplitude (x, y, z)"
        ),
        base_frequency_hz = [1.0; 3] => (
            "scenario.base_frequency_hz", "Hz", Rule::NonNegative, "base rate sinusoid frequency (x, y, z)"
        ),
        base_phase_rad = [std::f64::consts::FRAC_PI_2; 3] => (
            "scenario.base_phase_rad", "rad", Rule::Finite, "base rate sinusoid phase (x, y, z); pi/2: cosine"
        ),
        base_offset_rad_s = [0.0; 3] => (
            "scenario.base_offset_rad_s", "rad/s", Rule::Finite, "base rate offset (x, y, z)"
        ),
        command_axis = None => (
            "scenario.command_axis", "", Rule::None,
            "frame tracking the experiment command: none | azimuth | pitch | roll"
        ),
        command_amplitude_rad_s = 10.0_f64.to_radians() => (
            "scenario.command_amplitude_rad_s", "rad/s", Rule::Finite, "command amplitude"
        ),
        command_frequency_hz = 0.5 => ("scenario.command_frequency_hz", "Hz", Rule::NonNegative, "command frequency"),
        duration_s = 0.0 => ("scenario.duration_s", "s", Rule::NonNegative, "length of a run (0: until stopped)"),
        base_step_time_s = -1.0 => (
            "scenario.base_step_time_s", "s", Rule::Finite, "fault: base-rate step time (< 0: none)"
        ),
        base_step_rad_s = [0.0; 3] => ("scenario.base_step_rad_s", "rad/s", Rule::Finite, "fault: base-rate step (x, y, z)"),
        yaw_turn_rate_rad_s = 0.0 => (
            "scenario.yaw_turn_rate_rad_s", "rad/s", Rule::Finite,
            "base-yaw turn: rate added to the base z rate over [start, start + duration) (0: off)"
        ),
        yaw_turn_start_s = 0.0 => ("scenario.yaw_turn_start_s", "s", Rule::NonNegative, "base-yaw turn start"),
        yaw_turn_duration_s = 0.0 => (
            "scenario.yaw_turn_duration_s", "s", Rule::NonNegative, "base-yaw turn length (0: off)"
        ),
        vibration_hz = [0.0; 3] => (
            "scenario.vibration_hz", "Hz", Rule::NonNegative,
            "frame vibration (rotors) added to the base rate per base axis (x, y, z); 0: off"
        ),
        vibration_rad_s = [0.0; 3] => (
            "scenario.vibration_rad_s", "rad/s", Rule::Finite,
            "frame vibration amplitude per base axis (x, y, z); 0: off"
        ),
    }
}

impl Scenario {
    /// The base motion signals.
    #[must_use]
    pub fn base_motion(&self) -> BaseMotion {
        BaseMotion {
            axes: std::array::from_fn(|i| {
                let wave = Signal::Sinusoid {
                    amplitude: self.base_amplitude_rad_s[i],
                    frequency_hz: self.base_frequency_hz[i],
                    phase_rad: self.base_phase_rad[i],
                    offset: self.base_offset_rad_s[i],
                };
                let mut parts = vec![wave];
                if self.vibration_rad_s[i] != 0.0 && self.vibration_hz[i] != 0.0 {
                    parts.push(Signal::sine(self.vibration_rad_s[i], self.vibration_hz[i]));
                }
                if self.base_step_time_s >= 0.0 && self.base_step_rad_s[i] != 0.0 {
                    parts.push(Signal::Steps {
                        times_s: vec![self.base_step_time_s],
                        values: vec![self.base_step_rad_s[i]],
                    });
                }
                if i == 2 && self.yaw_turn_rate_rad_s != 0.0 && self.yaw_turn_duration_s > 0.0 {
                    let (t0, t1) = (self.yaw_turn_start_s, self.yaw_turn_start_s + self.yaw_turn_duration_s);
                    parts.push(Signal::Steps { times_s: vec![t0, t1], values: vec![self.yaw_turn_rate_rad_s, 0.0] });
                }
                if parts.len() == 1 { parts.remove(0) } else { Signal::Sum(parts) }
            }),
        }
    }

    /// The command profile (payload x, y, z), if any.
    #[must_use]
    pub fn command(&self) -> Option<[Signal; 3]> {
        self.command_axis.map(|axis| {
            let mut c = [Signal::ZERO, Signal::ZERO, Signal::ZERO];
            c[axis.payload_index()] = Signal::sine(self.command_amplitude_rad_s, self.command_frequency_hz);
            c
        })
    }
}
