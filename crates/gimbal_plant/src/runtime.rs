//! What `gimbal_sim` does, without ROS: the plant on its moving base, the
//! sensors, the scenario (base motion and, for experiments, the command
//! profile), advanced one period at a time.

use nalgebra::UnitQuaternion;

use crate::{
    BaseMotion, Plant, PlantParams, SensorParams, Sensors, Signal, Simulator, sensors::Measurement, simulator::Sample,
};
use gimbal_core::Axis;
use gimbal_core::params::{self, Field, NamedIndex, ParamError, Parameters, Rule, Table};

use gimbal_core::time::s_to_ns;

gimbal_core::spelled_enum! {
/// How the simulator keeps time.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SimMode("mode") {
    /// Owns `/clock`; advances one period only when the effort computed
    /// from the current sample has arrived.
    Lockstep => "lockstep",
    /// Wall-clock physics; applies the latest effort received.
    Realtime => "realtime",
}
}

/// The base motion and command profile.
#[derive(Debug, Clone, PartialEq)]
pub struct Scenario {
    /// Per base axis (x, y, z): a + b·sin(2π f t + φ) with amplitude
    /// `base_amplitude_rad_s`, frequency `base_frequency_hz`, phase
    /// `base_phase_rad`, offset `base_offset_rad_s`. Default the paper's
    /// 2π·cos(2πt) °/s on every axis.
    pub base_amplitude_rad_s: [f64; 3],
    /// Base sinusoid frequencies, Hz, ≥ 0.
    pub base_frequency_hz: [f64; 3],
    /// Base sinusoid phases, rad (π/2 = cosine).
    pub base_phase_rad: [f64; 3],
    /// Base rate offsets, rad/s.
    pub base_offset_rad_s: [f64; 3],
    /// Which frame tracks the experiment command, or none (publish no setpoint).
    pub command_axis: Option<Axis>,
    /// Command amplitude, rad/s. Default 10 °/s.
    pub command_amplitude_rad_s: f64,
    /// Command frequency, Hz. Default 0.5.
    pub command_frequency_hz: f64,
    /// Length of a run, s; 0 = run until stopped.
    pub duration_s: f64,
    /// Fault injection: at this time the base rate steps by
    /// `base_step_rad_s` (x, y, z) and stays there, s (negative: never).
    pub base_step_time_s: f64,
    /// Size of the base-rate step, rad/s.
    pub base_step_rad_s: [f64; 3],
    /// Base-yaw manoeuvre (the UAV turning): this rate is added to the base
    /// z rate over the time window [start, start + duration) given by
    /// `yaw_turn_start_s` and `yaw_turn_duration_s`, rad/s.
    /// `scenario.yaw_turn_rate_rad_s`, default 0 (off).
    pub yaw_turn_rate_rad_s: f64,
    /// Start of the turn, s, ≥ 0. `scenario.yaw_turn_start_s`, default 0.
    pub yaw_turn_start_s: f64,
    /// Length of the turn, s, ≥ 0 (0: off). `scenario.yaw_turn_duration_s`, default 0.
    pub yaw_turn_duration_s: f64,
    /// Frame vibration (a UAV's rotors, typically 80-200 Hz), added to the
    /// base rate as a sinusoid per base axis (x, y, z): frequency, Hz, ≥ 0.
    /// `scenario.vibration_hz`, default 0 (off).
    pub vibration_hz: [f64; 3],
    /// Amplitude of the vibration per base axis (x, y, z), rad/s (0: off).
    /// `scenario.vibration_rad_s`, default 0.
    pub vibration_rad_s: [f64; 3],
}

