//! What the vehicle says about itself: its attitude (the autopilot's
//! estimate, `vehicle/odometry` or a frame IMU's orientation), used for the
//! heading and horizon (`attitude.heading_source: vehicle`).

use nalgebra::{UnitQuaternion, Vector3};

use gimbal_core::control::estimator::HeadingSource;
use gimbal_core::geometry::kinematics;
use gimbal_core::time::s_to_ns;

use super::inputs::check_quaternion;
use super::{ControllerRuntime, InputError, Stamped};

/// A vehicle attitude that disagrees with the estimate for this long is
/// followed again, s.
pub const VEHICLE_JUMP_HOLD_S: f64 = 2.0;

/// What the runtime keeps of the vehicle's attitude.
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct VehicleTrack {
    /// The last accepted (vehicle → reference).
    pub(super) attitude: Option<Stamped<UnitQuaternion<f64>>>,
    /// The last update wanted the vehicle's attitude and had none usable.
    pub(super) stale: bool,
    /// Stamp of the IMU sample since which vehicle attitudes disagree with
    /// the estimate by more than `vehicle.max_jump_rad` (None: they agree,
    /// or the estimate does not follow the vehicle yet).
    pub(super) jump_since_ns: Option<i64>,
    /// The estimate has converged to the vehicle's attitude.
    pub(super) locked: bool,
    /// Stamp of the last IMU sample whose update the vehicle's attitude corrected.
    pub(super) used_ns: Option<i64>,
    /// Follow mode takes the vehicle's own heading unfiltered (it is fresh
    /// and the low-passed heading has caught up with it).
    pub(super) yaw_direct: bool,
}

/// After the last update corrected by the vehicle's attitude, the estimate
/// coasts on the gyro (no accelerometer) for this long when the vehicle's
/// attitude is missing or jumps, s.
pub const VEHICLE_COAST_S: f64 = 10.0;

impl ControllerRuntime {
    /// The vehicle's attitude (x, y, z, w): vehicle (base) → reference
    /// frame, z up, in the frame whose heading yaw lock is to hold (the
    /// autopilot's earth frame). A quaternion whose norm is within 10 % of
    /// 1 is normalised.
    ///
    /// # Errors
    /// [`InputError`] if non-finite, its norm is not within [0.9, 1.1], or
    /// its stamp is from the future or out of order.
    pub fn on_vehicle_attitude(&mut self, stamp_ns: i64, xyzw: [f64; 4], now_ns: i64) -> Result<(), InputError> {
        let checked = check_quaternion("vehicle", xyzw).and_then(|q| {
            let prev = self.vehicle.attitude.map(|v| v.stamp_ns);
            self.check_stamp("vehicle", stamp_ns, prev, now_ns).map(|()| q)
        });
        match checked {
            Ok(q) => {
                self.vehicle.attitude = Some(Stamped { stamp_ns, received_ns: now_ns, value: q });
                Ok(())
            }
            Err(e) => {
                self.counters.vehicle_rejected += 1;
                Err(e)
            }
        }
    }

    /// Counts a vehicle message without an orientation and says why it is
    /// of no use.
    pub fn refuse_vehicle_without_orientation(&mut self) -> InputError {
        self.counters.vehicle_rejected += 1;
        InputError::Invalid {
            topic: "vehicle",
            field: "orientation_covariance[0]",
            value: -1.0,
            reason: "says the message has no orientation: the heading needs the vehicle's attitude",
        }
    }

    /// Counts a vehicle message whose frame `field` is `frame` and says
    /// why it is refused (`reason`).
    pub fn refuse_vehicle_frame(
        &mut self,
        topic: &'static str,
        field: &'static str,
        frame: String,
        reason: &'static str,
    ) -> InputError {
        self.counters.vehicle_rejected += 1;
        InputError::Frame { topic, field, frame, reason }
    }

    /// The vehicle's attitude at the IMU sample stamped `imu_stamp_ns`, when
    /// `attitude.heading_source` is `vehicle` and the last one is within
    /// `vehicle.timeout_s` of that stamp.
    pub(super) fn fresh_vehicle(&self, imu_stamp_ns: i64) -> Option<UnitQuaternion<f64>> {
        if self.params.attitude.heading_source != HeadingSource::Vehicle {
            return None;
        }
        let v = self.vehicle.attitude?;
        ((imu_stamp_ns - v.stamp_ns).abs() <= s_to_ns(self.params.vehicle_timeout_s)).then_some(v.value)
    }

    /// The payload's attitude from the vehicle's and the joint angles, the
    /// estimator's reference for `heading_source: vehicle` (None without
    /// a fresh vehicle attitude or joint angles, or while it jumps).
    ///
    /// Once the estimate has converged to it (within `vehicle.max_jump_rad`),
    /// a reference further than that from the estimate is a jump (a bad
    /// message, the autopilot re-aligning): it is not used, counted as
    /// `vehicle_jumps`, and the estimate goes on without it. A disagreement
    /// that lasts [`VEHICLE_JUMP_HOLD_S`] is taken as the new truth: the
    /// estimate converges to it again, at the filter's gain (no jump).
    pub(super) fn vehicle_reference(&mut self, imu_stamp_ns: i64) -> Option<UnitQuaternion<f64>> {
        let vehicle = self.fresh_vehicle(imu_stamp_ns)?;
        let q = self.joints?.value.0;
        let reference = vehicle * kinematics::payload_in_base(&Vector3::from(q));
        if !self.estimator.initialized() {
            return Some(reference);
        }
        let off = self.estimator.attitude().angle_to(&reference);
        let limit = self.params.vehicle_max_jump_rad;
        if off <= limit {
            self.vehicle.locked = true;
            self.vehicle.jump_since_ns = None;
            return Some(reference);
        }
        if !self.vehicle.locked {
            // Still converging (the first vehicle attitude, or after a long jump).
            return Some(reference);
        }
        let since = *self.vehicle.jump_since_ns.get_or_insert(imu_stamp_ns);
        self.counters.vehicle_jumps += 1;
        if imu_stamp_ns - since >= s_to_ns(VEHICLE_JUMP_HOLD_S) {
            self.vehicle.locked = false;
            self.vehicle.jump_since_ns = None;
            return Some(reference);
        }
        None
    }

    /// Whether the last step wanted the vehicle's attitude and had none fresh.
    #[must_use]
    pub fn vehicle_stale(&self) -> bool {
        self.vehicle.stale
    }
}
