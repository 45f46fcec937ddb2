//! `gimbal_fsmc`: our own messages (`msg/ControllerState.msg`, `msg/SimTruth.msg`).

use super::*;

/// `gimbal_fsmc/msg/ControllerState`, published on `~/state`. See
/// `msg/ControllerState.msg` for the meaning of each field. Arrays of 3 are
/// in `joint_names` order; `f` is 3x3 row-major (row i: surface s_i, column
/// j: fuzzy output u_f_j).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ControllerState {
    /// Stamp of the sensor sample used.
    pub header: Header,
    /// `"fsmc"` or `"pi"`.
    pub controller: String,
    /// Whether the controller outputs effort.
    pub enabled: bool,
    /// Joint order of the arrays below.
    pub joint_names: Vec<String>,
    /// Integrated rate error ψ − ψ_d, rad.
    pub e: [f64; 3],
    /// Rate error ω − ω_d, rad/s.
    pub e_dot: [f64; 3],
    /// Sliding surface, rad/s.
    pub s: [f64; 3],
    /// Adaptive gain σ, N·m·s/rad (u_o = (a + σ) s).
    pub sigma: [f64; 3],
    /// Adaptive coupling matrix f, N·m, 3x3 row-major (row: s_i, column: u_f_j).
    pub f: [f64; 9],
    /// Fuzzy outputs, dimensionless, in [−1, 1].
    pub u_f: [f64; 3],
    /// Equivalent/ordinary control part, N·m.
    pub u_o: [f64; 3],
    /// Coupling compensation, N·m.
    pub u_c: [f64; 3],
    /// PI integrator, rad (zero under fsmc).
    pub pi_integral: [f64; 3],
    /// Effort before the limit, N·m.
    pub effort_unsaturated: [f64; 3],
    /// Effort as published, N·m.
    pub effort: [f64; 3],
    /// Whether each effort hit its limit.
    pub saturated: [bool; 3],
    /// Whether adaptation is frozen.
    pub adaptation_frozen: bool,
    /// Last measured control period, s.
    pub loop_period_s: f64,
    /// Median control period, s.
    pub loop_period_p50_s: f64,
    /// 99th percentile control period, s.
    pub loop_period_p99_s: f64,
    /// Longest control period, s.
    pub loop_period_max_s: f64,
    /// Control steps that missed their deadline.
    pub deadline_misses: u64,
    /// Input messages rejected (bad size, NaN, stale).
    pub rejected_inputs: u64,
    /// Payload → joint torque mapping in force: "jacobian" or "paper".
    pub kinematics: String,
    /// Attitude estimate (x, y, z, w): payload → reference frame.
    pub attitude: [f64; 4],
    /// REP-103 roll, pitch, yaw of the attitude estimate, rad.
    pub attitude_rpy: [f64; 3],
    /// Gyro-bias estimate (payload x, y, z), rad/s.
    pub gyro_bias: [f64; 3],
    /// Condition number of J(q); 0 when not computed (paper mapping).
    pub jacobian_condition: f64,
    /// The Jacobian mapping is damped (near the roll singularity).
    pub jacobian_damped: bool,
    /// Input messages dropped because the control thread's queue was full.
    pub dropped_inputs: u64,
    /// Steps not published because the publisher's queue was full.
    pub dropped_outputs: u64,
}
ros_message!(
    ControllerState,
    "gimbal_fsmc",
    "ControllerState",
    [
        ("header", "std_msgs/Header"),
        ("controller", "string"),
        ("enabled", "bool"),
        ("joint_names", "string[]"),
        ("e", "float64[3]"),
        ("e_dot", "float64[3]"),
        ("s", "float64[3]"),
        ("sigma", "float64[3]"),
        ("f", "float64[9]"),
        ("u_f", "float64[3]"),
        ("u_o", "float64[3]"),
        ("u_c", "float64[3]"),
        ("pi_integral", "float64[3]"),
        ("effort_unsaturated", "float64[3]"),
        ("effort", "float64[3]"),
        ("saturated", "bool[3]"),
        ("adaptation_frozen", "bool"),
        ("loop_period_s", "float64"),
        ("loop_period_p50_s", "float64"),
        ("loop_period_p99_s", "float64"),
        ("loop_period_max_s", "float64"),
        ("deadline_misses", "uint64"),
        ("rejected_inputs", "uint64"),
        ("kinematics", "string"),
        ("attitude", "float64[4]"),
        ("attitude_rpy", "float64[3]"),
        ("gyro_bias", "float64[3]"),
        ("jacobian_condition", "float64"),
        ("jacobian_damped", "bool"),
        ("dropped_inputs", "uint64"),
        ("dropped_outputs", "uint64"),
    ]
);

// gimbal_fsmc (msg/SimTruth.msg)

/// `gimbal_fsmc/msg/SimTruth`, published by `gimbal_sim` on `~/truth`: the
/// whole ground truth of one sample in one message. See `msg/SimTruth.msg`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct SimTruth {
    /// Simulation time of the sample; frame `world`.
    pub header: Header,
    /// True payload inertial rate ω_E (payload x, y, z), rad/s.
    pub payload_rate: [f64; 3],
    /// Base rate ω_B (base x, y, z), rad/s.
    pub base_rate: [f64; 3],
    /// Exact joint angles (azimuth, roll, pitch), rad.
    pub joint_position: [f64; 3],
    /// Exact joint rates, rad/s.
    pub joint_velocity: [f64; 3],
    /// True payload attitude x, y, z, w (active, payload → world).
    pub payload_attitude: [f64; 4],
    /// Base attitude x, y, z, w (active, base → world).
    pub base_attitude: [f64; 4],
    /// Drive torque held over the period from this sample on, after the limits, N·m.
    pub effort: [f64; 3],
    /// In real time: the age, when applied, of the sensor sample `effort`
    /// was computed from, s; −1 when there is none (zero torque, lockstep).
    pub effort_sample_age: f64,
}

ros_message!(
    SimTruth,
    "gimbal_fsmc",
    "SimTruth",
    [
        ("header", "std_msgs/Header"),
        ("payload_rate", "float64[3]"),
        ("base_rate", "float64[3]"),
        ("joint_position", "float64[3]"),
        ("joint_velocity", "float64[3]"),
        ("payload_attitude", "float64[4]"),
        ("base_attitude", "float64[4]"),
        ("effort", "float64[3]"),
        ("effort_sample_age", "float64"),
    ]
);
