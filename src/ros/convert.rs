//! Core values → the ROS messages the nodes publish. One place, used by
//! the nodes and by the recorder of in-process runs, so a recording holds
//! exactly what the nodes would have sent.

use super::msgs::{
    ControllerState, Float64MultiArray, Header, Imu, JointState, Quaternion, Time, Vector3, Vector3Stamped,
};
use crate::control::{ControllerKind, axes};
use crate::experiment::protocol::flatten;
use crate::runtime::SimNodeParams;
use crate::runtime::controller::StepOutput;
use crate::runtime::sim::SimSample;

/// A header stamped `stamp_ns` in `frame`.
#[must_use]
pub fn header(stamp_ns: i64, frame: &str) -> Header {
    Header { stamp: Time::from_nanos(stamp_ns), frame_id: frame.into() }
}

/// A `Vector3` from (x, y, z).
#[must_use]
pub fn vec3(v: [f64; 3]) -> Vector3 {
    Vector3 { x: v[0], y: v[1], z: v[2] }
}

/// What the simulator publishes as sensors for one sample.
#[derive(Debug, Clone)]
pub struct SensorMessages {
    /// The scenario's setpoint (`setpoint/rate`), when it has a command and `publish_setpoints`.
    pub setpoint: Option<Vector3Stamped>,
    /// Encoder angles, joint rates and the torque applied (`joint_states`).
    pub joint_states: JointState,
    /// The gyro (`imu`): no orientation or acceleration estimate (REP-145: covariance[0] = −1).
    pub imu: Imu,
}

/// The sensor messages of sample `s`, stamped `stamp_ns`; `applied` is the
/// torque applied over the last period (joint order).
#[must_use]
pub fn sensor_messages(params: &SimNodeParams, s: &SimSample, stamp_ns: i64, applied: [f64; 3]) -> SensorMessages {
    let noise_var = params.gyro_noise_rad_s * params.gyro_noise_rad_s;
    let setpoint = if params.publish_setpoints {
        s.command_rad_s.map(|c| Vector3Stamped { header: header(stamp_ns, "payload"), vector: vec3(c) })
    } else {
        None
    };
    let m = &s.measurement;
    let joint_states = JointState {
        header: header(stamp_ns, ""),
        name: params.joints.to_vec(),
        position: m.joint_position_rad.to_vec(),
        velocity: m.joint_velocity_rad_s.to_vec(),
        effort: applied.to_vec(),
    };
    let mut cov = [0.0; 9];
    cov[0] = noise_var;
    cov[4] = noise_var;
    cov[8] = noise_var;
    let mut no_estimate = [0.0; 9];
    no_estimate[0] = -1.0;
    let imu = Imu {
        header: header(stamp_ns, "payload"),
        orientation: Quaternion::default(),
        orientation_covariance: no_estimate,
        angular_velocity: vec3(m.gyro_rad_s),
        angular_velocity_covariance: cov,
        linear_acceleration: Vector3 { x: 0.0, y: 0.0, z: 0.0 },
        linear_acceleration_covariance: no_estimate,
    };
    SensorMessages { setpoint, joint_states, imu }
}

/// The simulator's ground truth for one sample (`~/truth/*`).
#[derive(Debug, Clone)]
pub struct TruthMessages {
    /// True payload inertial rate (x, y, z), rad/s.
    pub payload_rate: Vector3Stamped,
    /// Base rate (x, y, z), rad/s.
    pub base_rate: Vector3Stamped,
    /// Exact joint angles and rates.
    pub joint_states: JointState,
}

/// The truth messages of sample `s`, stamped `stamp_ns`.
#[must_use]
pub fn truth_messages(params: &SimNodeParams, s: &SimSample, stamp_ns: i64) -> TruthMessages {
    TruthMessages {
        payload_rate: Vector3Stamped { header: header(stamp_ns, "payload"), vector: vec3(s.truth.payload_rate_rad_s) },
        base_rate: Vector3Stamped { header: header(stamp_ns, "base"), vector: vec3(s.truth.base_rate_rad_s) },
        joint_states: JointState {
            header: header(stamp_ns, ""),
            name: params.joints.to_vec(),
            position: s.truth.joint_position_rad.to_vec(),
            velocity: s.truth.joint_velocity_rad_s.to_vec(),
            effort: Vec::new(),
        },
    }
}

/// Loop timing reported in `~/state`, s.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct LoopTiming {
    /// The last period.
    pub period_s: f64,
    /// Median period.
    pub p50_s: f64,
    /// 99th percentile.
    pub p99_s: f64,
    /// Longest.
    pub max_s: f64,
    /// Deadline misses.
    pub misses: u64,
}

/// What the controller publishes for one step.
#[derive(Debug, Clone)]
pub struct ControllerMessages {
    /// `effort`: names = joints, effort in N·m, stamp = the sample's.
    pub effort: JointState,
    /// `effort_commands`: the same efforts in joints order.
    pub effort_commands: Float64MultiArray,
    /// `~/state`.
    pub state: ControllerState,
    /// `~/sliding_surface`: s on the payload axes (x, y, z), rad/s.
    pub sliding_surface: Vector3Stamped,
    /// `~/sigma`: σ on the payload axes (x, y, z).
    pub sigma: Vector3Stamped,
}

/// The messages of one controller step.
#[must_use]
pub fn controller_messages(
    out: &StepOutput,
    kind: ControllerKind,
    enabled: bool,
    joints: &[String],
    timing: LoopTiming,
    rejected_inputs: u64,
) -> ControllerMessages {
    let r = &out.report;
    let on_payload = |a: [f64; 3]| vec3(axes::joint_to_payload(a));
    ControllerMessages {
        effort: JointState {
            header: header(out.stamp_ns, ""),
            name: joints.to_vec(),
            position: Vec::new(),
            velocity: Vec::new(),
            effort: out.effort_nm.to_vec(),
        },
        effort_commands: Float64MultiArray::from_vec(out.effort_nm.to_vec()),
        state: ControllerState {
            header: header(out.stamp_ns, ""),
            controller: kind.as_str().into(),
            enabled,
            joint_names: joints.to_vec(),
            e: r.e,
            e_dot: r.e_dot,
            s: r.s,
            sigma: r.sigma,
            f: flatten(&r.f),
            u_f: r.u_f,
            u_o: r.u_o,
            u_c: r.u_c,
            pi_integral: r.pi_integral,
            effort_unsaturated: r.effort_unsaturated_nm,
            effort: out.effort_nm,
            saturated: r.saturated,
            adaptation_frozen: r.adaptation_frozen,
            loop_period_s: timing.period_s,
            loop_period_p50_s: timing.p50_s,
            loop_period_p99_s: timing.p99_s,
            loop_period_max_s: timing.max_s,
            deadline_misses: timing.misses,
            rejected_inputs,
            // Filled in by the node, which counts them.
            dropped_inputs: 0,
            dropped_outputs: 0,
        },
        sliding_surface: Vector3Stamped { header: header(out.stamp_ns, ""), vector: on_payload(r.s) },
        sigma: Vector3Stamped { header: header(out.stamp_ns, ""), vector: on_payload(r.sigma) },
    }
}
