//! What the device reports: GIMBAL_DEVICE_INFORMATION, the failure
//! flags, GIMBAL_DEVICE_ATTITUDE_STATUS and HEARTBEAT.

use mavlink::dialects::common::{
    GIMBAL_DEVICE_ATTITUDE_STATUS_DATA, GIMBAL_DEVICE_INFORMATION_DATA, GimbalDeviceCapFlags, GimbalDeviceCapFlagsU16,
    GimbalDeviceErrorFlags, GimbalDeviceFlags, HEARTBEAT_DATA, MavAutopilot, MavMessage, MavModeFlag, MavState,
    MavType,
};
use mavlink::types::CharArray;
use nalgebra::{UnitQuaternion, Vector3};

use gimbal_core::geometry::attitude;

use super::{Device, YawFrame, flip_frd_flu, flip_vector, wrap_pi};

impl Device {
    /// GIMBAL_DEVICE_INFORMATION: names, limits, capabilities.
    #[must_use]
    pub fn information(&self, now_ns: i64) -> MavMessage {
        let c = &self.config;
        let infinite_yaw = c.yaw_limits_rad[1] - c.yaw_limits_rad[0] >= 2.0 * std::f64::consts::PI - 1e-9;
        let mut caps = GimbalDeviceCapFlags::GIMBAL_DEVICE_CAP_FLAGS_HAS_RETRACT
            | GimbalDeviceCapFlags::GIMBAL_DEVICE_CAP_FLAGS_HAS_NEUTRAL
            | GimbalDeviceCapFlags::GIMBAL_DEVICE_CAP_FLAGS_HAS_ROLL_AXIS
            | GimbalDeviceCapFlags::GIMBAL_DEVICE_CAP_FLAGS_HAS_ROLL_LOCK
            | GimbalDeviceCapFlags::GIMBAL_DEVICE_CAP_FLAGS_HAS_PITCH_AXIS
            | GimbalDeviceCapFlags::GIMBAL_DEVICE_CAP_FLAGS_HAS_PITCH_LOCK
            | GimbalDeviceCapFlags::GIMBAL_DEVICE_CAP_FLAGS_HAS_YAW_AXIS
            | GimbalDeviceCapFlags::GIMBAL_DEVICE_CAP_FLAGS_HAS_YAW_FOLLOW
            | GimbalDeviceCapFlags::GIMBAL_DEVICE_CAP_FLAGS_HAS_YAW_LOCK
            | GimbalDeviceCapFlags::GIMBAL_DEVICE_CAP_FLAGS_SUPPORTS_YAW_IN_EARTH_FRAME;
        if infinite_yaw {
            caps |= GimbalDeviceCapFlags::GIMBAL_DEVICE_CAP_FLAGS_SUPPORTS_INFINITE_YAW;
        }
        #[allow(clippy::cast_possible_truncation)]
        let f = |x: f64| x as f32;
        MavMessage::GIMBAL_DEVICE_INFORMATION(GIMBAL_DEVICE_INFORMATION_DATA {
            time_boot_ms: self.time_boot_ms(now_ns),
            vendor_name: CharArray::from("gimbal_fsmc"),
            model_name: CharArray::from("3-axis FSMC gimbal"),
            custom_name: CharArray::from(""),
            firmware_version: firmware_version(),
            hardware_version: 0,
            uid: 0,
            cap_flags: GimbalDeviceCapFlagsU16::from_bits_truncate((caps.bits() & 0xffff) as u16),
            custom_cap_flags: 0,
            roll_min: f(c.roll_limits_rad[0]),
            roll_max: f(c.roll_limits_rad[1]),
            pitch_min: f(c.pitch_limits_rad[0]),
            pitch_max: f(c.pitch_limits_rad[1]),
            yaw_min: if infinite_yaw { f32::NAN } else { f(c.yaw_limits_rad[0]) },
            yaw_max: if infinite_yaw { f32::NAN } else { f(c.yaw_limits_rad[1]) },
            gimbal_device_id: 0,
            cap_flags2: caps,
        })
    }