impl Default for Scenario {
    fn default() -> Self {
        Self {
            base_amplitude_rad_s: [std::f64::consts::TAU.to_radians(); 3],
            base_frequency_hz: [1.0; 3],
            base_phase_rad: [std::f64::consts::FRAC_PI_2; 3],
            base_offset_rad_s: [0.0; 3],
            command_axis: None,
            command_amplitude_rad_s: 10.0_f64.to_radians(),
            command_frequency_hz: 0.5,
            duration_s: 0.0,
            base_step_time_s: -1.0,
            base_step_rad_s: [0.0; 3],
            yaw_turn_rate_rad_s: 0.0,
            yaw_turn_start_s: 0.0,
            yaw_turn_duration_s: 0.0,
            vibration_hz: [0.0; 3],
            vibration_rad_s: [0.0; 3],
        }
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

/// Injected faults (parameters `faults.*`, settable live). Times are
/// simulation time since the run started; a negative start means never.
#[derive(Debug, Clone, PartialEq)]
pub struct Faults {
    /// No `imu` or `joint_states` published during [start, start + duration). `faults.dropout_start_s`.
    pub dropout_start_s: f64,
    /// `faults.dropout_duration_s`, s, ≥ 0.
    pub dropout_duration_s: f64,
    /// Extra gyro white noise during [start, start + duration). `faults.noise_burst_start_s`.
    pub noise_burst_start_s: f64,
    /// `faults.noise_burst_duration_s`, s, ≥ 0.
    pub noise_burst_duration_s: f64,
    /// RMS of the extra noise, rad/s, ≥ 0. `faults.noise_burst_rad_s`.
    pub noise_burst_rad_s: f64,
    /// Gyro axis (0 x, 1 y, 2 z) that freezes at its value from `stuck_gyro_start_s` on. `faults.stuck_gyro_axis`: none | x | y | z.
    pub stuck_gyro_axis: Option<usize>,
    /// `faults.stuck_gyro_start_s`.
    pub stuck_gyro_start_s: f64,
    /// Joint (0 azimuth, 1 roll, 2 pitch) whose motor produces no torque from `dead_motor_start_s` on. `faults.dead_motor`: none | azimuth | roll | pitch.
    pub dead_motor: Option<usize>,
    /// `faults.dead_motor_start_s`.
    pub dead_motor_start_s: f64,
}

impl Default for Faults {
    fn default() -> Self {
        Self {
            dropout_start_s: -1.0,
            dropout_duration_s: 0.0,
            noise_burst_start_s: -1.0,
            noise_burst_duration_s: 0.0,
            noise_burst_rad_s: 0.0,
            stuck_gyro_axis: None,
            stuck_gyro_start_s: -1.0,
            dead_motor: None,
            dead_motor_start_s: -1.0,
        }
    }
}

fn in_window(t: f64, start: f64, duration: f64) -> bool {
    start >= 0.0 && t >= start && t < start + duration
}

fn active_from(t: f64, start: f64) -> bool {
    start >= 0.0 && t >= start
}

/// All `gimbal_sim` parameters.
#[derive(Debug, Clone, PartialEq)]
pub struct SimNodeParams {
    /// The plant (`plant.*`).
    pub plant: PlantParams,
    /// Lockstep or real time. `mode`, default `lockstep`. Read-only.
    pub mode: SimMode,
    /// Sample (and control) period as a rate, Hz, > 0: one lockstep step, and
    /// the IMU and joint-state rate in real time. `rate_hz`, default 1000.
    pub rate_hz: f64,
    /// RK4 substeps per period, ≥ 1. `physics_substeps`, default 10.
    pub physics_substeps: u32,
    /// Names of the azimuth, roll and pitch joints. `joints`.
    pub joints: [String; 3],
    /// Gyro white noise RMS, rad/s, ≥ 0. `sensors.gyro_noise_rad_s`, default 0.
    pub gyro_noise_rad_s: f64,
    /// Encoder resolution, rad, ≥ 0. `sensors.encoder_resolution_rad`, default 360/2^19 °.
    pub encoder_resolution_rad: f64,
    /// Noise seed. `sensors.seed`, default 0.
    pub seed: i64,
    /// Gyro bias (x, y, z), rad/s. `sensors.gyro_bias_rad_s`, default 0.
    pub gyro_bias_rad_s: [f64; 3],
    /// Accelerometer white noise, standard deviation per sample, m/s², ≥ 0.
    /// `sensors.accel_noise_m_s2`, default 0.
    pub accel_noise_m_s2: f64,
    /// Accelerometer bias (x, y, z), m/s². `sensors.accel_bias_m_s2`, default 0.
    pub accel_bias_m_s2: [f64; 3],
    /// Fill `imu.orientation` with the payload's true attitude (an AHRS-like
    /// driver); otherwise `orientation_covariance[0] = −1` (REP-145: none).
    /// `sensors.publish_orientation`, default false.
    pub publish_orientation: bool,
    /// The scenario (`scenario.*`).
    pub scenario: Scenario,
    /// Publish the scenario's command (if it has one) on `setpoint/rate` with each sample. `publish_setpoints`, default true.
    pub publish_setpoints: bool,
    /// Lockstep: start running at launch; otherwise wait for `~/run`. `autostart`, default true.
    pub autostart: bool,
    /// Lockstep: give up on a sample whose effort has not come back after this long (wall), s, > 0. `effort_timeout_s`, default 5.
    pub effort_timeout_s: f64,
    /// Lockstep: publish the current sample again after this long without its effort (lost best-effort packets, late joiners), s, > 0. `resend_period_s`, default 0.05.
    pub resend_period_s: f64,
    /// Real time: apply zero torque when no effort arrived for this long, s, > 0. `effort_stale_s`, default 0.1.
    pub effort_stale_s: f64,
    /// Actuation delay: the effort received for a sample is applied this
    /// many periods later (rounded), s, in [0, 0.1]. Models transport and
    /// scheduling latency of a real loop (a real-time loop on one host
    /// shows one to two periods). `faults.actuation_delay_s`, default 0.
    pub actuation_delay_s: f64,
    /// Injected faults (`faults.*`).
    pub faults: Faults,
    /// How the emulated hardware is put together (a rotated IMU, reversed
    /// motors, encoder offsets): what the controller's edge parameters undo.
    pub hardware: HardwareEmulation,
}

/// A gimbal assembled differently from the payload frame and our joint
/// convention, as its drivers would report it.
#[derive(Debug, Clone, PartialEq)]
pub struct HardwareEmulation {
    /// The IMU's attitude relative to the payload frame, REP-103 roll,
    /// pitch, yaw, degrees: the published rate, acceleration and orientation
    /// are the IMU's. `sensors.imu_mounting_rpy_deg`, default 0.
    pub imu_mounting_rpy_deg: [f64; 3],
    /// Each motor driver's sense (azimuth, roll, pitch), ±1: −1 = mounted
    /// reversed, so its torque acts and its encoder counts against our
    /// joint axis. `plant.motor_direction`, default 1.
    pub motor_direction: [f64; 3],
    /// Each encoder's reading at our joint zero (in its driver's sense),
    /// rad. `sensors.encoder_offset_rad`, default 0.
    pub encoder_offset_rad: [f64; 3],
}

impl Default for HardwareEmulation {
    fn default() -> Self {
        Self { imu_mounting_rpy_deg: [0.0; 3], motor_direction: [1.0; 3], encoder_offset_rad: [0.0; 3] }
    }
}

impl HardwareEmulation {
    /// As the controller's edge parameters that undo it.
    #[must_use]
    pub fn as_edges(&self) -> gimbal_core::edges::EdgeParams {
        gimbal_core::edges::EdgeParams {
            imu_mounting_rpy_deg: self.imu_mounting_rpy_deg,
            joint_direction: self.motor_direction,
            joint_zero_offset_rad: self.encoder_offset_rad,
            ..gimbal_core::edges::EdgeParams::default()
        }
    }

    /// Checks every field.
    ///
    /// # Errors
    /// [`ParamError`] naming the bad field (by its simulator name) and value.
    pub fn validate(&self) -> Result<(), ParamError> {
        for i in 0..3 {
            let name = format!("sensors.imu_mounting_rpy_deg[{i}]");
            params::require_finite(&name, self.imu_mounting_rpy_deg[i])?;
            if self.imu_mounting_rpy_deg[i].abs() > 360.0 {
                return Err(ParamError::invalid(&name, self.imu_mounting_rpy_deg[i], "must be within [-360, 360]"));
            }
            let d = self.motor_direction[i];
            if d != 1.0 && d != -1.0 {
                return Err(ParamError::invalid(&format!("plant.motor_direction[{i}]"), d, "must be 1 or -1"));
            }
            params::require_finite(&format!("sensors.encoder_offset_rad[{i}]"), self.encoder_offset_rad[i])?;
        }
        Ok(())
    }
}

impl Default for SimNodeParams {
    fn default() -> Self {
        Self {
            plant: PlantParams::default(),
            mode: SimMode::Lockstep,
            rate_hz: 1000.0,
            physics_substeps: 10,
            joints: ["azimuth_joint".into(), "roll_joint".into(), "pitch_joint".into()],
            gyro_noise_rad_s: 0.0,
            encoder_resolution_rad: SensorParams::default().encoder_resolution_rad,
            seed: 0,
            gyro_bias_rad_s: [0.0; 3],
            accel_noise_m_s2: 0.0,
            accel_bias_m_s2: [0.0; 3],
            publish_orientation: false,
            scenario: Scenario::default(),
            publish_setpoints: true,
            autostart: true,
            effort_timeout_s: 5.0,
            resend_period_s: 0.05,
            effort_stale_s: 0.1,
            actuation_delay_s: 0.0,
            faults: Faults::default(),
            hardware: HardwareEmulation::default(),
        }
    }
}

impl SimNodeParams {
    /// The period, s.
    #[must_use]
    pub fn period_s(&self) -> f64 {
        1.0 / self.rate_hz
    }

    /// The end stops must be resolved by the physics step: RK4 is stable
    /// to ω h ≈ 2.8; this asks ω h ≤ 1 for the spring and (c/J) h ≤ 1 for
    /// the damper against the smallest principal inertia, when a stop is set.
    fn validate_end_stops(&self) -> Result<(), ParamError> {
        let p = &self.plant;
        if !p.has_end_stops() {
            return Ok(());
        }
        let j_min = p
            .inertia_azimuth_kg_m2
            .iter()
            .chain(&p.inertia_roll_kg_m2)
            .chain(&p.inertia_pitch_kg_m2)
            .fold(f64::INFINITY, |a, &b| a.min(b));
        let h = self.period_s() / f64::from(self.physics_substeps);
        let k = p.end_stop_stiffness_nm_per_rad;
        if (k / j_min).sqrt() * h > 1.0 {
            let max = j_min / (h * h);
            return Err(ParamError::invalid(
                "plant.end_stop_stiffness_nm_per_rad",
                k,
                format!("too stiff for the physics step {h} s: at most {max:.4e} (or raise physics_substeps)"),
            ));
        }
        let c = p.end_stop_damping_nm_s_per_rad;
        if c / j_min * h > 1.0 {
            let max = j_min / h;
            return Err(ParamError::invalid(
                "plant.end_stop_damping_nm_s_per_rad",
                c,
                format!("too large for the physics step {h} s: at most {max:.4e} (or raise physics_substeps)"),
            ));
        }
        Ok(())
    }

    fn sensor_params(&self) -> SensorParams {
        SensorParams {
            gyro_noise_rad_s: self.gyro_noise_rad_s,
            encoder_resolution_rad: self.encoder_resolution_rad,
            seed: self.seed as u64,
            gyro_bias_rad_s: self.gyro_bias_rad_s,
            accel_noise_m_s2: self.accel_noise_m_s2,
            accel_bias_m_s2: self.accel_bias_m_s2,
        }
    }
}

impl Table for SimNodeParams {
    fn fields(&mut self) -> Vec<Field<'_>> {
        let (s, f) = (&mut self.scenario, &mut self.faults);
        let mut v = vec![
            Field::new(
                "mode",
                &mut self.mode,
                "",
                Rule::None,
                "lockstep (owns /clock, one period per effort) | realtime (wall-clock physics, latest effort)",
            )
            .read_only(),
            Field::new(
                "rate_hz",
                &mut self.rate_hz,
                "Hz",
                Rule::AboveUpTo(0.0, 20_000.0),
                "sample rate: one lockstep step, the IMU and joint-state rate",
            ),
            Field::new(
                "physics_substeps",
                &mut self.physics_substeps,
                "",
                Rule::Int(1, 1000),
                "RK4 substeps per sample period",
            ),
            Field::new("joints", &mut self.joints, "", Rule::Names, "names of the azimuth, roll and pitch joints")
                .read_only(),
            Field::new(
                "sensors.gyro_noise_rad_s",
                &mut self.gyro_noise_rad_s,
                "rad/s",
                Rule::NonNegative,
                "gyro white noise RMS",
            ),
            Field::new(
                "sensors.encoder_resolution_rad",
                &mut self.encoder_resolution_rad,
                "rad",
                Rule::NonNegative,
                "encoder resolution (0: exact; default the paper's 360/2^19 °)",
            ),
            Field::new("sensors.seed", &mut self.seed, "", Rule::None, "noise seed"),
            Field::new(
                "sensors.gyro_bias_rad_s",
                &mut self.gyro_bias_rad_s,
                "rad/s",
                Rule::Finite,
                "gyro bias (x, y, z)",
            ),
            Field::new(
                "sensors.accel_noise_m_s2",
                &mut self.accel_noise_m_s2,
                "m/s²",
                Rule::NonNegative,
                "accelerometer white noise, standard deviation per sample (its own random stream)",
            ),
            Field::new(
                "sensors.accel_bias_m_s2",
                &mut self.accel_bias_m_s2,
                "m/s²",
                Rule::Finite,
                "accelerometer bias (x, y, z)",
            ),
            Field::new(
                "sensors.publish_orientation",
                &mut self.publish_orientation,
                "",
                Rule::None,
                "imu.orientation carries the IMU's true attitude (else orientation_covariance[0] = -1: none)",
            ),
            Field::new(
                "sensors.imu_mounting_rpy_deg",
                &mut self.hardware.imu_mounting_rpy_deg,
                "deg",
                Rule::Within(-360.0, 360.0),
                "emulated hardware: the IMU's attitude on the payload, REP-103 roll, pitch, yaw (it reports in its own axes)",
            )
            .read_only(),
            Field::new(
                "plant.motor_direction",
                &mut self.hardware.motor_direction,
                "",
                Rule::Within(-1.0, 1.0),
                "emulated hardware: each motor driver's sense (azimuth, roll, pitch), 1 or -1 (reversed: torque and encoder)",
            )
            .read_only(),
            Field::new(
                "sensors.encoder_offset_rad",
                &mut self.hardware.encoder_offset_rad,
                "rad",
                Rule::Finite,
                "emulated hardware: each encoder's reading at the joint's zero",
            )
            .read_only(),
            Field::new(
                "scenario.base_amplitude_rad_s",
                &mut s.base_amplitude_rad_s,
                "rad/s",
                Rule::Finite,
                "base rate sinusoid amplitude (x, y, z)",
            ),
            Field::new(
                "scenario.base_frequency_hz",
                &mut s.base_frequency_hz,
                "Hz",
                Rule::NonNegative,
                "base rate sinusoid frequency (x, y, z)",
            ),
            Field::new(
                "scenario.base_phase_rad",
                &mut s.base_phase_rad,
                "rad",
                Rule::Finite,
                "base rate sinusoid phase (x, y, z); pi/2: cosine",
            ),
            Field::new(
                "scenario.base_offset_rad_s",
                &mut s.base_offset_rad_s,
                "rad/s",
                Rule::Finite,
                "base rate offset (x, y, z)",
            ),
            Field::new(
                "scenario.command_axis",
                &mut s.command_axis,
                "",
                Rule::None,
                "frame tracking the experiment command: none | azimuth | pitch | roll",
            ),
            Field::new(
                "scenario.command_amplitude_rad_s",
                &mut s.command_amplitude_rad_s,
                "rad/s",
                Rule::Finite,
                "command amplitude",
            ),
            Field::new(
                "scenario.command_frequency_hz",
                &mut s.command_frequency_hz,
                "Hz",
                Rule::NonNegative,
                "command frequency",
            ),
            Field::new(
                "scenario.duration_s",
                &mut s.duration_s,
                "s",
                Rule::NonNegative,
                "length of a run (0: until stopped)",
            ),
            Field::new(
                "publish_setpoints",
                &mut self.publish_setpoints,
                "",
                Rule::None,
                "publish the scenario's command on setpoint/rate with each sample",
            ),
            Field::new(
                "autostart",
                &mut self.autostart,
                "",
                Rule::None,
                "lockstep: run at launch (else wait for ~/run)",
            ),
            Field::new(
                "effort_timeout_s",
                &mut self.effort_timeout_s,
                "s",
                Rule::Positive,
                "lockstep: give up on a sample whose effort has not come back after this long (wall)",
            ),
            Field::new(
                "resend_period_s",
                &mut self.resend_period_s,
                "s",
                Rule::Positive,
                "lockstep: publish an unanswered sample again after this long",
            ),
            Field::new(
                "effort_stale_s",
                &mut self.effort_stale_s,
                "s",
                Rule::Positive,
                "real time: zero torque after no effort for this long",
            ),
            Field::new(
                "faults.actuation_delay_s",
                &mut self.actuation_delay_s,
                "s",
                Rule::Within(0.0, 0.1),
                "fault: apply each effort this much later (rounded to periods)",
            ),
            Field::new(
                "scenario.base_step_time_s",
                &mut s.base_step_time_s,
                "s",
                Rule::Finite,
                "fault: base-rate step time (< 0: none)",
            ),
            Field::new(
                "scenario.base_step_rad_s",
                &mut s.base_step_rad_s,
                "rad/s",
                Rule::Finite,
                "fault: base-rate step (x, y, z)",
            ),
            Field::new(
                "scenario.yaw_turn_rate_rad_s",
                &mut s.yaw_turn_rate_rad_s,
                "rad/s",
                Rule::Finite,
                "base-yaw turn: rate added to the base z rate over [start, start + duration) (0: off)",
            ),
            Field::new(
                "scenario.yaw_turn_start_s",
                &mut s.yaw_turn_start_s,
                "s",
                Rule::NonNegative,
                "base-yaw turn start",
            ),
            Field::new(
                "scenario.yaw_turn_duration_s",
                &mut s.yaw_turn_duration_s,
                "s",
                Rule::NonNegative,
                "base-yaw turn length (0: off)",
            ),
            Field::new(
                "scenario.vibration_hz",
                &mut s.vibration_hz,
                "Hz",
                Rule::NonNegative,
                "frame vibration (rotors) added to the base rate per base axis (x, y, z); 0: off",
            ),
            Field::new(
                "scenario.vibration_rad_s",
                &mut s.vibration_rad_s,
                "rad/s",
                Rule::Finite,
                "frame vibration amplitude per base axis (x, y, z); 0: off",
            ),
            Field::new(
                "faults.dropout_start_s",
                &mut f.dropout_start_s,
                "s",
                Rule::Finite,
                "fault: no imu or joint_states from this time (< 0: never)",
            ),
            Field::new(
                "faults.dropout_duration_s",
                &mut f.dropout_duration_s,
                "s",
                Rule::NonNegative,
                "fault: sensor dropout length",
            ),
            Field::new(
                "faults.noise_burst_start_s",
                &mut f.noise_burst_start_s,
                "s",
                Rule::Finite,
                "fault: extra gyro noise from this time (< 0: never)",
            ),
            Field::new(
                "faults.noise_burst_duration_s",
                &mut f.noise_burst_duration_s,
                "s",
                Rule::NonNegative,
                "fault: noise burst length",
            ),
            Field::new(
                "faults.noise_burst_rad_s",
                &mut f.noise_burst_rad_s,
                "rad/s",
                Rule::NonNegative,
                "fault: noise burst RMS",
            ),
            Field::new(
                "faults.stuck_gyro_axis",
                NamedIndex { index: &mut f.stuck_gyro_axis, names: &["x", "y", "z"] },
                "",
                Rule::None,
                "fault: gyro axis that freezes: none | x | y | z",
            ),
            Field::new(
                "faults.stuck_gyro_start_s",
                &mut f.stuck_gyro_start_s,
                "s",
                Rule::Finite,
                "fault: the gyro axis freezes from this time (< 0: never)",
            ),
            Field::new(
                "faults.dead_motor",
                NamedIndex { index: &mut f.dead_motor, names: &["azimuth", "roll", "pitch"] },
                "",
                Rule::None,
                "fault: motor without torque: none | azimuth | roll | pitch",
            ),
            Field::new(
                "faults.dead_motor_start_s",
                &mut f.dead_motor_start_s,
                "s",
                Rule::Finite,
                "fault: the motor dies at this time (< 0: never)",
            ),
        ];
        v.extend(self.plant.fields());
        v
    }

    fn check(&self) -> Result<(), ParamError> {
        self.plant.check()?;
        self.hardware.validate()?;
        let s = &self.scenario;
        // The physics step must resolve the vibration (ten steps per cycle at least).
        let h = self.period_s() / f64::from(self.physics_substeps.max(1));
        for i in 0..3 {
            if s.vibration_hz[i] * h > 0.1 {
                return Err(ParamError::invalid(
                    &format!("scenario.vibration_hz[{i}]"),
                    s.vibration_hz[i],
                    format!("too fast for the physics step {h} s: at most {} Hz (or raise physics_substeps)", 0.1 / h),
                ));
            }
        }
        self.validate_end_stops()
    }
}

/// One sample as the sensors report it, with the truth behind it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SimSample {
    /// Sample index since the run started.
    pub index: u64,
    /// Sample time, ns.
    pub stamp_ns: i64,
    /// What the sensors report.
    pub measurement: Measurement,
    /// The truth.
    pub truth: Sample,
    /// The IMU's attitude (IMU → reference): the payload's, times the
    /// emulated mounting (`sensors.imu_mounting_rpy_deg`).
    pub imu_attitude: UnitQuaternion<f64>,
    /// The scenario's command (payload x, y, z), rad/s, if it has one.
    pub command_rad_s: Option<[f64; 3]>,
    /// A sensor dropout is in force: the node publishes no sensor data.
    pub dropped: bool,
}

