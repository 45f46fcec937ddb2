//! What `gimbal_controller` does, without ROS: input validation and
//! bookkeeping, the reference, staleness, enable/reset, and the step.

use nalgebra::{UnitQuaternion, Vector3};

use gimbal_core::control::estimator::{AttitudeEstimator, AttitudeParams, AttitudeSource};
use gimbal_core::control::filter::{FilterError, GyroFilter, GyroFilterParams};
use gimbal_core::control::{
    AnyController, ControlInput, Controller, ControllerConfig, Gains, Reference, StepReport, axes,
};
use gimbal_core::geometry::{attitude, kinematics};
use gimbal_core::params::{Field, ParamError, Parameters, Rule, Table};

use gimbal_core::edges::{CalibrationState, EdgeParams, EnableRefused, GyroCalibration, Mounting};
use gimbal_core::time::s_to_ns;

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
/// What the yaw of an attitude setpoint means (MAVLink gimbal protocol v2,
/// GIMBAL_MANAGER_FLAGS_YAW_LOCK).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum YawMode("yaw mode") {
    /// Yaw relative to the vehicle: the payload turns with it (smoothly,
    /// `yaw_follow_time_s`); roll and pitch stay earth-stabilized.
    Follow => "follow",
    /// Yaw in the earth frame, whatever the vehicle does.
    Lock => "lock",
}
}

/// The controller runtime's parameters (the node's own, QoS, `/tf`,
/// real-time, lifecycle and the debug rate, are `gimbal_ros`'s
/// `ControllerParams`). Arrays of three are in `joints` order.
#[derive(Debug, Clone, PartialEq)]
pub struct ControllerParams {
    /// Control rate, Hz, in (0, 20000]. `rate_hz`, default 1000. Read-only at run time.
    pub rate_hz: f64,
    /// Names of the azimuth, roll and pitch joints, in that order. `joints`. Read-only.
    pub joints: [String; 3],
    /// No IMU sample for this long → zero effort, adaptation frozen, STALE, s, > 0. `imu_timeout_s`, default 0.05.
    pub imu_timeout_s: f64,
    /// When to step. `trigger`, default `timer`. Read-only.
    pub trigger: Trigger,
    /// With `trigger: sample`: a sample is complete only once a setpoint
    /// stamped at or after it has arrived, and the one used is the latest
    /// stamped at or before it. `setpoint_sync`, default false.
    pub setpoint_sync: bool,
    /// With `trigger: sample`: a sample is complete only once the joint
    /// state with the same stamp has arrived. `joint_state_sync`, default false.
    pub joint_state_sync: bool,
    /// No joint state for this long → zero effort, adaptation frozen, STALE,
    /// s, ≥ 0; 0 = joint states are not required (only the soft limits use
    /// them). `joint_state_timeout_s`, default 0.
    pub joint_state_timeout_s: f64,
    /// After an outage (stale data, disabled), the effort ramps from zero to
    /// the computed value over this long: no torque jump, s, ≥ 0.
    /// `recovery_ramp_s`, default 0.05.
    pub recovery_ramp_s: f64,
    /// Gyro readings beyond this magnitude are rejected, rad/s, > 0. `limits.max_gyro_rate_rad_s`, default 35 (2000 °/s).
    pub max_gyro_rate_rad_s: f64,
    /// Rate setpoints beyond this are rejected, rad/s, > 0. `limits.max_setpoint_rate_rad_s`, default 3.
    pub max_setpoint_rate_rad_s: f64,
    /// Angle setpoints beyond this are rejected, rad, > 0. `limits.max_setpoint_angle_rad`, default π.
    pub max_setpoint_angle_rad: f64,
    /// Input stamps later than now plus this are rejected, s, > 0. `limits.max_future_stamp_s`, default 1.
    pub max_future_stamp_s: f64,
    /// Soft joint limits, lower, rad (joints order). `limits.joint_lower_rad`, default −1e9 (none).
    pub joint_lower_rad: [f64; 3],
    /// Soft joint limits, upper, rad. `limits.joint_upper_rad`, default 1e9 (none).
    pub joint_upper_rad: [f64; 3],
    /// Within this distance of a soft limit, effort towards it is scaled
    /// down linearly, reaching zero at the limit, rad, > 0. `limits.joint_margin_rad`, default 0.05.
    pub joint_margin_rad: f64,
    /// Payload torque → joint torque mapping. `kinematics`, default `jacobian`.
    pub kinematics: Kinematics,
    /// The Jacobian mapping is damped (least squares) while the smallest
    /// singular value of J(q) is below this (J's columns are unit joint
    /// axes; σ_min ≈ |cos θ_R| near the singularity), in (0, 1].
    /// `jacobian.min_singular_value`, default 0.2 (θ_R beyond ≈ 78°).
    pub jacobian_min_singular_value: f64,
    /// Largest damping factor λ of the damped mapping (reached at the
    /// singularity), > 0. `jacobian.damping`, default 0.2.
    pub jacobian_damping: f64,
    /// Attitude estimation (`attitude.*`).
    pub attitude: AttitudeParams,
    /// Meaning of the yaw of attitude setpoints. `yaw_mode`, default `follow`.
    pub yaw_mode: YawMode,
    /// Time constant of the yaw target's approach (follow: to the vehicle's
    /// heading plus the setpoint, which is low-passed with the same time
    /// constant first; lock: to the setpoint), s, > 0.
    /// `yaw_follow_time_s`, default 0.3.
    pub yaw_follow_time_s: f64,
    /// Follow mode: the yaw goal moves only when the vehicle's heading (plus
    /// the setpoint) is more than this away from it (a backlash), so the
    /// payload does not copy the vehicle's yaw wobble, rad, ≥ 0.
    /// `yaw_follow_deadband_rad`, default 0.75° (0.0131).
    pub yaw_follow_deadband_rad: f64,
    /// Gyro filter chain (low-pass, notch) between the IMU and the
    /// controller (`gyro_filter.*`), designed at `rate_hz`.
    pub gyro_filter: GyroFilterParams,
    /// Controller choice and gains; default [`ControllerConfig::product`]
    /// (bounded adaptation).
    pub control: ControllerConfig,
    /// The edges to the hardware: `start_enabled`, `imu.mounting_rpy_deg`,
    /// `joints.direction`, `joints.zero_offset_rad`, `calibration.*`.
    pub edges: EdgeParams,
}

impl Default for ControllerParams {
    fn default() -> Self {
        Self {
            rate_hz: 1000.0,
            joints: ["azimuth_joint".into(), "roll_joint".into(), "pitch_joint".into()],
            imu_timeout_s: 0.05,
            trigger: Trigger::Timer,
            setpoint_sync: false,
            joint_state_sync: false,
            joint_state_timeout_s: 0.0,
            recovery_ramp_s: 0.05,
            max_gyro_rate_rad_s: 35.0,
            max_setpoint_rate_rad_s: 3.0,
            max_setpoint_angle_rad: std::f64::consts::PI,
            max_future_stamp_s: 1.0,
            joint_lower_rad: [-1e9; 3],
            joint_upper_rad: [1e9; 3],
            joint_margin_rad: 0.05,
            kinematics: Kinematics::Jacobian,
            jacobian_min_singular_value: 0.2,
            jacobian_damping: 0.2,
            attitude: AttitudeParams::default(),
            yaw_mode: YawMode::Follow,
            yaw_follow_time_s: 0.3,
            yaw_follow_deadband_rad: 0.75_f64.to_radians(),
            gyro_filter: GyroFilterParams::default(),
            // The product's law; the paper's (`paper`) stays selectable and
            // is the experiment's default (ControllerConfig::default()).
            control: ControllerConfig::product(),
            edges: EdgeParams::default(),
        }
    }
}

impl ControllerParams {
    /// Control period, s.
    #[must_use]
    pub fn period_s(&self) -> f64 {
        1.0 / self.rate_hz
    }
}

