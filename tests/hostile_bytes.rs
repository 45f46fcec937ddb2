//! Property tests over every decoder and parser that takes bytes from
//! outside: the CDR payload of every message and service request the nodes
//! subscribe to (decoded by the same RustDDS adapter the readers use, then
//! handed to the same checks the nodes apply), the parameter YAML reader,
//! the `--ros-args` parser, and MAVLink frames and payloads into the
//! gimbal device. What must hold: no panic, a decoded value either passes
//! the checks or is refused with a message, and what the controller makes
//! of it is a finite, bounded effort.
//!
//! Each property runs [`cases`] cases: 10 000 by default (CI),
//! `HOSTILE_CASES=100000` for a longer search.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::Path;

use mavlink::dialects::common::MavMessage;
use mavlink::{MavlinkVersion, Message};
use proptest::prelude::*;

#[path = "common/hostile_values.rs"]
mod hostile_values;
use hostile_values::{hostile_f64, name};
#[path = "hostile_bytes/messages.rs"]
mod messages;
use messages::*;
use proptest::sample::Index;
use rustdds::RepresentationIdentifier;
use rustdds::no_key::{DeserializerAdapter, SerializerAdapter};
use serde::Serialize;
use serde::de::DeserializeOwned;

use gimbal_core::control::estimator::{AttitudeSource, HeadingSource};
use gimbal_core::params::{Parameters, ParamsDocument};
use gimbal_ros::args::parse_command_line;
use gimbal_ros::controller_node::ControllerNodeParams;
use gimbal_ros::msgs::{
    ChangeStateRequest, Clock, DiagnosticArray, Imu, JointState, Joy, Odometry, PointStamped, QuaternionStamped,
    SetBoolRequest, Vector3Stamped,
};
use gimbal_ros::service::{CycloneHeader, CycloneWrapped};
use gimbal_ros::{convert, param_server};
use gimbal_runtime::mavlink_device::{Action, Device, DeviceConfig, Manager, ManagerConfig};
use gimbal_runtime::{ControllerParams, ControllerRuntime};
use ros2_client::parameters::raw;
use ros2_client::rcl_interfaces::SetParametersRequest;

/// Cases per property: `HOSTILE_CASES`, default 10 000.
fn cases() -> u32 {
    std::env::var("HOSTILE_CASES").ok().and_then(|s| s.parse().ok()).unwrap_or(10_000)
}

fn config() -> ProptestConfig {
    ProptestConfig { cases: cases(), failure_persistence: None, ..ProptestConfig::default() }
}

// ---------------------------------------------------------------------------
// CDR payloads, valid and broken
// ---------------------------------------------------------------------------

/// What is done to a valid payload before it is decoded.
#[derive(Debug, Clone)]
enum Hack {
    Intact,
    Truncate(Index),
    FlipBit(Index, u8),
    /// A 4-byte word (a sequence or string length, mostly) overwritten.
    Word(Index, u32),
    /// An 8-byte double overwritten (NaN, inf, huge).
    Double(Index, f64),
    Append(Vec<u8>),
    Junk(Vec<u8>),
}

fn hack() -> impl Strategy<Value = Hack> {
    prop_oneof![
        1 => Just(Hack::Intact),
        2 => any::<Index>().prop_map(Hack::Truncate),
        2 => (any::<Index>(), 0u8..8).prop_map(|(i, b)| Hack::FlipBit(i, b)),
        3 => (
            any::<Index>(),
            prop_oneof![Just(u32::MAX), Just(0x7fff_ffff), Just(0x8000_0000), Just(0x0100_0000), 0u32..64, any::<u32>()]
        )
            .prop_map(|(i, w)| Hack::Word(i, w)),
        2 => (any::<Index>(), hostile_f64()).prop_map(|(i, d)| Hack::Double(i, d)),
        1 => prop::collection::vec(any::<u8>(), 1..64).prop_map(Hack::Append),
        1 => prop::collection::vec(any::<u8>(), 0..256).prop_map(Hack::Junk),
    ]
}

