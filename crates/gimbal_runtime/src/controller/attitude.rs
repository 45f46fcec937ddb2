//! The attitude estimate and the attitude error of an attitude command,
//! with the yaw target per `yaw_mode`.

use nalgebra::{UnitQuaternion, Vector3};

use gimbal_core::control::estimator::{AttitudeEstimator, AttitudeSource};
use gimbal_core::geometry::{attitude, kinematics};

use super::{ControllerRuntime, YawMode};

impl ControllerRuntime {
    /// The attitude estimate (payload → reference) and the gyro-bias
    /// estimate (x, y, z), rad/s.
    #[must_use]
    pub fn attitude(&self) -> (UnitQuaternion<f64>, Vector3<f64>) {
        (self.estimator.attitude(), self.estimator.bias())
    }

    /// Brings the attitude estimate forward by this step's sample (stamped
    /// `stamp_ns`) and returns the rate (x, y, z) to control with
    /// (bias-corrected).
    ///
    /// After a gap of more than `imu_timeout_s` in the estimator's input
    /// (the controller went stale, was calibrating, or its loop stalled;
    /// the IMU or the platform restarted) the payload may have turned unseen,
    /// unpowered: roll and pitch start again from the accelerometer, yaw
    /// and the bias estimate are kept. Carried on, the stale estimate would
    /// meet the new attitude as an error the bias integrator learns, k_I /
    /// k_P × the jump (0.05 °/s per degree with the defaults), and the
    /// control law would hold that bias as a payload drift for tens of
    /// seconds (about 1 °/s after a platform restart).
    pub(super) fn update_attitude(&mut self, gyro_xyz: [f64; 3], stamp_ns: i64, dt: f64) -> [f64; 3] {
        let joints_q = self.joints.map(|j| kinematics::payload_in_base(&Vector3::from(j.value.0)));
        let accel = self.imu_extras.accel_m_s2.map(Vector3::from);
        let orientation = self
            .imu_extras
            .orientation_xyzw
            .map(|o| UnitQuaternion::new_normalize(nalgebra::Quaternion::new(o[3], o[0], o[1], o[2])));
        let p = self.params.attitude;
        let reference = self.vehicle_reference(stamp_ns);
        self.vehicle.stale =
            p.heading_source == gimbal_core::control::estimator::HeadingSource::Vehicle && reference.is_none();
        if reference.is_some() {
            self.vehicle.used_ns = Some(stamp_ns);
        }
        // Without the vehicle's attitude for a while (a lost topic, a jump)
        // the estimate coasts on the bias-corrected gyro rather than turning
        // to the accelerometer at once, which a turning vehicle accelerates:
        // for VEHICLE_COAST_S after the last vehicle-corrected update.
        let coasting = self.vehicle.stale
            && self
                .vehicle
                .used_ns
                .is_some_and(|t| stamp_ns - t <= gimbal_core::time::s_to_ns(super::vehicle::VEHICLE_COAST_S));
        let accel = if coasting { None } else { accel };
        // A reading whose magnitude is gravity's within the tolerance.
        let level_by = accel.filter(|a| {
            p.source == AttitudeSource::Complementary
                && (a.norm() - gimbal_core::control::estimator::GRAVITY_M_S2).abs() <= p.accel_tolerance_m_s2
        });
        if !self.estimator.initialized() {
            // The first attitude: the driver's, or the joint chain's with the
            // vehicle taken as level and its heading as yaw zero, levelled by
            // the accelerometer when there is a plausible one.
            let from_joints = joints_q.unwrap_or_else(UnitQuaternion::identity);
            let q0 = match (p.source, orientation, level_by, reference) {
                (AttitudeSource::ImuOrientation, Some(o), _, _) => o,
                (AttitudeSource::Complementary, _, _, Some(r)) => r,
                (_, _, Some(a), _) => AttitudeEstimator::levelled(&a, &from_joints),
                _ => from_joints,
            };
            self.estimator.set(q0);
        } else if let Some(a) = level_by
            && reference.is_none()
            && self
                .attitude_stamp_ns
                .is_none_or(|t| !(0..=gimbal_core::time::s_to_ns(self.params.imu_timeout_s)).contains(&(stamp_ns - t)))
        {
            self.estimator.set(AttitudeEstimator::levelled(&a, &self.estimator.attitude()));
            self.counters.attitude_relevels += 1;
        }
        // The estimate moves on sample time, not step time: a timer step
        // that meets the sample of the step before again (the next one was
        // late) adds nothing, and one after a skipped sample (two arrived
        // between steps) covers both spacings. Integrating each step's
        // period instead gains or loses a period of rotation at each such
        // step, which adds up in a slew: under load, 2-7° of heading in a
        // 30° yaw slew, for good (nothing observes the heading).
        let spacing_ns = self.attitude_stamp_ns.map(|t| stamp_ns - t);
        let dt = match spacing_ns {
            Some(0) => 0.0,
            Some(d) if d > 0 && d <= gimbal_core::time::s_to_ns(self.params.imu_timeout_s) => {
                gimbal_core::time::ns_to_s(d)
            }
            _ => dt,
        };
        self.attitude_stamp_ns = Some(stamp_ns);
        let gyro = Vector3::from(gyro_xyz);
        let (rate, used) = self.estimator.update_with_reference(&p, &gyro, accel.as_ref(), reference.as_ref(), dt);
        self.counters.vehicle_attitude_steps += u64::from(used.reference_used);
        self.counters.vehicle_stale_steps += u64::from(self.vehicle.stale);
        if let (AttitudeSource::ImuOrientation, Some(o)) = (p.source, orientation) {
            self.estimator.set(o);
        }
        self.counters.accel_ignored += u64::from(
            used.accel_ignored
                || (accel.is_none() && p.source == AttitudeSource::Complementary && !used.reference_used),
        );
        [rate[0], rate[1], rate[2]]
    }