impl Table for ControllerParams {
    fn fields(&mut self) -> Vec<Field<'_>> {
        let a = &mut self.attitude;
        let mut v = vec![
            Field::new("rate_hz", &mut self.rate_hz, "Hz", Rule::AboveUpTo(0.0, 20_000.0), "control rate").read_only(),
            Field::new(
                "joints",
                &mut self.joints,
                "",
                Rule::Names,
                "names of the azimuth, roll and pitch joints, in that order",
            )
            .read_only(),
            Field::new(
                "imu_timeout_s",
                &mut self.imu_timeout_s,
                "s",
                Rule::Positive,
                "no IMU sample for this long: zero effort, adaptation frozen, STALE",
            ),
            Field::new(
                "trigger",
                &mut self.trigger,
                "",
                Rule::None,
                "step on: timer (own fixed-rate timer, latest samples) | sample (one step per IMU sample)",
            )
            .read_only(),
            Field::new(
                "setpoint_sync",
                &mut self.setpoint_sync,
                "",
                Rule::None,
                "sample trigger: wait for the setpoint of each sample",
            ),
            Field::new(
                "joint_state_sync",
                &mut self.joint_state_sync,
                "",
                Rule::None,
                "sample trigger: wait for the joint state of each sample",
            ),
            Field::new(
                "joint_state_timeout_s",
                &mut self.joint_state_timeout_s,
                "s",
                Rule::NonNegative,
                "no joint state for this long: zero effort, STALE; 0: imu_timeout_s with kinematics jacobian, not required with paper",
            ),
            Field::new(
                "recovery_ramp_s",
                &mut self.recovery_ramp_s,
                "s",
                Rule::NonNegative,
                "after an outage the effort ramps in from zero over this long",
            ),
            Field::new(
                "limits.max_gyro_rate_rad_s",
                &mut self.max_gyro_rate_rad_s,
                "rad/s",
                Rule::Positive,
                "reject gyro readings beyond this",
            ),
            Field::new(
                "limits.max_setpoint_rate_rad_s",
                &mut self.max_setpoint_rate_rad_s,
                "rad/s",
                Rule::Positive,
                "reject rate setpoints beyond this",
            ),
            Field::new(
                "limits.max_setpoint_angle_rad",
                &mut self.max_setpoint_angle_rad,
                "rad",
                Rule::Positive,
                "reject angle setpoints beyond this",
            ),
            Field::new(
                "limits.max_future_stamp_s",
                &mut self.max_future_stamp_s,
                "s",
                Rule::Positive,
                "reject input stamps later than now plus this",
            ),
            Field::new(
                "limits.joint_lower_rad",
                &mut self.joint_lower_rad,
                "rad",
                Rule::Finite,
                "soft joint limits, lower (azimuth, roll, pitch); -1e9: none",
            ),
            Field::new(
                "limits.joint_upper_rad",
                &mut self.joint_upper_rad,
                "rad",
                Rule::Finite,
                "soft joint limits, upper (azimuth, roll, pitch), above the lower; 1e9: none",
            ),
            Field::new(
                "limits.joint_margin_rad",
                &mut self.joint_margin_rad,
                "rad",
                Rule::Positive,
                "effort towards a soft limit fades to zero over this distance",
            ),
            Field::new(
                "kinematics",
                &mut self.kinematics,
                "",
                Rule::None,
                "payload torque to joint torques: jacobian (tau = J(q)^T T, needs joint_states) | paper (fixed pairing, exact only at q = 0)",
            ),
            Field::new(
                "jacobian.min_singular_value",
                &mut self.jacobian_min_singular_value,
                "1",
                Rule::AboveUpTo(0.0, 1.0),
                "damp the Jacobian mapping below this smallest singular value of J(q)",
            ),
            Field::new(
                "jacobian.damping",
                &mut self.jacobian_damping,
                "1",
                Rule::Positive,
                "largest damping factor of the Jacobian mapping (at the roll singularity)",
            ),
            Field::new(
                "attitude.source",
                &mut a.source,
                "",
                Rule::None,
                "attitude estimate: gyro | complementary (accelerometer-corrected, gyro bias estimated) | imu_orientation",
            ),
            Field::new(
                "attitude.kp_per_s",
                &mut a.kp_per_s,
                "1/s",
                Rule::NonNegative,
                "complementary filter proportional gain",
            ),
            Field::new(
                "attitude.ki_per_s2",
                &mut a.ki_per_s2,
                "1/s²",
                Rule::NonNegative,
                "complementary filter bias (integral) gain",
            ),
            Field::new(
                "attitude.accel_tolerance_m_s2",
                &mut a.accel_tolerance_m_s2,
                "m/s²",
                Rule::Positive,
                "ignore the accelerometer while | |a| - g | exceeds this",
            ),
            Field::new(
                "attitude.max_bias_rad_s",
                &mut a.max_bias_rad_s,
                "rad/s",
                Rule::NonNegative,
                "clamp of the gyro-bias estimate per axis",
            ),
            Field::new(
                "yaw_mode",
                &mut self.yaw_mode,
                "",
                Rule::None,
                "yaw of angle and attitude setpoints: follow (relative to the vehicle) | lock (earth frame)",
            ),
            Field::new(
                "yaw_follow_time_s",
                &mut self.yaw_follow_time_s,
                "s",
                Rule::Positive,
                "time constant of the yaw target's approach",
            ),
            Field::new(
                "yaw_follow_deadband_rad",
                &mut self.yaw_follow_deadband_rad,
                "rad",
                Rule::NonNegative,
                "follow mode: the yaw goal moves only beyond this from the vehicle's heading",
            ),
            Field::new(
                "start_enabled",
                &mut self.edges.start_enabled,
                "",
                Rule::None,
                "effort output enabled at start (else zero effort until ~/enable)",
            )
            .read_only(),
            Field::new(
                "imu.mounting_rpy_deg",
                &mut self.edges.imu_mounting_rpy_deg,
                "deg",
                Rule::Within(-360.0, 360.0),
                "the IMU's attitude on the payload, REP-103 roll, pitch, yaw (IMU to payload); gimbal_bringup prints it",
            )
            .read_only(),
            Field::new(
                "joints.direction",
                &mut self.edges.joint_direction,
                "",
                Rule::Within(-1.0, 1.0),
                "each motor driver's sense (azimuth, roll, pitch): 1, or -1 if its torque and encoder are reversed",
            )
            .read_only(),
            Field::new(
                "joints.zero_offset_rad",
                &mut self.edges.joint_zero_offset_rad,
                "rad",
                Rule::Within(-std::f64::consts::TAU, std::f64::consts::TAU),
                "each encoder's reading (driver's sense) at the joint's zero",
            )
            .read_only(),
            Field::new(
                "calibration.gyro_bias_s",
                &mut self.edges.calibration.gyro_bias_s,
                "s",
                Rule::Within(0.0, 60.0),
                "start-up gyro calibration: average this long while still, then remove the bias; enabling waits for it; 0: off",
            )
            .read_only(),
            Field::new(
                "calibration.still_rate_rad_s",
                &mut self.edges.calibration.still_rate_rad_s,
                "rad/s",
                Rule::Positive,
                "still = 50 ms gyro means within this of each other (or of the bias, once calibrated)",
            )
            .read_only(),
            Field::new(
                "calibration.max_bias_rad_s",
                &mut self.edges.calibration.max_bias_rad_s,
                "rad/s",
                Rule::Positive,
                "a steady rate beyond this is a turn, not a bias",
            )
            .read_only(),
            Field::new(
                "gyro_filter.lowpass_hz",
                &mut self.gyro_filter.lowpass_hz,
                "Hz",
                Rule::NonNegative,
                "gyro low-pass (2nd order) cutoff per axis (azimuth, roll, pitch = gyro z, x, y); 0: off, else <= 0.45 x rate_hz",
            ),
            Field::new(
                "gyro_filter.lowpass_q",
                &mut self.gyro_filter.lowpass_q,
                "",
                Rule::AboveUpTo(0.05, 100.0),
                "gyro low-pass quality factor (0.7071: Butterworth)",
            ),
            Field::new(
                "gyro_filter.notch_hz",
                &mut self.gyro_filter.notch_hz,
                "Hz",
                Rule::NonNegative,
                "gyro notch centre per axis (azimuth, roll, pitch); 0: off, else <= 0.45 x rate_hz",
            ),
            Field::new(
                "gyro_filter.notch_q",
                &mut self.gyro_filter.notch_q,
                "",
                Rule::AboveUpTo(0.05, 100.0),
                "gyro notch quality factor (centre / -3 dB bandwidth)",
            ),
            Field::new(
                "gyro_filter.crossover_hz",
                &mut self.gyro_filter.crossover_hz,
                "Hz",
                Rule::Positive,
                "frequency at which the filter chain's phase lag is reported (the loop's crossover)",
            ),
        ];
        v.extend(self.control.fields());
        v
    }

    fn check(&self) -> Result<(), ParamError> {
        for i in 0..3 {
            if self.joint_lower_rad[i] >= self.joint_upper_rad[i] {
                return Err(ParamError::invalid(
                    &format!("limits.joint_upper_rad[{i}]"),
                    self.joint_upper_rad[i],
                    format!("must be above limits.joint_lower_rad[{i}] = {}", self.joint_lower_rad[i]),
                ));
            }
        }
        self.edges.validate()?;
        self.gyro_filter.design(self.rate_hz).map_err(|e| filter_param_error(&e))?;
        self.control.check()
    }
}

/// A filter design error as the parameter it came from (`gyro_filter.*`).
fn filter_param_error(e: &FilterError) -> ParamError {
    let FilterError::Invalid { field, value, reason } = e;
    ParamError::invalid(&format!("gyro_filter.{field}"), value, *reason)
}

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
    /// `attitude.source` is `imu_orientation` but the IMU message has none.
    #[error(
        "imu: no orientation (orientation_covariance[0] = -1) but attitude.source = imu_orientation: \
         use a driver that fills orientation or set attitude.source to complementary or gyro"
    )]
    NoOrientation,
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

/// Counters of what happened, for `/diagnostics`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Counters {
    /// Steps computed.
    pub steps: u64,
    /// Steps with some joint saturated.
    pub saturated_steps: u64,
    /// Steps with zero effort because the IMU was stale.
    pub stale_steps: u64,
    /// IMU messages rejected.
    pub imu_rejected: u64,
    /// Joint states rejected.
    pub joint_states_rejected: u64,
    /// Setpoints rejected.
    pub setpoints_rejected: u64,
    /// Steps with effort reduced by a soft joint limit.
    pub limited_steps: u64,
    /// Times the input time jumped back (a source restarted).
    pub time_jumps: u64,
    /// Recoveries from an outage.
    pub recoveries: u64,
    /// Timer steps that used an IMU sample older than 1.5 periods (late or
    /// dropped samples; still fresh within `imu_timeout_s`). The period is
    /// the longer of the control period and the measured IMU spacing.
    pub late_samples: u64,
    /// Accelerometer readings ignored by the complementary filter
    /// (|‖a‖ − g| beyond `attitude.accel_tolerance_m_s2`, or no accelerometer).
    pub accel_ignored: u64,
    /// Attitude estimates levelled afresh from the accelerometer after the
    /// estimator went without IMU samples for longer than `imu_timeout_s`
    /// (an outage, a restarted IMU or simulator, a stalled loop): roll and
    /// pitch from the reading, yaw and the bias estimate kept.
    pub attitude_relevels: u64,
    /// Steps with the Jacobian mapping damped (near the roll singularity).
    pub damped_steps: u64,
    /// Sample-trigger steps whose spacing to the previous sample was outside
    /// [0.25, 4] control periods (a gap or a burst): they ran with the
    /// nominal period as dt.
    pub dt_outliers: u64,
    /// Steps with zero effort because required joint states were stale
    /// (`joint_state_timeout_s`), in either trigger.
    pub stale_joint_state_steps: u64,
    /// IMU samples missing by stamp: an interval between consecutive IMU
    /// stamps over 1.5 periods counts the periods it spans minus one (lost
    /// packets, or a source that fell behind).
    pub imu_gaps: u64,
}

impl Counters {
    /// All rejected inputs.
    #[must_use]
    pub fn rejected(&self) -> u64 {
        self.imu_rejected + self.joint_states_rejected + self.setpoints_rejected
    }
}

/// The state a step ran in.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Status {
    /// Controlling.
    Running,
    /// Disabled through `~/enable`: zero effort, adaptation frozen.
    Disabled,
    /// No IMU yet, or it is older than `imu_timeout_s`: zero effort, adaptation frozen.
    Stale,
    /// Joint states required (`joint_state_timeout_s` > 0) but missing or
    /// older than that: zero effort, adaptation frozen.
    StaleJointStates,
    /// The start-up gyro calibration (`calibration.gyro_bias_s`) has not
    /// finished: zero effort, adaptation frozen.
    Calibrating,
}

/// One step's result.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepOutput {
    /// Stamp of the IMU sample the effort was computed from, ns (the step
    /// time itself when there is none).
    pub stamp_ns: i64,
    /// Effort to publish, joint order, in the drivers' sense
    /// (`joints.direction` applied), N·m (zero unless running).
    pub effort_nm: [f64; 3],
    /// What the controller did (default when not running).
    pub report: StepReport,
    /// Joints whose effort a soft limit reduced.
    pub joint_limited: [bool; 3],
    /// The state the step ran in.
    pub status: Status,
    /// The attitude estimate (x, y, z, w): payload → reference frame.
    pub attitude_xyzw: [f64; 4],
    /// The gyro-bias estimate (x, y, z), rad/s.
    pub gyro_bias_rad_s: [f64; 3],
    /// Condition number of J(q) (1 at q = 0, ∞ at the roll singularity;
    /// 0 when not computed: `kinematics: paper` or no joint state).
    pub jacobian_condition: f64,
    /// The Jacobian mapping was damped in this step.
    pub jacobian_damped: bool,
    /// The mapping in force.
    pub kinematics: Kinematics,
    /// The joint angles the step used (azimuth, roll, pitch), rad, if any.
    pub joint_position_rad: Option<[f64; 3]>,
    /// Where the start-up gyro calibration is.
    pub calibration: CalibrationState,
}

