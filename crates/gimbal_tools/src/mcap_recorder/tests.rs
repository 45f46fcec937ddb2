use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use super::definition::{PRIMITIVES, decls, qualify, split_type};
use super::*;
use gimbal_ros::msgs::*;

use std::sync::atomic::{AtomicU32, Ordering};

/// Hashes from the Kilted wheels' `share/<pkg>/msg/<Name>.json`
/// (`type_hashes[0]`); ours computed by rosidl_generator_type_description
/// from `msg/ControllerState.msg` (update it when the .msg changes; the
/// interop test recomputes it with rosidl).
const KNOWN_HASHES: &[(&str, &str)] = &[
    ("builtin_interfaces/msg/Time", "RIHS01_b106235e25a4c5ed35098aa0a61a3ee9c9b18d197f398b0e4206cea9acf9c197"),
    ("std_msgs/msg/Header", "RIHS01_f49fb3ae2cf070f793645ff749683ac6b06203e41c891e17701b1cb597ce6a01"),
    ("std_msgs/msg/MultiArrayDimension", "RIHS01_5e773a60a4c7fc8a54985f307c7837aa2994252a126c301957a24e31282c9cbe"),
    ("std_msgs/msg/MultiArrayLayout", "RIHS01_4c66e6f78e740ac103a94cf63259f968e48c617e7699e829b63c21a5cb50dac6"),
    ("std_msgs/msg/Float64MultiArray", "RIHS01_1025ddc6b9552d191f89ef1a8d2f60f3d373e28b283d8891ddcc974e8c55397f"),
    ("geometry_msgs/msg/Vector3", "RIHS01_cc12fe83e4c02719f1ce8070bfd14aecd40f75a96696a67a2a1f37f7dbb0765d"),
    ("geometry_msgs/msg/Quaternion", "RIHS01_8a765f66778c8ff7c8ab94afcc590a2ed5325a1d9a076ffff38fbce36f458684"),
    ("geometry_msgs/msg/Vector3Stamped", "RIHS01_d4829622288cbb443886e7ea94ea5671a3b1be6bab4ad04224432a65f7d7887a"),
    ("sensor_msgs/msg/Imu", "RIHS01_7d9a00ff131080897a5ec7e26e315954b8eae3353c3f995c55faf71574000b5b"),
    ("sensor_msgs/msg/JointState", "RIHS01_a13ee3a330e346c9d87b5aa18d24e11690752bd33a0350f11c5882bc9179260e"),
    ("diagnostic_msgs/msg/KeyValue", "RIHS01_d68081eaa540288c5440753baecef0c4e16e81a5f78ad68902ded5100413bb42"),
    ("diagnostic_msgs/msg/DiagnosticStatus", "RIHS01_b0e3e692ea2d54a8af2f4ef1930e81556a2db55216b771f8a7d2724ed47bf0e4"),
    ("diagnostic_msgs/msg/DiagnosticArray", "RIHS01_5a8a36efb05fb25070fa0fb3810290c0e6cd4862b54a8fb975a1ee8dc55a333e"),
    ("rosgraph_msgs/msg/Clock", "RIHS01_692f7a66e93a3c83e71765d033b60349ba68023a8c689a79e48078bcb5c58564"),
    ("gimbal_fsmc/msg/ControllerState", "RIHS01_e27021d7a6915d89c8a1c68e2a1085a1fa04f290ab4a503c773066d3cfc7108c"),
];

fn temp_path(name: &str) -> PathBuf {
    static N: AtomicU32 = AtomicU32::new(0);
    let n = N.fetch_add(1, Ordering::Relaxed);
    std::env::temp_dir().join(format!("gimbal_fsmc_record_{}_{n}_{name}", std::process::id()))
}

fn header(ns: i64, frame: &str) -> Header {
    Header { stamp: Time::from_nanos(ns), frame_id: frame.into() }
}

#[test]
fn type_hashes_match_rosidl() {
    for (ty, hash) in KNOWN_HASHES {
        assert_eq!(type_hash(ty).as_deref(), Some(*hash), "{ty}");
    }
    assert_eq!(KNOWN_HASHES.len(), DEFINITIONS.len());
}