/// The simulator node's logic.
#[derive(Debug, Clone)]
pub struct SimRuntime {
    params: SimNodeParams,
    sim: Simulator,
    sensors: Sensors,
    command: Option<[Signal; 3]>,
    current: SimSample,
    /// Efforts waiting out the actuation delay (ring buffer).
    delayed: [[f64; 3]; MAX_DELAY_STEPS],
    delay_steps: usize,
    burst: Sensors,
    stuck_value: Option<f64>,
}

const MAX_DELAY_STEPS: usize = 2048;

impl SimRuntime {
    /// A run at t = 0 (joints at `plant.initial_joint_angles_rad`, payload
    /// inertially still, base level).
    ///
    /// # Errors
    /// [`ParamError`] if `params` do not validate.
    pub fn new(params: SimNodeParams) -> Result<Self, ParamError> {
        params.validate()?;
        let plant = Plant::new(params.plant.clone()).map_err(|e| ParamError::invalid("plant", "", e.to_string()))?;
        let sim = Simulator::new(plant, params.scenario.base_motion(), params.period_s(), params.physics_substeps)
            .map_err(|e| ParamError::invalid("rate_hz", params.rate_hz, e.to_string()))?;
        let delay_steps = ((params.actuation_delay_s * params.rate_hz).round() as usize).min(MAX_DELAY_STEPS - 1);
        let burst_params = SensorParams {
            gyro_noise_rad_s: params.faults.noise_burst_rad_s,
            encoder_resolution_rad: 0.0,
            seed: (params.seed as u64) ^ 0x5eed_b0b5,
            ..SensorParams::default()
        };
        let mut rt = Self {
            burst: Sensors::new(burst_params),
            stuck_value: None,
            delayed: [[0.0; 3]; MAX_DELAY_STEPS],
            delay_steps,
            sensors: Sensors::new(params.sensor_params()),
            command: params.scenario.command(),
            sim,
            params,
            current: SimSample {
                index: 0,
                stamp_ns: 0,
                measurement: Measurement {
                    gyro_rad_s: [0.0; 3],
                    joint_position_rad: [0.0; 3],
                    joint_velocity_rad_s: [0.0; 3],
                    accel_m_s2: [0.0; 3],
                },
                truth: Sample {
                    t_s: 0.0,
                    payload_rate_rad_s: [0.0; 3],
                    base_rate_rad_s: [0.0; 3],
                    joint_position_rad: [0.0; 3],
                    joint_velocity_rad_s: [0.0; 3],
                    payload_attitude: UnitQuaternion::identity(),
                    base_attitude: UnitQuaternion::identity(),
                },
                imu_attitude: UnitQuaternion::identity(),
                command_rad_s: None,
                dropped: false,
            },
        };
        rt.take_sample();
        Ok(rt)
    }

