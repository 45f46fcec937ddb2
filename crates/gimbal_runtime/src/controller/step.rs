//! The step: freshness of the inputs, the timer and sample triggers, the
//! control law with the recovery ramp, and the soft joint limits.

use gimbal_core::control::feedforward::base_rate_from_payload;
use gimbal_core::control::{ControlInput, Controller, Gains, Reference, StepReport, axes};
use gimbal_core::time::s_to_ns;

use super::{Command, ControllerRuntime, Kinematics, Status, StepOutput, age_s};

/// A sample spacing outside [`DT_MIN_PERIODS`, `DT_MAX_PERIODS`] control
/// periods is an outlier (a gap or a burst): the step uses the nominal period.
const DT_MIN_PERIODS: f64 = 0.25;

/// See [`DT_MIN_PERIODS`].
const DT_MAX_PERIODS: f64 = 4.0;

/// A timer step whose IMU sample arrived longer ago than this many sample
/// periods used a late (or dropped) sample.
const LATE_SAMPLE_PERIODS: f64 = 1.5;

impl ControllerRuntime {
    /// A timer step's sample is late when it arrived longer ago than this:
    /// 1.5 × the longer of the control period and the measured IMU spacing
    /// (an IMU slower than the loop is not late every other step), s.
    fn late_threshold_s(&self) -> f64 {
        LATE_SAMPLE_PERIODS * self.params.period_s().max(self.imu_spacing_s.unwrap_or(0.0))
    }

    /// dt for a sample-trigger step on a sample stamped `stamp_ns`: its
    /// spacing to the previous sample used, bounded to [0.25, 4] control
    /// periods; outside (a gap, a burst, the first sample), the nominal
    /// period (outliers counted), s.
    fn sample_dt_s(&mut self, stamp_ns: i64) -> f64 {
        let nominal_s = self.params.period_s();
        let Some(prev_ns) = self.last_sample_ns else { return nominal_s };
        let spacing_s = gimbal_core::time::ns_to_s(stamp_ns - prev_ns);
        if (DT_MIN_PERIODS * nominal_s..=DT_MAX_PERIODS * nominal_s).contains(&spacing_s) {
            spacing_s
        } else {
            self.counters.dt_outliers += 1;
            nominal_s
        }
    }

