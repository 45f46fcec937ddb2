//! The bridge's parameters (start-up only) and their validation.

use gimbal_core::params::{ParamError, ParamSet, ParamValue, as_f64, as_f64_array, as_i64, as_string, as_string_array};
use gimbal_runtime::mavlink_device::{DeviceConfig, ManagerConfig};

/// Which part of the MAVLink gimbal protocol the bridge plays.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Role {
    /// The gimbal device, behind the autopilot's gimbal manager.
    Device,
    /// The gimbal manager and its device in one component.
    Manager,
}

/// The bridge's settings.
#[derive(Debug, Clone, PartialEq)]
pub struct BridgeParams {
    /// Device or manager.
    pub role: Role,
    /// The manager's settings (used with [`Role::Manager`]).
    pub manager: ManagerConfig,
    /// Where MAVLink is spoken (`udpin:`, `udpout:`, `serial:`).
    pub mavlink_url: String,
    /// The controller node's full name.
    pub controller: String,
    /// Joint names in `joint_states` (azimuth, roll, pitch).
    pub joints: [String; 3],
    /// The device.
    pub device: DeviceConfig,
}

impl Default for BridgeParams {
    fn default() -> Self {
        Self {
            role: Role::Device,
            manager: ManagerConfig::default(),
            mavlink_url: "udpin:0.0.0.0:14570".into(),
            controller: "/gimbal_controller".into(),
            joints: ["azimuth_joint".into(), "roll_joint".into(), "pitch_joint".into()],
            device: DeviceConfig::default(),
        }
    }
}