fn apply(mut b: Vec<u8>, h: &Hack) -> Vec<u8> {
    let at = |i: &Index, b: &[u8], w: usize| if b.len() > w { Some(i.index(b.len() - w + 1)) } else { None };
    match h {
        Hack::Intact => {}
        Hack::Truncate(i) => b.truncate(i.index(b.len().max(1))),
        Hack::FlipBit(i, bit) => {
            if let Some(k) = at(i, &b, 1) {
                b[k] ^= 1 << bit;
            }
        }
        Hack::Word(i, w) => {
            if let Some(k) = at(i, &b, 4) {
                b[k..k + 4].copy_from_slice(&w.to_le_bytes());
            }
        }
        Hack::Double(i, d) => {
            if let Some(k) = at(i, &b, 8) {
                b[k..k + 8].copy_from_slice(&d.to_le_bytes());
            }
        }
        Hack::Append(extra) => b.extend_from_slice(extra),
        Hack::Junk(j) => b.clone_from(j),
    }
    b
}

fn cdr<T: Serialize>(m: &T) -> Vec<u8> {
    <rustdds::CDRSerializerAdapter<T> as SerializerAdapter<T>>::to_bytes(m).unwrap().to_vec()
}

/// The payload as a reader decodes it; `big_endian`: the encapsulation a
/// big-endian writer would announce.
fn decode<T: DeserializeOwned + 'static>(bytes: &[u8], big_endian: bool) -> Option<T> {
    let rep = if big_endian { RepresentationIdentifier::CDR_BE } else { RepresentationIdentifier::CDR_LE };
    <rustdds::CDRDeserializerAdapter<T> as DeserializerAdapter<T>>::from_bytes(bytes, rep).ok()
}

// ---------------------------------------------------------------------------
// The controller behind the decoders
// ---------------------------------------------------------------------------

fn runtime() -> ControllerRuntime {
    let mut p = ControllerParams::default();
    p.attitude.source = AttitudeSource::Complementary;
    p.attitude.heading_source = HeadingSource::Vehicle;
    ControllerRuntime::new(p).unwrap()
}

fn check_effort(rt: &mut ControllerRuntime, now_ns: i64) -> Result<(), TestCaseError> {
    let limit = rt.params().control.effort_limit_nm;
    let e = rt.step_timer(now_ns).effort_nm;
    for i in 0..3 {
        prop_assert!(e[i].is_finite() && e[i].abs() <= limit[i], "effort[{i}] = {} (limit {})", e[i], limit[i]);
    }
    Ok(())
}

/// A refusal says something.
fn refused<E: std::fmt::Display>(r: Result<(), E>) -> Result<(), TestCaseError> {
    if let Err(e) = r {
        prop_assert!(!e.to_string().trim().is_empty(), "an empty refusal");
    }
    Ok(())
}

/// The time of the first sample, so that in-range stamps are not all stale.
const NOW_NS: i64 = 50_000_000_000;