    fn run(&mut self, stamp_ns: i64, status: Status, now_ns: i64) -> StepOutput {
        let dt = self.dt_s;
        let status = match status {
            Status::Running if !self.calibration.ready() => Status::Calibrating,
            Status::Running if !self.enabled => Status::Disabled,
            s => s,
        };
        let recovering = status == Status::Running && self.status != Status::Running && self.has_run;
        self.status = status;
        let mut joint_limited = [false; 3];
        // The Jacobian mapping cannot act without the joint angles.
        let status =
            if status == Status::Running && self.params.kinematics == Kinematics::Jacobian && self.joints.is_none() {
                Status::StaleJointStates
            } else {
                status
            };
        let mut jacobian_condition = 0.0;
        let mut jacobian_damped = false;
        let mut feedforward_nm = [0.0; 3];
        let mut feedforward_limited = false;
        let (effort_nm, report) = match (status, self.imu) {
            (Status::Running, Some(imu)) => {
                if recovering {
                    // Bumpless restart: the effort ramps in. The integrated
                    // error is kept: it holds the inertial attitude
                    // reference, and dropping it at every outage lets the
                    // attitude, and with it the joint angles, drift (over
                    // hundreds of outages, e.g. on a loaded machine, the
                    // roll joint walks towards gimbal lock).
                    self.ramp_total = (self.params.recovery_ramp_s / dt).round() as u32;
                    self.ramp_left = self.ramp_total;
                    self.counters.recoveries += 1;
                }
                self.has_run = true;
                let gyro = self.gyro_filter.step(imu.value);
                let rate_xyz = self.update_attitude(axes::joint_to_payload(gyro), imu.stamp_ns, dt);
                self.apply_manual(now_ns, dt);
                if !matches!(self.reference, Command::Point(_)) {
                    self.pointing.look = None;
                    self.pointing.commanded = None;
                }
                let mut attitude_rate = [0.0; 3];
                let reference = match self.reference {
                    Command::Rate(r) => {
                        self.clear_attitude_targets();
                        Reference { rate_rad_s: axes::payload_to_joint(r), angle_error_rad: None }
                    }
                    Command::Attitude(euler) => {
                        let (rate, error) = self.attitude_error(euler, dt);
                        attitude_rate = rate;
                        Reference {
                            rate_rad_s: axes::payload_to_joint(rate),
                            angle_error_rad: Some(axes::payload_to_joint(error)),
                        }
                    }
                    Command::Point(target) => {
                        // The yaw of a later angle setpoint starts afresh
                        // from the attitude then.
                        self.clear_attitude_targets();
                        let q = self.estimator.attitude();
                        let (rate, error) = self.pointing_reference(target, &q, imu.stamp_ns, dt);
                        Reference {
                            rate_rad_s: axes::payload_to_joint(rate),
                            angle_error_rad: Some(axes::payload_to_joint(error)),
                        }
                    }
                };
                let torque_map = match (self.params.kinematics, self.joints) {
                    (Kinematics::Jacobian, Some(j)) => {
                        let m = gimbal_core::control::mapping::jacobian_map(
                            &j.value.0,
                            self.params.jacobian_min_singular_value,
                            self.params.jacobian_damping,
                        );
                        jacobian_condition = m.condition;
                        jacobian_damped = m.damped;
                        Some(m.map)
                    }
                    _ => None,
                };
                let payload_rate = match self.reference {
                    Command::Rate(r) => r,
                    Command::Attitude(_) => attitude_rate,
                    Command::Point(_) => self.pointing.rate_rad_s,
                };
                let ff = self.feedforward(imu.stamp_ns, payload_rate, rate_xyz, dt);
                feedforward_nm = ff.torque_nm;
                feedforward_limited = ff.limited.iter().any(|&l| l);
                let input = ControlInput {
                    rate_rad_s: axes::payload_to_joint(rate_xyz),
                    reference,
                    freeze_adaptation: self.freeze_next,
                    torque_map,
                    joint_feedforward_nm: ff.torque_nm,
                };
                match self.controller.step(&input, dt) {
                    Ok(report) => {
                        let mut effort = report.effort_nm;
                        if self.ramp_left > 0 {
                            let k = f64::from(self.ramp_total - self.ramp_left) / f64::from(self.ramp_total);
                            effort = effort.map(|e| e * k);
                            self.ramp_left -= 1;
                        }
                        let report = *report;
                        joint_limited = self.apply_soft_limits(&mut effort);
                        (effort, report)
                    }
                    // Inputs are validated on arrival, so this is unreachable
                    // in practice; zero effort is the safe answer anyway.
                    Err(_) => ([0.0; 3], StepReport::default()),
                }
            }
            (s, imu) => {
                // Disabled, or waiting for joint states, with a fresh IMU,
                // after the estimate has started: the payload may be turned
                // (by hand, by the vehicle) while no effort is applied, so
                // the attitude estimate keeps following it; enabled again,
                // an angle setpoint's yaw still refers to the same heading.
                // The estimate still starts at the first running step (with
                // the joint angles it may need), and nothing follows while
                // calibrating (the bias is not removed yet) or stale (no
                // samples to follow).
                if let (Status::Disabled | Status::StaleJointStates, Some(imu)) = (s, imu)
                    && self.estimator.initialized()
                {
                    let gyro = self.gyro_filter.step(imu.value);
                    self.update_attitude(axes::joint_to_payload(gyro), imu.stamp_ns, dt);
                }
                self.counters.stale_steps += u64::from(matches!(status, Status::Stale | Status::StaleJointStates));
                self.counters.stale_joint_state_steps += u64::from(status == Status::StaleJointStates);
                let Gains { f, sigma } = self.controller.gains();
                let report = StepReport { adaptation_frozen: true, f, sigma, ..StepReport::default() };
                (self.controller.safe_effort(), report)
            }
        };
        let (q, b) = (self.estimator.attitude(), self.estimator.bias());
        let out = StepOutput {
            stamp_ns,
            effort_nm: self.params.edges.effort_out(effort_nm),
            report,
            status,
            joint_limited,
            attitude_xyzw: [q.i, q.j, q.k, q.w],
            gyro_bias_rad_s: [b[0], b[1], b[2]],
            jacobian_condition,
            jacobian_damped,
            kinematics: self.params.kinematics,
            joint_position_rad: self.joints.map(|j| j.value.0),
            calibration: self.calibration.state(),
            feedforward_nm,
            feedforward_limited,
        };
        self.counters.steps += 1;
        self.counters.feedforward_steps += u64::from(feedforward_nm.iter().any(|&t| t != 0.0));
        self.counters.feedforward_limited_steps += u64::from(feedforward_limited);
        self.counters.saturated_steps += u64::from(out.report.saturated.iter().any(|&s| s));
        self.counters.limited_steps += u64::from(joint_limited.iter().any(|&s| s));
        self.counters.damped_steps += u64::from(out.jacobian_damped);
        out
    }

