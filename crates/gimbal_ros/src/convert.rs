//! Core values → the ROS messages the nodes publish. One place, used by
//! the nodes and by the recorder of in-process runs, so a recording holds
//! exactly what the nodes would have sent.

use nalgebra::UnitQuaternion;

use crate::msgs::{
    ControllerState, Float64MultiArray, Header, Imu, JointState, Odometry, Point, PointStamped, Pose,
    PoseWithCovariance, Quaternion, QuaternionStamped, SimTruth, Time, Twist, TwistWithCovariance, Vector3,
    Vector3Stamped,
};
use gimbal_core::control::row_major;
use gimbal_core::control::{ControllerKind, axes};
use gimbal_plant::SimNodeParams;
use gimbal_plant::runtime::SimSample;
use gimbal_runtime::controller::StepOutput;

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

/// A `Quaternion` message from an attitude (x, y, z, w).
#[must_use]
pub fn quaternion(q: &UnitQuaternion<f64>) -> Quaternion {
    Quaternion { x: q.i, y: q.j, z: q.k, w: q.w }
}

/// `header.frame_id` of the simulator's attitudes (`~/truth/payload_attitude`,
/// `~/truth/base_attitude`): the reference frame, earth-fixed, z up, yaw 0
/// where the base pointed at the start of the run.
pub const REFERENCE_FRAME: &str = "world";

/// What the simulator publishes as sensors for one sample.
#[derive(Debug, Clone)]
pub struct SensorMessages {
    /// The scenario's setpoint (`setpoint/rate`), when it has a command and `publish_setpoints`.
    pub setpoint: Option<Vector3Stamped>,
    /// Encoder angles, joint rates and the torque applied (`joint_states`).
    pub joint_states: JointState,
    /// The gyro and accelerometer (`imu`); the orientation only with
    /// `sensors.publish_orientation` (else REP-145's `orientation_covariance[0] = −1`).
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
    let accel_var = params.accel_noise_m_s2 * params.accel_noise_m_s2;
    let mut accel_cov = [0.0; 9];
    accel_cov[0] = accel_var;
    accel_cov[4] = accel_var;
    accel_cov[8] = accel_var;
    let (orientation, orientation_covariance) = if params.publish_orientation {
        // The truth: exact, so a zero covariance.
        (quaternion(&s.imu_attitude), [0.0; 9])
    } else {
        let mut none = [0.0; 9];
        none[0] = -1.0;
        (Quaternion::default(), none)
    };
    let imu = Imu {
        header: header(stamp_ns, "payload"),
        orientation,
        orientation_covariance,
        angular_velocity: vec3(m.gyro_rad_s),
        angular_velocity_covariance: cov,
        linear_acceleration: vec3(m.accel_m_s2),
        linear_acceleration_covariance: accel_cov,
    };
    SensorMessages { setpoint, joint_states, imu }
}

/// `vehicle/imu` of sample `s`, stamped `stamp_ns`: what an autopilot
/// and a frame IMU know of the vehicle: its attitude (base → reference)
/// and specific force in its own axes (frame `base`) from the truth, its
/// rate as the frame IMU measures it (`vehicle.gyro_*`: noise and bias).
#[must_use]
pub fn vehicle_imu(s: &SimSample, stamp_ns: i64) -> Imu {
    let t = &s.truth;
    let f = gimbal_plant::sensors::specific_force(&t.base_attitude, t.base_acceleration_m_s2);
    Imu {
        header: header(stamp_ns, "base"),
        orientation: quaternion(&t.base_attitude),
        orientation_covariance: [0.0; 9],
        angular_velocity: vec3(s.vehicle_gyro_rad_s),
        angular_velocity_covariance: [0.0; 9],
        linear_acceleration: vec3(f),
        linear_acceleration_covariance: [0.0; 9],
    }
}

