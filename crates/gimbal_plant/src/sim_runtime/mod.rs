//! What `gimbal_sim` does, without ROS: the plant on its moving base, the
//! sensors, the scenario (base motion and, for experiments, the command
//! profile), advanced one period at a time.

use nalgebra::UnitQuaternion;

use crate::{Plant, SensorParams, Sensors, Signal, Simulator, sensors::Measurement, simulator::Sample};
use gimbal_core::params::{ParamError, Parameters};

use gimbal_core::time::s_to_ns;

mod faults;
mod hardware;
mod params;
mod scenario;

pub use faults::Faults;
use faults::{active_from, in_window};
pub use hardware::HardwareEmulation;
pub use params::{SimMode, SimNodeParams};
pub use scenario::{FLIGHT_PROFILE_S, FLIGHT_TURN, Profile, Scenario};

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
    /// The frame IMU's angular velocity (base axes): the base rate with
    /// `vehicle.gyro_noise_rad_s` and `vehicle.gyro_bias_rad_s`, rad/s.
    pub vehicle_gyro_rad_s: [f64; 3],
    /// The vehicle's position (world frame), m ([`Scenario::vehicle_position_m`]).
    pub vehicle_position_m: [f64; 3],
    /// The vehicle's velocity (world frame), m/s.
    pub vehicle_velocity_m_s: [f64; 3],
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
    /// The frame IMU on the base (`vehicle.gyro_*`).
    frame_imu: Sensors,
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
            frame_imu: Sensors::new(params.frame_imu_params()),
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
                    base_acceleration_m_s2: [0.0; 3],
                },
                imu_attitude: UnitQuaternion::identity(),
                command_rad_s: None,
                dropped: false,
                vehicle_gyro_rad_s: [0.0; 3],
                vehicle_position_m: [0.0; 3],
                vehicle_velocity_m_s: [0.0; 3],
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
        let vehicle_gyro_rad_s =
            self.frame_imu.measure(&Sample { payload_rate_rad_s: truth.base_rate_rad_s, ..truth }).gyro_rad_s;
        self.current = SimSample {
            vehicle_gyro_rad_s,
            vehicle_position_m: self.params.scenario.vehicle_position_m(t),
            vehicle_velocity_m_s: self.params.scenario.vehicle_velocity_m_s(t),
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
            if fresh.params.frame_imu_params() != self.params.frame_imu_params() {
                self.frame_imu = fresh.frame_imu;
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
mod tests;
