//! The inputs: IMU samples, joint states, and their validation (finite,
//! within the configured limits, stamps in order and not from the future).

use nalgebra::UnitQuaternion;

use gimbal_core::control::axes;
use gimbal_core::control::estimator::AttitudeSource;
use gimbal_core::edges::CalibrationState;
use gimbal_core::time::s_to_ns;

use super::{ControllerRuntime, SPACING_AVERAGE_SAMPLES, Stamped};

/// A rejected input message. The previous good input stays in use.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum InputError {
    /// A field is not finite.
    #[error("{topic}: {field} = {value} is not finite")]
    NonFinite {
        /// The topic.
        topic: &'static str,
        /// Which field.
        field: &'static str,
        /// The value.
        value: f64,
    },
    /// A joint-state entry is not finite.
    #[error("joint_states: {field} = {value} is not finite")]
    JointNonFinite {
        /// Which entry, e.g. `position[2] (pitch_joint)`.
        field: String,
        /// The value.
        value: f64,
    },
    /// A field is beyond its configured limit.
    #[error("{topic}: {field} = {value} exceeds the limit {limit} (parameter {parameter})")]
    OutOfRange {
        /// The topic.
        topic: &'static str,
        /// Which field.
        field: &'static str,
        /// The value.
        value: f64,
        /// The limit.
        limit: f64,
        /// The parameter that sets it.
        parameter: &'static str,
    },
    /// A joint of `joints` is missing from a JointState.
    #[error("joint_states: joint '{joint}' missing (names = {names:?})")]
    MissingJoint {
        /// Which joint.
        joint: String,
        /// The names received.
        names: Vec<String>,
    },
    /// A JointState array has the wrong length.
    #[error("joint_states: {field} has {got} entries for {names} names")]
    Length {
        /// Which array.
        field: &'static str,
        /// Its length.
        got: usize,
        /// Number of names.
        names: usize,
    },
    /// A stamp lies in the future.
    #[error("{topic}: stamp {stamp_ns} ns is more than limits.max_future_stamp_s ahead of now ({now_ns} ns)")]
    FromTheFuture {
        /// The topic.
        topic: &'static str,
        /// The stamp.
        stamp_ns: i64,
        /// Now.
        now_ns: i64,
    },
    /// A `joy` axis the mapping reads is missing or unusable.
    #[error("joy: {field} = {value} {reason}")]
    Joy {
        /// Which entry, e.g. `axes[3]`.
        field: String,
        /// The value.
        value: f64,
        /// Why it is refused.
        reason: &'static str,
    },
    /// A field is outside its valid range (not a parameter: a definition).
    #[error("{topic}: {field} = {value} {reason}")]
    Invalid {
        /// The topic.
        topic: &'static str,
        /// Which field.
        field: &'static str,
        /// The value.
        value: f64,
        /// Why.
        reason: &'static str,
    },
    /// A command the configuration cannot carry out.
    #[error("{topic}: refused: {reason}")]
    Unsupported {
        /// The topic.
        topic: &'static str,
        /// Why.
        reason: &'static str,
    },
    /// `attitude.source` is `imu_orientation` but the IMU message has none.
    #[error(
        "imu: no orientation (orientation_covariance[0] = -1) but attitude.source = imu_orientation: \
         use a driver that fills orientation or set attitude.source to complementary or gyro"
    )]
    NoOrientation,
    /// A frame name says the data is in frames the controller does not use.
    #[error("{topic}: {field} = '{frame}' {reason}")]
    Frame {
        /// The topic.
        topic: &'static str,
        /// Which field.
        field: &'static str,
        /// The frame name given.
        frame: String,
        /// Why it is refused.
        reason: &'static str,
    },
    /// A place given in another frame than the world frame of the
    /// vehicle's odometry (or before any odometry named it).
    #[error("{topic}: header.frame_id = '{frame}' is not the world frame of vehicle/odometry ({expected})")]
    WorldFrame {
        /// The topic.
        topic: &'static str,
        /// The frame name given.
        frame: String,
        /// The odometry's `header.frame_id`, or why there is none.
        expected: String,
    },
    /// A stamp went backwards.
    #[error("{topic}: stamp {stamp_ns} ns is older than the previous {previous_ns} ns")]
    OutOfOrder {
        /// The topic.
        topic: &'static str,
        /// The stamp.
        stamp_ns: i64,
        /// The previous stamp.
        previous_ns: i64,
    },
}

