//! What the vehicle says about itself: its attitude (the autopilot's
//! estimate, `vehicle/odometry` or a frame IMU's orientation), used for the
//! heading and horizon (`attitude.heading_source: vehicle`), and its rate,
//! whose derivative gives its angular acceleration, for the frame-motion
//! feed-forward (`feedforward.frame.*`).

use nalgebra::{UnitQuaternion, Vector3};

use gimbal_core::control::estimator::HeadingSource;
use gimbal_core::geometry::{attitude, kinematics};
use gimbal_core::time::s_to_ns;

use gimbal_core::control::feedforward::VehicleMotion;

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
    /// The estimate has been set from, or corrected by, the vehicle's
    /// attitude since start (before, its heading is the joint chain's
    /// guess: the vehicle's nose as yaw zero).
    pub(super) seeded: bool,
    /// Stamp of the last IMU sample whose update the vehicle's attitude corrected.
    pub(super) used_ns: Option<i64>,
    /// Follow mode takes the vehicle's own heading unfiltered (it is fresh
    /// and the low-passed heading has caught up with it).
    pub(super) yaw_direct: bool,
    /// The last accepted vehicle rate ω_B (base axes), rad/s.
    pub(super) rate: Option<Stamped<[f64; 3]>>,
    /// ω̇_B, low-passed (`feedforward.frame.accel_lowpass_hz`), rad/s²;
    /// None until two rates a usable interval apart.
    pub(super) accel_rad_s2: Option<[f64; 3]>,
    /// The frame feed-forward's fade, 0 (off) to 1 (in full).
    pub(super) frame_gain: f64,
    /// The last frame feed-forward torque computed, N·m: what fades out
    /// when the vehicle's rate stops or goes stale.
    pub(super) frame_torque_nm: [f64; 3],
    /// The estimated bias of the vehicle's rate (`feedforward.frame.bias_time_s`), rad/s.
    pub(super) rate_bias_rad_s: [f64; 3],
}

/// The largest vehicle rate taken, rad/s (2000 °/s: a MEMS gyro's full scale).
pub const MAX_VEHICLE_RATE_RAD_S: f64 = 34.9;

