//! The hardware `gimbal_sim` emulates: a gimbal assembled differently from
//! the payload frame and our joint convention, as its drivers would report
//! it (what the controller's edge parameters undo).

use gimbal_core::params::{self, ParamError, Rule};

/// A gimbal assembled differently from the payload frame and our joint
/// convention, as its drivers would report it.
#[derive(Debug, Clone, PartialEq)]
pub struct HardwareEmulation {
    /// The IMU's attitude on the payload, REP-103 roll, pitch, yaw (it reports in its own axes), deg.
    pub imu_mounting_rpy_deg: [f64; 3],
    /// Each motor driver's sense (azimuth, roll, pitch): −1 = torque and encoder against our joint axis.
    pub motor_direction: [f64; 3],
    /// Each encoder's reading at our joint zero (in its driver's sense), rad.
    pub encoder_offset_rad: [f64; 3],
}

gimbal_core::param_table! {
    HardwareEmulation {
        imu_mounting_rpy_deg = [0.0; 3] => (
            "sensors.imu_mounting_rpy_deg", "deg", Rule::Within(-360.0, 360.0),
            "emulated hardware: the IMU's attitude on the payload, REP-103 roll, pitch, yaw (it reports in its own axes)",
            read_only
        ),
        // Exactly ±1 (HardwareEmulation::validate).
        motor_direction = [1.0; 3] => (
            "plant.motor_direction", "", Rule::Within(-1.0, 1.0),
            "emulated hardware: each motor driver's sense (azimuth, roll, pitch), 1 or -1 (reversed: torque and encoder)",
            read_only
        ),
        encoder_offset_rad = [0.0; 3] => (
            "sensors.encoder_offset_rad", "rad", Rule::Finite,
            "emulated hardware: each encoder's reading at the joint's zero", read_only
        ),
    }
    check = HardwareEmulation::validate;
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