    /// The feed-forward of this step (joint order), bounded; zero without a
    /// joint state. The friction at the joint rates of the last joint state
    /// or, with the frame-motion feed-forward in full, at its joint-rate
    /// demand (blended while it fades); plus the frames' inertial torque for
    /// the vehicle's motion at the IMU sample stamped `imu_stamp_ns`, faded in
    /// over `feedforward.frame.fade_s` when fresh vehicle motion comes and out
    /// (from its last value) when it stops, goes stale, or J(q) is singular.
    /// The vehicle's rate is taken less its estimated bias: the payload's
    /// measured rate `measured_xyz` and the joint rates give the base's rate
    /// too ([`base_rate_from_payload`]), and the difference, averaged over
    /// `feedforward.frame.bias_time_s`, is the vehicle rate's bias (not
    /// estimated from joint states without velocities).
    fn feedforward(
        &mut self,
        imu_stamp_ns: i64,
        payload_rate_rad_s: [f64; 3],
        measured_xyz: [f64; 3],
        dt: f64,
    ) -> gimbal_core::control::feedforward::FeedforwardTorque {
        let Some(j) = self.joints else { return gimbal_core::control::feedforward::FeedforwardTorque::default() };
        if !self.params.feedforward.frame.enabled {
            self.vehicle.frame_gain = 0.0;
        }
        if !self.params.feedforward.any_enabled() {
            return gimbal_core::control::feedforward::FeedforwardTorque::default();
        }
        let mut qd = j.value.1;
        let mut frame_nm = [0.0; 3];
        if self.params.feedforward.frame.enabled {
            let mut motion = self.fresh_vehicle_motion(imu_stamp_ns);
            let frame = &self.params.feedforward.frame;
            if let Some(v) = &mut motion {
                let b = &mut self.vehicle.rate_bias_rad_s;
                if frame.bias_time_s > 0.0 && self.counters.joint_states_without_velocity == 0 {
                    let implied = base_rate_from_payload(j.value.0, j.value.1, measured_xyz);
                    let k = dt / (frame.bias_time_s + dt);
                    for i in 0..3 {
                        b[i] += k * ((v.rate_rad_s[i] - implied[i]) - b[i]);
                    }
                }
                v.rate_rad_s = std::array::from_fn(|i| v.rate_rad_s[i] - b[i]);
            }
            let demand = motion.and_then(|v| frame.demand(j.value.0, payload_rate_rad_s, &v));
            let step = dt / frame.fade_s;
            let g = &mut self.vehicle.frame_gain;
            *g = if demand.is_some() { (*g + step).min(1.0) } else { (*g - step).max(0.0) };
            let g = *g;
            if let Some(d) = demand {
                self.vehicle.frame_torque_nm = d.torque_nm;
                qd = std::array::from_fn(|i| qd[i] + g * (d.joint_rate_rad_s[i] - qd[i]));
            }
            frame_nm = self.vehicle.frame_torque_nm.map(|t| t * g);
            self.counters.frame_feedforward_steps += u64::from(g > 0.0);
        }
        self.params.feedforward.bounded(qd, frame_nm)
    }

    /// Forgets the attitude command's targets (a rate command or pointing is
    /// in force): a later attitude command starts afresh from the attitude
    /// then.
    pub(super) fn clear_attitude_targets(&mut self) {
        self.targets = super::follow::AxisTargets::default();
        self.vehicle_yaw_lpf_rad = None;
    }

    /// Near a soft limit, effort towards it fades linearly to zero at the
    /// limit (and is zero beyond it); effort away from it is untouched.
    fn apply_soft_limits(&self, effort: &mut [f64; 3]) -> [bool; 3] {
        let mut limited = [false; 3];
        let Some(j) = self.joints else { return limited };
        let m = self.params.joint_margin_rad;
        for i in 0..3 {
            let q = j.value.0[i];
            let room = if effort[i] > 0.0 {
                self.params.joint_upper_rad[i] - q
            } else if effort[i] < 0.0 {
                q - self.params.joint_lower_rad[i]
            } else {
                continue;
            };
            if room < m {
                effort[i] *= (room / m).max(0.0);
                limited[i] = true;
            }
        }
        limited
    }