    /// The parameters in force.
    #[must_use]
    pub fn params(&self) -> &SimNodeParams {
        &self.params
    }

    fn take_sample(&mut self) {
        let truth = self.sim.sample();
        let t = truth.t_s;
        let f = &self.params.faults;
        // The emulated hardware: the IMU senses in its own axes, the
        // encoders count in their drivers' sense from their own zero.
        let hw = &self.params.hardware;
        let mounting = gimbal_core::edges::Mounting::from_rpy_deg(hw.imu_mounting_rpy_deg);
        let imu_attitude = mounting.orientation_to_imu(&truth.payload_attitude);
        let as_sensed = if *hw == HardwareEmulation::default() {
            truth
        } else {
            let e = hw.as_edges();
            Sample {
                payload_rate_rad_s: mounting.to_imu(truth.payload_rate_rad_s),
                payload_attitude: imu_attitude,
                joint_position_rad: std::array::from_fn(|i| {
                    e.joint_direction[i] * truth.joint_position_rad[i] + e.joint_zero_offset_rad[i]
                }),
                joint_velocity_rad_s: e.effort_out(truth.joint_velocity_rad_s),
                ..truth
            }
        };
        let mut measurement = self.sensors.measure(&as_sensed);
        if in_window(t, f.noise_burst_start_s, f.noise_burst_duration_s) {
            let extra = self.burst.measure(&Sample { payload_rate_rad_s: [0.0; 3], ..truth });
            for i in 0..3 {
                measurement.gyro_rad_s[i] += extra.gyro_rad_s[i];
            }
        }
        if let Some(axis) = f.stuck_gyro_axis
            && active_from(t, f.stuck_gyro_start_s)
        {
            let v = *self.stuck_value.get_or_insert(measurement.gyro_rad_s[axis]);
            measurement.gyro_rad_s[axis] = v;
        }
        self.current = SimSample {
            index: self.sim.step_index(),
            // From the step count, so stamps are exact multiples of the period.
            stamp_ns: s_to_ns(t),
            measurement,
            truth,
            imu_attitude,
            command_rad_s: self.command.as_ref().map(|c| [c[0].value(t), c[1].value(t), c[2].value(t)]),
            dropped: in_window(t, f.dropout_start_s, f.dropout_duration_s),
        };
    }