proptest! {
    #![proptest_config(config())]

    #[test]
    fn imu_payloads_decode_or_are_refused_and_the_effort_stays_bounded(
        m in imu(), h in hack(), be in any::<bool>(), vehicle in any::<bool>(),
    ) {
        let bytes = apply(cdr(&m), &h);
        if let Some(d) = decode::<Imu>(&bytes, be) {
            let mut rt = runtime();
            let stamp = d.header.stamp.to_nanos();
            let av = &d.angular_velocity;
            // The controller's `imu` and `vehicle/imu` take the same type.
            if vehicle {
                let o = d.orientation;
                if d.orientation_covariance[0] != -1.0 {
                    refused(rt.on_vehicle_attitude(stamp, [o.x, o.y, o.z, o.w], NOW_NS))?;
                }
            } else {
                refused(rt.on_imu_full(stamp, [av.x, av.y, av.z], convert::imu_extras(&d), NOW_NS))?;
            }
            check_effort(&mut rt, NOW_NS)?;
        }
    }

    #[test]
    fn odometry_payloads_decode_or_are_refused_and_the_effort_stays_bounded(
        m in odometry(), h in hack(), be in any::<bool>(),
    ) {
        if let Some(d) = decode::<Odometry>(&apply(cdr(&m), &h), be) {
            let mut rt = runtime();
            let (o, p, v) = (d.pose.pose.orientation, d.pose.pose.position, d.twist.twist.linear);
            let stamp = d.header.stamp.to_nanos();
            refused(rt.on_vehicle_attitude(stamp, [o.x, o.y, o.z, o.w], NOW_NS))?;
            // The pose's position and the twist's velocity, as the node takes them.
            refused(rt.on_vehicle_motion(stamp, [p.x, p.y, p.z], Some([v.x, v.y, v.z]), NOW_NS))?;
            refused(rt.point_reachable([0.0; 3], NOW_NS))?;
            check_effort(&mut rt, NOW_NS)?;
        }
    }

    #[test]
    fn joint_state_payloads_decode_or_are_refused_for_the_controller_and_the_simulator(
        m in joint_state(), h in hack(), be in any::<bool>(),
    ) {
        let bytes = apply(cdr(&m), &h);
        if let Some(d) = decode::<JointState>(&bytes, be) {
            let mut rt = runtime();
            refused(rt.on_joint_state(d.header.stamp.to_nanos(), &d.name, &d.position, &d.velocity, NOW_NS))?;
            check_effort(&mut rt, NOW_NS)?;
            // The simulator's `effort`: finite efforts of the three joints, or a reason.
            let joints = ["azimuth_joint", "roll_joint", "pitch_joint"].map(str::to_owned);
            match convert::match_effort(&joints, &d.name, &d.effort) {
                Ok(e) => prop_assert!(e.iter().all(|x| x.is_finite()), "{e:?}"),
                Err(e) => prop_assert!(!e.to_string().is_empty()),
            }
        }
    }

    #[test]
    fn setpoint_payloads_decode_or_are_refused_and_the_effort_stays_bounded(
        v in vector3_stamped(), q in quaternion_stamped(), pt in point_stamped(), h in hack(), be in any::<bool>(),
        which in 0u8..4,
    ) {
        let mut rt = runtime();
        match which {
            0 | 1 => {
                if let Some(d) = decode::<Vector3Stamped>(&apply(cdr(&v), &h), be) {
                    let (s, x) = (d.header.stamp.to_nanos(), [d.vector.x, d.vector.y, d.vector.z]);
                    refused(if which == 0 { rt.on_rate_setpoint(s, x, NOW_NS) } else { rt.on_angle_setpoint(s, x, NOW_NS) })?;
                }
            }
            3 => {
                if let Some(d) = decode::<PointStamped>(&apply(cdr(&pt), &h), be) {
                    // A pose to look from, then the place.
                    rt.on_vehicle_attitude(NOW_NS, [0.0, 0.0, 0.0, 1.0], NOW_NS).unwrap();
                    rt.on_vehicle_position(NOW_NS, [20.0, 0.0, 10.0], NOW_NS).unwrap();
                    let x = [d.point.x, d.point.y, d.point.z];
                    refused(rt.point_reachable(x, NOW_NS))?;
                    refused(rt.on_point_setpoint(d.header.stamp.to_nanos(), x, NOW_NS))?;
                }
            }
            _ => {
                if let Some(d) = decode::<QuaternionStamped>(&apply(cdr(&q), &h), be) {
                    let o = d.quaternion;
                    refused(rt.on_attitude_setpoint(d.header.stamp.to_nanos(), [o.x, o.y, o.z, o.w], NOW_NS))?;
                }
            }
        }
        check_effort(&mut rt, NOW_NS)?;
    }

    #[test]
    fn joy_payloads_decode_or_are_refused_and_the_effort_stays_bounded(
        j in joy(), h in hack(), be in any::<bool>(), map in prop::array::uniform3(-1i64..8),
    ) {
        let mut p = ControllerParams::default();
        p.manual.axis = map;
        let mut rt = ControllerRuntime::new(p).unwrap();
        if let Some(d) = decode::<Joy>(&apply(cdr(&j), &h), be) {
            let mapped: Vec<f32> = map.iter().filter_map(|&a| usize::try_from(a).ok()).map(|k| d.axes.get(k).copied().unwrap_or(f32::NAN)).collect();
            let r = rt.on_joy(&d.axes, NOW_NS);
            // Refused exactly when a mapped axis is missing, not finite or beyond full travel.
            let bad = mapped.iter().any(|x| !x.is_finite() || x.abs() > 1.05);
            prop_assert_eq!(r.is_err(), bad, "{:?} mapped {:?}: {:?}", map, mapped, r);
            refused(r)?;
        }
        check_effort(&mut rt, NOW_NS)?;
    }

    #[test]
    fn clock_diagnostics_and_service_request_payloads_decode_or_fail_cleanly(
        t in time(), diag in diagnostic_array(), b in any::<bool>(), id in any::<u8>(), label in name(),
        h in hack(), be in any::<bool>(),
    ) {
        if let Some(c) = decode::<Clock>(&apply(cdr(&Clock { clock: t }), &h), be) {
            // Any decoded time converts without overflow.
            let _ = c.clock.to_nanos();
        }
        let _ = decode::<DiagnosticArray>(&apply(cdr(&diag), &h), be);
        let _ = decode::<SetBoolRequest>(&apply(cdr(&SetBoolRequest { data: b }), &h), be);
        let transition = gimbal_ros::msgs::LifecycleTransition { id, label };
        let _ = decode::<ChangeStateRequest>(&apply(cdr(&ChangeStateRequest { transition }), &h), be);
    }

    /// The servers' second request reader: rmw_cyclonedds's format, the
    /// call's 16-byte header, then the request.
    #[test]
    fn cyclone_format_service_request_payloads_decode_or_fail_cleanly(
        guid in any::<u64>(), seq in any::<i64>(), b in any::<bool>(), req in set_parameters(),
        h in hack(), be in any::<bool>(),
    ) {
        let header = CycloneHeader { guid, seq };
        let _ = decode::<CycloneWrapped<SetBoolRequest>>(
            &apply(cdr(&CycloneWrapped { header, body: SetBoolRequest { data: b } }), &h), be);
        if let Some(d) = decode::<CycloneWrapped<SetParametersRequest>>(
            &apply(cdr(&CycloneWrapped { header, body: req }), &h), be)
        {
            let set: Vec<(String, raw::ParameterValue)> =
                d.body.parameter.iter().map(|p| (p.name.clone(), p.value.clone())).collect();
            // Planned like any other set: all or nothing, never a panic.
            let _ = param_server::plan(&ControllerNodeParams::default(), &set);
        }
        // An unchanged payload decodes to what was sent.
        let clean = cdr(&CycloneWrapped { header, body: SetBoolRequest { data: b } });
        let d = decode::<CycloneWrapped<SetBoolRequest>>(&clean, false);
        prop_assert!(d.is_some_and(|d| d.header == header && d.body.data == b));
    }

    #[test]
    fn set_parameters_payloads_are_applied_all_or_nothing(req in set_parameters(), h in hack(), be in any::<bool>()) {
        if let Some(d) = decode::<SetParametersRequest>(&apply(cdr(&req), &h), be) {
            let set: Vec<(String, raw::ParameterValue)> =
                d.parameter.iter().map(|p| (p.name.clone(), p.value.clone())).collect();
            let base = ControllerNodeParams::default();
            match param_server::plan(&base, &set) {
                Ok(plan) => {
                    if let Some(t) = plan.table {
                        prop_assert!(t.validate().is_ok(), "an accepted set gave an invalid table");
                    }
                }
                Err(e) => {
                    // The reason names the parameter it refused.
                    prop_assert!(e.contains('\'') || e.contains("parameter"), "unclear refusal: {e}");
                }
            }
        }
    }
}