impl BridgeParams {
    /// The defaults with `set` applied; every name must be known.
    ///
    /// # Errors
    /// The parameter and its value: unknown names, wrong types, out of range.
    pub fn from_overrides(set: &ParamSet) -> Result<Self, ParamError> {
        let mut p = Self::default();
        let id = |name: &str, v: &ParamValue| -> Result<u8, ParamError> {
            let x = as_i64(name, v)?;
            u8::try_from(x)
                .ok()
                .filter(|&x| x > 0)
                .ok_or_else(|| ParamError::invalid(name, x, "must be 1..255 (0 is broadcast)"))
        };
        let deg2 = |name: &str, v: &ParamValue| -> Result<[f64; 2], ParamError> {
            Ok(as_f64_array::<2>(name, v)?.map(f64::to_radians))
        };
        for (name, v) in set.iter() {
            match name {
                "mavlink_url" => {
                    let s = as_string(name, v)?;
                    let known = ["udpin:", "udpout:", "udpbcast:", "tcpin:", "tcpout:", "serial:"];
                    if !known.iter().any(|k| s.starts_with(k)) {
                        return Err(ParamError::invalid(name, &s, format!("must start with one of {known:?}")));
                    }
                    p.mavlink_url = s;
                }
                "controller" => {
                    let s = as_string(name, v)?;
                    if !s.starts_with('/') || s.len() < 2 || s.ends_with('/') {
                        return Err(ParamError::invalid(
                            name,
                            &s,
                            "must be a node's full name, e.g. /gimbal_controller",
                        ));
                    }
                    p.controller = s;
                }
                "joints" => {
                    let j = as_string_array(name, v)?;
                    p.joints = <[String; 3]>::try_from(j.clone()).map_err(|_| {
                        ParamError::invalid(name, format!("{j:?}"), "expected three joint names (azimuth, roll, pitch)")
                    })?;
                }
                "system_id" => p.device.system_id = id(name, v)?,
                "component_id" => p.device.component_id = id(name, v)?,
                "status_rate_hz" => p.device.status_rate_hz = as_f64(name, v)?,
                "heartbeat_rate_hz" => p.device.heartbeat_rate_hz = as_f64(name, v)?,
                "roll_limits_deg" => p.device.roll_limits_rad = deg2(name, v)?,
                "pitch_limits_deg" => p.device.pitch_limits_rad = deg2(name, v)?,
                "yaw_limits_deg" => p.device.yaw_limits_rad = deg2(name, v)?,
                "manager_timeout_s" => p.device.manager_timeout_s = as_f64(name, v)?,
                "role" => {
                    p.role = match as_string(name, v)?.as_str() {
                        "device" => Role::Device,
                        "manager" => Role::Manager,
                        other => return Err(ParamError::invalid(name, other, "must be device or manager")),
                    }
                }
                "manual_rate_deg_s" => p.manager.manual_rate_rad_s = as_f64(name, v)?.to_radians(),
                "manager_status_rate_hz" => p.manager.status_rate_hz = as_f64(name, v)?,
                "position_timeout_s" => p.manager.position_timeout_s = as_f64(name, v)?,
                "vehicle_odometry" => {
                    p.manager.publish_odometry = match as_string(name, v)?.as_str() {
                        "subscribe" => false,
                        "publish" => true,
                        other => return Err(ParamError::invalid(name, other, "must be subscribe or publish")),
                    }
                }
                "input_timeout_s" => p.device.input_timeout_s = as_f64(name, v)?,
                "use_sim_time" => {}
                _ => {
                    return Err(ParamError::invalid(
                        name,
                        v.describe_for_error(),
                        "unknown parameter of gimbal_mavlink (see `ros2 run gimbal_fsmc gimbal_mavlink --help` in the README)",
                    ));
                }
            }
        }
        if p.manager.publish_odometry && p.role != Role::Manager {
            return Err(ParamError::invalid(
                "vehicle_odometry",
                "publish",
                "is for role: manager (the device publishes the autopilot's attitude on it anyway)",
            ));
        }
        p.device.validate().and_then(|()| p.manager.validate()).map_err(|e| {
            let field = match e.field {
                f @ ("roll_limits_rad" | "pitch_limits_rad" | "yaw_limits_rad") => f.replace("_rad", "_deg"),
                "manual_rate_rad_s" => "manual_rate_deg_s".to_owned(),
                f => f.to_owned(),
            };
            let value = match e.field {
                "manual_rate_rad_s" => {
                    e.value.parse::<f64>().map_or(e.value.clone(), |x| format!("{}", x.to_degrees()))
                }
                _ => e.value,
            };
            ParamError::invalid(&field, value, e.reason)
        })?;
        Ok(p)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parameters_are_validated_with_the_name() {
        let mut s = ParamSet::new();
        s.insert("pitch_limits_deg", ParamValue::DoubleArray(vec![-120.0, 30.0]));
        let e = BridgeParams::from_overrides(&s).unwrap_err().to_string();
        assert!(e.contains("pitch_limits_deg"), "{e}");
        let mut s = ParamSet::new();
        s.insert("mavlink_url", ParamValue::String("com1".into()));
        assert!(BridgeParams::from_overrides(&s).unwrap_err().to_string().contains("mavlink_url"));
        let mut s = ParamSet::new();
        s.insert("component_id", ParamValue::Integer(300));
        assert!(BridgeParams::from_overrides(&s).unwrap_err().to_string().contains("component_id"));
        let mut s = ParamSet::new();
        s.insert("pitch_limit", ParamValue::Double(1.0));
        assert!(BridgeParams::from_overrides(&s).unwrap_err().to_string().contains("unknown parameter"));
        let mut s = ParamSet::new();
        s.insert("status_rate_hz", ParamValue::Integer(20));
        s.insert("controller", ParamValue::String("/gimbal/gimbal_controller".into()));
        let p = BridgeParams::from_overrides(&s).unwrap();
        assert_eq!((p.device.status_rate_hz, p.controller.as_str()), (20.0, "/gimbal/gimbal_controller"));
        assert_eq!(p.role, Role::Device);
        let mut s = ParamSet::new();
        s.insert("role", ParamValue::String("manager".into()));
        s.insert("manual_rate_deg_s", ParamValue::Double(45.0));
        let p = BridgeParams::from_overrides(&s).unwrap();
        assert_eq!(p.role, Role::Manager);
        assert!((p.manager.manual_rate_rad_s - 45f64.to_radians()).abs() < 1e-12);
        let mut s = ParamSet::new();
        s.insert("vehicle_odometry", ParamValue::String("publish".into()));
        let e = BridgeParams::from_overrides(&s).unwrap_err().to_string();
        assert!(e.contains("vehicle_odometry") && e.contains("role: manager"), "{e}");
        s.insert("role", ParamValue::String("manager".into()));
        assert!(BridgeParams::from_overrides(&s).unwrap().manager.publish_odometry);
        let mut s = ParamSet::new();
        s.insert("role", ParamValue::String("autopilot".into()));
        assert!(BridgeParams::from_overrides(&s).unwrap_err().to_string().contains("role"));
        let mut s = ParamSet::new();
        s.insert("manual_rate_deg_s", ParamValue::Double(-5.0));
        let e = BridgeParams::from_overrides(&s).unwrap_err().to_string();
        assert!(e.contains("manual_rate_deg_s") && e.contains("-5"), "{e}");
    }
}