    /// The failure flags now: stale or missing controller inputs, the
    /// controller's own diagnosis, limits, no manager.
    #[must_use]
    pub fn failure_flags(&self, now_ns: i64) -> GimbalDeviceErrorFlags {
        let mut f = GimbalDeviceErrorFlags::empty();
        let timeout_ns = (self.config.input_timeout_s * 1e9) as i64;
        let fresh = |t: i64| now_ns - t <= timeout_ns;
        if !self.attitude.is_some_and(|(_, t)| fresh(t)) {
            f |= GimbalDeviceErrorFlags::GIMBAL_DEVICE_ERROR_FLAGS_COMMS_ERROR;
        }
        // Diagnostics come at about 1 Hz: allow three periods.
        match &self.diagnosis {
            Some(d) if now_ns - d.received_ns <= 3_000_000_000 + timeout_ns => {
                if d.level == 3 {
                    if d.message.contains("joint states") {
                        f |= GimbalDeviceErrorFlags::GIMBAL_DEVICE_ERROR_FLAGS_ENCODER_ERROR;
                    } else {
                        f |= GimbalDeviceErrorFlags::GIMBAL_DEVICE_ERROR_FLAGS_COMMS_ERROR;
                    }
                }
                if d.level == 2 {
                    f |= GimbalDeviceErrorFlags::GIMBAL_DEVICE_ERROR_FLAGS_SOFTWARE_ERROR;
                }
                if d.message.contains("soft joint limit") {
                    // The controller's order: azimuth (yaw), roll, pitch.
                    let flags = [
                        GimbalDeviceErrorFlags::GIMBAL_DEVICE_ERROR_FLAGS_AT_YAW_LIMIT,
                        GimbalDeviceErrorFlags::GIMBAL_DEVICE_ERROR_FLAGS_AT_ROLL_LIMIT,
                        GimbalDeviceErrorFlags::GIMBAL_DEVICE_ERROR_FLAGS_AT_PITCH_LIMIT,
                    ];
                    let list = d.message.rsplit('[').next().unwrap_or("");
                    for (k, word) in list.split(',').take(3).enumerate() {
                        if word.contains("true") {
                            f |= flags[k];
                        }
                    }
                }
            }
            _ => f |= GimbalDeviceErrorFlags::GIMBAL_DEVICE_ERROR_FLAGS_COMMS_ERROR,
        }
        let commanded = [
            GimbalDeviceErrorFlags::GIMBAL_DEVICE_ERROR_FLAGS_AT_ROLL_LIMIT,
            GimbalDeviceErrorFlags::GIMBAL_DEVICE_ERROR_FLAGS_AT_PITCH_LIMIT,
            GimbalDeviceErrorFlags::GIMBAL_DEVICE_ERROR_FLAGS_AT_YAW_LIMIT,
        ];
        for (k, flag) in commanded.into_iter().enumerate() {
            if self.limited[k] {
                f |= flag;
            }
        }
        let manager_timeout_ns = (self.config.manager_timeout_s * 1e9) as i64;
        if self.manager_ns.is_none_or(|t| now_ns - t > manager_timeout_ns) {
            f |= GimbalDeviceErrorFlags::GIMBAL_DEVICE_ERROR_FLAGS_NO_MANAGER;
        }
        f
    }