    /// The current sample (measured once; resending it gives the same values).
    #[must_use]
    pub fn sample(&self) -> &SimSample {
        &self.current
    }

    /// Whether the scenario's duration has been reached.
    #[must_use]
    pub fn done(&self) -> bool {
        // By time, not by sample count: `rate_hz` may change during a run.
        // Half a period of tolerance = the sample count round(d · rate_hz).
        let d = self.params.scenario.duration_s;
        d > 0.0 && self.current.truth.t_s >= d - 0.5 * self.params.period_s()
    }

    /// Applies `effort_nm` (joint order) over one period and takes the next sample.
    ///
    /// # Errors
    /// A non-finite effort or a diverging state; nothing changes then.
    pub fn advance(&mut self, effort_nm: [f64; 3]) -> Result<(), crate::PlantError> {
        // A reversed motor: the driver's torque acts against our joint axis.
        let mut effort_nm = self.params.hardware.as_edges().effort_out(effort_nm);
        if let Some(j) = self.params.faults.dead_motor
            && active_from(self.current.truth.t_s, self.params.faults.dead_motor_start_s)
        {
            effort_nm[j] = 0.0;
        }
        let effort_nm = if self.delay_steps == 0 {
            effort_nm
        } else {
            // Slot k mod d holds the effort of sample k − d until replaced.
            let slot = (self.current.index as usize) % self.delay_steps;
            let applied = self.delayed[slot];
            if let Some(index) = effort_nm.iter().position(|x| !x.is_finite()) {
                return Err(crate::PlantError::NonFiniteTorque { index, value: effort_nm[index] });
            }
            self.delayed[slot] = effort_nm;
            applied
        };
        self.sim.advance(effort_nm)?;
        self.take_sample();
        Ok(())
    }

