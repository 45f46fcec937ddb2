//! What a step reports: its state, its output, the counters, and the
//! command being tracked.

use gimbal_core::control::StepReport;
use gimbal_core::edges::CalibrationState;

use super::Kinematics;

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
    /// Joint states accepted without velocities: their joint rates count as
    /// zero, so the friction feed-forward sees no motion.
    pub joint_states_without_velocity: u64,
    /// Steps in which a joystick stick (`joy`, `manual.*`) moved the command.
    pub manual_steps: u64,
    /// Steps that added a non-zero feed-forward (`feedforward.*`).
    pub feedforward_steps: u64,
    /// Steps in which `feedforward.max_nm` cut some joint's feed-forward.
    pub feedforward_limited_steps: u64,
    /// Steps that added the frame-motion feed-forward (in full or fading).
    pub frame_feedforward_steps: u64,
    /// Vehicle attitudes rejected.
    pub vehicle_rejected: u64,
    /// Attitude updates corrected by the vehicle's attitude (`attitude.heading_source: vehicle`).
    pub vehicle_attitude_steps: u64,
    /// Attitude updates whose vehicle attitude disagreed with the estimate by
    /// more than `vehicle.max_jump_rad` and was not used.
    pub vehicle_jumps: u64,
    /// Attitude updates that wanted the vehicle's attitude and had none
    /// within `vehicle.timeout_s` (or no joint angles): they used the accelerometer.
    pub vehicle_stale_steps: u64,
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
    /// The feed-forward added to the controller's demand before the effort
    /// limit, joint order, our joint convention, N·m (zero when off or not running).
    pub feedforward_nm: [f64; 3],
    /// `feedforward.max_nm` cut the feed-forward of some joint in this step.
    pub feedforward_limited: bool,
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
    /// The camera axis (payload x) at a place (x, y, z) in the world frame
    /// of the vehicle's odometry, m (`setpoint/point`), the horizon level.
    Point([f64; 3]),
}

impl Default for Command {
    fn default() -> Self {
        Command::Rate([0.0; 3])
    }
}
