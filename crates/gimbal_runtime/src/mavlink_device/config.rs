//! The device's settings and their validation.

use super::MAV_COMP_ID_GIMBAL;

/// A device setting refused, naming the field and the value.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{field} = {value}: {reason}")]
pub struct DeviceConfigError {
    /// The setting.
    pub field: &'static str,
    /// The value as given.
    pub value: String,
    /// Why it is refused.
    pub reason: &'static str,
}

/// What the device is and how it reports.
#[derive(Debug, Clone, PartialEq)]
pub struct DeviceConfig {
    /// MAVLink system id (the vehicle's, normally 1).
    pub system_id: u8,
    /// MAVLink component id ([`MAV_COMP_ID_GIMBAL`] for the first gimbal).
    pub component_id: u8,
    /// GIMBAL_DEVICE_ATTITUDE_STATUS rate, Hz (MAVLink suggests about 5-10 Hz).
    pub status_rate_hz: f64,
    /// HEARTBEAT rate, Hz (1 Hz is the MAVLink norm).
    pub heartbeat_rate_hz: f64,
    /// Hardware roll range (MAVLink sign: positive rolling right), rad.
    pub roll_limits_rad: [f64; 2],
    /// Hardware pitch range (MAVLink sign: positive up, −π/2 is down), rad.
    pub pitch_limits_rad: [f64; 2],
    /// Hardware yaw range relative to the vehicle (positive right), rad;
    /// ±π or wider is reported as infinite yaw.
    pub yaw_limits_rad: [f64; 2],
    /// Without a message from a manager for this long, NO_MANAGER is
    /// reported, s.
    pub manager_timeout_s: f64,
    /// The controller's attitude or diagnostics older than this are a
    /// communication failure, s.
    pub input_timeout_s: f64,
}

impl Default for DeviceConfig {
    fn default() -> Self {
        Self {
            system_id: 1,
            component_id: MAV_COMP_ID_GIMBAL,
            status_rate_hz: 10.0,
            heartbeat_rate_hz: 1.0,
            roll_limits_rad: [-45f64.to_radians(), 45f64.to_radians()],
            pitch_limits_rad: [-90f64.to_radians(), 30f64.to_radians()],
            yaw_limits_rad: [-std::f64::consts::PI, std::f64::consts::PI],
            manager_timeout_s: 3.0,
            input_timeout_s: 0.5,
        }
    }
}

impl DeviceConfig {
    /// Checks every field.
    ///
    /// # Errors
    /// The first field out of range, with its value.
    pub fn validate(&self) -> Result<(), DeviceConfigError> {
        let err = |field, value: String, reason| Err(DeviceConfigError { field, value, reason });
        if self.system_id == 0 {
            return err("system_id", "0".into(), "must be 1..255 (0 is broadcast)");
        }
        if self.component_id == 0 {
            return err("component_id", "0".into(), "must be 1..255 (0 is broadcast)");
        }
        for (field, v) in [
            ("status_rate_hz", self.status_rate_hz),
            ("heartbeat_rate_hz", self.heartbeat_rate_hz),
            ("manager_timeout_s", self.manager_timeout_s),
            ("input_timeout_s", self.input_timeout_s),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return err(field, format!("{v}"), "must be finite and > 0");
            }
        }
        if self.status_rate_hz > 200.0 {
            return err("status_rate_hz", format!("{}", self.status_rate_hz), "must be at most 200 Hz");
        }
        for (field, [lo, hi], bound) in [
            ("roll_limits_rad", self.roll_limits_rad, std::f64::consts::PI),
            ("pitch_limits_rad", self.pitch_limits_rad, std::f64::consts::FRAC_PI_2),
            ("yaw_limits_rad", self.yaw_limits_rad, 1e9),
        ] {
            if !(lo.is_finite() && hi.is_finite() && lo < hi && lo >= -bound - 1e-12 && hi <= bound + 1e-12) {
                return err(field, format!("[{lo}, {hi}]"), "must be finite, lower < upper, within the axis' range");
            }
        }
        Ok(())
    }
}