/// The accelerometer and orientation parts of an IMU message.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ImuExtras {
    /// `linear_acceleration` (x, y, z), m/s², if the driver fills it
    /// (`linear_acceleration_covariance[0]` ≠ −1).
    pub accel_m_s2: Option<[f64; 3]>,
    /// `orientation` (x, y, z, w), if the driver fills it
    /// (`orientation_covariance[0]` ≠ −1).
    pub orientation_xyzw: Option<[f64; 4]>,
}

/// A backwards jump of the input time larger than this means its source
/// restarted (a simulator run from t = 0): the input history is dropped.
const TIME_JUMP_NS: i64 = 100_000_000;

impl ControllerRuntime {
    /// `topic`'s source restarted its clock: its history (only its own; the
    /// other topics may come from other sources) is forgotten.
    fn forget_inputs(&mut self, topic: &'static str) {
        match topic {
            "imu" => {
                self.imu = None;
                self.attitude_stamp_ns = None;
                self.imu_spacing_s = None;
                self.last_sample_ns = None;
            }
            "joint_states" => self.joints = None,
            // setpoint/rate and setpoint/angle share one history.
            _ => {
                self.pending_len = 0;
                self.newest_setpoint_ns = None;
            }
        }
        self.counters.time_jumps += 1;
    }

    pub(super) fn check_stamp(
        &mut self,
        topic: &'static str,
        stamp_ns: i64,
        prev: Option<i64>,
        now_ns: i64,
    ) -> Result<(), InputError> {
        if stamp_ns > now_ns.saturating_add(s_to_ns(self.params.max_future_stamp_s)) {
            return Err(InputError::FromTheFuture { topic, stamp_ns, now_ns });
        }
        if let Some(previous_ns) = prev {
            if stamp_ns < previous_ns.saturating_sub(TIME_JUMP_NS) {
                self.forget_inputs(topic);
            } else if stamp_ns < previous_ns {
                return Err(InputError::OutOfOrder { topic, stamp_ns, previous_ns });
            }
        }
        Ok(())
    }

    /// An IMU message: stamp and `angular_velocity` (x, y, z), rad/s.
    ///
    /// # Errors
    /// [`InputError`] if a rate is non-finite or beyond
    /// `limits.max_gyro_rate_rad_s`, or the stamp went backwards.
    pub fn on_imu(&mut self, stamp_ns: i64, rate_xyz: [f64; 3], now_ns: i64) -> Result<(), InputError> {
        let prev = self.imu.map(|s| s.stamp_ns);
        let r = self.check_imu(rate_xyz).and_then(|()| self.check_stamp("imu", stamp_ns, prev, now_ns));
        if r.is_err() {
            self.counters.imu_rejected += 1;
            return r;
        }
        // After a restart `self.imu` is None: no spacing across it.
        if let Some(prev) = self.imu {
            let gap_ns = stamp_ns.saturating_sub(prev.stamp_ns);
            // Missing samples, in units of the longer of the control period
            // and the measured IMU spacing (as for late samples), before the
            // spacing learns from this interval.
            let period_ns = s_to_ns(self.params.period_s().max(self.imu_spacing_s.unwrap_or(0.0))).max(1);
            if gap_ns > period_ns + period_ns / 2 {
                self.counters.imu_gaps += u64::try_from((gap_ns + period_ns / 2) / period_ns - 1).unwrap_or(0);
            }
            let spacing_s = gimbal_core::time::ns_to_s(gap_ns);
            if spacing_s > 0.0 && spacing_s <= self.params.imu_timeout_s {
                let mean = self.imu_spacing_s.get_or_insert(spacing_s);
                *mean += (spacing_s - *mean) / SPACING_AVERAGE_SAMPLES;
            }
        }
        // The edges: IMU axes → payload axes, then the start-up bias out.
        // Everything after this sees the payload frame only.
        let rate = self.mounting.to_payload(rate_xyz);
        self.calibration.on_sample(stamp_ns, rate, self.params.imu_timeout_s);
        let rate = match self.calibration.state() {
            CalibrationState::Done { bias_rad_s } => std::array::from_fn(|i| rate[i] - bias_rad_s[i]),
            _ => rate,
        };
        self.imu = Some(Stamped { stamp_ns, received_ns: now_ns, value: axes::payload_to_joint(rate) });
        Ok(())
    }