// ---------------------------------------------------------------------------
// The parameter YAML reader
// ---------------------------------------------------------------------------

/// Every parameter file the package ships, as seeds.
fn shipped_yaml() -> Vec<String> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("params");
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "yaml"))
        .map(|p| std::fs::read_to_string(p).unwrap())
        .collect();
    v.sort();
    v
}

const YAML_TOKENS: [&str; 24] = [
    "[",
    "]",
    "{",
    "}",
    ":",
    ": ",
    "- ",
    "&a ",
    "*a",
    "!!str ",
    "!!binary ",
    "\t",
    ".nan",
    ".inf",
    "-.inf",
    "1e999",
    "'",
    "\"",
    "\n  ",
    "\n",
    "ros__parameters:",
    "/**:",
    "? ",
    "0x7fffffffffffffffff",
];

#[derive(Debug, Clone)]
enum YamlHack {
    Seed,
    Truncate(Index),
    Insert(Index, String),
    Delete(Index, usize),
    Nest(usize, bool),
    Random(String),
}

fn yaml_hack() -> impl Strategy<Value = YamlHack> {
    let token = prop_oneof![prop::sample::select(YAML_TOKENS.to_vec()).prop_map(str::to_owned), "\\PC{1,6}"];
    prop_oneof![
        1 => Just(YamlHack::Seed),
        2 => any::<Index>().prop_map(YamlHack::Truncate),
        4 => (any::<Index>(), token).prop_map(|(i, t)| YamlHack::Insert(i, t)),
        2 => (any::<Index>(), 1usize..20).prop_map(|(i, n)| YamlHack::Delete(i, n)),
        1 => (1usize..200_000, any::<bool>()).prop_map(|(n, flow)| YamlHack::Nest(n, flow)),
        1 => "\\PC{0,200}".prop_map(YamlHack::Random),
    ]
}

