//! The plant on its base, advanced one control period at a time with the
//! drive torque held (zero-order hold) over RK4 substeps.

use nalgebra::{UnitQuaternion, Vector3};

use crate::plant::{JointSinCos, Plant, PlantError, PlantState};
use crate::signal::BaseMotion;
use gimbal_core::geometry::kinematics::payload_in_base;

/// Why a simulator could not be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SimulatorError {
    /// The control period is not finite and > 0.
    #[error("control period = {0} s: must be finite and > 0")]
    Period(f64),
    /// Zero physics substeps.
    #[error("physics substeps = {0}: must be >= 1")]
    Substeps(u32),
}

/// The true state at one sample time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    /// Simulated time, s.
    pub t_s: f64,
    /// True payload inertial rate ω_E (x, y, z) in the pitch frame, rad/s.
    pub payload_rate_rad_s: [f64; 3],
    /// Base rate ω_B (x, y, z) in the base frame, rad/s.
    pub base_rate_rad_s: [f64; 3],
    /// Joint angles (azimuth, roll, pitch), rad.
    pub joint_position_rad: [f64; 3],
    /// Joint rates (azimuth, roll, pitch), rad/s.
    pub joint_velocity_rad_s: [f64; 3],
    /// Attitude of the payload (pitch frame) in the reference frame (active,
    /// payload → reference; z up, yaw 0 at the start of the run).
    pub payload_attitude: UnitQuaternion<f64>,
    /// Attitude of the base in the reference frame (active, base →
    /// reference), integrated from ω_B; identity (level, yaw 0) at t = 0.
    pub base_attitude: UnitQuaternion<f64>,
    /// The vehicle's linear acceleration in the reference frame (z up),
    /// m/s²: its lateral acceleration turned by its heading.
    pub base_acceleration_m_s2: [f64; 3],
}

/// Plant + base motion + fixed-step time keeping.
#[derive(Debug, Clone)]
pub struct Simulator {
    plant: Plant,
    base: BaseMotion,
    state: PlantState,
    base_attitude: UnitQuaternion<f64>,
    step: u64,
    period_s: f64,
    substeps: u32,
    /// Time and step count when the period last changed (0, 0 from the start).
    epoch_s: f64,
    epoch_step: u64,
}

impl Simulator {
    /// A simulator at t = 0 with the joints at the plant's
    /// `initial_joint_angles_rad` (default 0), the payload inertially still
    /// and the base level (attitude identity).
    ///
    /// # Errors
    /// [`SimulatorError`] for a bad period or substep count.
    pub fn new(plant: Plant, base: BaseMotion, period_s: f64, substeps: u32) -> Result<Self, SimulatorError> {
        if !(period_s.is_finite() && period_s > 0.0) {
            return Err(SimulatorError::Period(period_s));
        }
        if substeps == 0 {
            return Err(SimulatorError::Substeps(substeps));
        }
        let (wb, _) = base.rate_and_acceleration(0.0);
        let q = Vector3::from(plant.params().initial_joint_angles_rad);
        let state = PlantState { q, qd: plant.still_payload_rates(&q, &wb) };
        Ok(Self {
            plant,
            base,
            state,
            base_attitude: UnitQuaternion::identity(),
            step: 0,
            period_s,
            substeps,
            epoch_s: 0.0,
            epoch_step: 0,
        })
    }

    /// Time of the current sample, s (computed from the step count, so it never drifts).
    #[must_use]
    pub fn time_s(&self) -> f64 {
        self.epoch_s + (self.step - self.epoch_step) as f64 * self.period_s
    }

    /// Replaces the plant's parameters from now on; the joint state and
    /// time are kept (a live `plant.*` set).
    pub fn set_plant(&mut self, plant: Plant) {
        self.plant = plant;
    }

    /// A new period and substep count from now on; time continues from the
    /// current sample (a live `rate_hz` / `physics_substeps` set).
    ///
    /// # Errors
    /// [`SimulatorError`] for a bad period or substep count; nothing changes then.
    pub fn set_timing(&mut self, period_s: f64, substeps: u32) -> Result<(), SimulatorError> {
        if !(period_s.is_finite() && period_s > 0.0) {
            return Err(SimulatorError::Period(period_s));
        }
        if substeps == 0 {
            return Err(SimulatorError::Substeps(substeps));
        }
        self.epoch_s = self.time_s();
        self.epoch_step = self.step;
        self.period_s = period_s;
        self.substeps = substeps;
        Ok(())
    }