    pub(super) fn freshness(&self, now_ns: i64) -> Status {
        let imu_timeout = s_to_ns(self.params.imu_timeout_s);
        if self.imu.is_none_or(|s| now_ns - s.received_ns > imu_timeout) {
            return Status::Stale;
        }
        if let Some(t) = self.joint_state_timeout_s() {
            let t = s_to_ns(t);
            if self.joints.is_none_or(|j| now_ns - j.received_ns > t) {
                return Status::StaleJointStates;
            }
        }
        Status::Running
    }

    /// How old joint states may be, s, or `None` when they are not required:
    /// `joint_state_timeout_s` when set (> 0); else, with the Jacobian
    /// mapping (which cannot work without the joint angles), `imu_timeout_s`.
    #[must_use]
    pub fn joint_state_timeout_s(&self) -> Option<f64> {
        if self.params.joint_state_timeout_s > 0.0 {
            Some(self.params.joint_state_timeout_s)
        } else if self.params.kinematics == Kinematics::Jacobian {
            Some(self.params.imu_timeout_s)
        } else {
            None
        }
    }

    /// Timer trigger: one step at `now_ns` with the latest samples. Zero
    /// effort and frozen adaptation when the IMU is missing or older than
    /// `imu_timeout_s` (by arrival time), or when disabled.
    pub fn step_timer(&mut self, now_ns: i64) -> StepOutput {
        let status = self.freshness(now_ns);
        let stamp = self.imu.map_or(now_ns, |s| s.stamp_ns);
        let late_s = self.late_threshold_s();
        let late = status == Status::Running && self.imu.is_some_and(|s| age_s(now_ns, s.received_ns) > late_s);
        self.counters.late_samples += u64::from(late);
        self.dt_s = self.params.period_s();
        self.apply_setpoints_up_to(i64::MAX);
        // A late sample still gets an answer, but the gains do not learn
        // from data that no longer describes the plant.
        self.freeze_next = late;
        self.run(stamp, status, now_ns)
    }

    /// Sample trigger: steps once for the newest IMU sample if it has not
    /// been used yet and is complete (setpoint / joint state of its stamp
    /// arrived when `setpoint_sync` / `joint_state_sync` ask for it).
    /// Returns `None` when there is nothing to do yet.
    ///
    /// dt is the sample's spacing to the previous one used (bounded, see
    /// [`Counters::dt_outliers`](super::Counters::dt_outliers)). The
    /// freshness rules are the timer's, at the sample's arrival: required
    /// joint states older than `joint_state_timeout_s` give zero effort
    /// ([`Status::StaleJointStates`]); a missing IMU is
    /// [`Self::step_sample_stale`]'s.
    pub fn step_sample(&mut self) -> Option<StepOutput> {
        let imu = self.imu?;
        if self.last_sample_ns.is_some_and(|t| imu.stamp_ns <= t) {
            return None;
        }
        if self.params.setpoint_sync && self.newest_setpoint_ns.is_none_or(|t| t < imu.stamp_ns) {
            return None;
        }
        if self.params.joint_state_sync && self.joints.is_none_or(|j| j.stamp_ns != imu.stamp_ns) {
            return None;
        }
        self.apply_setpoints_up_to(imu.stamp_ns);
        self.dt_s = self.sample_dt_s(imu.stamp_ns);
        self.last_sample_ns = Some(imu.stamp_ns);
        self.freeze_next = false;
        let status = self.freshness(imu.received_ns);
        Some(self.run(imu.stamp_ns, status, imu.received_ns))
    }

    /// Sample trigger, between samples: when the IMU is missing or older
    /// than `imu_timeout_s` at `now_ns` (by arrival), a zero-effort
    /// [`Status::Stale`] step, as the timer trigger would give; `None`
    /// while the IMU is fresh. The node calls it a few times per
    /// `imu_timeout_s`, so an IMU that stops does not leave the last effort
    /// applied.
    pub fn step_sample_stale(&mut self, now_ns: i64) -> Option<StepOutput> {
        if self.freshness(now_ns) != Status::Stale {
            return None;
        }
        self.dt_s = self.params.period_s();
        self.freeze_next = false;
        let stamp = self.imu.map_or(now_ns, |s| s.stamp_ns);
        Some(self.run(stamp, Status::Stale, now_ns))
    }

    /// Stamp of the last sample `step_sample` used, ns.
    #[must_use]
    pub fn last_sample_ns(&self) -> Option<i64> {
        self.last_sample_ns
    }
}
