//! All `gimbal_sim` parameters, one table: the node's own, the sensors',
//! and the sub-tables of the emulated hardware, the scenario, the faults
//! and the plant.

use gimbal_core::params::{ParamError, Rule, Table};

use super::{Faults, HardwareEmulation, Scenario};
use crate::{PlantParams, SensorParams};

/// Mixed into `seed` for the frame IMU's noise stream.
const FRAME_IMU_SEED: u64 = 0xf4a3_e1a0;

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

/// All `gimbal_sim` parameters.
#[derive(Debug, Clone, PartialEq)]
pub struct SimNodeParams {
    /// The plant (`plant.*`).
    pub plant: PlantParams,
    /// Lockstep or real time.
    pub mode: SimMode,
    /// Sample rate: one lockstep step, and the IMU and joint-state rate in real time, Hz.
    pub rate_hz: f64,
    /// RK4 substeps per period.
    pub physics_substeps: u32,
    /// Names of the azimuth, roll and pitch joints.
    pub joints: [String; 3],
    /// Gyro white noise RMS, rad/s.
    pub gyro_noise_rad_s: f64,
    /// Encoder resolution (0 = exact), rad.
    pub encoder_resolution_rad: f64,
    /// Noise seed.
    pub seed: i64,
    /// Gyro bias (x, y, z), rad/s.
    pub gyro_bias_rad_s: [f64; 3],
    /// Accelerometer white noise, standard deviation per sample, m/s².
    pub accel_noise_m_s2: f64,
    /// Accelerometer bias (x, y, z), m/s².
    pub accel_bias_m_s2: [f64; 3],
    /// Fill `imu.orientation` with the true attitude (else REP-145's "none", `covariance[0]` = −1).
    pub publish_orientation: bool,
    /// Rate of `vehicle/imu` (the vehicle's attitude, rate and specific force, as an autopilot streams them; 0: off), Hz.
    pub vehicle_rate_hz: f64,
    /// White noise RMS of the frame IMU's angular velocity on `vehicle/imu`, rad/s.
    pub vehicle_gyro_noise_rad_s: f64,
    /// Bias (x, y, z) of the frame IMU's angular velocity on `vehicle/imu`, rad/s.
    pub vehicle_gyro_bias_rad_s: [f64; 3],
    /// The scenario (`scenario.*`).
    pub scenario: Scenario,
    /// Rate of the per-field truth topics (0: every sample), Hz.
    pub truth_topics_rate_hz: f64,
    /// Publish the scenario's command (if it has one) on `setpoint/rate` with each sample.
    pub publish_setpoints: bool,
    /// Lockstep: start running at launch; otherwise wait for `~/run`.
    pub autostart: bool,
    /// Lockstep: give up on a sample whose effort has not come back after this long (wall), s.
    pub effort_timeout_s: f64,
    /// Lockstep: publish the current sample again after this long without its effort, s.
    pub resend_period_s: f64,
    /// Real time: apply zero torque when no effort arrived for this long, s.
    pub effort_stale_s: f64,
    /// Actuation delay: the effort of a sample is applied this much later (rounded to periods), s.
    pub actuation_delay_s: f64,
    /// Injected faults (`faults.*`).
    pub faults: Faults,
    /// How the emulated hardware is put together (a rotated IMU, reversed motors, encoder offsets).
    pub hardware: HardwareEmulation,
}