/// `text` with `h` applied at a character boundary.
fn yaml_apply(text: &str, h: &YamlHack) -> String {
    let bounds: Vec<usize> = text.char_indices().map(|(i, _)| i).chain([text.len()]).collect();
    let at = |i: &Index| bounds[i.index(bounds.len())];
    match h {
        YamlHack::Seed => text.to_owned(),
        YamlHack::Truncate(i) => text[..at(i)].to_owned(),
        YamlHack::Insert(i, t) => {
            let k = at(i);
            format!("{}{t}{}", &text[..k], &text[k..])
        }
        YamlHack::Delete(i, n) => {
            let k = bounds[i.index(bounds.len())];
            let end = bounds.iter().copied().find(|&b| b >= k + n).unwrap_or(text.len());
            format!("{}{}", &text[..k], &text[end..])
        }
        YamlHack::Nest(n, true) => {
            format!("/**:\n  ros__parameters:\n    rate_hz: {}1{}\n", "[".repeat(*n), "]".repeat(*n))
        }
        YamlHack::Nest(n, false) => {
            let mut s = String::from("/**:\n  ros__parameters:\n");
            for k in 0..(*n).min(300) {
                s.push_str(&" ".repeat(4 + 2 * k));
                s.push_str("a:\n");
            }
            s
        }
        YamlHack::Random(r) => r.clone(),
    }
}

proptest! {
    #![proptest_config(config())]

    #[test]
    fn parameter_files_parse_or_are_refused_naming_the_file(seed in any::<Index>(), hacks in prop::collection::vec(yaml_hack(), 1..4)) {
        let seeds = shipped_yaml();
        let mut text = seeds[seed.index(seeds.len())].clone();
        for h in &hacks {
            text = yaml_apply(&text, h);
        }
        let path = Path::new("/tmp/hostile.yaml");
        match ParamsDocument::parse(&text, path) {
            Ok(doc) => {
                for (node, set) in doc.sections() {
                    match ControllerNodeParams::default().with(set) {
                        Ok(p) => prop_assert!(p.validate().is_ok(), "{node}: accepted an invalid table"),
                        Err(e) => prop_assert!(!e.to_string().is_empty()),
                    }
                }
            }
            Err(e) => prop_assert!(e.to_string().contains("hostile.yaml"), "the error does not name the file: {e}"),
        }
    }
}

// ---------------------------------------------------------------------------
// The --ros-args parser
// ---------------------------------------------------------------------------

fn ros_arg() -> impl Strategy<Value = String> {
    let fixed = vec![
        "--ros-args",
        "--",
        "-r",
        "--remap",
        "-p",
        "--param",
        "--params-file",
        "--log-level",
        "-e",
        "--enclave",
        "--disable-rosout-logs",
        "--enable-stdout-logs",
        "__node:=x",
        "__ns:=/a",
        "__ns:=a",
        "a:=b",
        ":=",
        "x:=",
        "rate_hz:=nan",
        "rate_hz:=[1,2",
        "control.kind:=pi",
        "gimbal_controller:rate_hz:=500",
        "node:__node:=y",
        "info",
        "DEBUG",
        "gimbal_ros:=debug",
        "/nonexistent/params.yaml",
        "-",
    ];
    prop_oneof![
        3 => prop::sample::select(fixed).prop_map(str::to_owned),
        1 => param_name().prop_map(|n| format!("{n}:=nan")),
        1 => "\\PC{0,16}",
    ]
}