    /// An IMU message with its accelerometer and orientation parts: as
    /// [`Self::on_imu`], and the extras kept for the attitude estimator.
    ///
    /// # Errors
    /// As [`Self::on_imu`]; also, for the source that uses them, a
    /// non-finite acceleration (`complementary`), or an orientation that is
    /// missing or not a unit quaternion (`imu_orientation`). Nothing is kept then.
    pub fn on_imu_full(
        &mut self,
        stamp_ns: i64,
        rate_xyz: [f64; 3],
        extras: ImuExtras,
        now_ns: i64,
    ) -> Result<(), InputError> {
        // Only what the attitude source uses is looked at (a driver may
        // leave the other fields at zero or garbage).
        let source = self.params.attitude.source;
        let extras = ImuExtras {
            accel_m_s2: extras.accel_m_s2.filter(|_| source == AttitudeSource::Complementary),
            orientation_xyzw: extras.orientation_xyzw.filter(|_| source == AttitudeSource::ImuOrientation),
        };
        let r = self.check_imu_extras(&extras);
        if r.is_err() {
            self.counters.imu_rejected += 1;
            return r;
        }
        self.on_imu(stamp_ns, rate_xyz, now_ns)?;
        self.imu_extras = ImuExtras {
            accel_m_s2: extras.accel_m_s2.map(|a| self.mounting.to_payload(a)),
            orientation_xyzw: extras.orientation_xyzw.map(|o| self.mounting.orientation_to_payload(o)),
        };
        Ok(())
    }

    fn check_imu_extras(&self, extras: &ImuExtras) -> Result<(), InputError> {
        if let Some(a) = extras.accel_m_s2 {
            for (x, field) in a.iter().zip(["linear_acceleration.x", "linear_acceleration.y", "linear_acceleration.z"])
            {
                if !x.is_finite() {
                    return Err(InputError::NonFinite { topic: "imu", field, value: *x });
                }
            }
        }
        match extras.orientation_xyzw {
            Some(o) => check_quaternion("imu", o).map(|_| ()),
            None if self.params.attitude.source == AttitudeSource::ImuOrientation => Err(InputError::NoOrientation),
            None => Ok(()),
        }
    }

    fn check_imu(&self, rate_xyz: [f64; 3]) -> Result<(), InputError> {
        for (x, field) in rate_xyz.iter().zip(["angular_velocity.x", "angular_velocity.y", "angular_velocity.z"]) {
            if !x.is_finite() {
                return Err(InputError::NonFinite { topic: "imu", field, value: *x });
            }
            if x.abs() > self.params.max_gyro_rate_rad_s {
                return Err(InputError::OutOfRange {
                    topic: "imu",
                    field,
                    value: *x,
                    limit: self.params.max_gyro_rate_rad_s,
                    parameter: "limits.max_gyro_rate_rad_s",
                });
            }
        }
        Ok(())
    }

    /// A JointState message, matched by name against `joints` (extra names ignored).
    ///
    /// # Errors
    /// [`InputError`] for a missing joint, arrays of the wrong length
    /// (`velocity` may be empty), or non-finite values.
    pub fn on_joint_state(
        &mut self,
        stamp_ns: i64,
        names: &[String],
        position: &[f64],
        velocity: &[f64],
        now_ns: i64,
    ) -> Result<(), InputError> {
        match self.check_joint_state(names, position, velocity) {
            Ok((pos, vel)) => {
                self.on_joint_arrays(stamp_ns, pos, vel, now_ns)?;
                if velocity.is_empty() {
                    self.count_joint_state_without_velocity();
                }
                Ok(())
            }
            Err(e) => {
                self.counters.joint_states_rejected += 1;
                Err(e)
            }
        }
    }

    fn check_joint_state(
        &self,
        names: &[String],
        position: &[f64],
        velocity: &[f64],
    ) -> Result<([f64; 3], [f64; 3]), InputError> {
        match_joint_state(&self.params.joints, names, position, velocity)
    }

