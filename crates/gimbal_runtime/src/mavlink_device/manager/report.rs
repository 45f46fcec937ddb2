//! What the manager reports: GIMBAL_MANAGER_STATUS and
//! GIMBAL_MANAGER_INFORMATION, and the device's status and heartbeat.

use mavlink::dialects::common::{
    GIMBAL_MANAGER_INFORMATION_DATA, GIMBAL_MANAGER_STATUS_DATA, GimbalManagerCapFlags, GimbalManagerFlags, MavMessage,
};

use super::Manager;
use crate::mavlink_device::YawFrame;

impl Manager {
    /// The flags in force, as GIMBAL_MANAGER_STATUS reports them.
    #[must_use]
    pub fn flags(&self) -> GimbalManagerFlags {
        let mut f = GimbalManagerFlags::GIMBAL_MANAGER_FLAGS_ROLL_LOCK
            | GimbalManagerFlags::GIMBAL_MANAGER_FLAGS_PITCH_LOCK
            | GimbalManagerFlags::GIMBAL_MANAGER_FLAGS_ACCEPTS_YAW_IN_EARTH_FRAME;
        f |= match self.device.yaw_frame {
            YawFrame::Earth => {
                GimbalManagerFlags::GIMBAL_MANAGER_FLAGS_YAW_LOCK
                    | GimbalManagerFlags::GIMBAL_MANAGER_FLAGS_YAW_IN_EARTH_FRAME
            }
            YawFrame::Vehicle => GimbalManagerFlags::GIMBAL_MANAGER_FLAGS_YAW_IN_VEHICLE_FRAME,
        };
        if self.device.retracted {
            f |= GimbalManagerFlags::GIMBAL_MANAGER_FLAGS_RETRACT;
        }
        if self.device.neutral {
            f |= GimbalManagerFlags::GIMBAL_MANAGER_FLAGS_NEUTRAL;
        }
        f
    }

    /// GIMBAL_MANAGER_STATUS: the flags in force and who holds control.
    #[must_use]
    pub fn status(&self, now_ns: i64) -> MavMessage {
        MavMessage::GIMBAL_MANAGER_STATUS(GIMBAL_MANAGER_STATUS_DATA {
            time_boot_ms: self.device.time_boot_ms(now_ns),
            flags: self.flags(),
            gimbal_device_id: self.device.config.component_id,
            primary_control_sysid: self.control.primary.0,
            primary_control_compid: self.control.primary.1,
            secondary_control_sysid: self.control.secondary.0,
            secondary_control_compid: self.control.secondary.1,
        })
    }

    /// GIMBAL_MANAGER_INFORMATION: the device's capabilities and limits,
    /// and pointing at a global location.
    #[must_use]
    pub fn information(&self, now_ns: i64) -> MavMessage {
        let MavMessage::GIMBAL_DEVICE_INFORMATION(i) = self.device.information(now_ns) else {
            unreachable!("Device::information returns GIMBAL_DEVICE_INFORMATION")
        };
        // The device's capability bits 0-12 mean the same for a manager.
        let caps = GimbalManagerCapFlags::from_bits_truncate(i.cap_flags2.bits() & 0x1fff)
            | GimbalManagerCapFlags::GIMBAL_MANAGER_CAP_FLAGS_CAN_POINT_LOCATION_GLOBAL;
        MavMessage::GIMBAL_MANAGER_INFORMATION(GIMBAL_MANAGER_INFORMATION_DATA {
            time_boot_ms: i.time_boot_ms,
            cap_flags: caps,
            roll_min: i.roll_min,
            roll_max: i.roll_max,
            pitch_min: i.pitch_min,
            pitch_max: i.pitch_max,
            yaw_min: i.yaw_min,
            yaw_max: i.yaw_max,
            gimbal_device_id: self.device.config.component_id,
        })
    }

    /// The device's GIMBAL_DEVICE_ATTITUDE_STATUS (this component is its
    /// own manager, so NO_MANAGER is never reported).
    pub fn attitude_status(&mut self, now_ns: i64) -> MavMessage {
        self.device.manager_ns = Some(now_ns);
        self.device.attitude_status(now_ns)
    }

    /// The device's HEARTBEAT.
    pub fn heartbeat(&mut self, now_ns: i64) -> MavMessage {
        self.device.manager_ns = Some(now_ns);
        self.device.heartbeat(now_ns)
    }
}