proptest! {
    #![proptest_config(config())]

    #[test]
    fn command_lines_parse_or_are_refused_and_parameters_apply_all_or_nothing(
        args in prop::collection::vec(ros_arg(), 0..10),
    ) {
        match parse_command_line(args.clone(), "gimbal_controller") {
            Ok(cl) => {
                let fqn = cl.ros.node_fqn("gimbal_controller");
                match cl.ros.load_parameter_overrides(&fqn) {
                    Ok(set) => match ControllerNodeParams::default().with(&set) {
                        Ok(p) => prop_assert!(p.validate().is_ok()),
                        Err(e) => prop_assert!(!e.to_string().is_empty()),
                    },
                    Err(e) => prop_assert!(!e.to_string().is_empty()),
                }
            }
            Err(e) => prop_assert!(!e.to_string().is_empty(), "{args:?}: an empty error"),
        }
    }
}

// ---------------------------------------------------------------------------
// MAVLink into the gimbal device
// ---------------------------------------------------------------------------

/// Message ids the device and the manager act on, and some they ignore.
const MAV_IDS: [u32; 13] = [0, 76, 75, 284, 286, 280, 281, 30, 282, 287, 288, 33, 31];

fn hostile_f32_bytes() -> impl Strategy<Value = [u8; 4]> {
    prop_oneof![
        Just(f32::NAN.to_le_bytes()),
        Just(f32::INFINITY.to_le_bytes()),
        Just(f32::NEG_INFINITY.to_le_bytes()),
        Just(f32::MAX.to_le_bytes()),
        any::<[u8; 4]>(),
    ]
}

/// Addressed to everyone, so that the device does not skip it.
fn broadcast(m: &mut MavMessage) {
    match m {
        MavMessage::COMMAND_LONG(c) => (c.target_system, c.target_component) = (0, 0),
        MavMessage::COMMAND_INT(c) => (c.target_system, c.target_component) = (0, 0),
        MavMessage::GIMBAL_DEVICE_SET_ATTITUDE(d) => (d.target_system, d.target_component) = (0, 0),
        MavMessage::AUTOPILOT_STATE_FOR_GIMBAL_DEVICE(a) => (a.target_system, a.target_component) = (0, 0),
        MavMessage::GIMBAL_MANAGER_SET_ATTITUDE(d) => (d.target_system, d.target_component) = (0, 0),
        MavMessage::GIMBAL_MANAGER_SET_PITCHYAW(d) => (d.target_system, d.target_component) = (0, 0),
        MavMessage::GIMBAL_MANAGER_SET_MANUAL_CONTROL(d) => (d.target_system, d.target_component) = (0, 0),
        _ => {}
    }
}

fn check_actions(actions: &[Action]) -> Result<(), TestCaseError> {
    for a in actions {
        match a {
            Action::Attitude(q) | Action::VehicleAttitude(q) => {
                prop_assert!(q.iter().all(|x| x.is_finite()), "attitude {q:?}");
                let n = q.iter().map(|x| x * x).sum::<f64>().sqrt();
                prop_assert!((n - 1.0).abs() < 1e-6, "attitude {q:?} is not a unit quaternion");
            }
            Action::Rate(r) => prop_assert!(r.iter().all(|x| x.is_finite()), "rate {r:?}"),
            Action::Point(p) => prop_assert!(p.iter().all(|x| x.is_finite() && x.abs() < 1.0e8), "point {p:?}"),
            Action::VehicleOdometry(o) => {
                let mut all = o
                    .position_m
                    .iter()
                    .chain(&o.orientation_xyzw)
                    .chain(&o.velocity_body_m_s)
                    .chain(&o.rate_body_rad_s);
                prop_assert!(all.all(|x| x.is_finite()), "odometry {o:?}");
            }
            Action::YawMode(_) | Action::Enable(_) => {}
        }
    }
    Ok(())
}

