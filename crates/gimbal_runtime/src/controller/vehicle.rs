//! What the vehicle says about itself: its attitude (the autopilot's
//! estimate, `vehicle/odometry` or a frame IMU's orientation), used for the
//! heading and horizon (`attitude.heading_source: vehicle`).

use nalgebra::{UnitQuaternion, Vector3};

use gimbal_core::control::estimator::HeadingSource;
use gimbal_core::geometry::kinematics;
use gimbal_core::time::s_to_ns;

use super::inputs::check_quaternion;
use super::{ControllerRuntime, InputError, Stamped};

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
            let prev = self.vehicle.map(|v| v.stamp_ns);
            self.check_stamp("vehicle", stamp_ns, prev, now_ns).map(|()| q)
        });
        match checked {
            Ok(q) => {
                self.vehicle = Some(Stamped { stamp_ns, received_ns: now_ns, value: q });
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

    /// The vehicle's attitude at the IMU sample stamped `imu_stamp_ns`, when
    /// `attitude.heading_source` is `vehicle` and the last one is within
    /// `vehicle.timeout_s` of that stamp.
    pub(super) fn fresh_vehicle(&self, imu_stamp_ns: i64) -> Option<UnitQuaternion<f64>> {
        if self.params.attitude.heading_source != HeadingSource::Vehicle {
            return None;
        }
        let v = self.vehicle?;
        ((imu_stamp_ns - v.stamp_ns).abs() <= s_to_ns(self.params.vehicle_timeout_s)).then_some(v.value)
    }

    /// The payload's attitude from the vehicle's and the joint angles, the
    /// estimator's reference for `heading_source: vehicle` (None without
    /// a fresh vehicle attitude or joint angles).
    pub(super) fn vehicle_reference(&self, imu_stamp_ns: i64) -> Option<UnitQuaternion<f64>> {
        let vehicle = self.fresh_vehicle(imu_stamp_ns)?;
        let q = self.joints?.value.0;
        Some(vehicle * kinematics::payload_in_base(&Vector3::from(q)))
    }

    /// Whether the last step wanted the vehicle's attitude and had none fresh.
    #[must_use]
    pub fn vehicle_stale(&self) -> bool {
        self.vehicle_stale
    }
}