    /// New parameters; the run restarts from t = 0 if `restart`, otherwise
    /// the plant state is kept and every live parameter takes effect from
    /// the next sample on, by group: `plant.*` (the whole plant table),
    /// `sensors.*` (the whole sensor table: a change restarts the noise
    /// streams from `sensors.seed`), `rate_hz` and `physics_substeps`
    /// (time continues from the current sample), `scenario.*`, `faults.*`,
    /// `actuation_delay_s`; the rest is read from [`Self::params`] where it
    /// is used. A parameter added to one of these tables falls under its
    /// group's rule without more code.
    ///
    /// # Errors
    /// [`ParamError`] if `params` do not validate; nothing changes then.
    pub fn reconfigure(&mut self, params: SimNodeParams, restart: bool) -> Result<(), ParamError> {
        let fresh = Self::new(params)?;
        if restart {
            *self = fresh;
        } else {
            if fresh.params.plant != self.params.plant {
                self.sim.set_plant(fresh.sim.plant().clone());
            }
            if fresh.params.sensor_params() != self.params.sensor_params() {
                self.sensors = fresh.sensors;
            }
            if (fresh.params.rate_hz, fresh.params.physics_substeps)
                != (self.params.rate_hz, self.params.physics_substeps)
            {
                self.sim
                    .set_timing(fresh.params.period_s(), fresh.params.physics_substeps)
                    .map_err(|e| ParamError::invalid("rate_hz", fresh.params.rate_hz, e.to_string()))?;
            }
            self.sim.set_base_motion(fresh.params.scenario.base_motion());
            self.command = fresh.command;
            self.burst = fresh.burst;
            if fresh.params.faults.stuck_gyro_axis != self.params.faults.stuck_gyro_axis {
                self.stuck_value = None;
            }
            if fresh.delay_steps != self.delay_steps {
                self.delay_steps = fresh.delay_steps;
                self.delayed = [[0.0; 3]; MAX_DELAY_STEPS];
            }
            self.params = fresh.params;
        }
        Ok(())
    }

