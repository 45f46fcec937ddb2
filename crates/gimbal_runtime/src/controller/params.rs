//! The controller runtime's parameters and its enumerated choices.

use gimbal_core::control::ControllerConfig;
use gimbal_core::control::estimator::AttitudeParams;
use gimbal_core::control::feedforward::FeedforwardParams;
use gimbal_core::control::filter::{FilterError, GyroFilterParams};
use gimbal_core::edges::EdgeParams;
use gimbal_core::params::{ParamError, Rule, Table};

gimbal_core::spelled_enum! {
/// When the controller steps.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Trigger("trigger") {
    /// On its own fixed-rate timer at `rate_hz`, with the latest samples
    /// (real time; the default).
    Timer => "timer",
    /// Once per new IMU sample, when that sample is complete (lockstep:
    /// deterministic, the simulator owns time).
    Sample => "sample",
}
}

gimbal_core::spelled_enum! {
/// How the controller's torque demand on the payload axes becomes joint
/// torques.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kinematics("kinematics") {
    /// τ = J(q)ᵀ T_E from the measured joint angles (virtual work), damped
    /// near the roll singularity: correct at any pose. Needs `joint_states`.
    Jacobian => "jacobian",
    /// The paper's fixed pairing (azimuth ↔ z, roll ↔ x, pitch ↔ y), exact
    /// only at zero joint angles: kept to reproduce the paper's tables.
    Paper => "paper",
}
}

gimbal_core::spelled_enum! {
/// What an axis's angle in an attitude setpoint means (`roll_mode`,
/// `pitch_mode`, `yaw_mode`; for yaw, MAVLink gimbal protocol v2's
/// GIMBAL_MANAGER_FLAGS_YAW_LOCK).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum AxisMode("axis mode") {
    /// Relative to the vehicle: the payload turns with it, smoothly
    /// (`yaw_follow_time_s`, `follow.*`), behind a deadband.
    Follow => "follow",
    /// In the earth frame, whatever the vehicle does.
    Lock => "lock",
    /// Relative to the vehicle, rigidly: no deadband, no lag (first-person
    /// view: with roll and pitch in fpv the horizon tilts with the vehicle).
    /// On a switch to it the target joins the vehicle's angle smoothly.
    Fpv => "fpv",
}
}

/// The yaw axis's [`AxisMode`].
pub type YawMode = AxisMode;

/// The controller runtime's parameters (the node's own, QoS, `/tf`,
/// real-time, lifecycle and the debug rate, are `gimbal_ros`'s
/// `ControllerNodeParams`). Arrays of three are in `joints` order.
#[derive(Debug, Clone, PartialEq)]
pub struct ControllerParams {
    /// Control rate, Hz.
    pub rate_hz: f64,
    /// Names of the azimuth, roll and pitch joints, in that order.
    pub joints: [String; 3],
    /// No IMU sample for this long → zero effort, adaptation frozen, STALE, s.
    pub imu_timeout_s: f64,
    /// When to step.
    pub trigger: Trigger,
    /// With `trigger: sample`: a sample waits for a setpoint stamped at or after it (the latest at or before it is used).
    pub setpoint_sync: bool,
    /// With `trigger: sample`: a sample waits for the joint state with its stamp.
    pub joint_state_sync: bool,
    /// No joint state for this long → zero effort, adaptation frozen, STALE (0 = not required), s.
    pub joint_state_timeout_s: f64,
    /// After an outage (stale data, disabled) the effort ramps in from zero over this long, s.
    pub recovery_ramp_s: f64,
    /// Gyro readings beyond this magnitude are rejected, rad/s.
    pub max_gyro_rate_rad_s: f64,
    /// Rate setpoints beyond this are rejected, rad/s.
    pub max_setpoint_rate_rad_s: f64,
    /// Angle setpoints beyond this are rejected, rad.
    pub max_setpoint_angle_rad: f64,
    /// Input stamps later than now plus this are rejected, s.
    pub max_future_stamp_s: f64,
    /// Soft joint limits, lower, rad.
    pub joint_lower_rad: [f64; 3],
    /// Soft joint limits, upper, rad.
    pub joint_upper_rad: [f64; 3],
    /// Effort towards a soft limit scales down linearly to zero over this distance from it, rad.
    pub joint_margin_rad: f64,
    /// Payload torque → joint torque mapping.
    pub kinematics: Kinematics,
    /// The Jacobian mapping is damped while the smallest singular value of J(q) is below this, 1.
    pub jacobian_min_singular_value: f64,
    /// Largest damping factor λ of the damped mapping (at the singularity), 1.
    pub jacobian_damping: f64,
    /// Attitude estimation (`attitude.*`).
    pub attitude: AttitudeParams,
    /// A vehicle attitude further than this from the IMU sample's stamp is stale, s.
    pub vehicle_timeout_s: f64,
    /// Once the estimate follows the vehicle, a vehicle attitude that disagrees with it by more than this is a jump and is not used, rad.
    pub vehicle_max_jump_rad: f64,
    /// Meaning of the yaw of attitude setpoints.
    pub yaw_mode: YawMode,
    /// Meaning of the roll of attitude setpoints.
    pub roll_mode: AxisMode,
    /// Meaning of the pitch of attitude setpoints.
    pub pitch_mode: AxisMode,
    /// Time constant of the yaw target's approach, s.
    pub yaw_follow_time_s: f64,
    /// Follow mode: backlash of the yaw goal around the vehicle's heading (plus the setpoint), rad.
    pub yaw_follow_deadband_rad: f64,
    /// Follow shaping (`follow.*`).
    pub follow: super::follow::FollowParams,
    /// Joystick mapping (`manual.*`).
    pub manual: super::manual::ManualParams,
    /// Gyro filter chain between the IMU and the controller (`gyro_filter.*`), designed at `rate_hz`.
    pub gyro_filter: GyroFilterParams,
    /// Controller choice and gains.
    pub control: ControllerConfig,
    /// Feed-forward added to the controller's joint torques (`feedforward.*`).
    pub feedforward: FeedforwardParams,
    /// The edges to the hardware (`start_enabled`, `imu.*`, `joints.*`, `calibration.*`).
    pub edges: EdgeParams,
}