/// `vehicle/odometry` from the truth, as an autopilot bridge publishes it:
/// the base's attitude in [`REFERENCE_FRAME`] (child frame `base`) and its
/// rate in its own axes, its position and its velocity (in the child
/// frame). The position moves in the flying scenarios (`orbit`, `pass`);
/// elsewhere the base rotates in place at the origin.
#[must_use]
pub fn vehicle_odometry(s: &SimSample, stamp_ns: i64) -> Odometry {
    let t = &s.truth;
    let [x, y, z] = s.vehicle_position_m;
    // The twist is in the child frame (the base), as nav_msgs/Odometry has it.
    let v = t.base_attitude.inverse_transform_vector(&nalgebra::Vector3::from(s.vehicle_velocity_m_s));
    Odometry {
        header: header(stamp_ns, REFERENCE_FRAME),
        child_frame_id: "base".into(),
        pose: PoseWithCovariance {
            pose: Pose { position: Point { x, y, z }, orientation: quaternion(&t.base_attitude) },
            covariance: [0.0; 36],
        },
        twist: TwistWithCovariance {
            twist: Twist { linear: Vector3 { x: v.x, y: v.y, z: v.z }, angular: vec3(t.base_rate_rad_s) },
            covariance: [0.0; 36],
        },
    }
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
    /// True payload attitude (active, payload → [`REFERENCE_FRAME`]).
    pub payload_attitude: QuaternionStamped,
    /// Base attitude (active, base → [`REFERENCE_FRAME`]), integrated from ω_B.
    pub base_attitude: QuaternionStamped,
    /// The camera axis (payload x), a unit vector in [`REFERENCE_FRAME`].
    pub camera_axis: Vector3Stamped,
    /// The vehicle's position in [`REFERENCE_FRAME`], m (what
    /// `vehicle/odometry` carries, stamped with simulation time like the
    /// rest of the truth).
    pub vehicle_position: PointStamped,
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
        payload_attitude: QuaternionStamped {
            header: header(stamp_ns, REFERENCE_FRAME),
            quaternion: quaternion(&s.truth.payload_attitude),
        },
        base_attitude: QuaternionStamped {
            header: header(stamp_ns, REFERENCE_FRAME),
            quaternion: quaternion(&s.truth.base_attitude),
        },
        camera_axis: Vector3Stamped {
            header: header(stamp_ns, REFERENCE_FRAME),
            vector: vec3((s.truth.payload_attitude * nalgebra::Vector3::x()).into()),
        },
        vehicle_position: {
            let [x, y, z] = s.vehicle_position_m;
            PointStamped { header: header(stamp_ns, REFERENCE_FRAME), point: Point { x, y, z } }
        },
    }
}

