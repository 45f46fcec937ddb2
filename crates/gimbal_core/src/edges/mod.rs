//! The controller's edges to the hardware: how the IMU is mounted on the
//! payload, which way each motor driver counts, where its encoder's zero
//! is, and the start-up gyro calibration that gates enabling.
//!
//! Everything here is applied where the data enters or leaves the
//! controller runtime, so the controller itself only ever sees the payload
//! frame (REP-103, x along the camera's optical axis, z up when level) and
//! our joint convention (positive joint angle = positive rotation about the
//! joint's axis of `docs/design.md`, zero at the mechanical zero).

#[allow(unused_imports)]
use crate::prelude::*;

use nalgebra::{Rotation3, UnitQuaternion, Vector3};

use crate::params::{self, ParamError, Rule};

/// The edge parameters of `gimbal_controller`.
#[derive(Debug, Clone, PartialEq)]
pub struct EdgeParams {
    /// Whether the effort output is enabled at start (else zero effort until `~/enable`).
    pub start_enabled: bool,
    /// The IMU's attitude on the payload, REP-103 roll, pitch, yaw (R = Rz Ry Rx, IMU → payload), deg.
    pub imu_mounting_rpy_deg: [f64; 3],
    /// Sense of each motor driver (azimuth, roll, pitch): +1, or −1 if its torque and encoder are reversed.
    pub joint_direction: [f64; 3],
    /// Each driver's encoder reading (in its own sense) at our zero of the joint, rad.
    pub joint_zero_offset_rad: [f64; 3],
    /// Start-up gyro calibration (`calibration.*`).
    pub calibration: CalibrationParams,
}

crate::param_table! {
    EdgeParams {
        // `params/hardware.yaml` starts disabled.
        start_enabled = true => (
            "start_enabled", "", Rule::None,
            "effort output enabled at start (else zero effort until ~/enable)", read_only
        ),
        // Rates and accelerations are rotated by R, the orientation by R⁻¹
        // on the right.
        imu_mounting_rpy_deg = [0.0; 3] => (
            "imu.mounting_rpy_deg", "deg", Rule::Within(-360.0, 360.0),
            "the IMU's attitude on the payload, REP-103 roll, pitch, yaw (IMU to payload); gimbal_bringup prints it",
            read_only
        ),
        // Exactly ±1 (EdgeParams::validate).
        joint_direction = [1.0; 3] => (
            "joints.direction", "", Rule::Within(-1.0, 1.0),
            "each motor driver's sense (azimuth, roll, pitch): 1, or -1 if its torque and encoder are reversed",
            read_only
        ),
        joint_zero_offset_rad = [0.0; 3] => (
            "joints.zero_offset_rad", "rad", Rule::Within(-core::f64::consts::TAU, core::f64::consts::TAU),
            "each encoder's reading (driver's sense) at the joint's zero", read_only
        ),
        calibration => table,
    }
    check = EdgeParams::validate;
}

impl EdgeParams {
    /// Checks every field.
    ///
    /// # Errors
    /// [`ParamError`] naming the first bad field and its value.
    pub fn validate(&self) -> Result<(), ParamError> {
        for (i, &a) in self.imu_mounting_rpy_deg.iter().enumerate() {
            let name = format!("imu.mounting_rpy_deg[{i}]");
            params::require_finite(&name, a)?;
            if a.abs() > 360.0 {
                return Err(ParamError::invalid(&name, a, "must be within [-360, 360] degrees"));
            }
        }
        for (i, &d) in self.joint_direction.iter().enumerate() {
            if d != 1.0 && d != -1.0 {
                return Err(ParamError::invalid(&format!("joints.direction[{i}]"), d, "must be 1 or -1"));
            }
        }
        for (i, &o) in self.joint_zero_offset_rad.iter().enumerate() {
            let name = format!("joints.zero_offset_rad[{i}]");
            params::require_finite(&name, o)?;
            if o.abs() > core::f64::consts::TAU {
                return Err(ParamError::invalid(&name, o, "must be within [-2 pi, 2 pi] rad"));
            }
        }
        self.calibration.validate()
    }