/// The embedded definitions declare exactly the fields of the Rust
/// structs (names, types, order).
#[test]
fn definitions_match_fields() {
    fn check<T: RosMessage>() {
        let ty = T::ros_type_string();
        let text = definition_text(&ty).unwrap_or_else(|| panic!("no definition for {ty}"));
        let fields: Vec<(String, String)> = decls(text)
            .filter(|d| !d.constant)
            .map(|d| {
                let base = d.base();
                let ty = if PRIMITIVES.contains(&base) {
                    d.ty.to_string()
                } else {
                    format!("{}{}", qualify(base, T::PACKAGE), &d.ty[base.len()..])
                };
                (d.name.to_string(), ty)
            })
            .collect();
        let expected: Vec<(String, String)> = T::FIELDS.iter().map(|(n, t)| (n.to_string(), t.to_string())).collect();
        assert_eq!(fields, expected, "{ty}");
    }
    check::<Time>();
    check::<Header>();
    check::<MultiArrayDimension>();
    check::<MultiArrayLayout>();
    check::<Float64MultiArray>();
    check::<Vector3>();
    check::<Quaternion>();
    check::<Vector3Stamped>();
    check::<Imu>();
    check::<JointState>();
    check::<KeyValue>();
    check::<DiagnosticStatus>();
    check::<DiagnosticArray>();
    check::<Clock>();
    check::<ControllerState>();
}

/// When the Kilted wheels' venv is there, the embedded copies equal its
/// `share/<pkg>/msg/*.msg`.
#[test]
fn definitions_match_venv_share() {
    let share = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../.venv/share");
    if !share.is_dir() {
        eprintln!("skipped: no {}", share.display());
        return;
    }
    for (ty, text) in DEFINITIONS.iter().filter(|(t, _)| !t.starts_with("gimbal_fsmc/")) {
        let (pkg, name) = split_type(ty).unwrap();
        let file = share.join(pkg).join("msg").join(format!("{name}.msg"));
        assert_eq!(std::fs::read_to_string(&file).unwrap(), *text, "{}", file.display());
    }
}

#[test]
fn full_definition_format() {
    let sep = "=".repeat(80);
    let expected = format!(
        "{}\n{sep}\nMSG: geometry_msgs/Vector3\n{}\n{sep}\nMSG: std_msgs/Header\n{}\n{sep}\nMSG: builtin_interfaces/Time\n{}",
        defs::GEOMETRY_MSGS_VECTOR3_STAMPED,
        defs::GEOMETRY_MSGS_VECTOR3,
        defs::STD_MSGS_HEADER,
        defs::BUILTIN_INTERFACES_TIME
    );
    assert_eq!(message_definition("geometry_msgs/msg/Vector3Stamped").unwrap(), expected);
    assert_eq!(message_definition("geometry_msgs/Vector3Stamped").unwrap(), expected);
    // Time is written once although Header and Clock-like paths reach it;
    // the order is depth first over sorted dependency names.
    let imu = message_definition("sensor_msgs/msg/Imu").unwrap();
    let order: Vec<&str> = imu.lines().filter_map(|l| l.strip_prefix("MSG: ")).collect();
    assert_eq!(
        order,
        ["geometry_msgs/Quaternion", "geometry_msgs/Vector3", "std_msgs/Header", "builtin_interfaces/Time"]
    );
    let fma = message_definition("std_msgs/msg/Float64MultiArray").unwrap();
    let order: Vec<&str> = fma.lines().filter_map(|l| l.strip_prefix("MSG: ")).collect();
    assert_eq!(order, ["std_msgs/MultiArrayLayout", "std_msgs/MultiArrayDimension"]);
    let cs = message_definition("gimbal_fsmc/msg/ControllerState").unwrap();
    assert!(cs.starts_with(defs::GIMBAL_FSMC_CONTROLLER_STATE));
    let order: Vec<&str> = cs.lines().filter_map(|l| l.strip_prefix("MSG: ")).collect();
    assert_eq!(order, ["std_msgs/Header", "builtin_interfaces/Time"]);
    assert_eq!(message_definition("rosgraph_msgs/msg/Clock").unwrap().matches("MSG: ").count(), 1);
    assert_eq!(message_definition("nope_msgs/msg/Nope"), None);
    assert_eq!(message_definition("sensor_msgs/srv/Imu"), None);
    assert_eq!(
        dependency_closure("diagnostic_msgs/msg/DiagnosticArray").unwrap().into_iter().collect::<Vec<_>>(),
        [
            "builtin_interfaces/msg/Time",
            "diagnostic_msgs/msg/DiagnosticStatus",
            "diagnostic_msgs/msg/KeyValue",
            "std_msgs/msg/Header"
        ]
    );
}