/// What the controller tracks, in payload axes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Command {
    /// Inertial rate of the payload (x, y, z), rad/s (`setpoint/rate`).
    Rate([f64; 3]),
    /// Attitude of the payload as REP-103 roll, pitch, yaw in the reference
    /// frame, rad (`setpoint/angle`, `setpoint/attitude`); the yaw's meaning
    /// depends on `yaw_mode`.
    Attitude([f64; 3]),
}

impl Default for Command {
    fn default() -> Self {
        Command::Rate([0.0; 3])
    }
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

#[derive(Debug, Clone, Copy)]
struct Stamped<T> {
    stamp_ns: i64,
    received_ns: i64,
    value: T,
}

const SETPOINT_QUEUE: usize = 16;

/// The controller node's logic.
#[derive(Debug, Clone)]
pub struct ControllerRuntime {
    params: ControllerParams,
    controller: AnyController,
    enabled: bool,
    imu: Option<Stamped<[f64; 3]>>,
    joints: Option<Stamped<([f64; 3], [f64; 3])>>,
    /// Setpoints not yet in force, oldest first (sample trigger with sync).
    pending: [(i64, Command); SETPOINT_QUEUE],
    pending_len: usize,
    newest_setpoint_ns: Option<i64>,
    reference: Command,
    imu_extras: ImuExtras,
    estimator: AttitudeEstimator,
    /// Stamp of the IMU sample the estimator last took in, ns (None: none
    /// since start, reset or the IMU's clock restarting).
    attitude_stamp_ns: Option<i64>,
    /// Filtered yaw target of an attitude command, rad (None: not yet / rate command).
    yaw_target_rad: Option<f64>,
    /// Follow mode: the yaw goal behind the deadband, rad (None: not in follow).
    yaw_goal_rad: Option<f64>,
    /// Follow mode: the vehicle's heading, low-passed, rad.
    vehicle_yaw_lpf_rad: Option<f64>,
    last_sample_ns: Option<i64>,
    counters: Counters,
    status: Status,
    /// Whether the controller has run since start or reset (the first start
    /// is not ramped: it starts from zero state anyway).
    has_run: bool,
    /// Freeze adaptation in the next step (its sample is late).
    freeze_next: bool,
    /// Time step of the next `run`, s: the control period (timer trigger)
    /// or the bounded spacing of the samples (sample trigger).
    dt_s: f64,
    /// Mean spacing of the accepted IMU stamps (exponential average over
    /// about [`SPACING_AVERAGE_SAMPLES`] samples), s; `None` until two samples.
    imu_spacing_s: Option<f64>,
    ramp_left: u32,
    ramp_total: u32,
    /// IMU → payload (`imu.mounting_rpy_deg`).
    mounting: Mounting,
    /// The start-up gyro calibration.
    calibration: GyroCalibration,
    /// The gyro filter chain (joint order).
    gyro_filter: GyroFilter,
}

/// A backwards jump of the input time larger than this means its source
/// restarted (a simulator run from t = 0): the input history is dropped.
const TIME_JUMP_NS: i64 = 100_000_000;

/// A sample spacing outside [`DT_MIN_PERIODS`, `DT_MAX_PERIODS`] control
/// periods is an outlier (a gap or a burst): the step uses the nominal period.
const DT_MIN_PERIODS: f64 = 0.25;
/// See [`DT_MIN_PERIODS`].
const DT_MAX_PERIODS: f64 = 4.0;
/// A timer step whose IMU sample arrived longer ago than this many sample
/// periods used a late (or dropped) sample.
const LATE_SAMPLE_PERIODS: f64 = 1.5;
/// Averaging length of the measured IMU spacing, samples.
const SPACING_AVERAGE_SAMPLES: f64 = 100.0;
/// The measured sample rate may differ from `rate_hz` by this fraction
/// before the diagnostics warn (sample trigger).
pub const SAMPLE_RATE_TOLERANCE: f64 = 0.1;

/// Age at `now_ns` of something received at `received_ns`, s.
fn age_s(now_ns: i64, received_ns: i64) -> f64 {
    gimbal_core::time::ns_to_s(now_ns - received_ns)
}

impl ControllerRuntime {
    /// Builds the runtime.
    ///
    /// # Errors
    /// [`ParamError`] if `params` do not validate.
    pub fn new(params: ControllerParams) -> Result<Self, ParamError> {
        params.validate()?;
        let dt_s = params.period_s();
        let gyro_filter = GyroFilter::new(&params.gyro_filter, params.rate_hz).map_err(|e| filter_param_error(&e))?;
        Ok(Self {
            gyro_filter,
            controller: AnyController::new(&params.control)?,
            mounting: params.edges.mounting(),
            calibration: GyroCalibration::new(params.edges.calibration),
            enabled: params.edges.start_enabled,
            params,
            imu: None,
            joints: None,
            pending: [(0, Command::default()); SETPOINT_QUEUE],
            pending_len: 0,
            newest_setpoint_ns: None,
            reference: Command::default(),
            imu_extras: ImuExtras::default(),
            estimator: AttitudeEstimator::default(),
            attitude_stamp_ns: None,
            yaw_target_rad: None,
            yaw_goal_rad: None,
            vehicle_yaw_lpf_rad: None,
            last_sample_ns: None,
            counters: Counters::default(),
            status: Status::Stale,
            has_run: false,
            freeze_next: false,
            dt_s,
            imu_spacing_s: None,
            ramp_left: 0,
            ramp_total: 0,
        })
    }

    /// The parameters in force.
    #[must_use]
    pub fn params(&self) -> &ControllerParams {
        &self.params
    }

    /// The counters.
    #[must_use]
    pub fn counters(&self) -> &Counters {
        &self.counters
    }

    /// The controller (for its adaptive gains).
    #[must_use]
    pub fn controller(&self) -> &AnyController {
        &self.controller
    }

    /// The gyro filter chain (its response and phase lag at the crossover).
    #[must_use]
    pub fn gyro_filter(&self) -> &GyroFilter {
        &self.gyro_filter
    }

    /// Whether `~/enable` is on.
    #[must_use]
    pub fn enabled(&self) -> bool {
        self.enabled
    }

    /// The status of the last step.
    #[must_use]
    pub fn status(&self) -> Status {
        self.status
    }

    /// Stamp of the last IMU sample accepted, ns.
    #[must_use]
    pub fn last_imu_stamp_ns(&self) -> Option<i64> {
        self.imu.map(|s| s.stamp_ns)
    }

    /// Age of the last IMU sample at `now_ns` by its arrival time, s.
    #[must_use]
    pub fn imu_age_s(&self, now_ns: i64) -> Option<f64> {
        self.imu.map(|s| age_s(now_ns, s.received_ns))
    }

    /// IMU sample rate measured from the stamps (mean over about the last
    /// 100 samples; gaps longer than `imu_timeout_s` are left out), Hz.
    /// `None` until two samples have arrived.
    #[must_use]
    pub fn measured_sample_rate_hz(&self) -> Option<f64> {
        self.imu_spacing_s.map(|s| 1.0 / s)
    }

    /// Whether the measured sample rate differs from `rate_hz` by more than
    /// [`SAMPLE_RATE_TOLERANCE`]: with `trigger: sample` the gains are then
    /// discretized at another rate than configured (they are continuous-time
    /// gains, the step uses the measured spacing as dt, but `rate_hz` no
    /// longer describes the loop).
    #[must_use]
    pub fn sample_rate_mismatch(&self) -> bool {
        self.measured_sample_rate_hz()
            .is_some_and(|r| (r - self.params.rate_hz).abs() > SAMPLE_RATE_TOLERANCE * self.params.rate_hz)
    }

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

    /// New parameters, applied live: gains retune bumplessly; a change of
    /// controller kind starts the new controller from its initial state.
    /// Read-only parameters must be unchanged (the ROS layer refuses those).
    ///
    /// # Errors
    /// [`ParamError`] if `params` do not validate; nothing changes then.
    pub fn retune(&mut self, params: ControllerParams) -> Result<(), ParamError> {
        params.validate()?;
        if params.control.kind == self.controller.kind() {
            self.controller.retune(&params.control);
        } else {
            self.controller = AnyController::new(&params.control)?;
        }
        self.mounting = params.edges.mounting();
        self.calibration.retune(params.edges.calibration);
        // validate() designed it already; the chain keeps its output level.
        self.gyro_filter.retune(&params.gyro_filter, params.rate_hz).map_err(|e| filter_param_error(&e))?;
        self.params = params;
        Ok(())
    }

    /// `~/enable`: off means zero effort and frozen adaptation (always
    /// accepted). On is refused, and the controller stays disabled, while
    /// the IMU or required joint states are stale at `now_ns`, and, with a
    /// start-up calibration (`calibration.gyro_bias_s` > 0), until it has
    /// finished and while the payload moves.
    ///
    /// # Errors
    /// [`EnableRefused`] saying why.
    pub fn set_enabled(&mut self, on: bool, now_ns: i64) -> Result<(), EnableRefused> {
        if on {
            self.check_enable(now_ns)?;
        }
        self.enabled = on;
        Ok(())
    }

    fn check_enable(&self, now_ns: i64) -> Result<(), EnableRefused> {
        let age = |received_ns: Option<i64>| match received_ns {
            None => "never".to_owned(),
            Some(r) => format!("{:.3} s ago", age_s(now_ns, r)),
        };
        match self.freshness(now_ns) {
            Status::Stale => {
                return Err(EnableRefused::ImuStale {
                    age: age(self.imu.map(|s| s.received_ns)),
                    timeout_s: self.params.imu_timeout_s,
                });
            }
            Status::StaleJointStates => {
                return Err(EnableRefused::JointStatesStale {
                    age: age(self.joints.map(|s| s.received_ns)),
                    timeout_s: self.joint_state_timeout_s().unwrap_or(0.0),
                });
            }
            _ => {}
        }
        self.calibration.check_enable()
    }

    /// Where the start-up gyro calibration is.
    #[must_use]
    pub fn calibration(&self) -> CalibrationState {
        self.calibration.state()
    }

    /// `~/reset`: adaptive gains and integrators back to their initial
    /// values, and the input history (samples, pending setpoints, stamps)
    /// forgotten, so a source restarting its time at zero is accepted.
    pub fn reset(&mut self) {
        self.controller.reset();
        self.imu = None;
        self.joints = None;
        self.pending_len = 0;
        self.newest_setpoint_ns = None;
        self.reference = Command::default();
        self.imu_extras = ImuExtras::default();
        self.estimator.reset();
        self.attitude_stamp_ns = None;
        self.yaw_target_rad = None;
        self.yaw_goal_rad = None;
        self.vehicle_yaw_lpf_rad = None;
        self.last_sample_ns = None;
        self.has_run = false;
        self.ramp_left = 0;
        self.gyro_filter.reset();
    }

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