    /// Index of the current sample.
    #[must_use]
    pub fn step_index(&self) -> u64 {
        self.step
    }

    /// Control period, s.
    #[must_use]
    pub fn period_s(&self) -> f64 {
        self.period_s
    }

    /// The plant.
    #[must_use]
    pub fn plant(&self) -> &Plant {
        &self.plant
    }

    /// The joint state.
    #[must_use]
    pub fn state(&self) -> &PlantState {
        &self.state
    }

    /// The base attitude (active, base → reference frame).
    #[must_use]
    pub fn base_attitude(&self) -> &UnitQuaternion<f64> {
        &self.base_attitude
    }

    /// Replaces the base motion (e.g. a fault injection's sudden step).
    pub fn set_base_motion(&mut self, base: BaseMotion) {
        self.base = base;
    }

    /// The true state now.
    #[must_use]
    pub fn sample(&self) -> Sample {
        let t = self.time_s();
        let (wb, _) = self.base.rate_and_acceleration(t);
        let we = self.plant.payload_rate(&self.state, &wb);
        Sample {
            t_s: t,
            payload_rate_rad_s: we.into(),
            base_rate_rad_s: wb.into(),
            joint_position_rad: self.state.q.into(),
            joint_velocity_rad_s: self.state.qd.into(),
            payload_attitude: self.base_attitude * payload_in_base(&self.state.q),
            base_attitude: self.base_attitude,
            base_acceleration_m_s2: self.base_acceleration(t),
        }
    }

    /// The base's linear acceleration at `t` in the reference frame, m/s².
    fn base_acceleration(&self, t: f64) -> [f64; 3] {
        let lateral = self.base.lateral_m_s2.value(t);
        if lateral == 0.0 {
            return [0.0; 3];
        }
        // Left of the heading: the base's x axis projected on the horizon, turned by +90°.
        let x = self.base_attitude * Vector3::x();
        let heading = x.y.atan2(x.x);
        [-lateral * heading.sin(), lateral * heading.cos(), 0.0]
    }

    /// Advances one control period with `drive_nm` (azimuth, roll, pitch) held.
    ///
    /// # Errors
    /// [`PlantError`] if the torque is not finite or the state diverges; the
    /// state and time are then unchanged.
    pub fn advance(&mut self, drive_nm: [f64; 3]) -> Result<(), PlantError> {
        let h = self.period_s / f64::from(self.substeps);
        let t0 = self.time_s();
        let drive = Vector3::from(drive_nm);
        let (mut s, mut att) = (self.state, self.base_attitude);
        // One sin_cos of the joints per period; the substeps carry it.
        let mut sc = JointSinCos::of(&s);
        for i in 0..self.substeps {
            self.plant.step_rk4_carrying(&mut s, &mut att, &mut sc, t0 + f64::from(i) * h, h, &drive, &self.base)?;
        }
        self.state = s;
        self.base_attitude = att;
        self.step += 1;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::PlantParams;

    #[test]
    fn start_pose_begins_inertially_still() {
        let q0 = [0.3, -0.4, -1.2];
        let plant = Plant::new(PlantParams { initial_joint_angles_rad: q0, ..PlantParams::default() }).unwrap();
        let sim = Simulator::new(plant, BaseMotion::paper(), 1e-3, 10).unwrap();
        let s = sim.sample();
        assert_eq!(s.joint_position_rad, q0);
        assert!(Vector3::from(s.payload_rate_rad_s).norm() < 1e-15, "{:?}", s.payload_rate_rad_s);
        assert!(Vector3::from(s.base_rate_rad_s).norm() > 0.1, "the base moves");
        assert_eq!(s.payload_attitude, payload_in_base(&Vector3::from(q0)));
        assert_eq!(s.base_attitude, UnitQuaternion::identity());
    }

    #[test]
    fn payload_attitude_is_the_base_attitude_composed_with_the_joints() {
        let mut sim =
            Simulator::new(Plant::new(PlantParams::default()).unwrap(), BaseMotion::paper(), 1e-3, 10).unwrap();
        for _ in 0..300 {
            sim.advance([0.05, -0.03, 0.02]).unwrap();
        }
        let s = sim.sample();
        assert!(s.base_attitude.angle() > 1e-3, "the base has turned");
        let composed = s.base_attitude * payload_in_base(&Vector3::from(s.joint_position_rad));
        assert!(s.payload_attitude.angle_to(&composed) < 1e-15);
    }
}
