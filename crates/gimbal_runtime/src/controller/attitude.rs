//! The attitude estimate and the attitude error of an attitude command,
//! with the yaw target per `yaw_mode`.

use nalgebra::{UnitQuaternion, Vector3};

use gimbal_core::control::estimator::{AttitudeEstimator, AttitudeSource};
use gimbal_core::geometry::{attitude, kinematics};

use super::follow::{JOIN_S, Join, Target, step_law, wrap_pi};
use super::{AxisMode, ControllerRuntime};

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
        let seeded = self.vehicle.seeded;
        self.vehicle.seeded |= reference.is_some();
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
        } else if let Some(r) = reference
            && !seeded
            && matches!(self.reference, super::Command::Rate(_))
        {
            // The first vehicle attitude after an IMU sample came before it
            // (the two topics start in either order): the estimate's heading
            // is the joint chain's guess, arbitrarily far from the vehicle's.
            // Set, as at the first sample, rather than converged to at the
            // filter's gain: converging, the bias estimate learns part of
            // the difference and the estimate carries it for tens of seconds
            // (0.2° on the orbit, unseen by the controller). Only under a
            // rate command (the start-up hold), where no target is relative
            // to the estimate; under an angle or point command it converges.
            self.estimator.set(r);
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

    /// The attitude command's feed-forward rate and error (both payload x,
    /// y, z; rad/s, rad) for an attitude command `euler` (REP-103 roll,
    /// pitch, yaw), each axis per its mode (`roll_mode`, `pitch_mode`,
    /// `yaw_mode`):
    /// - yaw in lock and follow, roll and pitch in follow: the target
    ///   approaches its goal (the setpoint; in follow, plus the vehicle's
    ///   angle, behind a deadband) under the follow shaping
    ///   ([`super::follow`]); yaw's first-order lag is `yaw_follow_time_s`;
    /// - roll and pitch in lock, and fpv axes: the target is the goal (in fpv
    ///   the vehicle's angle plus the setpoint, rigidly);
    /// - after a mode change the axis's setpoint angle is taken again in the
    ///   new mode's frame (the camera stays where it looks) unless the
    ///   setpoint came with the change, and the target blends from the old
    ///   law into the new over [`JOIN_S`]: no jump.
    ///
    /// The rate fed forward is the targets' shaped motion (not their jumps
    /// with the setpoint or the vehicle); the error is log(q_d⁻¹ ⊗ q).
    pub(super) fn attitude_error(&mut self, mut euler: [f64; 3], dt: f64) -> ([f64; 3], [f64; 3]) {
        let q = self.estimator.attitude();
        let p = &self.params;
        let modes = [p.roll_mode, p.pitch_mode, p.yaw_mode];
        // The vehicle's own attitude when it says it (only when this step's
        // update used it: fresh, not a jump); else from the estimate and
        // the joint angles; unknown without joint angles (the axis then acts
        // as in lock).
        let fresh = if self.vehicle.stale { None } else { self.imu.and_then(|i| self.fresh_vehicle(i.stamp_ns)) };
        let vehicle = match (fresh, self.joints) {
            (Some(v), _) => Some(attitude::to_euler(&v)),
            (None, Some(j)) => {
                Some(attitude::to_euler(&(q * kinematics::payload_in_base(&Vector3::from(j.value.0)).inverse())))
            }
            (None, None) => None,
        };
        let (follow, yaw_time_s) = (self.params.follow, self.params.yaw_follow_time_s);
        let estimate = attitude::to_euler(&q);
        let effective = |m: AxisMode| if vehicle.is_some() { m } else { AxisMode::Lock };
        let mut target = [0.0; 3];
        let mut rate = [0.0; 3];
        for i in 0..3 {
            let mode = effective(modes[i]);
            let shape = follow.shape(i, yaw_time_s);
            // Yaw's goal is approached through its lag in lock too.
            let shaped = |m: AxisMode| m == AxisMode::Follow || (i == 2 && m == AxisMode::Lock);
            let prev = self.targets.modes.map(|m| m[i]);
            if let Some(prev) = prev.filter(|p| *p != mode) {
                // The old law goes on, blended out; the new starts from the
                // target in force.
                let setpoint = euler[i];
                self.targets.join[i] =
                    self.targets.target[i].map(|from| Join { from_mode: Some(prev), from, setpoint, since: 0.0 });
                if let Some(t) = &mut self.targets.target[i] {
                    t.rate = 0.0;
                }
                if mode == AxisMode::Follow {
                    self.targets.held_goal[i] = None;
                }
                // The camera stays where it looks: the setpoint's angle on
                // this axis is taken again in the new mode's frame; but a
                // setpoint that came with the change (within
                // FRESH_SETPOINT_S: a ground station or the MAVLink bridge
                // sets the mode and sends the angle meant for it) stands.
                let fresh_setpoint = match (self.newest_setpoint_ns, self.imu) {
                    (Some(s), Some(imu)) => imu.stamp_ns - s < gimbal_core::time::s_to_ns(FRESH_SETPOINT_S),
                    _ => false,
                };
                if let (Some(t), Some(v), false) = (self.targets.target[i], vehicle, fresh_setpoint) {
                    let relative = if mode == AxisMode::Lock { 0.0 } else { v[i] };
                    let a = wrap_pi(t.angle - relative);
                    euler[i] =
                        if i == 1 { a.clamp(-std::f64::consts::FRAC_PI_2, std::f64::consts::FRAC_PI_2) } else { a };
                    if let super::Command::Attitude(e) = &mut self.reference {
                        e[i] = euler[i];
                    }
                }
            }
            let goal = self.axis_goal(i, mode, vehicle, euler, fresh.is_some(), dt);
            if self.targets.target[i].is_none() {
                // The first target: in lock the goal (roll and pitch go
                // there, as a setpoint does), else where the payload is,
                // joined from there (yaw: the estimate's heading in the sense
                // of this command's roll and pitch, not its Euler yaw, which at
                // and near nadir is any angle: the payload would be turned to
                // it).
                let start = match (i, mode) {
                    (2, _) => attitude::heading_for(&q, euler[0], euler[1]),
                    (_, AxisMode::Lock) => goal,
                    _ => estimate[i],
                };
                let t = Target { angle: start, rate: 0.0 };
                self.targets.target[i] = Some(t);
                if !shaped(mode) && mode != AxisMode::Lock {
                    self.targets.join[i] = Some(Join { from_mode: None, from: t, setpoint: euler[i], since: 0.0 });
                }
            }
            let Some(t) = &mut self.targets.target[i] else { continue };
            let to_ff = step_law(t, goal, shaped(mode), &shape, dt);
            let to = *t;
            (target[i], rate[i]) = match self.targets.join[i] {
                Some(mut j) if j.since + dt < JOIN_S => {
                    j.since += dt;
                    let from_ff = match j.from_mode {
                        Some(m) => {
                            let mut old = euler;
                            old[i] = j.setpoint;
                            let g = self.axis_goal(i, m, vehicle, old, fresh.is_some(), dt);
                            step_law(&mut j.from, g, shaped(m), &shape, dt)
                        }
                        None => 0.0,
                    };
                    self.targets.join[i] = Some(j);
                    let w = j.weight();
                    (wrap_pi(j.from.angle + w * wrap_pi(to.angle - j.from.angle)), (1.0 - w) * from_ff + w * to_ff)
                }
                _ => {
                    self.targets.join[i] = None;
                    (to.angle, to_ff)
                }
            };
            // Follow's state only while a law in force uses it.
            let follows = |m: Option<AxisMode>| m == Some(AxisMode::Follow);
            if !follows(Some(mode)) && !follows(self.targets.join[i].and_then(|j| j.from_mode)) {
                self.targets.held_goal[i] = None;
                if i == 2 {
                    self.vehicle_yaw_lpf_rad = None;
                }
            }
        }
        self.targets.modes = Some(modes.map(effective));
        // Pitch stays a pitch.
        target[1] = target[1].clamp(-std::f64::consts::FRAC_PI_2, std::f64::consts::FRAC_PI_2);
        let qd = attitude::from_euler(target[0], target[1], target[2]);
        let rate = euler_rates_to_body(target[0], target[1], rate);
        let e = attitude::log(&(qd.inverse() * q));
        (rate, [e[0], e[1], e[2]])
    }

    /// Axis `i`'s goal in `mode` for the setpoint `euler`: in lock the
    /// setpoint; in fpv the vehicle's angle plus it; in follow the same
    /// behind the deadband (yaw: the heading of [`Self::follow_heading`]).
    fn axis_goal(
        &mut self,
        i: usize,
        mode: AxisMode,
        vehicle: Option<[f64; 3]>,
        euler: [f64; 3],
        fresh: bool,
        dt: f64,
    ) -> f64 {
        match (mode, vehicle) {
            (AxisMode::Follow, Some(v)) if i == 2 => {
                let h = self.follow_heading(v[2], fresh, dt);
                self.targets.backlash(2, h + euler[2], self.params.yaw_follow_deadband_rad)
            }
            (AxisMode::Follow, Some(v)) => {
                self.targets.backlash(i, v[i] + euler[i], self.params.follow.deadband_rad[i])
            }
            (AxisMode::Fpv, Some(v)) => wrap_pi(v[i] + euler[i]),
            _ => euler[i],
        }
    }

    /// Follow mode's heading to follow: the vehicle's heading `v`, low-passed
    /// (its yaw wobble is a disturbance to reject, not a turn to follow)
    /// while it comes from the estimate; the vehicle's own heading (`fresh`)
    /// is not: the yaw target's lag is then the only smoothing (one lag, not
    /// two, behind a turn), and the deadband rejects its wobble. Back from the
    /// estimate's heading (low-passed, so behind in a turn) to the vehicle's:
    /// low-passed too until within 0.5°, then direct; no jump either way.
    fn follow_heading(&mut self, v: f64, fresh: bool, dt: f64) -> f64 {
        let k = 1.0 - (-dt / self.params.yaw_follow_time_s).exp();
        let h = *self.vehicle_yaw_lpf_rad.get_or_insert(v);
        let direct = fresh && (self.vehicle.yaw_direct || wrap_pi(v - h).abs() < 0.5_f64.to_radians());
        self.vehicle.yaw_direct = direct;
        let h = if direct { v } else { wrap_pi(h + k * wrap_pi(v - h)) };
        self.vehicle_yaw_lpf_rad = Some(h);
        h
    }
}

/// A setpoint younger than this at a mode change was meant for the new
/// mode: it is not re-expressed (see [`ControllerRuntime::attitude_error`]), s.
const FRESH_SETPOINT_S: f64 = 0.5;

/// The body rates (x, y, z) of the REP-103 (z-y-x) Euler angles roll `r`
/// and pitch `p` changing at `d` (roll, pitch, yaw rates), rad/s.
fn euler_rates_to_body(r: f64, p: f64, d: [f64; 3]) -> [f64; 3] {
    let (sr, cr) = r.sin_cos();
    let (sp, cp) = p.sin_cos();
    [d[0] - sp * d[2], cr * d[1] + sr * cp * d[2], -sr * d[1] + cr * cp * d[2]]
}