    /// Back to t = 0 with the current parameters.
    pub fn restart(&mut self) {
        if let Ok(fresh) = Self::new(self.params.clone()) {
            *self = fresh;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use gimbal_core::params::ParamValue;

    #[test]
    fn default_scenario_is_the_paper_disturbance() {
        assert_eq!(
            Scenario::default().base_motion().rate_and_acceleration(0.3),
            BaseMotion::paper().rate_and_acceleration(0.3)
        );
    }

    #[test]
    fn samples_are_stamped_on_exact_periods_and_repeatable() {
        let mut a = SimRuntime::new(SimNodeParams { gyro_noise_rad_s: 0.01, ..SimNodeParams::default() }).unwrap();
        let mut b = a.clone();
        for _ in 0..3 {
            a.advance([0.01, 0.0, 0.0]).unwrap();
            b.advance([0.01, 0.0, 0.0]).unwrap();
        }
        assert_eq!(a.sample().stamp_ns, 3_000_000);
        assert_eq!(a.sample(), b.sample());
    }

    #[test]
    fn actuation_delay_applies_each_effort_later() {
        let p = SimNodeParams { actuation_delay_s: 0.002, ..SimNodeParams::default() };
        let mut delayed = SimRuntime::new(p).unwrap();
        let mut direct = SimRuntime::new(SimNodeParams::default()).unwrap();
        let e = |k: u64| [0.01 * k as f64, 0.0, -0.02];
        for k in 0..10 {
            delayed.advance(e(k)).unwrap();
            // Two periods late, zero before the first arrives.
            direct.advance(if k >= 2 { e(k - 2) } else { [0.0; 3] }).unwrap();
        }
        assert_eq!(delayed.sample().truth, direct.sample().truth);
    }

    #[test]
    fn duration_ends_the_run() {
        let mut p = SimNodeParams::default();
        p.scenario.duration_s = 0.002;
        let mut r = SimRuntime::new(p).unwrap();
        assert!(!r.done());
        r.advance([0.0; 3]).unwrap();
        r.advance([0.0; 3]).unwrap();
        assert!(r.done());
    }

    #[test]
    fn command_axis_parameter_selects_the_payload_axis() {
        let mut p = SimNodeParams::default();
        p.set_one("scenario.command_axis", &ParamValue::String("roll".into())).unwrap();
        let c = p.scenario.command().unwrap();
        assert!(c[0].value(0.5) > 0.0 && c[1].value(0.5) == 0.0);
        assert!(p.set_one("scenario.command_axis", &ParamValue::String("yaw".into())).is_err());
    }

    #[test]
    fn invalid_params_are_refused_by_name() {
        let mut p = SimNodeParams::default();
        p.plant.inertia_azimuth_kg_m2[0] = 0.0;
        assert!(SimRuntime::new(p).unwrap_err().to_string().contains("plant.inertia_azimuth_kg_m2[0]"));
        let mut set = gimbal_core::params::ParamSet::new();
        set.insert("physics_substeps", ParamValue::Integer(0));
        assert!(SimNodeParams::default().with(&set).unwrap_err().to_string().contains("physics_substeps"));
    }

    fn with_faults(f: impl FnOnce(&mut SimNodeParams)) -> SimRuntime {
        let mut p = SimNodeParams::default();
        f(&mut p);
        SimRuntime::new(p).unwrap()
    }

    fn run_for(rt: &mut SimRuntime, steps: usize, effort: [f64; 3]) -> Vec<SimSample> {
        (0..steps)
            .map(|_| {
                let s = *rt.sample();
                rt.advance(effort).unwrap();
                s
            })
            .collect()
    }

    #[test]
    fn a_dropout_marks_its_window_only() {
        let mut rt = with_faults(|p| {
            p.faults.dropout_start_s = 0.010;
            p.faults.dropout_duration_s = 0.005;
        });
        let dropped: Vec<bool> = run_for(&mut rt, 20, [0.0; 3]).iter().map(|s| s.dropped).collect();
        assert_eq!(dropped.iter().filter(|&&d| d).count(), 5);
        assert!(dropped[10] && dropped[14] && !dropped[9] && !dropped[15]);
    }

    #[test]
    fn a_noise_burst_adds_noise_in_its_window_only() {
        let mut clean = with_faults(|_| {});
        let mut noisy = with_faults(|p| {
            p.faults.noise_burst_start_s = 0.005;
            p.faults.noise_burst_duration_s = 0.005;
            p.faults.noise_burst_rad_s = 0.01;
        });
        let (a, b) = (run_for(&mut clean, 15, [0.0; 3]), run_for(&mut noisy, 15, [0.0; 3]));
        for k in 0..15 {
            let same = a[k].measurement.gyro_rad_s == b[k].measurement.gyro_rad_s;
            assert_eq!(same, !(5..10).contains(&k), "sample {k}");
        }
    }

    #[test]
    fn a_stuck_gyro_axis_repeats_its_value() {
        let mut rt = with_faults(|p| {
            p.faults.stuck_gyro_axis = Some(1);
            p.faults.stuck_gyro_start_s = 0.002;
        });
        let s = run_for(&mut rt, 50, [0.0, 0.0, 0.3]);
        let v = s[2].measurement.gyro_rad_s[1];
        assert!(s[2..].iter().all(|x| x.measurement.gyro_rad_s[1] == v));
        assert!(s[49].truth.payload_rate_rad_s[1] != v, "the truth moves on");
    }

    #[test]
    fn a_dead_motor_produces_no_torque() {
        let mut dead = with_faults(|p| {
            p.faults.dead_motor = Some(2);
            p.faults.dead_motor_start_s = 0.0;
        });
        let mut zero = with_faults(|_| {});
        let a = run_for(&mut dead, 20, [0.0, 0.0, 0.5]);
        let b = run_for(&mut zero, 20, [0.0; 3]);
        assert_eq!(a[19].truth, b[19].truth);
    }

    #[test]
    fn a_base_step_changes_the_base_rate_at_its_time() {
        let mut rt = with_faults(|p| {
            p.scenario.base_step_time_s = 0.005;
            p.scenario.base_step_rad_s = [0.0, 0.0, 0.2];
        });
        let mut reference = with_faults(|_| {});
        let (a, b) = (run_for(&mut rt, 10, [0.0; 3]), run_for(&mut reference, 10, [0.0; 3]));
        assert_eq!(a[4].truth.base_rate_rad_s, b[4].truth.base_rate_rad_s);
        assert!((a[6].truth.base_rate_rad_s[2] - b[6].truth.base_rate_rad_s[2] - 0.2).abs() < 1e-12);
    }

    #[test]
    fn faults_are_validated_by_name() {
        let mut p = SimNodeParams::default();
        assert!(
            p.set_one("faults.dead_motor", &ParamValue::String("yaw".into()))
                .unwrap_err()
                .to_string()
                .contains("faults.dead_motor")
        );
        p.faults.noise_burst_rad_s = -1.0;
        assert!(p.validate().unwrap_err().to_string().contains("faults.noise_burst_rad_s"));
    }

    #[test]
    fn a_yaw_turn_integrates_to_the_right_heading() {
        // Still base otherwise; 20 °/s for 5 s from 0.5 s: the heading ends at 100°.
        let mut rt = with_faults(|p| {
            p.scenario.base_amplitude_rad_s = [0.0; 3];
            p.scenario.yaw_turn_rate_rad_s = 20.0_f64.to_radians();
            p.scenario.yaw_turn_start_s = 0.5;
            p.scenario.yaw_turn_duration_s = 5.0;
        });
        let s = run_for(&mut rt, 6000, [0.0; 3]);
        assert_eq!(s[499].truth.base_rate_rad_s[2], 0.0);
        assert!((s[500].truth.base_rate_rad_s[2] - 20.0_f64.to_radians()).abs() < 1e-15);
        assert_eq!(s[5500].truth.base_rate_rad_s[2], 0.0);
        let yaw = |k: usize| gimbal_core::geometry::attitude::to_euler(&s[k].truth.base_attitude)[2];
        // RK4's last stage of the substep ending at the onset already sees the
        // new rate: +rate·h/6 while turning (h = 0.1 ms), given back at the end.
        let edge = 20.0_f64.to_radians() * 1e-4 / 6.0;
        assert!((yaw(3000) - 50.0_f64.to_radians() - edge).abs() < 1e-9, "{}", yaw(3000).to_degrees());
        assert!((yaw(5999) - 100.0_f64.to_radians()).abs() < 1e-9, "{}", yaw(5999).to_degrees());
        // The payload is dragged along only through the azimuth friction (no torque applied).
        assert!(gimbal_core::geometry::attitude::to_euler(&s[5999].truth.payload_attitude)[2] > 0.0);
    }

    #[test]
    fn a_yaw_turn_adds_to_the_base_step() {
        let mut p = SimNodeParams::default();
        p.scenario.base_step_time_s = 1.0;
        p.scenario.base_step_rad_s = [0.0, 0.0, 0.1];
        p.scenario.yaw_turn_rate_rad_s = 0.2;
        p.scenario.yaw_turn_start_s = 2.0;
        p.scenario.yaw_turn_duration_s = 1.0;
        let base = p.scenario.base_motion();
        let wave = Scenario::default().base_motion();
        let dz = |t: f64| base.rate_and_acceleration(t).0[2] - wave.rate_and_acceleration(t).0[2];
        assert!(dz(0.5).abs() < 1e-15 && (dz(1.5) - 0.1).abs() < 1e-15);
        assert!((dz(2.5) - 0.3).abs() < 1e-15 && (dz(3.5) - 0.1).abs() < 1e-15);
        assert_eq!(base.rate_and_acceleration(2.5).0[0], wave.rate_and_acceleration(2.5).0[0]);
    }

    #[test]
    fn a_start_pose_starts_still_and_the_accelerometer_sees_it() {
        let mut rt = with_faults(|p| p.plant.initial_joint_angles_rad = [0.0, 0.0, std::f64::consts::FRAC_PI_2]);
        let s = *rt.sample();
        assert!(nalgebra::Vector3::from(s.truth.payload_rate_rad_s).norm() < 1e-15);
        // Camera down: up is the payload's −x.
        let a = s.measurement.accel_m_s2;
        assert!((a[0] + 9.80665).abs() < 1e-12 && a[1].abs() < 1e-12 && a[2].abs() < 1e-12, "{a:?}");
        rt.advance([0.0; 3]).unwrap();
        assert!(rt.sample().measurement.accel_m_s2.iter().all(|x| x.is_finite()));
    }

    #[test]
    fn gyro_bias_and_accelerometer_parameters_reach_the_sensors() {
        let mut plain = with_faults(|_| {});
        let mut biased = with_faults(|p| {
            p.set_one("sensors.gyro_bias_rad_s", &ParamValue::DoubleArray(vec![0.01, 0.0, -0.01])).unwrap();
            p.set_one("sensors.accel_bias_m_s2", &ParamValue::DoubleArray(vec![0.0, 0.5, 0.0])).unwrap();
            p.set_one("sensors.accel_noise_m_s2", &ParamValue::Double(0.02)).unwrap();
        });
        let (a, b) = (run_for(&mut plain, 5, [0.0; 3]), run_for(&mut biased, 5, [0.0; 3]));
        for k in 0..5 {
            assert_eq!(a[k].truth, b[k].truth);
            let (ga, gb) = (a[k].measurement.gyro_rad_s, b[k].measurement.gyro_rad_s);
            assert!((gb[0] - ga[0] - 0.01).abs() < 1e-15 && gb[1] == ga[1] && (gb[2] - ga[2] + 0.01).abs() < 1e-15);
            let (aa, ab) = (a[k].measurement.accel_m_s2, b[k].measurement.accel_m_s2);
            assert!(ab[0] != aa[0] && (ab[1] - aa[1] - 0.5).abs() < 0.2, "{aa:?} {ab:?}");
        }
    }

    #[test]
    fn new_sim_parameters_are_validated_by_name() {
        let refused = |name: &str, v: ParamValue| {
            let mut p = SimNodeParams::default();
            let r = p.set_one(name, &v).and_then(|()| p.validate());
            let msg = r.unwrap_err().to_string();
            assert!(msg.contains(name), "{name}: {msg}");
        };
        refused("sensors.gyro_bias_rad_s", ParamValue::DoubleArray(vec![0.0, 0.0]));
        refused("sensors.gyro_bias_rad_s", ParamValue::DoubleArray(vec![0.0, f64::NAN, 0.0]));
        refused("sensors.accel_bias_m_s2", ParamValue::DoubleArray(vec![f64::INFINITY, 0.0, 0.0]));
        refused("sensors.accel_noise_m_s2", ParamValue::Double(-0.1));
        refused("sensors.publish_orientation", ParamValue::Double(1.0));
        refused("scenario.yaw_turn_rate_rad_s", ParamValue::Double(f64::NAN));
        refused("scenario.yaw_turn_start_s", ParamValue::Double(-1.0));
        refused("scenario.yaw_turn_duration_s", ParamValue::Double(-5.0));
        refused("plant.mass_kg", ParamValue::DoubleArray(vec![0.0, -0.5, 0.0]));
        refused("plant.cg_offset_m", ParamValue::DoubleArray(vec![0.0; 8]));
        refused("plant.end_stop_stiffness_nm_per_rad", ParamValue::Double(-1.0));
        // A stop that the physics step cannot resolve.
        let mut p = SimNodeParams::default();
        p.plant.joint_upper_rad[2] = 1.0;
        p.plant.end_stop_stiffness_nm_per_rad = 1e8;
        let msg = p.validate().unwrap_err().to_string();
        assert!(msg.contains("plant.end_stop_stiffness_nm_per_rad") && msg.contains("physics_substeps"), "{msg}");
        p.plant.joint_upper_rad[2] = 1e9;
        assert!(p.validate().is_ok(), "no stop set: the stiffness is never used");
        let names: Vec<String> = SimNodeParams::default().describe().into_iter().map(|d| d.name).collect();
        for n in [
            "sensors.gyro_bias_rad_s",
            "sensors.accel_noise_m_s2",
            "sensors.accel_bias_m_s2",
            "sensors.publish_orientation",
            "scenario.yaw_turn_rate_rad_s",
            "scenario.yaw_turn_start_s",
            "scenario.yaw_turn_duration_s",
            "plant.initial_joint_angles_rad",
            "plant.mass_kg",
            "plant.cg_offset_m",
            "plant.joint_lower_rad",
            "plant.joint_upper_rad",
        ] {
            assert!(names.iter().any(|x| x == n), "{n} described");
        }
    }

    #[test]
    fn a_gravity_loaded_run_differs_from_the_balanced_one_only_when_unbalanced() {
        let mut balanced = with_faults(|_| {});
        let mut massive_but_centred = with_faults(|p| p.plant.mass_kg = [1.0, 1.0, 1.0]);
        let mut offset = with_faults(|p| {
            p.plant.mass_kg = [0.0, 0.0, 0.5];
            p.plant.cg_offset_m[6] = 0.005;
        });
        let a = run_for(&mut balanced, 200, [0.0; 3]);
        let b = run_for(&mut massive_but_centred, 200, [0.0; 3]);
        let c = run_for(&mut offset, 200, [0.0; 3]);
        assert_eq!(a[199].truth, b[199].truth, "mass at the rotation point changes nothing");
        assert!(c[199].truth.joint_position_rad[2] > a[199].truth.joint_position_rad[2] + 1e-5, "the nose drops");
    }

    /// Live parameters the node, not [`SimRuntime`], reads (each where it is
    /// used, from `params()`, so a live set applies): the lockstep
    /// hand-shake and message options.
    /// plant.initial_joint_angles_rad is the pose at t = 0: it applies
    /// from the next run (`~/run`, `~/reset`), not mid-run.
    const READ_BY_THE_NODE: [&str; 7] = [
        "plant.initial_joint_angles_rad",
        "publish_setpoints",
        "autostart",
        "effort_timeout_s",
        "resend_period_s",
        "effort_stale_s",
        "sensors.publish_orientation",
    ];

    /// What a run shows from sample 100 on (a live set there), 400 samples.
    fn fingerprint(p: &SimNodeParams, change: Option<&SimNodeParams>) -> Vec<String> {
        let mut rt = SimRuntime::new(p.clone()).unwrap();
        let mut out = Vec::new();
        for k in 0..500 {
            if k == 100
                && let Some(c) = change
            {
                rt.reconfigure(c.clone(), false).unwrap();
            }
            if k >= 100 {
                out.push(format!("{:?} {}", rt.sample(), rt.done()));
            }
            let w = 0.05 * (k as f64 * 0.05).sin();
            if rt.advance([w, -w, 0.5 * w]).is_err() {
                out.push("diverged".into());
                break;
            }
        }
        out
    }

    #[test]
    fn every_live_parameter_changes_the_run_when_set_during_it() {
        // Faults armed later in the run, so their times and sizes matter.
        let mut base = SimNodeParams {
            faults: Faults {
                dropout_start_s: 0.3,
                dropout_duration_s: 0.05,
                noise_burst_start_s: 0.3,
                noise_burst_duration_s: 0.1,
                noise_burst_rad_s: 0.01,
                stuck_gyro_axis: Some(0),
                stuck_gyro_start_s: 0.35,
                dead_motor: Some(1),
                dead_motor_start_s: 0.4,
            },
            ..SimNodeParams::default()
        };
        base.scenario.base_step_time_s = 0.35;
        base.scenario.base_step_rad_s = [0.05, 0.0, 0.02];
        (base.scenario.yaw_turn_rate_rad_s, base.scenario.yaw_turn_start_s) = (0.5, 0.3);
        base.scenario.yaw_turn_duration_s = 0.1;
        (base.scenario.vibration_hz, base.scenario.vibration_rad_s) = ([120.0; 3], [0.01; 3]);
        // Gravity acts (a mass off the axes), end stops are reached.
        base.plant.mass_kg = [0.3; 3];
        base.plant.cg_offset_m = [0.0, 0.0, 0.01, 0.0, 0.0, 0.01, 0.01, 0.0, 0.0];
        base.plant.joint_lower_rad = [-0.005; 3];
        base.plant.joint_upper_rad = [0.005; 3];
        base.scenario.command_axis = Some(gimbal_core::Axis::Pitch);
        base.validate().unwrap();
        let reference = fingerprint(&base, None);
        let words = ["none", "x", "y", "z", "pitch", "roll", "azimuth", "lockstep", "realtime"];
        let mut no_effect = Vec::new();
        for d in base.describe().into_iter().filter(|d| !d.read_only()) {
            if READ_BY_THE_NODE.contains(&d.name.as_str()) {
                continue;
            }
            let changed = gimbal_core::params::candidate_values(&d.value, &words).into_iter().find_map(|v| {
                let mut q = base.clone();
                q.set_one(&d.name, &v).ok()?;
                q.validate().ok()?;
                (fingerprint(&base, Some(&q)) != reference).then_some(v)
            });
            if changed.is_none() {
                no_effect.push(d.name);
            }
        }
        assert!(no_effect.is_empty(), "accepted live but no effect on the run: {no_effect:?}");
    }
}