/// The one truth message of sample `s` (`~/truth`), stamped `stamp_ns`, with
/// the drive torque `effort_nm` held from it on and the age of the sensor
/// sample that torque was computed from (`effort_sample_age_s`, −1 for none).
#[must_use]
pub fn sim_truth(s: &SimSample, stamp_ns: i64, effort_nm: [f64; 3], effort_sample_age_s: f64) -> SimTruth {
    let q = |a: &UnitQuaternion<f64>| {
        let m = quaternion(a);
        [m.x, m.y, m.z, m.w]
    };
    SimTruth {
        header: header(stamp_ns, REFERENCE_FRAME),
        payload_rate: s.truth.payload_rate_rad_s,
        base_rate: s.truth.base_rate_rad_s,
        joint_position: s.truth.joint_position_rad,
        joint_velocity: s.truth.joint_velocity_rad_s,
        payload_attitude: q(&s.truth.payload_attitude),
        base_attitude: q(&s.truth.base_attitude),
        effort: effort_nm,
        effort_sample_age: effort_sample_age_s,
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
    /// `~/sigma`: σ on the payload axes (x, y, z), N·m·s/rad.
    pub sigma: Vector3Stamped,
    /// `~/attitude`: the attitude estimate, payload → [`ATTITUDE_FRAME`].
    pub attitude: QuaternionStamped,
}

/// The accelerometer and orientation of an IMU message, each only when the
/// driver fills it (REP-145: covariance element 0 = −1 means "not provided").
/// An all-zero acceleration with zero covariance is taken as "not provided"
/// too: many drivers without an accelerometer leave the field at its default.
#[must_use]
pub fn imu_extras(m: &Imu) -> gimbal_runtime::controller::ImuExtras {
    let a = &m.linear_acceleration;
    let accel_given = m.linear_acceleration_covariance[0] != -1.0
        && !(a.x == 0.0 && a.y == 0.0 && a.z == 0.0 && m.linear_acceleration_covariance.iter().all(|&c| c == 0.0));
    let o = &m.orientation;
    let orientation_given = m.orientation_covariance[0] != -1.0;
    gimbal_runtime::controller::ImuExtras {
        accel_m_s2: accel_given.then_some([a.x, a.y, a.z]),
        orientation_xyzw: orientation_given.then_some([o.x, o.y, o.z, o.w]),
    }
}

/// `header.frame_id` of `~/attitude`: the controller's reference frame
/// (earth-fixed, z up, yaw zero at start/reset).
pub const ATTITUDE_FRAME: &str = "gimbal_reference";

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
            f: row_major(&r.f),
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
            kinematics: out.kinematics.as_str().into(),
            attitude: out.attitude_xyzw,
            attitude_rpy: {
                let [x, y, z, w] = out.attitude_xyzw;
                gimbal_core::geometry::attitude::to_euler(&nalgebra::UnitQuaternion::new_normalize(
                    nalgebra::Quaternion::new(w, x, y, z),
                ))
            },
            gyro_bias: out.gyro_bias_rad_s,
            jacobian_condition: out.jacobian_condition,
            jacobian_damped: out.jacobian_damped,
            // Filled in by the node, which counts them.
            dropped_inputs: 0,
            dropped_outputs: 0,
        },
        attitude: QuaternionStamped {
            header: header(out.stamp_ns, ATTITUDE_FRAME),
            quaternion: {
                let [x, y, z, w] = out.attitude_xyzw;
                Quaternion { x, y, z, w }
            },
        },
        sliding_surface: Vector3Stamped { header: header(out.stamp_ns, ""), vector: on_payload(r.s) },
        sigma: Vector3Stamped { header: header(out.stamp_ns, ""), vector: on_payload(r.sigma) },
    }
}

/// `/tf` for one step: reference → base (from the attitude estimate and
/// the joint angles), then base → azimuth → roll → pitch → camera (from the
/// joint angles), all stamped `stamp_ns`. `frames`: reference, base,
/// azimuth, roll, pitch, camera.
#[must_use]
pub fn tf_message(
    frames: &[String; 6],
    camera_offset_m: [f64; 3],
    stamp_ns: i64,
    joints_rad: [f64; 3],
    attitude_xyzw: [f64; 4],
) -> crate::msgs::TFMessage {
    use gimbal_core::geometry::frames::{base_in_reference, gimbal_chain};
    let a = attitude_xyzw;
    let payload = UnitQuaternion::new_normalize(nalgebra::Quaternion::new(a[3], a[0], a[1], a[2]));
    let chain = gimbal_chain(joints_rad, camera_offset_m);
    let all = std::iter::once(base_in_reference(&payload, joints_rad)).chain(chain);
    crate::msgs::TFMessage {
        transforms: all
            .map(|t| crate::msgs::TransformStamped {
                header: header(stamp_ns, &frames[t.parent]),
                child_frame_id: frames[t.child].clone(),
                transform: crate::msgs::Transform {
                    translation: vec3(t.translation_m),
                    rotation: quaternion(&t.rotation),
                },
            })
            .collect(),
    }
}

