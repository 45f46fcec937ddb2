//! FRD/NED (MAVLink) against FLU (REP-103), and the yaw frame of a command.

use nalgebra::{Quaternion, UnitQuaternion};

/// The same rotation expressed between FRD and FLU frames (either way): a
/// half turn about x on both sides, (w, x, y, z) → (w, x, −y, −z).
#[must_use]
pub fn flip_frd_flu(q: &UnitQuaternion<f64>) -> UnitQuaternion<f64> {
    UnitQuaternion::new_unchecked(Quaternion::new(q.w, q.i, -q.j, -q.k))
}

/// A vehicle attitude from MAVLink's convention (FRD body → NED earth) to
/// REP-103's (FLU body → ENU earth): q_ENU←NED ⊗ q ⊗ q_FRD←FLU, where
/// ENU←NED swaps x and y and negates z (a half turn about (1, 1, 0)/√2)
/// and FRD←FLU is a half turn about x. A vehicle level with its nose North
/// (NED identity) is yawed +90° in ENU.
#[must_use]
pub fn ned_frd_to_enu_flu(q: &UnitQuaternion<f64>) -> UnitQuaternion<f64> {
    let h = std::f64::consts::FRAC_1_SQRT_2;
    let enu_from_ned = UnitQuaternion::new_unchecked(Quaternion::new(0.0, h, h, 0.0));
    let frd_from_flu = UnitQuaternion::new_unchecked(Quaternion::new(0.0, 1.0, 0.0, 0.0));
    enu_from_ned * q * frd_from_flu
}

/// A vector between FRD and FLU axes (either way): (x, y, z) → (x, −y, −z).
#[must_use]
pub fn flip_vector(v: [f64; 3]) -> [f64; 3] {
    [v[0], -v[1], -v[2]]
}

use mavlink::dialects::common::GimbalDeviceFlags;

/// Which way the yaw of a command or report is meant.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum YawFrame {
    /// Relative to the vehicle's heading (the controller's `yaw_mode: follow`).
    Vehicle,
    /// Relative to North (the controller's `yaw_mode: lock`).
    Earth,
}

impl YawFrame {
    /// The frame a command's flags ask for: YAW_IN_EARTH_FRAME, else
    /// YAW_IN_VEHICLE_FRAME, else YAW_LOCK (earth), else the vehicle's.
    #[must_use]
    pub fn of(f: GimbalDeviceFlags) -> Self {
        if f.contains(GimbalDeviceFlags::GIMBAL_DEVICE_FLAGS_YAW_IN_EARTH_FRAME) {
            Self::Earth
        } else if f.contains(GimbalDeviceFlags::GIMBAL_DEVICE_FLAGS_YAW_IN_VEHICLE_FRAME) {
            Self::Vehicle
        } else if f.contains(GimbalDeviceFlags::GIMBAL_DEVICE_FLAGS_YAW_LOCK) {
            Self::Earth
        } else {
            Self::Vehicle
        }
    }

    /// The controller's `yaw_mode` value for this frame.
    #[must_use]
    pub fn yaw_mode(self) -> &'static str {
        match self {
            Self::Vehicle => "follow",
            Self::Earth => "lock",
        }
    }
}
