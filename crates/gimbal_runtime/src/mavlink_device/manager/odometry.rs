//! The vehicle's odometry from the autopilot's own messages, for a vehicle
//! whose ROS 2 graph has no `vehicle/odometry` (`publish_odometry`):
//! GLOBAL_POSITION_INT (position, velocity) and ATTITUDE_QUATERNION
//! (attitude, body rates) in REP-103 frames, the position east-north-up
//! from the first fix.

use nalgebra::{UnitQuaternion, Vector3};

use super::{Geo, Manager, geo};
use crate::mavlink_device::{Action, flip_vector, ned_frd_to_enu_flu};

/// The vehicle's odometry in REP-103 frames (`odom` → `base_link`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VehicleOdometry {
    /// Position east-north-up from the first fix, m.
    pub position_m: [f64; 3],
    /// Attitude, FLU body → ENU (x, y, z, w).
    pub orientation_xyzw: [f64; 4],
    /// Velocity in the body frame (FLU), m/s.
    pub velocity_body_m_s: [f64; 3],
    /// Angular velocity in the body frame (FLU), rad/s.
    pub rate_body_rad_s: [f64; 3],
}

/// The autopilot's attitude as the manager keeps it.
#[derive(Debug, Clone, Copy)]
pub(super) struct AutopilotAttitude {
    /// FLU body → ENU.
    pub(super) q: UnitQuaternion<f64>,
    /// Body rates, FLU, rad/s.
    pub(super) rate_rad_s: [f64; 3],
    pub(super) received_ns: i64,
}

impl Manager {
    /// ATTITUDE_QUATERNION: `q_ned` (FRD → NED) and the body rates (FRD).
    pub(super) fn on_autopilot_attitude_quaternion(
        &mut self,
        q_ned: &UnitQuaternion<f64>,
        rates_frd: [f64; 3],
        now_ns: i64,
    ) {
        let rate_rad_s = flip_vector(rates_frd);
        let rate_rad_s = if rate_rad_s.iter().all(|x| x.is_finite() && x.abs() < 50.0) { rate_rad_s } else { [0.0; 3] };
        self.attitude = Some(AutopilotAttitude { q: ned_frd_to_enu_flu(q_ned), rate_rad_s, received_ns: now_ns });
    }

    /// With `publish_odometry`, the odometry of a new fix (`msl`, velocity
    /// north-east-down in m/s) and a recent attitude; the manager takes it
    /// as its own odometry too.
    pub(super) fn odometry_from_fix(&mut self, msl: &Geo, velocity_ned_m_s: [f64; 3], now_ns: i64) -> Option<Action> {
        if !self.config.publish_odometry {
            return None;
        }
        let timeout_ns = (self.config.position_timeout_s * 1e9) as i64;
        let att = self.attitude.filter(|a| now_ns - a.received_ns <= timeout_ns)?;
        let origin = *self.origin.get_or_insert(*msl);
        let position_m = geo::enu_offset(&origin, msl);
        let [n, e, d] = velocity_ned_m_s;
        let world = [e, n, -d];
        let body = att.q.inverse() * Vector3::from(world);
        self.on_vehicle_odometry(position_m, Some(world), now_ns);
        Some(Action::VehicleOdometry(VehicleOdometry {
            position_m,
            orientation_xyzw: [att.q.i, att.q.j, att.q.k, att.q.w],
            velocity_body_m_s: [body.x, body.y, body.z],
            rate_body_rad_s: att.rate_rad_s,
        }))
    }
}