gimbal_core::param_table! {
    ControllerParams {
        rate_hz = 1000.0 => ("rate_hz", "Hz", Rule::AboveUpTo(0.0, 20_000.0), "control rate", read_only),
        joints = ["azimuth_joint", "roll_joint", "pitch_joint"].map(String::from) => (
            "joints", "", Rule::Names, "names of the azimuth, roll and pitch joints, in that order", read_only
        ),
        imu_timeout_s = 0.05 => (
            "imu_timeout_s", "s", Rule::Positive, "no IMU sample for this long: zero effort, adaptation frozen, STALE"
        ),
        // Timer: real time. Sample: lockstep, deterministic, the simulator
        // owns time.
        trigger = Trigger::Timer => (
            "trigger", "", Rule::None,
            "step on: timer (own fixed-rate timer, latest samples) | sample (one step per IMU sample)", read_only
        ),
        setpoint_sync = false => (
            "setpoint_sync", "", Rule::None, "sample trigger: wait for the setpoint of each sample"
        ),
        joint_state_sync = false => (
            "joint_state_sync", "", Rule::None, "sample trigger: wait for the joint state of each sample"
        ),
        // Only the soft limits use joint states when they are not required.
        joint_state_timeout_s = 0.0 => (
            "joint_state_timeout_s", "s", Rule::NonNegative,
            "no joint state for this long: zero effort, STALE; 0: imu_timeout_s with kinematics jacobian, not required with paper"
        ),
        // No torque jump.
        recovery_ramp_s = 0.05 => (
            "recovery_ramp_s", "s", Rule::NonNegative, "after an outage the effort ramps in from zero over this long"
        ),
        // 2000 °/s.
        max_gyro_rate_rad_s = 35.0 => (
            "limits.max_gyro_rate_rad_s", "rad/s", Rule::Positive, "reject gyro readings beyond this"
        ),
        max_setpoint_rate_rad_s = 3.0 => (
            "limits.max_setpoint_rate_rad_s", "rad/s", Rule::Positive, "reject rate setpoints beyond this"
        ),
        max_setpoint_angle_rad = std::f64::consts::PI => (
            "limits.max_setpoint_angle_rad", "rad", Rule::Positive, "reject angle setpoints beyond this"
        ),
        max_future_stamp_s = 1.0 => (
            "limits.max_future_stamp_s", "s", Rule::Positive, "reject input stamps later than now plus this"
        ),
        joint_lower_rad = [-1e9; 3] => (
            "limits.joint_lower_rad", "rad", Rule::Finite,
            "soft joint limits, lower (azimuth, roll, pitch); -1e9: none"
        ),
        joint_upper_rad = [1e9; 3] => (
            "limits.joint_upper_rad", "rad", Rule::Finite,
            "soft joint limits, upper (azimuth, roll, pitch), above the lower; 1e9: none"
        ),
        joint_margin_rad = 0.05 => (
            "limits.joint_margin_rad", "rad", Rule::Positive,
            "effort towards a soft limit fades to zero over this distance"
        ),
        kinematics = Kinematics::Jacobian => (
            "kinematics", "", Rule::None,
            "payload torque to joint torques: jacobian (tau = J(q)^T T, needs joint_states) | paper (fixed pairing, exact only at q = 0)"
        ),
        // J's columns are unit joint axes; σ_min ≈ |cos θ_R| near the
        // singularity, so 0.2 damps beyond θ_R ≈ 78°.
        jacobian_min_singular_value = 0.2 => (
            "jacobian.min_singular_value", "1", Rule::AboveUpTo(0.0, 1.0),
            "damp the Jacobian mapping below this smallest singular value of J(q)"
        ),
        jacobian_damping = 0.2 => (
            "jacobian.damping", "1", Rule::Positive,
            "largest damping factor of the Jacobian mapping (at the roll singularity)"
        ),
        attitude => table,
        // The autopilot streams its attitude at 50 Hz or more.
        vehicle_timeout_s = 0.2 => (
            "vehicle.timeout_s", "s", Rule::Positive,
            "a vehicle attitude further than this from the IMU sample's stamp is stale (attitude.heading_source: vehicle)"
        ),
        // 5°: the estimate between two 50 Hz vehicle samples moves far less.
        vehicle_max_jump_rad = 5.0_f64.to_radians() => (
            "vehicle.max_jump_rad", "rad", Rule::Positive,
            "once the estimate follows the vehicle, a vehicle attitude further than this from it is a jump: not used (for up to 2 s, then followed again, smoothly)"
        ),
        yaw_mode = YawMode::Follow => (
            "yaw_mode", "", Rule::None,
            "yaw of angle and attitude setpoints: follow (relative to the vehicle, smoothly) | lock (earth frame) | fpv (relative to the vehicle, rigidly)"
        ),
        roll_mode = AxisMode::Lock => (
            "roll_mode", "", Rule::None,
            "roll of angle and attitude setpoints: lock (earth frame, level) | follow (relative to the vehicle, smoothly) | fpv (relative to the vehicle, rigidly)"
        ),
        pitch_mode = AxisMode::Lock => (
            "pitch_mode", "", Rule::None,
            "pitch of angle and attitude setpoints: lock (earth frame) | follow (relative to the vehicle, smoothly) | fpv (relative to the vehicle, rigidly)"
        ),
        // Follow: to the vehicle's heading plus the setpoint, which is
        // low-passed with the same time constant first; lock: to the setpoint.
        yaw_follow_time_s = 0.3 => (
            "yaw_follow_time_s", "s", Rule::Positive, "time constant of the yaw target's approach"
        ),
        // 0.75°: the payload does not copy the vehicle's yaw wobble.
        yaw_follow_deadband_rad = 0.75_f64.to_radians() => (
            "yaw_follow_deadband_rad", "rad", Rule::NonNegative,
            "follow mode: the yaw goal moves only beyond this from the vehicle's heading"
        ),
        follow => table,
        manual => table,
        edges => table,
        gyro_filter => table,
        // The product's law; the paper's (`paper`) stays selectable and is
        // the experiment's default (ControllerConfig::default()).
        control = ControllerConfig::product() => table,
        feedforward => table,
    }
    check = ControllerParams::check_rules;
}