    /// The attitude error log(q_d⁻¹ ⊗ q) (payload x, y, z), rad, for an
    /// attitude command (REP-103 roll, pitch, yaw), with the yaw target
    /// brought towards its goal (vehicle heading + yaw in follow, the yaw in
    /// lock) through a first-order lag of `yaw_follow_time_s`: no jump when
    /// the mode or the command changes.
    pub(super) fn attitude_error(&mut self, euler: [f64; 3], dt: f64) -> [f64; 3] {
        let q = self.estimator.attitude();
        // The vehicle's own heading when it says it; else from the estimate
        // and the joint angles.
        // Only when this step's update used it (fresh, not a jump).
        let fresh = if self.vehicle.stale { None } else { self.imu.and_then(|i| self.fresh_vehicle(i.stamp_ns)) };
        let vehicle_yaw = match (self.params.yaw_mode, self.joints, fresh) {
            (YawMode::Follow, _, Some(v)) => Some(attitude::to_euler(&v)[2]),
            (YawMode::Follow, Some(j), None) => {
                let base = q * kinematics::payload_in_base(&Vector3::from(j.value.0)).inverse();
                Some(attitude::to_euler(&base)[2])
            }
            // Without joint angles the vehicle's heading is unknown: follow acts as lock.
            _ => None,
        };
        let k = 1.0 - (-dt / self.params.yaw_follow_time_s).exp();
        let goal = match vehicle_yaw {
            Some(v) => {
                // The vehicle's heading, low-passed (its yaw wobble is a
                // disturbance to reject, not a turn to follow), then a
                // backlash: the goal is dragged along only by the part of the
                // heading change beyond the deadband.
                // The vehicle's own heading is not low-passed: the yaw
                // target's lag below is then the only smoothing (one lag,
                // not two, behind a turn); the deadband rejects its wobble.
                let h = *self.vehicle_yaw_lpf_rad.get_or_insert(v);
                // Back from the estimate's heading (low-passed, so behind in a
                // turn) to the vehicle's: low-passed too until within 0.5°, then
                // direct; no jump either way.
                let direct =
                    fresh.is_some() && (self.vehicle.yaw_direct || wrap_pi(v - h).abs() < 0.5_f64.to_radians());
                self.vehicle.yaw_direct = direct;
                let h = if direct { v } else { wrap_pi(h + k * wrap_pi(v - h)) };
                self.vehicle_yaw_lpf_rad = Some(h);
                let raw = h + euler[2];
                let g = *self.yaw_goal_rad.get_or_insert(raw);
                let d = wrap_pi(raw - g);
                let db = self.params.yaw_follow_deadband_rad;
                let g = wrap_pi(g + (d - d.clamp(-db, db)));
                self.yaw_goal_rad = Some(g);
                g
            }
            None => {
                self.yaw_goal_rad = None;
                self.vehicle_yaw_lpf_rad = None;
                euler[2]
            }
        };
        // The first target: the estimate's heading in the sense of this
        // command's roll and pitch (not its Euler yaw, which at and near
        // nadir is any angle: the payload would be turned to it).
        let y = *self.yaw_target_rad.get_or_insert_with(|| attitude::heading_for(&q, euler[0], euler[1]));
        let y = wrap_pi(y + k * wrap_pi(goal - y));
        self.yaw_target_rad = Some(y);
        let qd = attitude::from_euler(euler[0], euler[1], y);
        let e = attitude::log(&(qd.inverse() * q));
        [e[0], e[1], e[2]]
    }
}

/// `a` wrapped into (−π, π].
fn wrap_pi(a: f64) -> f64 {
    let w = a.rem_euclid(std::f64::consts::TAU);
    if w > std::f64::consts::PI { w - std::f64::consts::TAU } else { w }
}