/// Two vehicle rates further apart than this give no acceleration (the
/// derivative restarts), s.
const MAX_RATE_INTERVAL_S: f64 = 0.1;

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

    /// The vehicle's rate ω_B (x, y, z in its own, the base's, axes, rad/s;
    /// `vehicle/imu`'s angular velocity, or `vehicle/odometry`'s twist in
    /// its child frame) stamped `stamp_ns`: its derivative, low-passed, is
    /// the vehicle's angular acceleration for the frame-motion feed-forward.
    ///
    /// # Errors
    /// [`InputError`] if a component is not finite or beyond
    /// 34.9 rad/s (2000 °/s), or the stamp is from the future or out of
    /// order (the derivative is left as it was).
    pub fn on_vehicle_rate(&mut self, stamp_ns: i64, rate_rad_s: [f64; 3], now_ns: i64) -> Result<(), InputError> {
        let checked = check_vehicle_rate(rate_rad_s).and_then(|()| {
            let prev = self.vehicle.rate.map(|v| v.stamp_ns);
            self.check_stamp("vehicle", stamp_ns, prev, now_ns)
        });
        if let Err(e) = checked {
            self.counters.vehicle_rejected += 1;
            return Err(e);
        }
        let v = &mut self.vehicle;
        match v.rate {
            Some(prev) if stamp_ns > prev.stamp_ns => {
                let dt = gimbal_core::time::ns_to_s(stamp_ns - prev.stamp_ns);
                if dt <= MAX_RATE_INTERVAL_S {
                    let raw: [f64; 3] = std::array::from_fn(|i| (rate_rad_s[i] - prev.value[i]) / dt);
                    let tau = 1.0 / (2.0 * std::f64::consts::PI * self.params.feedforward.frame.accel_lowpass_hz);
                    let k = dt / (dt + tau);
                    v.accel_rad_s2 = Some(match v.accel_rad_s2 {
                        Some(a) => std::array::from_fn(|i| a[i] + k * (raw[i] - a[i])),
                        None => raw,
                    });
                } else {
                    v.accel_rad_s2 = None;
                }
            }
            _ => v.accel_rad_s2 = None,
        }
        v.rate = Some(Stamped { stamp_ns, received_ns: now_ns, value: rate_rad_s });
        Ok(())
    }

    /// The vehicle's motion at the IMU sample stamped `imu_stamp_ns`: its
    /// last rate and acceleration when the rate is within
    /// `vehicle.timeout_s` of that stamp and an acceleration is known.
    pub(super) fn fresh_vehicle_motion(&self, imu_stamp_ns: i64) -> Option<VehicleMotion> {
        let r = self.vehicle.rate?;
        let accel_rad_s2 = self.vehicle.accel_rad_s2?;
        ((imu_stamp_ns - r.stamp_ns).abs() <= s_to_ns(self.params.vehicle_timeout_s))
            .then_some(VehicleMotion { rate_rad_s: r.value, accel_rad_s2 })
    }

    /// The estimated bias of the vehicle's rate, rad/s (zero until estimated).
    #[must_use]
    pub fn vehicle_rate_bias_rad_s(&self) -> [f64; 3] {
        self.vehicle.rate_bias_rad_s
    }

    /// Whether the frame-motion feed-forward is on and has no fresh vehicle
    /// motion (it fades out, or stays off, and the loop runs without it).
    #[must_use]
    pub fn frame_feedforward_stale(&self) -> bool {
        self.params.feedforward.frame.enabled && self.vehicle.frame_gain < 1.0
    }

    /// Whether the heading takes the vehicle's attitude (`attitude.heading_source: vehicle`).
    #[must_use]
    pub fn wants_vehicle_attitude(&self) -> bool {
        self.params.attitude.heading_source == HeadingSource::Vehicle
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
    /// `vehicle.timeout_s` of that stamp: brought forward to that stamp by
    /// the vehicle's own rate when one of about the same time is known.
    ///
    /// An autopilot's attitude comes at 30-50 Hz, the IMU at 1 kHz: used as
    /// it is, the vehicle's attitude is up to a period old, and composed with
    /// the joint angles of now it is off by the vehicle's turn since (0.6° at
    /// 30 °/s of rocking and 20 ms, more when a message is late), an error
    /// the estimator is pulled towards.
    pub(super) fn fresh_vehicle(&self, imu_stamp_ns: i64) -> Option<UnitQuaternion<f64>> {
        if self.params.attitude.heading_source != HeadingSource::Vehicle {
            return None;
        }
        let v = self.vehicle.attitude?;
        let timeout_ns = s_to_ns(self.params.vehicle_timeout_s);
        let age_ns = imu_stamp_ns - v.stamp_ns;
        if age_ns.abs() > timeout_ns {
            return None;
        }
        match self.vehicle.rate {
            Some(r) if (r.stamp_ns - v.stamp_ns).abs() <= timeout_ns => {
                let w = Vector3::from(r.value);
                Some(attitude::integrate(&v.value, &w, gimbal_core::time::ns_to_s(age_ns)))
            }
            _ => Some(v.value),
        }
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

fn check_vehicle_rate(rate_rad_s: [f64; 3]) -> Result<(), InputError> {
    for (x, field) in rate_rad_s.iter().zip(["angular_velocity.x", "angular_velocity.y", "angular_velocity.z"]) {
        if !x.is_finite() {
            return Err(InputError::NonFinite { topic: "vehicle", field, value: *x });
        }
        if x.abs() > MAX_VEHICLE_RATE_RAD_S {
            return Err(InputError::Invalid {
                topic: "vehicle",
                field,
                value: *x,
                reason: "is beyond 34.9 rad/s (2000 °/s), more than a vehicle turns",
            });
        }
    }
    Ok(())
}
