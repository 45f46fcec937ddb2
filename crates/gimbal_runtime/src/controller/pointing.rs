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
    /// The vehicle's velocity with that position (world frame), m/s.
    pub(super) velocity_m_s: Option<[f64; 3]>,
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
        self.on_vehicle_motion(stamp_ns, position_m, None, now_ns)
    }

    /// [`Self::on_vehicle_position`] with the vehicle's velocity (world
    /// frame), m/s, when known: the position is then brought forward to
    /// each step's IMU stamp (an odometry at 50 Hz is up to 20 ms old: 0.1 m
    /// at 5 m/s, 0.26° of line of sight at 22 m). A velocity that is not
    /// finite or beyond 1 000 m/s is not used.
    ///
    /// # Errors
    /// As [`Self::on_vehicle_position`].
    pub fn on_vehicle_motion(
        &mut self,
        stamp_ns: i64,
        position_m: [f64; 3],
        velocity_m_s: Option<[f64; 3]>,
        now_ns: i64,
    ) -> Result<(), InputError> {
        self.pointing.velocity_m_s = velocity_m_s.filter(|v| v.iter().all(|c| c.is_finite() && c.abs() <= 1000.0));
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
                let ahead_s = gimbal_core::time::ns_to_s(stamp_ns - p.stamp_ns).clamp(0.0, POSITION_STALE_S);
                let v = self.pointing.velocity_m_s.map_or_else(Vector3::zeros, Vector3::from);
                let los = Vector3::from(target_m) - (Vector3::from(p.value) + v * ahead_s);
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

/// Why a place cannot be pointed at now.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PointRefused {
    /// The controller does not hold the world's heading.
    #[error("needs attitude.heading_source: vehicle (the attitude estimate's heading is the world's only then)")]
    NoHeading,
    /// No vehicle pose to look from yet (or none for longer than 0.5 s).
    #[error("no fresh vehicle {0} (vehicle/odometry) to look from")]
    NoPose(&'static str),
    /// The target is where the vehicle is.
    #[error("the target is {0:.3} m from the vehicle: no line of sight")]
    AtVehicle(f64),
    /// Non-finite or beyond the world's extent.
    #[error("{0}")]
    Invalid(String),
    /// A joint would have to go beyond its soft limit.
    #[error(
        "out of range: {joint} would have to be at {angle_deg:.1}° (limits.joint_lower_rad/upper_rad: \
         {lower_deg:.1}° .. {upper_deg:.1}°)"
    )]
    OutOfRange {
        /// The joint's name.
        joint: String,
        /// Where it would have to be, °.
        angle_deg: f64,
        /// Its soft limits, °.
        lower_deg: f64,
        /// See `lower_deg`.
        upper_deg: f64,
    },
}

impl ControllerRuntime {
    /// Puts `command` (one this runtime accepted before, e.g. the command
    /// in force before a point-at goal) in force again from `now_ns`, as a
    /// new setpoint would be.
    ///
    /// # Errors
    /// [`InputError`] as the setpoint's own topic would refuse it now.
    pub fn restore_command(&mut self, command: Command, now_ns: i64) -> Result<(), InputError> {
        match command {
            Command::Rate(r) => self.on_rate_setpoint(0, r, now_ns),
            Command::Attitude(e) => self.accept_setpoint(Ok(()), 0, Command::Attitude(e), now_ns),
            Command::Point(t) => self.on_point_setpoint(0, t, now_ns),
        }
    }

    /// Counts and returns the refusal of a point setpoint given in `frame`
    /// where the world frame is `expected` (the odometry's
    /// `header.frame_id`, or a note that none came yet).
    pub fn refuse_point_frame(&mut self, topic: &'static str, frame: String, expected: String) -> InputError {
        self.counters.setpoints_rejected += 1;
        InputError::WorldFrame { topic, frame, expected }
    }

    /// Whether `target_m` (world frame, m) can be looked at from the
    /// vehicle's pose now: the look-at attitude's joint angles within the
    /// soft limits (`limits.joint_lower_rad` / `joint_upper_rad`).
    ///
    /// # Errors
    /// [`PointRefused`] naming what is missing, or the joint out of range.
    pub fn point_reachable(&self, target_m: [f64; 3], now_ns: i64) -> Result<(), PointRefused> {
        check_vector("target", target_m, MAX_POSITION_M, "(the world's extent)")
            .map_err(|e| PointRefused::Invalid(e.to_string()))?;
        if self.params.attitude.heading_source != HeadingSource::Vehicle {
            return Err(PointRefused::NoHeading);
        }
        let stale = |stamp_ns: i64| age_s(now_ns, stamp_ns) > POSITION_STALE_S;
        let position =
            self.pointing.position.filter(|p| !stale(p.received_ns)).ok_or(PointRefused::NoPose("position"))?;
        let vehicle =
            self.vehicle.attitude.filter(|a| !stale(a.received_ns)).ok_or(PointRefused::NoPose("attitude"))?;
        let los = Vector3::from(target_m) - Vector3::from(position.value);
        let desired = look_at::upright(&los).ok_or(PointRefused::AtVehicle(los.norm()))?;
        let joints = gimbal_core::geometry::kinematics::joint_angles_for(&(vehicle.value.inverse() * desired));
        for i in 0..3 {
            let (lo, hi) = (self.params.joint_lower_rad[i], self.params.joint_upper_rad[i]);
            // A joint angle and its turns by whole revolutions are the same pose.
            let turns = [0.0, std::f64::consts::TAU, -std::f64::consts::TAU];
            if !turns.iter().any(|t| (lo..=hi).contains(&(joints[i] + t))) {
                return Err(PointRefused::OutOfRange {
                    joint: self.params.joints[i].clone(),
                    angle_deg: joints[i].to_degrees(),
                    lower_deg: lo.to_degrees(),
                    upper_deg: hi.to_degrees(),
                });
            }
        }
        Ok(())
    }

    /// The angle between the camera axis of the attitude estimate (payload
    /// x) and the line of sight of the pointing command in force, rad; None
    /// when not pointing.
    #[must_use]
    pub fn pointing_error_rad(&self) -> Option<f64> {
        let los = Vector3::from(self.line_of_sight()?);
        let axis = self.estimator.attitude() * Vector3::x();
        Some(axis.angle(&los))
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