impl ControllerParams {
    /// Control period, s.
    #[must_use]
    pub fn period_s(&self) -> f64 {
        1.0 / self.rate_hz
    }

    fn check_rules(&self) -> Result<(), ParamError> {
        for i in 0..3 {
            if self.joint_lower_rad[i] >= self.joint_upper_rad[i] {
                return Err(ParamError::invalid(
                    &format!("limits.joint_upper_rad[{i}]"),
                    self.joint_upper_rad[i],
                    format!("must be above limits.joint_lower_rad[{i}] = {}", self.joint_lower_rad[i]),
                ));
            }
        }
        if self.attitude.heading_source == gimbal_core::control::estimator::HeadingSource::Vehicle
            && self.attitude.source != gimbal_core::control::estimator::AttitudeSource::Complementary
        {
            return Err(ParamError::invalid(
                "attitude.heading_source",
                "vehicle",
                format!("needs attitude.source complementary (it is {})", self.attitude.source.as_str()),
            ));
        }
        for i in 0..3 {
            let r = self.manual.max_rate_rad_s[i];
            if r.abs() > self.max_setpoint_rate_rad_s {
                return Err(ParamError::invalid(
                    &format!("manual.max_rate_rad_s[{i}]"),
                    r,
                    format!("must be within limits.max_setpoint_rate_rad_s = {}", self.max_setpoint_rate_rad_s),
                ));
            }
        }
        self.edges.validate()?;
        self.gyro_filter.design(self.rate_hz).map_err(|e| filter_param_error(&e))?;
        Table::check(&self.control)
    }
}

/// A filter design error as the parameter it came from (`gyro_filter.*`).
pub(super) fn filter_param_error(e: &FilterError) -> ParamError {
    let FilterError::Invalid { field, value, reason } = e;
    ParamError::invalid(&format!("gyro_filter.{field}"), value, *reason)
}