proptest! {
    #![proptest_config(config())]

    #[test]
    fn mavlink_payloads_parse_or_are_refused_and_the_device_commands_only_finite_values(
        id in prop::sample::select(MAV_IDS.to_vec()),
        payload in prop::collection::vec(any::<u8>(), 0..64),
        floats in prop::collection::vec((any::<Index>(), hostile_f32_bytes()), 0..4),
        command in prop_oneof![Just(None), (0u16..3000).prop_map(Some)],
        frame in prop::collection::vec(any::<u8>(), 0..300),
    ) {
        let mut device = Device::new(DeviceConfig::default(), 0).unwrap();
        device.on_attitude([0.0, 0.0, 0.0, 1.0], 1_000_000);
        // The manager, with the vehicle's odometry known (a region of interest can be pointed at).
        // It makes the vehicle's odometry from the autopilot's messages too.
        let config = ManagerConfig { publish_odometry: true, ..ManagerConfig::default() };
        let mut manager = Manager::new(device.clone(), config).unwrap();
        manager.on_vehicle_odometry([1.0, 2.0, 10.0], Some([0.0, 5.0, 0.0]), 1_000_000);
        let fix = mavlink::dialects::common::GLOBAL_POSITION_INT_DATA { lat: 470_000_000, lon: 80_000_000, ..Default::default() };
        manager.on_message((1, 1), &MavMessage::GLOBAL_POSITION_INT(fix), 1_000_000);
        let roi = mavlink::dialects::common::COMMAND_LONG_DATA {
            command: mavlink::dialects::common::MavCmd::MAV_CMD_DO_SET_ROI_LOCATION,
            param5: 47.0001,
            param6: 8.0,
            ..Default::default()
        };
        let (_, actions) = manager.on_message((1, 1), &MavMessage::COMMAND_LONG(roi), 1_000_000);
        prop_assert!(actions.iter().any(|a| matches!(a, Action::Point(_))), "the region of interest: {actions:?}");
        let mut p = payload;
        for (i, f) in &floats {
            if p.len() >= 4 {
                let k = i.index(p.len() - 3);
                p[k..k + 4].copy_from_slice(f);
            }
        }
        // COMMAND_LONG's command id sits after its seven floats.
        if let (76, Some(c)) = (id, command)
            && p.len() >= 30
        {
            p[28..30].copy_from_slice(&c.to_le_bytes());
        }
        let mut now = 2_000_000;
        // The bridge reads frames from a stream: the message's own frame
        // (when its payload parsed), then junk.
        let mut stream = Vec::new();
        if let Ok(mut m) = MavMessage::parse(MavlinkVersion::V2, id, &p) {
            broadcast(&mut m);
            let (_, actions) = device.on_message(&m, now);
            check_actions(&actions)?;
            let (_, actions) = manager.on_message((1, 1), &m, now);
            check_actions(&actions)?;
            mavlink::write_v2_msg(&mut stream, mavlink::MavHeader::default(), &m).unwrap();
        }
        stream.extend_from_slice(&frame);
        let mut reader = mavlink::MavlinkReader::new(&stream[..]);
        while let Ok((_, mut m)) = reader.read_any_message::<MavMessage>() {
            now += 1_000_000;
            broadcast(&mut m);
            let (_, actions) = device.on_message(&m, now);
            check_actions(&actions)?;
            let (_, actions) = manager.on_message((1, 1), &m, now);
            check_actions(&actions)?;
        }
    }
}

#[test]
fn a_valid_frame_survives_the_round_trip_the_property_relies_on() {
    // The stream half of the MAVLink property decodes real frames.
    let mut buf = Vec::new();
    let hb = MavMessage::HEARTBEAT(mavlink::dialects::common::HEARTBEAT_DATA::default());
    mavlink::write_v2_msg(&mut buf, mavlink::MavHeader::default(), &hb).unwrap();
    let mut reader = mavlink::MavlinkReader::new(&buf[..]);
    let (_, m) = reader.read_any_message::<MavMessage>().unwrap();
    assert_eq!(m.message_id(), 0);
    // And the CDR half decodes intact payloads.
    let js = JointState { name: vec!["a".into()], position: vec![1.0], ..JointState::default() };
    assert_eq!(decode::<JointState>(&cdr(&js), false).unwrap().position, vec![1.0]);
}