    /// The IMU → payload rotation.
    #[must_use]
    pub fn mounting(&self) -> Mounting {
        Mounting::from_rpy_deg(self.imu_mounting_rpy_deg)
    }

    /// Driver joint angles → ours: d (q_driver − zero_offset), rad.
    #[must_use]
    pub fn joint_position_in(&self, driver_rad: [f64; 3]) -> [f64; 3] {
        if self.joint_direction == [1.0; 3] && self.joint_zero_offset_rad == [0.0; 3] {
            // Bit for bit the driver's values in the default set-up.
            return driver_rad;
        }
        core::array::from_fn(|i| self.joint_direction[i] * (driver_rad[i] - self.joint_zero_offset_rad[i]))
    }

    /// Driver joint rates → ours, rad/s.
    #[must_use]
    pub fn joint_velocity_in(&self, driver_rad_s: [f64; 3]) -> [f64; 3] {
        flip(&self.joint_direction, driver_rad_s)
    }

    /// Our joint torques → the drivers' sense, N·m.
    #[must_use]
    pub fn effort_out(&self, ours_nm: [f64; 3]) -> [f64; 3] {
        flip(&self.joint_direction, ours_nm)
    }
}

fn flip(direction: &[f64; 3], v: [f64; 3]) -> [f64; 3] {
    if *direction == [1.0; 3] { v } else { core::array::from_fn(|i| direction[i] * v[i]) }
}

/// How the IMU sits on the payload: the rotation R, IMU → payload.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Mounting {
    q: UnitQuaternion<f64>,
    identity: bool,
}

impl Mounting {
    /// From REP-103 roll, pitch, yaw in degrees.
    #[must_use]
    pub fn from_rpy_deg(rpy_deg: [f64; 3]) -> Self {
        let [r, p, y] = rpy_deg.map(f64::to_radians);
        Self { q: crate::geometry::attitude::from_euler(r, p, y), identity: rpy_deg == [0.0; 3] }
    }

    /// The rotation (IMU → payload, active).
    #[must_use]
    pub fn rotation(&self) -> UnitQuaternion<f64> {
        self.q
    }

    /// A vector in IMU axes (a rate, an acceleration) → payload axes.
    #[must_use]
    pub fn to_payload(&self, imu: [f64; 3]) -> [f64; 3] {
        if self.identity {
            return imu;
        }
        (self.q * Vector3::from(imu)).into()
    }

    /// A vector in payload axes → what the mounted IMU reads.
    #[must_use]
    pub fn to_imu(&self, payload: [f64; 3]) -> [f64; 3] {
        if self.identity {
            return payload;
        }
        self.q.inverse_transform_vector(&Vector3::from(payload)).into()
    }

    /// The IMU's orientation (IMU → reference, x, y, z, w) → the payload's:
    /// q_payload = q_imu R⁻¹.
    #[must_use]
    pub fn orientation_to_payload(&self, imu_xyzw: [f64; 4]) -> [f64; 4] {
        if self.identity {
            return imu_xyzw;
        }
        let q = nalgebra::Quaternion::new(imu_xyzw[3], imu_xyzw[0], imu_xyzw[1], imu_xyzw[2]);
        let p = UnitQuaternion::new_normalize(q) * self.q.inverse();
        [p.i, p.j, p.k, p.w]
    }

    /// The payload's orientation → the mounted IMU's: q_imu = q_payload R.
    #[must_use]
    pub fn orientation_to_imu(&self, payload: &UnitQuaternion<f64>) -> UnitQuaternion<f64> {
        if self.identity { *payload } else { payload * self.q }
    }
}

/// REP-103 roll, pitch, yaw (degrees) of a rotation matrix.
#[must_use]
pub fn rpy_deg_of(r: &Rotation3<f64>) -> [f64; 3] {
    crate::geometry::attitude::to_euler(&UnitQuaternion::from_rotation_matrix(r)).map(f64::to_degrees)
}

mod calibration;

pub use calibration::{BLOCK_S, CalibrationParams, CalibrationState, EnableRefused, GyroCalibration, Motion};

#[cfg(test)]
mod tests;