/// Why an `effort` JointState was ignored.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EffortError {
    /// `effort` and `name` differ in length.
    #[error("effort has {efforts} entries for {names} names")]
    Length {
        /// Entries of `effort`.
        efforts: usize,
        /// Entries of `name`.
        names: usize,
    },
    /// A simulated joint is not named.
    #[error("joint '{joint}' missing (names = {names:?})")]
    MissingJoint {
        /// The joint not found.
        joint: String,
        /// The message's names.
        names: Vec<String>,
    },
    /// An effort is NaN or infinite.
    #[error("effort[{index}] ({joint}) = {value} is not finite")]
    NotFinite {
        /// Index in the message.
        index: usize,
        /// The joint it belongs to.
        joint: String,
        /// The value.
        value: f64,
    },
}

/// Efforts of an `effort` JointState in `joints` order.
pub fn match_effort(joints: &[String; 3], names: &[String], effort: &[f64]) -> Result<[f64; 3], EffortError> {
    if effort.len() != names.len() {
        return Err(EffortError::Length { efforts: effort.len(), names: names.len() });
    }
    let mut out = [0.0; 3];
    for (k, j) in joints.iter().enumerate() {
        let i = names
            .iter()
            .position(|n| n == j)
            .ok_or_else(|| EffortError::MissingJoint { joint: j.clone(), names: names.to_vec() })?;
        if !effort[i].is_finite() {
            return Err(EffortError::NotFinite { index: i, joint: j.clone(), value: effort[i] });
        }
        out[k] = effort[i];
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use gimbal_plant::SimRuntime;

    fn sample_at_pitch(pitch_rad: f64) -> (SimNodeParams, SimSample) {
        let mut p = SimNodeParams::default();
        p.plant.initial_joint_angles_rad = [0.0, 0.0, pitch_rad];
        let rt = SimRuntime::new(p.clone()).unwrap();
        (p, *rt.sample())
    }

    #[test]
    fn imu_carries_the_accelerometer_and_says_it_has_no_orientation_by_default() {
        let (p, s) = sample_at_pitch(0.3);
        let imu = sensor_messages(&p, &s, 7, [0.0; 3]).imu;
        assert_eq!(imu.orientation_covariance[0], -1.0);
        let a = s.measurement.accel_m_s2;
        assert_eq!([imu.linear_acceleration.x, imu.linear_acceleration.y, imu.linear_acceleration.z], a);
        assert!((a[0] + 9.80665 * 0.3_f64.sin()).abs() < 1e-12, "{a:?}");
        assert_eq!(imu.linear_acceleration_covariance, [0.0; 9]);
    }

    #[test]
    fn imu_orientation_is_the_true_payload_attitude_when_asked() {
        let (mut p, s) = sample_at_pitch(-0.5);
        p.publish_orientation = true;
        p.accel_noise_m_s2 = 0.1;
        let imu = sensor_messages(&p, &s, 7, [0.0; 3]).imu;
        assert_eq!(imu.orientation_covariance, [0.0; 9]);
        let o = imu.orientation;
        let q = nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(o.w, o.x, o.y, o.z));
        assert!(q.angle_to(&gimbal_core::geometry::attitude::from_euler(0.0, -0.5, 0.0)) < 1e-12);
        assert!((imu.linear_acceleration_covariance[4] - 0.01).abs() < 1e-15);
    }

    #[test]
    fn truth_attitudes_are_stamped_in_the_reference_frame() {
        let (p, s) = sample_at_pitch(0.2);
        let t = truth_messages(&p, &s, 42);
        assert_eq!(t.payload_attitude.header, header(42, REFERENCE_FRAME));
        assert_eq!(t.base_attitude.quaternion, Quaternion::default());
        let expected = quaternion(&s.truth.payload_attitude);
        assert_eq!(t.payload_attitude.quaternion, expected);
        assert!((expected.y - 0.1_f64.sin()).abs() < 1e-15, "{expected:?}");
    }
}
