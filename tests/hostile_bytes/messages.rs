//! Strategies for the messages and requests of `tests/hostile_bytes.rs`:
//! valid samples whose values a hostile peer chose.

use proptest::prelude::*;
use ros2_client::parameters::raw;
use ros2_client::rcl_interfaces::SetParametersRequest;

use gimbal_core::params::Parameters;
use gimbal_ros::controller_node::ControllerNodeParams;
use gimbal_ros::msgs::{
    DiagnosticArray, DiagnosticStatus, Header, Imu, JointState, Joy, KeyValue, Odometry, Point, PointStamped, Pose,
    PoseWithCovariance, Quaternion, QuaternionStamped, Time, Twist, TwistWithCovariance, Vector3, Vector3Stamped,
};

use super::hostile_values::{hostile_f64, name};

// ---------------------------------------------------------------------------
// Values a hostile peer would send
// ---------------------------------------------------------------------------

pub fn time() -> impl Strategy<Value = Time> {
    prop_oneof![(any::<i32>(), any::<u32>()), (0i32..100, 0u32..1_000_000_000), (Just(i32::MIN), Just(u32::MAX)),]
        .prop_map(|(sec, nanosec)| Time { sec, nanosec })
}

pub fn header() -> impl Strategy<Value = Header> {
    (time(), name()).prop_map(|(stamp, frame_id)| Header { stamp, frame_id })
}

pub fn vector3() -> impl Strategy<Value = Vector3> {
    (hostile_f64(), hostile_f64(), hostile_f64()).prop_map(|(x, y, z)| Vector3 { x, y, z })
}

pub fn quaternion() -> impl Strategy<Value = Quaternion> {
    prop_oneof![
        (hostile_f64(), hostile_f64(), hostile_f64(), hostile_f64()).prop_map(|(x, y, z, w)| Quaternion { x, y, z, w }),
        Just(Quaternion { x: 0.0, y: 0.0, z: 0.0, w: 1.0 }),
    ]
}

pub fn covariance() -> impl Strategy<Value = [f64; 9]> {
    prop_oneof![Just([0.0; 9]), Just([-1.0; 9]), prop::array::uniform9(hostile_f64())]
}

pub fn imu() -> impl Strategy<Value = Imu> {
    (header(), quaternion(), covariance(), vector3(), covariance(), vector3(), covariance()).prop_map(
        |(header, orientation, oc, angular_velocity, ac, linear_acceleration, lc)| Imu {
            header,
            orientation,
            orientation_covariance: oc,
            angular_velocity,
            angular_velocity_covariance: ac,
            linear_acceleration,
            linear_acceleration_covariance: lc,
        },
    )
}

pub fn odometry() -> impl Strategy<Value = Odometry> {
    let cov = || {
        prop_oneof![
            Just([0.0; 36]),
            prop::collection::vec(hostile_f64(), 36).prop_map(|v| {
                let mut c = [0.0; 36];
                c.copy_from_slice(&v);
                c
            })
        ]
    };
    (header(), name(), vector3(), quaternion(), cov(), vector3(), vector3(), cov()).prop_map(
        |(header, child_frame_id, p, orientation, pc, linear, angular, tc)| Odometry {
            header,
            child_frame_id,
            pose: PoseWithCovariance {
                pose: Pose { position: Point { x: p.x, y: p.y, z: p.z }, orientation },
                covariance: pc,
            },
            twist: TwistWithCovariance { twist: Twist { linear, angular }, covariance: tc },
        },
    )
}

pub fn joint_state() -> impl Strategy<Value = JointState> {
    let v = || prop::collection::vec(hostile_f64(), 0..5);
    (header(), prop::collection::vec(name(), 0..5), v(), v(), v())
        .prop_map(|(header, name, position, velocity, effort)| JointState { header, name, position, velocity, effort })
}

pub fn vector3_stamped() -> impl Strategy<Value = Vector3Stamped> {
    (header(), vector3()).prop_map(|(header, vector)| Vector3Stamped { header, vector })
}

pub fn point_stamped() -> impl Strategy<Value = PointStamped> {
    (header(), vector3()).prop_map(|(header, v)| PointStamped { header, point: Point { x: v.x, y: v.y, z: v.z } })
}

/// A joystick's reading: axes in range, beyond it, or not finite.
pub fn joy() -> impl Strategy<Value = Joy> {
    let axis = prop_oneof![4 => -1.0f32..=1.0, 1 => hostile_f64().prop_map(|x| x as f32)];
    (header(), prop::collection::vec(axis, 0..8), prop::collection::vec(any::<i32>(), 0..4))
        .prop_map(|(header, axes, buttons)| Joy { header, axes, buttons })
}

pub fn quaternion_stamped() -> impl Strategy<Value = QuaternionStamped> {
    (header(), quaternion()).prop_map(|(header, quaternion)| QuaternionStamped { header, quaternion })
}

pub fn diagnostic_array() -> impl Strategy<Value = DiagnosticArray> {
    let status = (any::<u8>(), name(), name(), name(), prop::collection::vec((name(), name()), 0..4)).prop_map(
        |(level, name, message, hardware_id, kv)| DiagnosticStatus {
            level,
            name,
            message,
            hardware_id,
            values: kv.into_iter().map(|(key, value)| KeyValue { key, value }).collect(),
        },
    );
    (header(), prop::collection::vec(status, 0..3)).prop_map(|(header, status)| DiagnosticArray { header, status })
}

/// A parameter value of any type code (also undefined ones), with hostile contents.
pub fn raw_value() -> impl Strategy<Value = raw::ParameterValue> {
    (
        prop_oneof![0u8..10, any::<u8>()],
        any::<bool>(),
        prop_oneof![any::<i64>(), -5i64..2000],
        hostile_f64(),
        name(),
        prop::collection::vec(hostile_f64(), 0..13),
        prop::collection::vec(name(), 0..4),
        prop::collection::vec(any::<i64>(), 0..4),
    )
        .prop_map(|(ptype, b, i, d, s, da, sa, ia)| raw::ParameterValue {
            ptype,
            boolean_value: b,
            int_value: i,
            double_value: d,
            string_value: s,
            byte_array: vec![1, 2, 3],
            bool_array: vec![b; 3],
            int_array: ia,
            double_array: da,
            string_array: sa,
        })
}

/// A name of the controller's table, or something else.
pub fn param_name() -> impl Strategy<Value = String> {
    let names: Vec<String> = ControllerNodeParams::default().describe().into_iter().map(|d| d.name).collect();
    prop_oneof![3 => prop::sample::select(names), 1 => Just("use_sim_time".to_owned()), 1 => name()]
}

pub fn set_parameters() -> impl Strategy<Value = SetParametersRequest> {
    prop::collection::vec((param_name(), raw_value()), 0..5).prop_map(|v| SetParametersRequest {
        parameter: v.into_iter().map(|(name, value)| raw::Parameter { name, value }).collect(),
    })
}