gimbal_core::param_table! {
    SimNodeParams {
        mode = SimMode::Lockstep => (
            "mode", "", Rule::None,
            "lockstep (owns /clock, one period per effort) | realtime (wall-clock physics, latest effort)", read_only
        ),
        rate_hz = 1000.0 => (
            "rate_hz", "Hz", Rule::AboveUpTo(0.0, 20_000.0),
            "sample rate: one lockstep step, the IMU and joint-state rate"
        ),
        physics_substeps = 10 => ("physics_substeps", "", Rule::Int(1, 1000), "RK4 substeps per sample period"),
        joints = ["azimuth_joint", "roll_joint", "pitch_joint"].map(String::from) => (
            "joints", "", Rule::Names, "names of the azimuth, roll and pitch joints", read_only
        ),
        gyro_noise_rad_s = 0.0 => ("sensors.gyro_noise_rad_s", "rad/s", Rule::NonNegative, "gyro white noise RMS"),
        encoder_resolution_rad = SensorParams::default().encoder_resolution_rad => (
            "sensors.encoder_resolution_rad", "rad", Rule::NonNegative,
            "encoder resolution (0: exact; default the paper's 360/2^19 °)"
        ),
        seed = 0 => ("sensors.seed", "", Rule::None, "noise seed"),
        gyro_bias_rad_s = [0.0; 3] => ("sensors.gyro_bias_rad_s", "rad/s", Rule::Finite, "gyro bias (x, y, z)"),
        accel_noise_m_s2 = 0.0 => (
            "sensors.accel_noise_m_s2", "m/s²", Rule::NonNegative,
            "accelerometer white noise, standard deviation per sample (its own random stream)"
        ),
        accel_bias_m_s2 = [0.0; 3] => ("sensors.accel_bias_m_s2", "m/s²", Rule::Finite, "accelerometer bias (x, y, z)"),
        publish_orientation = false => (
            "sensors.publish_orientation", "", Rule::None,
            "imu.orientation carries the IMU's true attitude (else orientation_covariance[0] = -1: none)"
        ),
        // ArduPilot streams AUTOPILOT_STATE_FOR_GIMBAL_DEVICE at 50 Hz.
        vehicle_rate_hz = 50.0 => (
            "vehicle.rate_hz", "Hz", Rule::NonNegative,
            "rate of vehicle/imu: the vehicle's true attitude and specific force, the frame IMU's rate (0: off; at most one per sample)"
        ),
        // A MEMS gyro's 0.005 °/s/√Hz sampled at 1 kHz: 0.11 °/s RMS.
        vehicle_gyro_noise_rad_s = 0.002 => (
            "vehicle.gyro_noise_rad_s", "rad/s", Rule::NonNegative,
            "white noise RMS of the frame IMU's angular velocity on vehicle/imu (its own stream, from seed)"
        ),
        vehicle_gyro_bias_rad_s = [0.0; 3] => (
            "vehicle.gyro_bias_rad_s", "rad/s", Rule::Finite,
            "bias (x, y, z) of the frame IMU's angular velocity on vehicle/imu"
        ),
        hardware => table,
        scenario => table,
        truth_topics_rate_hz = 0.0 => (
            "truth.topics_rate_hz", "Hz", Rule::NonNegative,
            "rate of the per-field truth topics (~/truth/payload_rate, ~/truth/camera_axis, ...): 0 every sample; ~/truth is always every sample"
        ),
        publish_setpoints = true => (
            "publish_setpoints", "", Rule::None, "publish the scenario's command on setpoint/rate with each sample"
        ),
        autostart = true => ("autostart", "", Rule::None, "lockstep: run at launch (else wait for ~/run)"),
        effort_timeout_s = 5.0 => (
            "effort_timeout_s", "s", Rule::Positive,
            "lockstep: give up on a sample whose effort has not come back after this long (wall)"
        ),
        // Lost best-effort packets, late joiners.
        resend_period_s = 0.05 => (
            "resend_period_s", "s", Rule::Positive, "lockstep: publish an unanswered sample again after this long"
        ),
        effort_stale_s = 0.1 => (
            "effort_stale_s", "s", Rule::Positive, "real time: zero torque after no effort for this long"
        ),
        // Transport and scheduling latency of a real loop (a real-time loop
        // on one host shows one to two periods).
        actuation_delay_s = 0.0 => (
            "faults.actuation_delay_s", "s", Rule::Within(0.0, 0.1),
            "fault: apply each effort this much later (rounded to periods)"
        ),
        faults => table,
        plant => table,
    }
    check = SimNodeParams::check_rules;
}

impl SimNodeParams {
    /// The period, s.
    #[must_use]
    pub fn period_s(&self) -> f64 {
        1.0 / self.rate_hz
    }

    /// Whether sample `index` carries the per-field truth topics: every
    /// rate_hz / truth.topics_rate_hz samples (every sample at 0).
    #[must_use]
    pub fn publishes_truth_topics(&self, index: u64) -> bool {
        self.truth_topics_rate_hz <= 0.0
            || index.is_multiple_of((self.rate_hz / self.truth_topics_rate_hz).round().max(1.0) as u64)
    }

    /// Whether sample `index` carries `vehicle/imu`: every rate_hz /
    /// vehicle.rate_hz samples (at most every sample; never at rate 0).
    #[must_use]
    pub fn publishes_vehicle(&self, index: u64) -> bool {
        self.vehicle_rate_hz > 0.0
            && index.is_multiple_of((self.rate_hz / self.vehicle_rate_hz).round().max(1.0) as u64)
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

    pub(super) fn sensor_params(&self) -> SensorParams {
        SensorParams {
            gyro_noise_rad_s: self.gyro_noise_rad_s,
            encoder_resolution_rad: self.encoder_resolution_rad,
            seed: self.seed as u64,
            gyro_bias_rad_s: self.gyro_bias_rad_s,
            accel_noise_m_s2: self.accel_noise_m_s2,
            accel_bias_m_s2: self.accel_bias_m_s2,
        }
    }

    /// The frame IMU on the base: the base rate with its own noise and bias,
    /// on its own noise stream (the payload sensors' stay as they are).
    pub(super) fn frame_imu_params(&self) -> SensorParams {
        SensorParams {
            gyro_noise_rad_s: self.vehicle_gyro_noise_rad_s,
            encoder_resolution_rad: 0.0,
            seed: (self.seed as u64) ^ FRAME_IMU_SEED,
            gyro_bias_rad_s: self.vehicle_gyro_bias_rad_s,
            accel_noise_m_s2: 0.0,
            accel_bias_m_s2: [0.0; 3],
        }
    }

    fn check_rules(&self) -> Result<(), ParamError> {
        Table::check(&self.plant)?;
        self.hardware.validate()?;
        let s = &self.scenario;
        if s.accelerates()
            && self
                .plant
                .mass_kg
                .iter()
                .zip(self.plant.cg_offset_m.chunks(3))
                .any(|(m, c)| *m > 0.0 && c.iter().any(|x| *x != 0.0))
        {
            return Err(ParamError::invalid(
                "scenario",
                "flight",
                "the vehicle's acceleration is not modelled on unbalanced frames (plant.mass_kg with plant.cg_offset_m): balance them, or set flight.scale to 0",
            ));
        }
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