fn state(k: i64) -> ControllerState {
    ControllerState {
        header: header(k * 1_000_000, "payload"),
        controller: "fsmc".into(),
        enabled: true,
        joint_names: vec!["azimuth_joint".into(), "roll_joint".into(), "pitch_joint".into()],
        e: [1.0, -2.0, k as f64],
        effort: [0.5, -0.25, 0.125],
        saturated: [false, true, false],
        deadline_misses: k as u64,
        ..Default::default()
    }
}

/// Writes a small file and reads it back with the `mcap` crate.
#[test]
fn write_and_read_back() {
    let path = temp_path("small.mcap");
    let mut rec = Recorder::create(&path).unwrap();
    rec.add_topic::<Clock>("/clock", Some(OfferedQos::DEFAULT)).unwrap();
    rec.add_topic::<DiagnosticArray>("/diagnostics", None).unwrap(); // registered, never written
    for k in 0..5_i64 {
        let t = 1_000_000_000 + k * 1_000_000;
        rec.write("/clock", t, t, &Clock { clock: Time::from_nanos(t) }).unwrap();
        let imu = Imu {
            header: header(t, "payload"),
            angular_velocity: Vector3::new(0.1 * k as f64, -0.2, 0.3),
            orientation_covariance: [-1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
            ..Default::default()
        };
        rec.write("/imu", t, t, &imu).unwrap();
        rec.write("/gimbal_controller/state", t + 10, t, &state(k)).unwrap();
        let vs = Vector3Stamped { header: header(t, "payload"), vector: Vector3::new(1.0, 2.0, 3.0) };
        rec.write("/gimbal_sim/truth/payload_rate", t, t, &vs).unwrap();
        rec.write("/gimbal_sim/truth/base_rate", t, t, &vs).unwrap();
    }
    rec.write("/effort_commands", 1_000_000_000, 1_000_000_000, &Float64MultiArray::from_vec(vec![0.1, 0.2, 0.3]))
        .unwrap();
    // Errors: another type on a recorded topic, a relative name, a negative time.
    let err = rec.write("/imu", 0, 0, &Clock::default()).unwrap_err();
    assert!(matches!(err, RecordError::TopicType { .. }), "{err}");
    assert!(err.to_string().contains(&path.display().to_string()), "{err}");
    assert!(err.to_string().contains("sensor_msgs/msg/Imu"), "{err}");
    assert!(matches!(rec.write("imu", 0, 0, &Clock::default()), Err(RecordError::TopicName { .. })));
    assert!(matches!(rec.write("/clock", -1, 0, &Clock::default()), Err(RecordError::NegativeTime { .. })));
    let summary = rec.finish().unwrap();
    assert_eq!(summary.count("/clock"), 5);
    assert_eq!(summary.count("/imu"), 5);
    assert_eq!(summary.count("/effort_commands"), 1);
    assert_eq!(summary.count("/diagnostics"), 0);
    assert_eq!(summary.total, 26);
    assert_eq!(summary.time_range_ns, Some((1_000_000_000, 1_004_000_010)));
    assert_eq!(summary.types["/gimbal_controller/state"], "gimbal_fsmc/msg/ControllerState");

    let bytes = std::fs::read(&path).unwrap();
    let s = mcap::Summary::read(&bytes).unwrap().expect("summary section");
    let stats = s.stats.as_ref().unwrap();
    assert_eq!(stats.message_count, 26);
    assert_eq!(stats.channel_count, 7);
    assert_eq!(stats.schema_count, 6); // Clock, DiagnosticArray, Imu, ControllerState, Vector3Stamped, Float64MultiArray
    let mut by_topic: BTreeMap<String, u64> = BTreeMap::new();
    for (id, ch) in &s.channels {
        let schema = ch.schema.as_ref().expect("schema");
        assert_eq!(ch.message_encoding, "cdr");
        assert_eq!(schema.encoding, "ros2msg");
        assert_eq!(std::str::from_utf8(&schema.data).unwrap(), message_definition(&schema.name).unwrap());
        assert_eq!(ch.metadata.get("topic_type_hash"), type_hash(&schema.name).as_ref(), "{}", ch.topic);
        assert!(ch.metadata.contains_key("offered_qos_profiles"));
        by_topic.insert(ch.topic.clone(), stats.channel_message_counts.get(id).copied().unwrap_or(0));
        assert_eq!(summary.types[&ch.topic], schema.name);
    }
    assert_eq!(by_topic, summary.messages);
    let clock = s.channels.values().find(|c| c.topic == "/clock").unwrap();
    assert!(clock.metadata["offered_qos_profiles"].starts_with("- history: keep_last\n  depth: 10\n"));
    let imu = s.channels.values().find(|c| c.topic == "/imu").unwrap();
    assert_eq!(imu.metadata["offered_qos_profiles"], "");

    // Messages: header + CDR that decodes back to what was written.
    let mut n = 0;
    let mut last_seq: BTreeMap<String, u32> = BTreeMap::new();
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        n += 1;
        assert_eq!(&m.data[..4], &CDR_LE_HEADER);
        let seq = last_seq.entry(m.channel.topic.clone()).or_insert(0);
        assert_eq!(m.sequence, *seq + 1);
        *seq = m.sequence;
        if m.channel.topic == "/gimbal_controller/state" {
            let k = i64::from(m.sequence) - 1;
            use rustdds::no_key::DeserializerAdapter;
            let v =
                <rustdds::CDRDeserializerAdapter<ControllerState> as DeserializerAdapter<ControllerState>>::from_bytes(
                    &m.data[4..],
                    rustdds::RepresentationIdentifier::CDR_LE,
                )
                .unwrap();
            assert_eq!(v, state(k));
            assert_eq!(m.log_time, (1_000_000_000 + k * 1_000_000 + 10) as u64);
            assert_eq!(m.publish_time, (1_000_000_000 + k * 1_000_000) as u64);
        }
    }
    assert_eq!(n, 26);

    // The rosbag2 metadata record.
    assert_eq!(s.metadata_indexes.len(), 1);
    let md = mcap::read::metadata(&bytes, &s.metadata_indexes[0]).unwrap();
    assert_eq!(md.name, "rosbag2");
    let y = &md.metadata["serialized_metadata"];
    assert_eq!(y, &summary.serialized_metadata);
    assert!(y.starts_with("version: 9\nstorage_identifier: mcap\nduration:\n  nanoseconds: 4000010\n"), "{y}");
    assert!(y.contains("      name: /imu\n      type: sensor_msgs/msg/Imu\n      serialization_format: cdr\n"));
    assert!(y.contains("    message_count: 5\n"));
    assert!(summary.metadata_yaml().starts_with("rosbag2_bagfile_information:\n  version: 9\n"));
    let _ = std::fs::remove_file(&path);
}

#[test]
fn recorder_is_send() {
    fn send<T: Send>() {}
    send::<Recorder>();
    send::<RecordError>();
}

#[test]
fn create_error_names_the_path() {
    let path = temp_path("no/such/dir/x.mcap");
    let err = Recorder::create(&path).unwrap_err();
    assert!(matches!(err, RecordError::Io { .. }));
    assert!(err.to_string().contains(&path.display().to_string()), "{err}");
}