    /// GIMBAL_DEVICE_ATTITUDE_STATUS: the payload's attitude in the vehicle
    /// frame when the joint angles give the vehicle's heading (else in the
    /// earth frame), its angular velocity from successive attitudes, the
    /// flags in force and the failure flags.
    #[must_use]
    pub fn attitude_status(&self, now_ns: i64) -> MavMessage {
        let mut flags = GimbalDeviceFlags::GIMBAL_DEVICE_FLAGS_ROLL_LOCK
            | GimbalDeviceFlags::GIMBAL_DEVICE_FLAGS_PITCH_LOCK
            | GimbalDeviceFlags::GIMBAL_DEVICE_FLAGS_ACCEPTS_YAW_IN_EARTH_FRAME;
        if self.yaw_frame == YawFrame::Earth {
            flags |= GimbalDeviceFlags::GIMBAL_DEVICE_FLAGS_YAW_LOCK;
        }
        if self.retracted {
            flags |= GimbalDeviceFlags::GIMBAL_DEVICE_FLAGS_RETRACT;
        }
        if self.neutral {
            flags |= GimbalDeviceFlags::GIMBAL_DEVICE_FLAGS_NEUTRAL;
        }
        let (mut q_out, mut w_out, mut delta_yaw) = ([f32::NAN; 4], [f32::NAN; 3], f32::NAN);
        if let Some((q_ref, t)) = self.attitude {
            let w_ref = self.previous_attitude.and_then(|(q0, t0)| {
                let dt = (t - t0) as f64 * 1e-9;
                (dt > 1e-4 && dt < 1.0).then(|| attitude::log(&(q_ref * q0.inverse())) / dt)
            });
            // From the reference frame (FLU) to the frame reported (FRD).
            let (q_frd, w_frd) = match self.vehicle_yaw_rad() {
                Some(psi) => {
                    flags |= GimbalDeviceFlags::GIMBAL_DEVICE_FLAGS_YAW_IN_VEHICLE_FRAME;
                    let to_vehicle = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), -psi);
                    // The vehicle's heading from North (NED sign): North → ref, then ref → vehicle.
                    delta_yaw = wrap_pi(self.north_yaw_rad - psi) as f32;
                    (flip_frd_flu(&(to_vehicle * q_ref)), w_ref.map(|w| flip_vector((to_vehicle * w).into())))
                }
                None => {
                    flags |= GimbalDeviceFlags::GIMBAL_DEVICE_FLAGS_YAW_IN_EARTH_FRAME;
                    let north = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), self.north_yaw_rad);
                    (north * flip_frd_flu(&q_ref), w_ref.map(|w| flip_vector(w.into())))
                }
            };
            q_out = [q_frd.w as f32, q_frd.i as f32, q_frd.j as f32, q_frd.k as f32];
            if let Some(w) = w_frd {
                w_out = w.map(|x| x as f32);
            }
        }
        MavMessage::GIMBAL_DEVICE_ATTITUDE_STATUS(GIMBAL_DEVICE_ATTITUDE_STATUS_DATA {
            target_system: 0,
            target_component: 0,
            time_boot_ms: self.time_boot_ms(now_ns),
            flags,
            q: q_out,
            angular_velocity_x: w_out[0],
            angular_velocity_y: w_out[1],
            angular_velocity_z: w_out[2],
            failure_flags: self.failure_flags(now_ns),
            delta_yaw,
            delta_yaw_velocity: f32::NAN,
            gimbal_device_id: 0,
        })
    }

    /// HEARTBEAT as a gimbal: ACTIVE when stabilizing without failures,
    /// STANDBY when retracted or the controller is disabled, CRITICAL with
    /// a failure (other than having no manager yet).
    #[must_use]
    pub fn heartbeat(&self, now_ns: i64) -> MavMessage {
        let failures = self.failure_flags(now_ns) - GimbalDeviceErrorFlags::GIMBAL_DEVICE_ERROR_FLAGS_NO_MANAGER;
        let disabled = self.diagnosis.as_ref().and_then(|d| d.enabled) == Some(false);
        let status = if !failures.is_empty() {
            MavState::MAV_STATE_CRITICAL
        } else if self.retracted || disabled {
            MavState::MAV_STATE_STANDBY
        } else {
            MavState::MAV_STATE_ACTIVE
        };
        MavMessage::HEARTBEAT(HEARTBEAT_DATA {
            custom_mode: 0,
            mavtype: MavType::MAV_TYPE_GIMBAL,
            autopilot: MavAutopilot::MAV_AUTOPILOT_INVALID,
            base_mode: MavModeFlag::empty(),
            system_status: status,
            mavlink_version: 3,
        })
    }
}

/// This crate's version as MAVLink encodes firmware versions.
fn firmware_version() -> u32 {
    let part = |s: &str| s.parse::<u32>().unwrap_or(0) & 0xff;
    part(env!("CARGO_PKG_VERSION_MAJOR"))
        | part(env!("CARGO_PKG_VERSION_MINOR")) << 8
        | part(env!("CARGO_PKG_VERSION_PATCH")) << 16
}