    /// A JointState already matched to `joints` order (by
    /// [`match_joint_state`], off the control thread).
    ///
    /// # Errors
    /// [`InputError`] for a stamp from the future or out of order.
    pub fn on_joint_arrays(
        &mut self,
        stamp_ns: i64,
        position: [f64; 3],
        velocity: [f64; 3],
        now_ns: i64,
    ) -> Result<(), InputError> {
        let prev = self.joints.map(|j| j.stamp_ns);
        if let Err(e) = self.check_stamp("joint_states", stamp_ns, prev, now_ns) {
            self.counters.joint_states_rejected += 1;
            return Err(e);
        }
        // The edges: the drivers' sense and zero → our joint convention.
        let value = (self.params.edges.joint_position_in(position), self.params.edges.joint_velocity_in(velocity));
        self.joints = Some(Stamped { stamp_ns, received_ns: now_ns, value });
        Ok(())
    }

    /// Counts an accepted JointState that came without velocities (matched
    /// off the control thread, where the message was seen).
    pub fn count_joint_state_without_velocity(&mut self) {
        self.counters.joint_states_without_velocity += 1;
    }

    /// Counts a JointState rejected off the control thread.
    pub fn count_rejected_joint_state(&mut self) {
        self.counters.joint_states_rejected += 1;
    }

    /// Joint angles and rates (joint order) of the last accepted JointState.
    #[must_use]
    pub fn joint_state(&self) -> Option<([f64; 3], [f64; 3])> {
        self.joints.map(|j| j.value)
    }
}

/// Matches a JointState to `joints` order: (positions, velocities).
///
/// # Errors
/// [`InputError`] for a missing joint, arrays of the wrong length
/// (`velocity` may be empty), or non-finite values.
pub fn match_joint_state(
    joints: &[String; 3],
    names: &[String],
    position: &[f64],
    velocity: &[f64],
) -> Result<([f64; 3], [f64; 3]), InputError> {
    {
        if position.len() != names.len() {
            return Err(InputError::Length { field: "position", got: position.len(), names: names.len() });
        }
        if !velocity.is_empty() && velocity.len() != names.len() {
            return Err(InputError::Length { field: "velocity", got: velocity.len(), names: names.len() });
        }
        let mut pos = [0.0; 3];
        let mut vel = [0.0; 3];
        for (k, joint) in joints.iter().enumerate() {
            let Some(i) = names.iter().position(|n| n == joint) else {
                return Err(InputError::MissingJoint { joint: joint.clone(), names: names.to_vec() });
            };
            pos[k] = position[i];
            vel[k] = velocity.get(i).copied().unwrap_or(0.0);
            for (field, x) in [("position", pos[k]), ("velocity", vel[k])] {
                if !x.is_finite() {
                    return Err(InputError::JointNonFinite { field: format!("{field}[{i}] ({joint})"), value: x });
                }
            }
        }
        Ok((pos, vel))
    }
}

/// A finite quaternion of norm within [0.9, 1.1], normalised.
pub(super) fn check_quaternion(topic: &'static str, xyzw: [f64; 4]) -> Result<UnitQuaternion<f64>, InputError> {
    for (x, field) in xyzw.iter().zip(["quaternion.x", "quaternion.y", "quaternion.z", "quaternion.w"]) {
        if !x.is_finite() {
            return Err(InputError::NonFinite { topic, field, value: *x });
        }
    }
    let q = nalgebra::Quaternion::new(xyzw[3], xyzw[0], xyzw[1], xyzw[2]);
    let n = q.norm();
    if !(0.9..=1.1).contains(&n) {
        return Err(InputError::Invalid {
            topic,
            field: "quaternion (norm)",
            value: n,
            reason: "is not a unit quaternion (norm must be within [0.9, 1.1]; it is normalised)",
        });
    }
    Ok(UnitQuaternion::new_normalize(q))
}

pub(super) fn check_vector(
    topic: &'static str,
    v: [f64; 3],
    limit: f64,
    parameter: &'static str,
) -> Result<(), InputError> {
    for (x, field) in v.iter().zip(["vector.x", "vector.y", "vector.z"]) {
        if !x.is_finite() {
            return Err(InputError::NonFinite { topic, field, value: *x });
        }
        if x.abs() > limit {
            return Err(InputError::OutOfRange { topic, field, value: *x, limit, parameter });
        }
    }
    Ok(())
}