    fn check_stamp(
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
            Ok((pos, vel)) => self.on_joint_arrays(stamp_ns, pos, vel, now_ns),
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

    /// Counts a JointState rejected off the control thread.
    pub fn count_rejected_joint_state(&mut self) {
        self.counters.joint_states_rejected += 1;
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

impl ControllerRuntime {
    /// Joint angles and rates (joint order) of the last accepted JointState.
    #[must_use]
    pub fn joint_state(&self) -> Option<([f64; 3], [f64; 3])> {
        self.joints.map(|j| j.value)
    }

    /// A rate setpoint (x, y, z), rad/s: rate tracking from its stamp on.
    ///
    /// # Errors
    /// [`InputError`] if non-finite or beyond `limits.max_setpoint_rate_rad_s`.
    pub fn on_rate_setpoint(&mut self, stamp_ns: i64, rate_xyz: [f64; 3], now_ns: i64) -> Result<(), InputError> {
        let lim = self.params.max_setpoint_rate_rad_s;
        let r = check_vector("setpoint/rate", rate_xyz, lim, "limits.max_setpoint_rate_rad_s");
        self.accept_setpoint(r, stamp_ns, Command::Rate(rate_xyz), now_ns)
    }

    /// An angle setpoint: the payload's REP-103 roll, pitch, yaw (x, y, z),
    /// rad, in the reference frame (yaw per `yaw_mode`): attitude hold from
    /// its stamp on, zero feed-forward rate.
    ///
    /// # Errors
    /// [`InputError`] if non-finite, beyond `limits.max_setpoint_angle_rad`,
    /// or with |pitch| > 90°.
    pub fn on_angle_setpoint(&mut self, stamp_ns: i64, angle_xyz: [f64; 3], now_ns: i64) -> Result<(), InputError> {
        let lim = self.params.max_setpoint_angle_rad;
        let r = check_vector("setpoint/angle", angle_xyz, lim, "limits.max_setpoint_angle_rad").and_then(|()| {
            if angle_xyz[1].abs() > std::f64::consts::FRAC_PI_2 {
                Err(InputError::Invalid {
                    topic: "setpoint/angle",
                    field: "vector.y",
                    value: angle_xyz[1],
                    reason: "is not a pitch in [-pi/2, pi/2] (REP-103 roll, pitch, yaw)",
                })
            } else {
                Ok(())
            }
        });
        self.accept_setpoint(r, stamp_ns, Command::Attitude(angle_xyz), now_ns)
    }

    /// An attitude setpoint (x, y, z, w): payload → reference frame. A
    /// quaternion whose norm is within 10 % of 1 is normalised; the yaw it
    /// contains is read per `yaw_mode`.
    ///
    /// # Errors
    /// [`InputError`] if non-finite or its norm is not within [0.9, 1.1].
    pub fn on_attitude_setpoint(&mut self, stamp_ns: i64, xyzw: [f64; 4], now_ns: i64) -> Result<(), InputError> {
        let check = check_quaternion("setpoint/attitude", xyzw);
        let euler = match check {
            Ok(q) => attitude::to_euler(&q),
            Err(_) => [0.0; 3],
        };
        self.accept_setpoint(check.map(|_| ()), stamp_ns, Command::Attitude(euler), now_ns)
    }

    /// The command in force.
    #[must_use]
    pub fn command(&self) -> Command {
        self.reference
    }

    fn accept_setpoint(
        &mut self,
        check: Result<(), InputError>,
        stamp_ns: i64,
        r: Command,
        now_ns: i64,
    ) -> Result<(), InputError> {
        // An unstamped setpoint (`ros2 topic pub` fills in zero) is in force
        // from its arrival. With setpoint_sync the stamp is the lockstep
        // sample's, and t = 0 is the first sample: used as is.
        let synced = self.params.trigger == Trigger::Sample && self.params.setpoint_sync;
        let stamp_ns = if stamp_ns == 0 && !synced { now_ns } else { stamp_ns };
        let prev = self.newest_setpoint_ns;
        if let Err(e) = check.and_then(|()| self.check_stamp("setpoint", stamp_ns, prev, now_ns)) {
            self.counters.setpoints_rejected += 1;
            return Err(e);
        }
        self.newest_setpoint_ns = Some(stamp_ns);
        if self.params.trigger == Trigger::Sample && self.params.setpoint_sync {
            if self.pending_len == SETPOINT_QUEUE {
                // Far ahead of the samples: keep the newest, fold the oldest in.
                self.reference = self.pending[0].1;
                self.pending.copy_within(1.., 0);
                self.pending_len -= 1;
            }
            self.pending[self.pending_len] = (stamp_ns, r);
            self.pending_len += 1;
        } else {
            self.reference = r;
        }
        Ok(())
    }

    /// Brings in force every pending setpoint stamped at or before `t_ns`.
    fn apply_setpoints_up_to(&mut self, t_ns: i64) {
        let n = self.pending[..self.pending_len].iter().take_while(|(s, _)| *s <= t_ns).count();
        if n > 0 {
            self.reference = self.pending[n - 1].1;
            self.pending.copy_within(n..self.pending_len, 0);
            self.pending_len -= n;
        }
    }

    fn run(&mut self, stamp_ns: i64, status: Status) -> StepOutput {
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
        let (effort_nm, report) = match (status, self.imu) {
            (Status::Running, Some(imu)) => {
                if recovering {
                    // Bumpless restart: the effort ramps in. The integrated
                    // error is kept: it holds the inertial attitude
                    // reference, and dropping it at every outage lets the
                    // attitude, and with it the joint angles, drift
                    // (seen in a soak: hundreds of outages on a loaded
                    // machine walked the roll joint towards gimbal lock).
                    self.ramp_total = (self.params.recovery_ramp_s / dt).round() as u32;
                    self.ramp_left = self.ramp_total;
                    self.counters.recoveries += 1;
                }
                self.has_run = true;
                let gyro = self.gyro_filter.step(imu.value);
                let rate_xyz = self.update_attitude(axes::joint_to_payload(gyro), imu.stamp_ns, dt);
                let reference = match self.reference {
                    Command::Rate(r) => {
                        self.yaw_target_rad = None;
                        self.yaw_goal_rad = None;
                        self.vehicle_yaw_lpf_rad = None;
                        Reference { rate_rad_s: axes::payload_to_joint(r), angle_error_rad: None }
                    }
                    Command::Attitude(euler) => Reference {
                        rate_rad_s: [0.0; 3],
                        angle_error_rad: Some(axes::payload_to_joint(self.attitude_error(euler, dt))),
                    },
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
                let input = ControlInput {
                    rate_rad_s: axes::payload_to_joint(rate_xyz),
                    reference,
                    freeze_adaptation: self.freeze_next,
                    torque_map,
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
        };
        self.counters.steps += 1;
        self.counters.saturated_steps += u64::from(out.report.saturated.iter().any(|&s| s));
        self.counters.limited_steps += u64::from(joint_limited.iter().any(|&s| s));
        self.counters.damped_steps += u64::from(out.jacobian_damped);
        out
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

    fn freshness(&self, now_ns: i64) -> Status {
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
    /// seconds (seen after a platform restart: 1 °/s).
    fn update_attitude(&mut self, gyro_xyz: [f64; 3], stamp_ns: i64, dt: f64) -> [f64; 3] {
        let joints_q = self.joints.map(|j| kinematics::payload_in_base(&Vector3::from(j.value.0)));
        let accel = self.imu_extras.accel_m_s2.map(Vector3::from);
        let orientation = self
            .imu_extras
            .orientation_xyzw
            .map(|o| UnitQuaternion::new_normalize(nalgebra::Quaternion::new(o[3], o[0], o[1], o[2])));
        let p = self.params.attitude;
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
            let q0 = match (p.source, orientation, level_by) {
                (AttitudeSource::ImuOrientation, Some(o), _) => o,
                (_, _, Some(a)) => AttitudeEstimator::levelled(&a, &from_joints),
                _ => from_joints,
            };
            self.estimator.set(q0);
        } else if let Some(a) = level_by
            && self
                .attitude_stamp_ns
                .is_none_or(|t| !(0..=gimbal_core::time::s_to_ns(self.params.imu_timeout_s)).contains(&(stamp_ns - t)))
        {
            self.estimator.set(AttitudeEstimator::levelled(&a, &self.estimator.attitude()));
            self.counters.attitude_relevels += 1;
        }
        self.attitude_stamp_ns = Some(stamp_ns);
        let gyro = Vector3::from(gyro_xyz);
        let (rate, used) = self.estimator.update(&p, &gyro, accel.as_ref(), dt);
        if let (AttitudeSource::ImuOrientation, Some(o)) = (p.source, orientation) {
            self.estimator.set(o);
        }
        self.counters.accel_ignored +=
            u64::from(used.accel_ignored || (accel.is_none() && p.source == AttitudeSource::Complementary));
        [rate[0], rate[1], rate[2]]
    }

    /// The attitude error log(q_d⁻¹ ⊗ q) (payload x, y, z), rad, for an
    /// attitude command (REP-103 roll, pitch, yaw), with the yaw target
    /// brought towards its goal (vehicle heading + yaw in follow, the yaw in
    /// lock) through a first-order lag of `yaw_follow_time_s`: no jump when
    /// the mode or the command changes.
    fn attitude_error(&mut self, euler: [f64; 3], dt: f64) -> [f64; 3] {
        let q = self.estimator.attitude();
        let vehicle_yaw = match (self.params.yaw_mode, self.joints) {
            (YawMode::Follow, Some(j)) => {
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
                let h = *self.vehicle_yaw_lpf_rad.get_or_insert(v);
                let h = wrap_pi(h + k * wrap_pi(v - h));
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
        let y = *self.yaw_target_rad.get_or_insert_with(|| attitude::to_euler(&q)[2]);
        let y = wrap_pi(y + k * wrap_pi(goal - y));
        self.yaw_target_rad = Some(y);
        let qd = attitude::from_euler(euler[0], euler[1], y);
        let e = attitude::log(&(qd.inverse() * q));
        [e[0], e[1], e[2]]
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
        self.run(stamp, status)
    }

    /// Sample trigger: steps once for the newest IMU sample if it has not
    /// been used yet and is complete (setpoint / joint state of its stamp
    /// arrived when `setpoint_sync` / `joint_state_sync` ask for it).
    /// Returns `None` when there is nothing to do yet.
    ///
    /// dt is the sample's spacing to the previous one used (bounded, see
    /// [`Counters::dt_outliers`]). The freshness rules are the timer's, at
    /// the sample's arrival: required joint states older than
    /// `joint_state_timeout_s` give zero effort ([`Status::StaleJointStates`]);
    /// a missing IMU is [`Self::step_sample_stale`]'s.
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
        Some(self.run(imu.stamp_ns, status))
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
        Some(self.run(stamp, Status::Stale))
    }

    /// Stamp of the last sample `step_sample` used, ns.
    #[must_use]
    pub fn last_sample_ns(&self) -> Option<i64> {
        self.last_sample_ns
    }
}

/// A finite quaternion of norm within [0.9, 1.1], normalised.
fn check_quaternion(topic: &'static str, xyzw: [f64; 4]) -> Result<UnitQuaternion<f64>, InputError> {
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

/// `a` wrapped into (−π, π].
fn wrap_pi(a: f64) -> f64 {
    let w = a.rem_euclid(std::f64::consts::TAU);
    if w > std::f64::consts::PI { w - std::f64::consts::TAU } else { w }
}

fn check_vector(topic: &'static str, v: [f64; 3], limit: f64, parameter: &'static str) -> Result<(), InputError> {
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

#[cfg(test)]
mod tests {
    use super::*;

    const MS: i64 = 1_000_000;

    /// The paper's pairing, so that these IMU-only tests need no joint
    /// states (the Jacobian mapping has tests of its own below).
    fn paper() -> ControllerParams {
        ControllerParams { kinematics: Kinematics::Paper, ..ControllerParams::default() }
    }

    fn runtime(trigger: Trigger, sync: bool) -> ControllerRuntime {
        ControllerRuntime::new(ControllerParams { trigger, setpoint_sync: sync, ..paper() }).unwrap()
    }

    fn names() -> Vec<String> {
        ["azimuth_joint", "roll_joint", "pitch_joint"].map(String::from).to_vec()
    }

    #[test]
    fn jacobian_mapping_without_joint_states_gives_zero_effort() {
        let mut r = ControllerRuntime::new(ControllerParams::default()).unwrap();
        r.on_imu(0, [0.05, 0.0, 0.0], 0).unwrap();
        let out = r.step_timer(0);
        assert_eq!((out.status, out.effort_nm), (Status::StaleJointStates, [0.0; 3]));
        // Stale joint states (older than imu_timeout_s when joint_state_timeout_s is 0) too.
        r.on_joint_state(0, &names(), &[0.0; 3], &[], 0).unwrap();
        r.on_imu(MS, [0.05, 0.0, 0.0], MS).unwrap();
        assert_eq!(r.step_timer(MS).status, Status::Running);
        r.on_imu(60 * MS, [0.05, 0.0, 0.0], 60 * MS).unwrap();
        assert_eq!(r.step_timer(60 * MS).status, Status::StaleJointStates);
    }

    #[test]
    fn jacobian_and_paper_agree_bit_for_bit_at_zero_angles() {
        let mut outs = Vec::new();
        for kinematics in [Kinematics::Jacobian, Kinematics::Paper] {
            for kind in [gimbal_core::control::ControllerKind::Fsmc, gimbal_core::control::ControllerKind::Pi] {
                let mut p = ControllerParams { kinematics, ..ControllerParams::default() };
                p.control.kind = kind;
                let mut r = ControllerRuntime::new(p).unwrap();
                r.on_joint_state(0, &names(), &[0.0; 3], &[], 0).unwrap();
                r.on_imu(0, [0.03, -0.02, 0.01], 0).unwrap();
                outs.push(r.step_timer(0).effort_nm);
            }
        }
        assert_eq!(outs[0], outs[2], "fsmc");
        assert_eq!(outs[1], outs[3], "pi");
        assert!(outs[0].iter().all(|&e| e != 0.0));
    }

    #[test]
    fn at_nadir_a_roll_rate_is_answered_by_the_azimuth_joint() {
        let mut r = ControllerRuntime::new(ControllerParams::default()).unwrap();
        r.on_joint_state(0, &names(), &[0.0, 0.0, -std::f64::consts::FRAC_PI_2], &[], 0).unwrap();
        r.on_imu(0, [0.05, 0.0, 0.0], 0).unwrap();
        let out = r.step_timer(0);
        // Payload x is the azimuth axis at pitch −90°: a restoring torque on azimuth only.
        assert!(out.effort_nm[0] < 0.0 && out.effort_nm[1].abs() < 1e-15 && out.effort_nm[2].abs() < 1e-15);
        assert!((out.jacobian_condition - 1.0).abs() < 1e-12 && !out.jacobian_damped);
        let mut p = paper();
        p.kinematics = Kinematics::Paper;
        let mut r = ControllerRuntime::new(p).unwrap();
        r.on_imu(0, [0.05, 0.0, 0.0], 0).unwrap();
        let out = r.step_timer(0);
        assert!(out.effort_nm[1] < 0.0 && out.effort_nm[0] == 0.0, "paper pairing: roll joint, {:?}", out.effort_nm);
    }

    #[test]
    fn attitude_setpoints_hold_the_reference_frame_attitude() {
        // The payload is at pitch −60° (joints, vehicle level); the command
        // is pitch −50°: the error is +10° about payload y... i.e. the
        // payload must pitch up: a positive pitch-joint effort.
        let mut p = ControllerParams { yaw_mode: YawMode::Lock, ..ControllerParams::default() };
        p.attitude.source = AttitudeSource::Gyro;
        let mut r = ControllerRuntime::new(p).unwrap();
        r.on_joint_state(0, &names(), &[0.0, 0.0, -60_f64.to_radians()], &[], 0).unwrap();
        r.on_angle_setpoint(0, [0.0, -50_f64.to_radians(), 0.0], 0).unwrap();
        r.on_imu(0, [0.0; 3], 0).unwrap();
        let out = r.step_timer(0);
        let e = axes::joint_to_payload(out.report.e);
        assert!((e[1] + 10_f64.to_radians()).abs() < 1e-9 && e[0].abs() < 1e-9 && e[2].abs() < 1e-9, "{e:?}");
        assert!(out.effort_nm[2] > 0.0, "{:?}", out.effort_nm);
        let rpy = attitude::to_euler(&r.attitude().0);
        assert!((rpy[1] + 60_f64.to_radians()).abs() < 1e-9, "start attitude from the joints: {rpy:?}");
    }

    #[test]
    fn switching_the_yaw_mode_live_does_not_jump_the_attitude_error() {
        let mut p = ControllerParams { yaw_mode: YawMode::Lock, ..ControllerParams::default() };
        p.attitude.source = AttitudeSource::Gyro;
        let mut r = ControllerRuntime::new(p.clone()).unwrap();
        r.on_angle_setpoint(0, [0.0, -0.5, 0.0], 0).unwrap();
        let mut prev: Option<[f64; 3]> = None;
        let mut largest = 0.0_f64;
        for k in 0..3000 {
            let t = k * MS;
            // The vehicle has turned 20° (the payload held): lock keeps the
            // earth yaw, follow walks the target over to the vehicle's.
            r.on_joint_state(t, &names(), &[-20_f64.to_radians(), 0.0, -0.5], &[], t).unwrap();
            r.on_imu(t, [0.0; 3], t).unwrap();
            if k == 1000 {
                p.yaw_mode = YawMode::Follow;
                r.retune(p.clone()).unwrap();
            }
            if k == 2000 {
                p.yaw_mode = YawMode::Lock;
                r.retune(p.clone()).unwrap();
            }
            let e = r.step_timer(t).report.e;
            if let Some(pe) = prev {
                largest = largest.max((0..3).map(|i| (e[i] - pe[i]).abs()).fold(0.0, f64::max));
            }
            prev = Some(e);
        }
        // 20° approached with a 0.3 s time constant: at most ~1.1 mrad per 1 ms step.
        assert!(largest < 2e-3, "largest step change of the attitude error {largest} rad");
    }

    #[test]
    fn quaternion_setpoints_are_validated_and_normalised() {
        let mut r = runtime(Trigger::Timer, false);
        assert!(r.on_attitude_setpoint(0, [0.0, 0.0, 0.0, 0.0], 0).is_err());
        assert!(r.on_attitude_setpoint(0, [f64::NAN, 0.0, 0.0, 1.0], 0).is_err());
        let e = r.on_attitude_setpoint(0, [0.0, 0.0, 0.0, 2.0], 0).unwrap_err().to_string();
        assert!(e.contains("norm") && e.contains("setpoint/attitude"), "{e}");
        assert_eq!(r.counters().setpoints_rejected, 3);
        let h = (0.5_f64).sqrt() * 1.05;
        r.on_attitude_setpoint(MS, [0.0, h, 0.0, h], MS).unwrap();
        match r.command() {
            Command::Attitude(rpy) => assert!((rpy[1] - std::f64::consts::FRAC_PI_2).abs() < 1e-6, "{rpy:?}"),
            c => panic!("{c:?}"),
        }
        let e = r.on_angle_setpoint(2 * MS, [0.0, 2.0, 0.0], 2 * MS).unwrap_err().to_string();
        assert!(e.contains("vector.y") && e.contains("pitch"), "{e}");
    }

    /// An IMU's extras at rest with the payload rolled by `roll` (rad):
    /// gravity's specific force, no driver orientation.
    fn up(roll: f64) -> ImuExtras {
        let g = gimbal_core::control::estimator::GRAVITY_M_S2;
        ImuExtras { accel_m_s2: Some([0.0, g * roll.sin(), g * roll.cos()]), orientation_xyzw: None }
    }

    #[test]
    fn after_an_imu_gap_beyond_the_timeout_roll_and_pitch_are_levelled_afresh_and_the_bias_learns_nothing() {
        // The payload still and level, then the IMU silent while the payload
        // tips 10° in roll (a restarted platform, an outage); the samples
        // come back with the accelerometer showing the new attitude.
        let tipped = 10_f64.to_radians();
        // imu_timeout_s is 50 ms; late samples within it keep the estimate.
        for (gap_ms, relevel) in [(1000, true), (60, true), (40, false)] {
            let mut r = ControllerRuntime::new(paper()).unwrap();
            let mut t = 0;
            for _ in 0..1000 {
                r.on_imu_full(t, [0.0; 3], up(0.0), t).unwrap();
                r.step_timer(t);
                t += MS;
            }
            let yaw_before = attitude::to_euler(&r.attitude().0)[2];
            let mut status = Status::Running;
            for _ in 0..gap_ms {
                status = r.step_timer(t).status;
                t += MS;
            }
            assert_eq!(status == Status::Stale, relevel, "gap {gap_ms} ms: {status:?}");
            r.on_imu_full(t, [0.0; 3], up(tipped), t).unwrap();
            r.step_timer(t);
            let rpy = attitude::to_euler(&r.attitude().0);
            assert_eq!(r.counters().attitude_relevels, u64::from(relevel), "gap {gap_ms} ms");
            if relevel {
                assert!((rpy[0] - tipped).abs() < 1e-3, "roll {rpy:?} after a {gap_ms} ms gap");
                assert!((rpy[2] - yaw_before).abs() < 1e-9, "yaw kept: {rpy:?}");
            } else {
                assert!(rpy[0].abs() < 1e-3, "a {gap_ms} ms gap keeps the estimate: {rpy:?}");
            }
            for _ in 0..3000 {
                t += MS;
                r.on_imu_full(t, [0.0; 3], up(tipped), t).unwrap();
                r.step_timer(t);
            }
            let bias_dps = r.attitude().1.norm().to_degrees();
            if relevel {
                assert!(bias_dps < 0.005, "bias {bias_dps} °/s learnt from a levelled restart");
            } else {
                // What the re-levelling avoids: k_I / k_P × 10° ≈ 0.5 °/s.
                assert!(bias_dps > 0.2, "bias {bias_dps} °/s");
            }
        }
    }

    #[test]
    fn while_disabled_the_attitude_estimate_follows_the_payload() {
        // Level and still, disabled, then turned 30° in yaw (by hand) over
        // 1 s and tipped 5° in roll; enabled again, the estimate has both.
        let mut r = ControllerRuntime::new(paper()).unwrap();
        let mut t = 0;
        let step = |r: &mut ControllerRuntime, t: &mut i64, rate: [f64; 3], roll: f64| {
            r.on_imu_full(*t, rate, up(roll), *t).unwrap();
            let out = r.step_timer(*t);
            *t += MS;
            out.status
        };
        for _ in 0..500 {
            assert_eq!(step(&mut r, &mut t, [0.0; 3], 0.0), Status::Running);
        }
        r.set_enabled(false, t).unwrap();
        let yaw_rate = 30_f64.to_radians();
        for _ in 0..1000 {
            assert_eq!(step(&mut r, &mut t, [0.0, 0.0, yaw_rate], 0.0), Status::Disabled);
        }
        let roll_rate = 5_f64.to_radians() / 0.1;
        for k in 0..100 {
            let roll = 5_f64.to_radians() * f64::from(k + 1) / 100.0;
            assert_eq!(step(&mut r, &mut t, [roll_rate, 0.0, 0.0], roll), Status::Disabled);
        }
        r.set_enabled(true, t - MS).unwrap();
        assert_eq!(step(&mut r, &mut t, [0.0; 3], 5_f64.to_radians()), Status::Running);
        let rpy = attitude::to_euler(&r.attitude().0);
        assert!((rpy[2].to_degrees() - 30.0).abs() < 0.1, "yaw {rpy:?}");
        assert!((rpy[0].to_degrees() - 5.0).abs() < 0.2, "roll {rpy:?}");
        assert_eq!(r.counters().attitude_relevels, 0, "followed, not levelled afresh");
    }

    #[test]
    fn imu_before_the_joint_states_the_estimate_still_starts_from_the_joint_angles() {
        // The Jacobian mapping waits for joint states; the IMU comes first.
        // The estimate must not start then (vehicle level, joints unknown)
        // but at the first running step, from the joint angles.
        let mut p = ControllerParams::default();
        p.attitude.source = AttitudeSource::Gyro;
        let mut r = ControllerRuntime::new(p).unwrap();
        let mut t = 0;
        for _ in 0..100 {
            r.on_imu(t, [0.0; 3], t).unwrap();
            assert_eq!(r.step_timer(t).status, Status::StaleJointStates);
            t += MS;
        }
        let pitch = -60_f64.to_radians();
        r.on_joint_state(t, &names(), &[0.0, 0.0, pitch], &[], t).unwrap();
        r.on_imu(t, [0.0; 3], t).unwrap();
        assert_eq!(r.step_timer(t).status, Status::Running);
        let rpy = attitude::to_euler(&r.attitude().0);
        assert!((rpy[1] - pitch).abs() < 1e-9, "{rpy:?}");
    }

    #[test]
    fn imu_orientation_source_refuses_an_imu_without_orientation() {
        let mut p = paper();
        p.attitude.source = AttitudeSource::ImuOrientation;
        let mut r = ControllerRuntime::new(p).unwrap();
        let e = r.on_imu_full(0, [0.0; 3], ImuExtras::default(), 0).unwrap_err();
        assert!(matches!(e, InputError::NoOrientation) && e.to_string().contains("attitude.source"), "{e}");
        let q = attitude::from_euler(0.1, -0.4, 0.3);
        let extras = ImuExtras { accel_m_s2: None, orientation_xyzw: Some([q.i, q.j, q.k, q.w]) };
        r.on_imu_full(MS, [0.0; 3], extras, MS).unwrap();
        r.step_timer(MS);
        assert!(r.attitude().0.angle_to(&q) < 1e-12);
    }

    #[test]
    fn yaw_follow_turns_the_target_with_the_vehicle_and_lock_holds_it() {
        // Follow: the goal stops the deadband (0.75°) short of the vehicle's heading.
        for (mode, want_deg) in [(YawMode::Follow, 29.25), (YawMode::Lock, 0.0)] {
            let mut p = ControllerParams { yaw_mode: mode, ..ControllerParams::default() };
            p.attitude.source = AttitudeSource::Gyro;
            let mut r = ControllerRuntime::new(p).unwrap();
            r.on_angle_setpoint(0, [0.0, -0.5, 0.0], 0).unwrap();
            // The vehicle has turned +30° while the payload stayed put: the
            // azimuth joint reads −30°.
            let mut t = 0;
            for k in 0..5000 {
                t = k * MS;
                let az = if k == 0 { 0.0 } else { -30_f64.to_radians() };
                r.on_joint_state(t, &names(), &[az, 0.0, -0.5], &[], t).unwrap();
                r.on_imu(t, [0.0; 3], t).unwrap();
                r.step_timer(t);
            }
            let _ = t;
            let y = r.yaw_target_rad.unwrap().to_degrees();
            assert!((y - want_deg).abs() < 0.01, "{mode:?}: yaw target {y}");
        }
    }

    #[test]
    fn missing_imu_stamps_are_counted_as_gaps() {
        let mut r = ControllerRuntime::new(ControllerParams::default()).unwrap();
        let ms = 1_000_000;
        for (k, stamp) in [0, 1, 2, 5, 6, 7, 9].iter().enumerate() {
            r.on_imu(stamp * ms, [0.0; 3], i64::try_from(k).unwrap() * ms).unwrap();
        }
        // 2 -> 5 misses two samples, 7 -> 9 one; 1 ms steps miss none.
        assert_eq!(r.counters().imu_gaps, 3);
    }

    #[test]
    fn no_imu_means_stale_and_zero_effort() {
        let mut r = runtime(Trigger::Timer, false);
        let out = r.step_timer(0);
        assert_eq!((out.status, out.effort_nm), (Status::Stale, [0.0; 3]));
    }

    #[test]
    fn imu_older_than_the_timeout_gives_zero_effort() {
        let mut r = runtime(Trigger::Timer, false);
        r.on_imu(0, [0.1, 0.0, 0.0], 0).unwrap();
        assert_eq!(r.step_timer(10 * MS).status, Status::Running);
        let out = r.step_timer(61 * MS);
        assert_eq!((out.status, out.effort_nm), (Status::Stale, [0.0; 3]));
        assert_eq!(r.counters().stale_steps, 1);
    }

    #[test]
    fn gyro_axes_map_to_their_joints() {
        let mut r = runtime(Trigger::Timer, false);
        // A positive roll rate (x) must produce a restoring torque on the roll joint only.
        r.on_imu(0, [0.05, 0.0, 0.0], 0).unwrap();
        let out = r.step_timer(0);
        assert!(out.effort_nm[1] < 0.0 && out.effort_nm[0] == 0.0 && out.effort_nm[2] == 0.0, "{:?}", out.effort_nm);
    }

    #[test]
    fn disabled_gives_zero_effort() {
        let mut r = runtime(Trigger::Timer, false);
        r.on_imu(0, [0.05, 0.0, 0.0], 0).unwrap();
        r.set_enabled(false, 0).unwrap();
        let out = r.step_timer(0);
        assert_eq!((out.status, out.effort_nm), (Status::Disabled, [0.0; 3]));
    }

    #[test]
    fn bad_imu_is_rejected_counted_and_the_last_good_one_kept() {
        let mut r = runtime(Trigger::Timer, false);
        r.on_imu(0, [0.01, 0.0, 0.0], 0).unwrap();
        assert!(r.on_imu(MS, [f64::NAN, 0.0, 0.0], MS).is_err());
        let e = r.on_imu(MS, [0.0, 100.0, 0.0], MS).unwrap_err().to_string();
        assert!(e.contains("angular_velocity.y") && e.contains("limits.max_gyro_rate_rad_s"), "{e}");
        assert_eq!(r.counters().imu_rejected, 2);
        assert_eq!(r.last_imu_stamp_ns(), Some(0));
    }

    #[test]
    fn imu_stamp_going_backwards_is_rejected() {
        let mut r = runtime(Trigger::Timer, false);
        r.on_imu(5 * MS, [0.0; 3], 0).unwrap();
        assert!(matches!(r.on_imu(4 * MS, [0.0; 3], 0), Err(InputError::OutOfOrder { .. })));
    }

    #[test]
    fn joint_states_are_matched_by_name() {
        let mut r = runtime(Trigger::Timer, false);
        let names: Vec<String> = ["extra", "pitch_joint", "azimuth_joint", "roll_joint"].map(String::from).to_vec();
        r.on_joint_state(0, &names, &[9.0, 3.0, 1.0, 2.0], &[], 0).unwrap();
        assert_eq!(r.joint_state(), Some(([1.0, 2.0, 3.0], [0.0; 3])));
        let short: Vec<String> = ["azimuth_joint", "roll_joint"].map(String::from).to_vec();
        assert!(matches!(r.on_joint_state(0, &short, &[0.0, 0.0], &[], 0), Err(InputError::MissingJoint { .. })));
        assert!(matches!(r.on_joint_state(0, &names, &[0.0; 3], &[], 0), Err(InputError::Length { .. })));
        assert_eq!(r.counters().joint_states_rejected, 2);
    }

    #[test]
    fn sample_trigger_steps_once_per_sample() {
        let mut r = runtime(Trigger::Sample, false);
        assert!(r.step_sample().is_none());
        r.on_imu(MS, [0.0; 3], 0).unwrap();
        assert_eq!(r.step_sample().map(|o| o.stamp_ns), Some(MS));
        assert!(r.step_sample().is_none(), "a duplicate sample is not stepped twice");
        r.on_imu(MS, [0.0; 3], 0).unwrap();
        assert!(r.step_sample().is_none());
    }

    #[test]
    fn setpoint_sync_waits_for_the_setpoint_of_the_sample() {
        let mut r = runtime(Trigger::Sample, true);
        r.on_imu(MS, [0.0; 3], 0).unwrap();
        assert!(r.step_sample().is_none(), "no setpoint for this sample yet");
        r.on_rate_setpoint(0, [0.0, 0.1, 0.0], 0).unwrap();
        assert!(r.step_sample().is_none(), "setpoint is older than the sample");
        r.on_rate_setpoint(2 * MS, [0.0, 0.3, 0.0], 2 * MS).unwrap();
        let out = r.step_sample().unwrap();
        // The setpoint in force is the one stamped at 0 (≤ sample), not the 2 ms one.
        assert!((out.report.e_dot[2] + 0.1).abs() < 1e-15, "{:?}", out.report.e_dot);
    }

    #[test]
    fn out_of_range_setpoint_is_refused_naming_the_parameter() {
        let mut r = runtime(Trigger::Timer, false);
        let e = r.on_angle_setpoint(0, [0.0, 0.0, 4.0], 0).unwrap_err().to_string();
        assert!(e.contains("limits.max_setpoint_angle_rad"), "{e}");
        assert_eq!(r.counters().setpoints_rejected, 1);
    }

    #[test]
    fn gyro_filter_retunes_live_without_a_torque_jump_and_reports_its_lag() {
        let p =
            ControllerParams { trigger: Trigger::Sample, kinematics: Kinematics::Paper, ..ControllerParams::default() };
        let mut r = ControllerRuntime::new(p.clone()).unwrap();
        assert_eq!(r.gyro_filter().phase_lag_at_crossover_rad(), [0.0; 3]);
        let ms = 1_000_000;
        let mut last = [0.0; 3];
        let step = |r: &mut ControllerRuntime, k: i64| {
            let w = 0.01 * (k as f64 * 0.01).sin();
            r.on_imu(k * ms, [w, -w, 0.5 * w], k * ms).unwrap();
            r.step_sample().unwrap().effort_nm
        };
        for k in 0..300 {
            last = step(&mut r, k);
        }
        let mut q = p;
        q.gyro_filter.lowpass_hz = [60.0; 3];
        q.gyro_filter.notch_hz = [120.0; 3];
        r.retune(q.clone()).unwrap();
        let next = step(&mut r, 300);
        for i in 0..3 {
            assert!((next[i] - last[i]).abs() < 2e-3, "joint {i}: {} -> {} N·m", last[i], next[i]);
        }
        let lag = r.gyro_filter().phase_lag_at_crossover_rad();
        assert!(lag.iter().all(|x| *x > 0.05 && *x < 0.5), "{lag:?} rad at 10 Hz");
        q.gyro_filter.notch_hz = [480.0; 3];
        let e = r.retune(q).unwrap_err().to_string();
        assert!(e.contains("gyro_filter.notch_hz") && e.contains("480"), "{e}");
    }

    #[test]
    fn retune_with_invalid_params_changes_nothing() {
        let mut r = runtime(Trigger::Timer, false);
        let mut p = r.params().clone();
        p.control.fsmc.c[0] = -1.0;
        assert!(r.retune(p).is_err());
        assert_eq!(r.params().control.fsmc.c[0], 10.0);
    }

    #[test]
    fn params_reject_duplicate_joints_and_bad_rates() {
        let mut p = ControllerParams::default();
        p.joints[2] = "roll_joint".into();
        assert!(p.validate().unwrap_err().to_string().contains("joints[2]"));
        let p = ControllerParams { rate_hz: 0.0, ..ControllerParams::default() };
        assert!(p.validate().unwrap_err().to_string().contains("rate_hz"));
    }

    #[test]
    fn recovery_after_an_outage_ramps_in_without_a_torque_jump() {
        let mut r = runtime(Trigger::Timer, false);
        let mut t = 0;
        let mut last = 0.0_f64;
        for _ in 0..200 {
            t += MS;
            r.on_imu(t, [0.02, 0.0, 0.0], t).unwrap();
            last = r.step_timer(t).effort_nm[1];
        }
        assert!(last.abs() > 1e-3, "controller is pushing before the outage: {last}");
        // Outage: 100 ms without IMU → stale (zero effort) once imu_timeout_s = 50 ms has passed.
        for k in 1..=100 {
            t += MS;
            let out = r.step_timer(t);
            assert_eq!(out.effort_nm == [0.0; 3], k > 50, "step {k} of the outage: {:?}", out.effort_nm);
        }
        assert_eq!(r.status(), Status::Stale);
        // Data returns: the first effort is zero, then it ramps up in small steps.
        let mut prev = 0.0_f64;
        let mut max_jump = 0.0_f64;
        for k in 0..100 {
            t += MS;
            r.on_imu(t, [0.02, 0.0, 0.0], t).unwrap();
            let e = r.step_timer(t).effort_nm[1];
            if k == 0 {
                assert_eq!(e, 0.0);
            }
            max_jump = max_jump.max((e - prev).abs());
            prev = e;
        }
        assert_eq!(r.counters().recoveries, 1);
        assert!(max_jump < 0.25 * last.abs().max(prev.abs()), "largest step change {max_jump} vs effort {prev}");
    }

    #[test]
    fn effort_towards_a_soft_limit_fades_and_away_from_it_is_kept() {
        let p = ControllerParams { joint_upper_rad: [1e9, 0.5, 1e9], joint_lower_rad: [-1e9, -0.5, -1e9], ..paper() };
        let mut r = ControllerRuntime::new(p).unwrap();
        let names: Vec<String> = ["azimuth_joint", "roll_joint", "pitch_joint"].map(String::from).to_vec();
        // Roll joint 0.48 rad: 0.02 from the upper limit, inside the 0.05 margin.
        r.on_joint_state(0, &names, &[0.0, 0.48, 0.0], &[], 0).unwrap();
        // A negative roll rate makes the controller push roll positive (towards the limit).
        r.on_imu(0, [-0.05, 0.0, 0.0], 0).unwrap();
        let free = runtime(Trigger::Timer, false).step_timer_with(-0.05);
        let out = r.step_timer(0);
        assert!(out.joint_limited[1]);
        assert!((out.effort_nm[1] - free * 0.4).abs() < 1e-12, "{} vs {}", out.effort_nm[1], free);
        // Beyond the limit: nothing towards it; away from it: untouched.
        r.on_joint_state(MS, &names, &[0.0, 0.6, 0.0], &[], MS).unwrap();
        r.on_imu(MS, [-0.05, 0.0, 0.0], MS).unwrap();
        assert_eq!(r.step_timer(MS).effort_nm[1], 0.0);
        r.on_imu(2 * MS, [0.5, 0.0, 0.0], 2 * MS).unwrap();
        let out = r.step_timer(2 * MS);
        assert!(out.effort_nm[1] < 0.0 && !out.joint_limited[1]);
    }

    impl ControllerRuntime {
        fn step_timer_with(&mut self, roll_rate: f64) -> f64 {
            self.on_imu(0, [roll_rate, 0.0, 0.0], 0).unwrap();
            self.step_timer(0).effort_nm[1]
        }
    }

    #[test]
    fn stamps_from_the_future_are_rejected() {
        let mut r = runtime(Trigger::Timer, false);
        let e = r.on_imu(5_000 * MS, [0.0; 3], 0).unwrap_err();
        assert!(matches!(e, InputError::FromTheFuture { .. }), "{e}");
        assert!(r.on_rate_setpoint(5_000 * MS, [0.0; 3], 0).is_err());
        assert_eq!(r.counters().imu_rejected + r.counters().setpoints_rejected, 2);
    }

    #[test]
    fn a_source_restarting_its_clock_is_accepted_after_a_large_jump_back() {
        let mut r = runtime(Trigger::Sample, false);
        r.on_imu(10_000 * MS, [0.0; 3], 10_000 * MS).unwrap();
        assert!(r.step_sample().is_some());
        // A small step back is reordering: refused.
        assert!(r.on_imu(9_990 * MS, [0.0; 3], 10_000 * MS).is_err());
        // A jump back to zero is a restart: accepted, and stepped.
        r.on_imu(0, [0.0; 3], 10_000 * MS).unwrap();
        assert_eq!(r.step_sample().map(|o| o.stamp_ns), Some(0));
        assert_eq!(r.counters().time_jumps, 1);
    }

    #[test]
    fn required_joint_states_going_stale_stop_the_effort() {
        let p = ControllerParams { joint_state_timeout_s: 0.02, ..paper() };
        let mut r = ControllerRuntime::new(p).unwrap();
        let names: Vec<String> = ["azimuth_joint", "roll_joint", "pitch_joint"].map(String::from).to_vec();
        r.on_joint_state(0, &names, &[0.0; 3], &[], 0).unwrap();
        r.on_imu(0, [0.1, 0.0, 0.0], 0).unwrap();
        assert_eq!(r.step_timer(MS).status, Status::Running);
        r.on_imu(30 * MS, [0.1, 0.0, 0.0], 30 * MS).unwrap();
        let out = r.step_timer(30 * MS);
        assert_eq!((out.status, out.effort_nm), (Status::StaleJointStates, [0.0; 3]));
    }

    fn sample_runtime(rate_hz: f64) -> ControllerRuntime {
        ControllerRuntime::new(ControllerParams { trigger: Trigger::Sample, rate_hz, ..paper() }).unwrap()
    }

    #[test]
    fn sample_trigger_integrates_over_the_sample_spacing_not_the_configured_period() {
        // An IMU at 500 Hz: with rate_hz 1000 the integrators and both
        // adaptation laws must advance as with rate_hz 500.
        let run = |rate_hz: f64| {
            let mut r = sample_runtime(rate_hz);
            let mut last = None;
            for k in 0..300 {
                let t = 2 * k * MS;
                // The first sample has no spacing (it runs with the nominal
                // period): zero rates, so that step integrates nothing.
                let w = 0.02 * (0.01 * k as f64).sin();
                let z = if k == 0 { 0.0 } else { 0.01 };
                r.on_imu(t, [w, -0.5 * w, z], t).unwrap();
                last = r.step_sample();
            }
            (last.unwrap(), r)
        };
        let ((a, ra), (b, rb)) = (run(1000.0), run(500.0));
        for i in 0..3 {
            for (x, y, what) in [(a.report.e[i], b.report.e[i], "e"), (a.report.sigma[i], b.report.sigma[i], "sigma")] {
                assert!((x - y).abs() <= 1e-12 * y.abs().max(1e-9), "{what}[{i}]: {x} (rate_hz 1000) vs {y} (500)");
            }
        }
        assert!(a.report.sigma.iter().any(|&s| s.abs() > 1e-6), "sigma adapted: {:?}", a.report.sigma);
        assert!(!a.report.adaptation_frozen);
        assert_eq!((ra.counters().dt_outliers, ra.counters().late_samples), (0, 0));
        let hz = ra.measured_sample_rate_hz().unwrap();
        assert!((hz - 500.0).abs() < 1e-6, "measured {hz} Hz");
        assert!(ra.sample_rate_mismatch() && !rb.sample_rate_mismatch());
    }

    #[test]
    fn sample_spacing_outliers_use_the_nominal_period_and_are_counted() {
        let mut r = sample_runtime(1000.0);
        for t in [0, MS, 2 * MS, 50 * MS, 51 * MS] {
            r.on_imu(t, [0.01, 0.0, 0.0], t).unwrap();
            assert!(r.step_sample().is_some());
        }
        // 2 → 50 ms is 48 periods: an outlier, integrated as one period.
        assert_eq!(r.counters().dt_outliers, 1);
        let e = r.step_sample_with_e();
        assert!((e - 0.01 * 0.006).abs() < 1e-15, "e after 6 samples of 1 ms each: {e}");
    }

    impl ControllerRuntime {
        fn step_sample_with_e(&mut self) -> f64 {
            let t = self.last_sample_ns.unwrap() + MS;
            self.on_imu(t, [0.01, 0.0, 0.0], t).unwrap();
            self.step_sample().unwrap().report.e[1]
        }
    }

    #[test]
    fn a_slow_imu_is_not_late_on_every_other_timer_step() {
        // IMU at 500 Hz arriving 0.2 ms after its stamp, timer at 1 kHz: the
        // sample used is up to 1.8 ms old, which is on time for a 2 ms IMU.
        // Until two samples have arrived the IMU's spacing is unknown, so
        // only steps after the first 4 ms count.
        let mut r = runtime(Trigger::Timer, false);
        let (mut frozen, mut late_at_start) = (0, 0);
        for m in 0..400 {
            if m % 2 == 0 {
                r.on_imu(m * MS, [0.01, 0.0, 0.0], m * MS + MS / 5).unwrap();
            }
            let out = r.step_timer(m * MS + MS / 10 + MS);
            if m == 3 {
                late_at_start = r.counters().late_samples;
            }
            frozen += u32::from(m > 3 && out.report.adaptation_frozen);
        }
        assert_eq!((r.counters().late_samples - late_at_start, frozen), (0, 0));
        // A sample that really is late (4 ms, two IMU periods) still counts.
        r.on_imu(400 * MS, [0.01, 0.0, 0.0], 400 * MS).unwrap();
        r.step_timer(404 * MS);
        assert_eq!(r.counters().late_samples - late_at_start, 1);
    }

    #[test]
    fn sample_trigger_enforces_the_joint_state_timeout() {
        let p = ControllerParams { trigger: Trigger::Sample, joint_state_timeout_s: 0.02, ..paper() };
        let mut r = ControllerRuntime::new(p).unwrap();
        let names: Vec<String> = ["azimuth_joint", "roll_joint", "pitch_joint"].map(String::from).to_vec();
        r.on_joint_state(0, &names, &[0.0; 3], &[], 0).unwrap();
        for k in 0..=30 {
            r.on_imu(k * MS, [0.1, 0.0, 0.0], k * MS).unwrap();
            let out = r.step_sample().unwrap();
            let want = if k <= 20 { Status::Running } else { Status::StaleJointStates };
            assert_eq!(out.status, want, "sample at {k} ms");
            if k > 20 {
                assert_eq!(out.effort_nm, [0.0; 3]);
            }
        }
        assert_eq!(r.counters().stale_joint_state_steps, 10);
    }

    #[test]
    fn sample_trigger_gives_zero_effort_when_the_imu_stops() {
        let mut r = sample_runtime(1000.0);
        r.on_imu(0, [0.1, 0.0, 0.0], 0).unwrap();
        assert_ne!(r.step_sample().unwrap().effort_nm, [0.0; 3]);
        assert!(r.step_sample_stale(40 * MS).is_none(), "fresh within imu_timeout_s");
        let out = r.step_sample_stale(60 * MS).unwrap();
        assert_eq!((out.status, out.effort_nm), (Status::Stale, [0.0; 3]));
        assert_eq!(r.counters().stale_steps, 1);
    }

    #[test]
    fn an_unstamped_setpoint_after_stamped_ones_keeps_the_other_inputs() {
        let mut r = runtime(Trigger::Timer, false);
        let t = 10_000 * MS;
        let names: Vec<String> = ["azimuth_joint", "roll_joint", "pitch_joint"].map(String::from).to_vec();
        r.on_joint_state(t, &names, &[0.0; 3], &[], t).unwrap();
        r.on_rate_setpoint(t, [0.0, 0.1, 0.0], t).unwrap();
        r.on_imu(t, [0.0; 3], t).unwrap();
        assert_eq!(r.step_timer(t).status, Status::Running);
        // `ros2 topic pub` with a zero stamp: takes its arrival time.
        r.on_rate_setpoint(0, [0.0, 0.2, 0.0], t + MS).unwrap();
        let out = r.step_timer(t + MS);
        assert_eq!(out.status, Status::Running, "IMU and joint states kept");
        assert!((out.report.e_dot[2] + 0.2).abs() < 1e-15, "the new setpoint is in force: {:?}", out.report.e_dot);
        assert_eq!(r.counters().time_jumps, 0);
        assert_eq!(r.counters().recoveries, 0);
    }

    #[test]
    fn one_topic_restarting_its_clock_forgets_only_its_own_history() {
        let mut r = runtime(Trigger::Timer, false);
        let t = 10_000 * MS;
        r.on_rate_setpoint(t, [0.0, 0.1, 0.0], t).unwrap();
        r.on_imu(t, [0.0; 3], t).unwrap();
        // A setpoint source restarting at 1 ms: accepted, IMU kept.
        r.on_rate_setpoint(MS, [0.0, 0.2, 0.0], t).unwrap();
        assert_eq!(r.counters().time_jumps, 1);
        assert_eq!(r.step_timer(t).status, Status::Running);
        // ... and its next message, slightly later, is in order.
        r.on_rate_setpoint(2 * MS, [0.0, 0.3, 0.0], t).unwrap();
        // The IMU restarting keeps the setpoint history.
        r.on_imu(MS, [0.0; 3], t + MS).unwrap();
        assert!(r.on_rate_setpoint(2 * MS - 1, [0.0; 3], t + MS).is_err(), "setpoint order still checked");
        assert_eq!(r.counters().time_jumps, 2);
    }

    fn hardware_params(calibration_s: f64) -> ControllerParams {
        let mut p = ControllerParams { kinematics: Kinematics::Paper, ..ControllerParams::default() };
        p.edges.start_enabled = false;
        p.edges.calibration.gyro_bias_s = calibration_s;
        p
    }

    #[test]
    fn start_disabled_means_zero_effort_until_enabled_and_enabling_needs_fresh_inputs() {
        let mut r = ControllerRuntime::new(hardware_params(0.0)).unwrap();
        assert!(!r.enabled());
        let e = r.set_enabled(true, 0).unwrap_err();
        assert!(matches!(e, EnableRefused::ImuStale { .. }) && e.to_string().contains("never"), "{e}");
        r.on_imu(0, [0.05, 0.0, 0.0], 0).unwrap();
        let out = r.step_timer(0);
        assert_eq!((out.status, out.effort_nm), (Status::Disabled, [0.0; 3]));
        // Stale by the time of the request: refused, still disabled.
        let e = r.set_enabled(true, 200_000_000).unwrap_err();
        assert!(e.to_string().contains("imu_timeout_s"), "{e}");
        assert!(!r.enabled());
        r.set_enabled(true, 1_000_000).unwrap();
        let out = r.step_timer(1_000_000);
        assert_eq!(out.status, Status::Running);
        assert!(out.effort_nm[1] != 0.0);
    }

    /// Feeds `seconds` of a simulator run with zero effort; returns the runtime.
    fn feed(r: &mut ControllerRuntime, sim: &mut gimbal_plant::SimRuntime, seconds: f64) {
        let n = (seconds * 1000.0).round() as usize;
        for _ in 0..n {
            let s = *sim.sample();
            let m = &s.measurement;
            r.on_joint_state(s.stamp_ns, &names(), &m.joint_position_rad, &m.joint_velocity_rad_s, s.stamp_ns).unwrap();
            r.on_imu(s.stamp_ns, m.gyro_rad_s, s.stamp_ns).unwrap();
            let out = r.step_timer(s.stamp_ns);
            sim.advance(out.effort_nm).unwrap();
        }
    }

    #[test]
    fn the_start_up_calibration_removes_a_half_degree_per_second_bias() {
        use gimbal_plant::runtime::{Scenario, SimNodeParams, SimRuntime};
        let bias = [0.5_f64.to_radians(), -0.5_f64.to_radians(), 0.5_f64.to_radians()];
        let mut sim = SimRuntime::new(SimNodeParams {
            scenario: Scenario { base_amplitude_rad_s: [0.0; 3], ..Scenario::default() },
            gyro_noise_rad_s: 0.002,
            gyro_bias_rad_s: bias,
            ..SimNodeParams::default()
        })
        .unwrap();
        let mut r = ControllerRuntime::new(hardware_params(2.0)).unwrap();
        feed(&mut r, &mut sim, 1.0);
        let e = r.set_enabled(true, sim.sample().stamp_ns).unwrap_err();
        assert!(matches!(e, EnableRefused::Calibrating { .. }), "{e}");
        assert_eq!(r.step_timer(sim.sample().stamp_ns).status, Status::Calibrating);
        feed(&mut r, &mut sim, 1.2);
        let CalibrationState::Done { bias_rad_s } = r.calibration() else { panic!("{:?}", r.calibration()) };
        for i in 0..3 {
            let err_deg_s = (bias_rad_s[i] - bias[i]).to_degrees().abs();
            assert!(err_deg_s < 0.02, "axis {i}: {err_deg_s} deg/s");
        }
        r.set_enabled(true, sim.sample().stamp_ns).unwrap();
        feed(&mut r, &mut sim, 0.1);
        assert_eq!(r.status(), Status::Running);
    }

    #[test]
    fn enabling_while_the_payload_moves_is_refused_with_the_reason() {
        use gimbal_plant::runtime::{SimNodeParams, SimRuntime};
        // The paper's base motion drags the unpowered payload along.
        let mut sim = SimRuntime::new(SimNodeParams { gyro_noise_rad_s: 0.002, ..SimNodeParams::default() }).unwrap();
        let mut r = ControllerRuntime::new(hardware_params(2.0)).unwrap();
        feed(&mut r, &mut sim, 3.0);
        let e = r.set_enabled(true, sim.sample().stamp_ns).unwrap_err();
        assert!(matches!(e, EnableRefused::Moving { .. }), "{e}");
        assert!(e.to_string().contains("moving") || e.to_string().contains("turning"), "{e}");
        assert!(!r.enabled());
        // Disabling is always accepted.
        r.set_enabled(false, sim.sample().stamp_ns).unwrap();
    }

    #[test]
    fn the_edges_undo_a_rotated_imu_and_a_reversed_motor() {
        // IMU turned 90° about z, pitch motor reversed: the controller sees
        // the payload frame, and its pitch effort comes out negated.
        let mut p = ControllerParams { kinematics: Kinematics::Paper, ..ControllerParams::default() };
        p.edges.imu_mounting_rpy_deg = [0.0, 0.0, 90.0];
        p.edges.joint_direction = [1.0, 1.0, -1.0];
        p.edges.joint_zero_offset_rad = [0.0, 0.0, 0.1];
        let mut r = ControllerRuntime::new(p).unwrap();
        let mut plain = ControllerRuntime::new(paper()).unwrap();
        // A payload pitch rate (about y) of 0.05 reads on the IMU's x.
        r.on_imu(0, [0.05, 0.0, 0.0], 0).unwrap();
        plain.on_imu(0, [0.0, 0.05, 0.0], 0).unwrap();
        r.on_joint_state(0, &names(), &[0.0, 0.0, 0.3], &[0.0, 0.0, 1.0], 0).unwrap();
        let (q, qd) = r.joint_state().unwrap();
        assert!((q[2] + 0.2).abs() < 1e-12 && qd[2] == -1.0, "{q:?} {qd:?}");
        let (a, b) = (r.step_timer(0).effort_nm, plain.step_timer(0).effort_nm);
        assert!(b[2] != 0.0);
        let expected = [b[0], b[1], -b[2]];
        for i in 0..3 {
            assert!((a[i] - expected[i]).abs() < 1e-15, "{a:?} vs {expected:?}");
        }
    }
}
