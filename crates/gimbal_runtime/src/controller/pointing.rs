//! Pointing at a place (`setpoint/point`): the camera axis (payload x) at a
//! target in the world frame, from the vehicle's position (the odometry's
//! pose), with the horizon level and continuous through nadir
//! ([`gimbal_core::geometry::look_at`]); the look-at attitude's own rate is
//! fed forward, so a moving vehicle does not lag its target.
//!
//! The world frame is the one the vehicle's attitude and position are given
//! in (`vehicle/odometry`'s `header.frame_id`): the attitude estimate holds
//! that frame's heading only with `attitude.heading_source: vehicle`, so a
//! point setpoint is refused without it.

use nalgebra::{UnitQuaternion, Vector3};

use gimbal_core::control::estimator::HeadingSource;
use gimbal_core::geometry::{attitude, look_at};

use super::inputs::check_vector;
use super::{Command, ControllerRuntime, InputError, Stamped, age_s};

/// The largest target or vehicle coordinate taken, m (10 000 km: beyond it
/// a double's metre resolution is gone from a local frame anyway).
pub const MAX_POSITION_M: f64 = 1.0e7;

/// The rate at which a pointing command rights the image about the line of
/// sight after it passed through the vertical, rad/s.
pub const UPRIGHT_RATE_RAD_S: f64 = 1.0;

/// The fastest the pointing command turns the payload towards the look-at
/// attitude, rad/s: a new target far off is slewed to, not stepped to (a
/// step of tens of degrees saturates the effort and winds the controller's
/// integrators up).
pub const SLEW_RATE_RAD_S: f64 = 1.5;

/// A vehicle position older than this is not used: the look-at attitude is
/// held where it was, with no rate fed forward, s.
pub const POSITION_STALE_S: f64 = 0.5;

/// What the runtime keeps for pointing.
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct PointTrack {
    /// The last accepted vehicle position (world frame), m.
    pub(super) position: Option<Stamped<[f64; 3]>>,
    /// The look-at command since the point setpoint came in force (None:
    /// not pointing).
    pub(super) look: Option<look_at::LookAt>,
    /// The attitude commanded last: the look-at attitude, or on the way to
    /// it at [`SLEW_RATE_RAD_S`] (payload → reference).
    pub(super) commanded: Option<UnitQuaternion<f64>>,
    /// The commanded attitude's rate of the last step (payload axes), rad/s.
    pub(super) rate_rad_s: [f64; 3],
    /// The line of sight of the last step (world, unit).
    pub(super) line_of_sight: Option<[f64; 3]>,
}

impl ControllerRuntime {
    /// A point setpoint: the place to look at (x, y, z), m, in the world
    /// frame of the vehicle's odometry; pointing from its stamp on.
    ///
    /// # Errors
    /// [`InputError`] if non-finite, beyond 10 000 km, or the
    /// controller does not take the vehicle's heading
    /// (`attitude.heading_source` is not `vehicle`).
    pub fn on_point_setpoint(&mut self, stamp_ns: i64, target_m: [f64; 3], now_ns: i64) -> Result<(), InputError> {
        let r = check_vector("setpoint/point", target_m, MAX_POSITION_M, "(the world's extent)").and_then(|()| {
            if self.params.attitude.heading_source == HeadingSource::Vehicle {
                Ok(())
            } else {
                Err(InputError::Unsupported {
                    topic: "setpoint/point",
                    reason: "needs attitude.heading_source: vehicle (the attitude estimate's heading is the world's only then)",
                })
            }
        });
        self.accept_setpoint(r, stamp_ns, Command::Point(target_m), now_ns)
    }

    /// The vehicle's position (x, y, z), m, in the world frame of its
    /// attitude (`vehicle/odometry`'s pose).
    ///
    /// # Errors
    /// [`InputError`] if non-finite, beyond 10 000 km, or its stamp
    /// is from the future or out of order.
    pub fn on_vehicle_position(&mut self, stamp_ns: i64, position_m: [f64; 3], now_ns: i64) -> Result<(), InputError> {
        check_vector("vehicle/odometry", position_m, MAX_POSITION_M, "(the world's extent)").map_err(|e| match e {
            InputError::NonFinite { value, field, .. } => {
                InputError::NonFinite { topic: "vehicle/odometry", field: position_field(field), value }
            }
            InputError::OutOfRange { value, field, limit, parameter, .. } => InputError::OutOfRange {
                topic: "vehicle/odometry",
                field: position_field(field),
                value,
                limit,
                parameter,
            },
            e => e,
        })?;
        let prev = self.pointing.position.map(|p| p.stamp_ns);
        self.check_stamp("vehicle/odometry", stamp_ns, prev, now_ns)?;
        self.pointing.position = Some(Stamped { stamp_ns, received_ns: now_ns, value: position_m });
        Ok(())
    }

    /// The unit line of sight (world frame) of the pointing command in
    /// force, from its last step; None when not pointing.
    #[must_use]
    pub fn line_of_sight(&self) -> Option<[f64; 3]> {
        self.pointing.look.and(self.pointing.line_of_sight)
    }

    /// This step's pointing reference for `target_m`: the look-at
    /// attitude's rate (payload axes, rad/s) and the attitude error of the
    /// estimate against it (payload axes, rad), with the estimate `q`.
    pub(super) fn pointing_reference(
        &mut self,
        target_m: [f64; 3],
        q: &UnitQuaternion<f64>,
        stamp_ns: i64,
        dt: f64,
    ) -> ([f64; 3], [f64; 3]) {
        let look = self.pointing.look.get_or_insert_with(|| look_at::LookAt::starting_at(Some(*q)));
        let fresh = self.pointing.position.filter(|p| age_s(stamp_ns, p.stamp_ns) <= POSITION_STALE_S);
        let before = look.last();
        let desired = match fresh {
            Some(p) => {
                let los = Vector3::from(target_m) - Vector3::from(p.value);
                match look.step(&los, dt, UPRIGHT_RATE_RAD_S) {
                    Some(d) => {
                        let u = los.normalize();
                        self.pointing.line_of_sight = Some([u.x, u.y, u.z]);
                        Some(d)
                    }
                    None => before,
                }
            }
            None => before,
        };
        let desired = desired.unwrap_or(*q);
        // Towards the look-at attitude at most at the slew rate, from the
        // estimate at the start.
        let last = self.pointing.commanded;
        let from = last.unwrap_or(*q);
        let (angle, step) = (from.angle_to(&desired), SLEW_RATE_RAD_S * dt);
        let commanded = if angle <= step { desired } else { from.slerp(&desired, step / angle) };
        self.pointing.commanded = Some(commanded);
        let rate = match last {
            Some(l) => look_at::rate_between(&l, &commanded, dt),
            None => Vector3::zeros(),
        };
        self.pointing.rate_rad_s = [rate.x, rate.y, rate.z];
        let e = attitude::log(&(commanded.inverse() * q));
        ([rate.x, rate.y, rate.z], [e.x, e.y, e.z])
    }
}

/// The odometry's name of a vector field.
fn position_field(field: &'static str) -> &'static str {
    match field {
        "vector.x" => "pose.pose.position.x",
        "vector.y" => "pose.pose.position.y",
        _ => "pose.pose.position.z",
    }
}
