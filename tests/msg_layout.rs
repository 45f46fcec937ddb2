//! Checks that the Rust message structs in `gimbal_ros::msgs` have the
//! layout of their ROS 2 definitions: `msg/*.msg` (our own) and the standard
//! definitions embedded below (copied from the Kilted wheels' `share/`, e.g.
//! `.venv/share/sensor_msgs/msg/Imu.msg`; when that venv exists the copies are
//! compared with it too).
//!
//! Per type, the test fails if a field is added, removed, renamed, retyped or
//! reordered on either side:
//! 1. `RosMessage::FIELDS` equals the parsed `.msg` (names, types, order);
//! 2. a sample built from the `.msg` (1 element per unbounded array, N per
//!    `T[N]`, values that only fit the declared width/sign/precision) goes
//!    JSON -> Rust struct -> JSON unchanged, and the serialized JSON lists the
//!    keys in `.msg` order (serde serializes struct fields in declaration
//!    order, which is the CDR order);
//! 3. its CDR encoding (RustDDS's adapter, as ros2-client publishes) has the
//!    length computed from the `.msg` with CDR alignment rules (catches e.g. a
//!    `Vec` where `T[N]` needs a fixed array without length prefix).

#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]

use std::collections::BTreeMap;
use std::path::Path;

use gimbal_ros::msgs::*;
use serde::{Serialize, de::DeserializeOwned};
use serde_json::{Value, json};

/// Standard definitions (ROS 2 Kilted: builtin_interfaces 2.3.0, std_msgs /
/// geometry_msgs / sensor_msgs / diagnostic_msgs / std_srvs 5.5.1,
/// rosgraph_msgs 2.3.0), comments dropped.
const STD_DEFS: &[(&str, &str)] = &[
    ("builtin_interfaces/Time", "int32 sec\nuint32 nanosec\n"),
    ("std_msgs/Header", "builtin_interfaces/Time stamp\nstring frame_id\n"),
    ("std_msgs/MultiArrayDimension", "string label\nuint32 size\nuint32 stride\n"),
    ("std_msgs/MultiArrayLayout", "MultiArrayDimension[] dim\nuint32 data_offset\n"),
    ("std_msgs/Float64MultiArray", "MultiArrayLayout  layout\nfloat64[]         data\n"),
    ("geometry_msgs/Vector3", "float64 x\nfloat64 y\nfloat64 z\n"),
    ("geometry_msgs/Quaternion", "float64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n"),
    ("geometry_msgs/Vector3Stamped", "std_msgs/Header header\nVector3 vector\n"),
    (
        "sensor_msgs/Imu",
        "std_msgs/Header header\n\
         geometry_msgs/Quaternion orientation\n\
         float64[9] orientation_covariance\n\
         geometry_msgs/Vector3 angular_velocity\n\
         float64[9] angular_velocity_covariance\n\
         geometry_msgs/Vector3 linear_acceleration\n\
         float64[9] linear_acceleration_covariance\n",
    ),
    (
        "sensor_msgs/JointState",
        "std_msgs/Header header\nstring[] name\nfloat64[] position\nfloat64[] velocity\nfloat64[] effort\n",
    ),
    ("diagnostic_msgs/KeyValue", "string key\nstring value\n"),
    (
        "diagnostic_msgs/DiagnosticStatus",
        "byte OK=0\nbyte WARN=1\nbyte ERROR=2\nbyte STALE=3\n\
         byte level\nstring name\nstring message\nstring hardware_id\nKeyValue[] values\n",
    ),
    ("diagnostic_msgs/DiagnosticArray", "std_msgs/Header header\nDiagnosticStatus[] status\n"),
    ("rosgraph_msgs/Clock", "builtin_interfaces/Time clock\n"),
    ("geometry_msgs/Transform", "Vector3 translation\nQuaternion rotation\n"),
    ("geometry_msgs/TransformStamped", "std_msgs/Header header\nstring child_frame_id\nTransform transform\n"),
    ("tf2_msgs/TFMessage", "geometry_msgs/TransformStamped[] transforms\n"),
    ("lifecycle_msgs/State", "uint8 PRIMARY_STATE_UNKNOWN = 0\nuint8 id\nstring label\n"),
    ("lifecycle_msgs/Transition", "uint8 TRANSITION_CREATE = 0\nuint8 id\nstring label\n"),
    ("lifecycle_msgs/TransitionDescription", "Transition transition\nState start_state\nState goal_state\n"),
    (
        "lifecycle_msgs/TransitionEvent",
        "uint64 timestamp\nTransition transition\nState start_state\nState goal_state\n",
    ),
];

/// Standard services (`.srv` text).
const STD_SRVS: &[(&str, &str)] = &[
    ("std_srvs/SetBool", "bool data\n---\nbool success\nstring message\n"),
    ("std_srvs/Trigger", "---\nbool success\nstring message\n"),
    ("lifecycle_msgs/ChangeState", "Transition transition\n---\nbool success\n"),
    ("lifecycle_msgs/GetState", "---\nState current_state\n"),
    ("lifecycle_msgs/GetAvailableStates", "---\nState[] available_states\n"),
    ("lifecycle_msgs/GetAvailableTransitions", "---\nTransitionDescription[] available_transitions\n"),
];

const PRIMITIVES: &[&str] = &[
    "bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16", "int32", "uint32", "int64",
    "uint64", "string", "wstring",
];

#[derive(Clone, Debug, PartialEq)]
enum Array {
    None,
    Fixed(usize),
    Unbounded,
}

#[derive(Clone, Debug)]
struct Field {
    name: String,
    base: String, // primitive or "pkg/Type"
    array: Array,
}

impl Field {
    /// `.msg` type syntax with the nested type package-qualified.
    fn type_string(&self) -> String {
        match self.array {
            Array::None => self.base.clone(),
            Array::Fixed(n) => format!("{}[{n}]", self.base),
            Array::Unbounded => format!("{}[]", self.base),
        }
    }
}

/// A tiny `.msg` parser: `type[N]|type[]|type name [default]`; comments,
/// blank lines and constants (`type NAME=value`) are skipped.
fn parse_msg(pkg: &str, text: &str) -> Vec<Field> {
    let mut fields = Vec::new();
    for (lineno, raw) in text.lines().enumerate() {
        let line = raw.split('#').next().unwrap().trim();
        if line.is_empty() {
            continue;
        }
        let toks: Vec<&str> = line.split_whitespace().collect();
        assert!(toks.len() >= 2, "{pkg}: line {}: cannot parse {raw:?}", lineno + 1);
        if toks[1].contains('=') || toks.get(2).is_some_and(|t| t.starts_with('=')) {
            continue; // constant
        }
        let (ty, array) = match toks[0].split_once('[') {
            None => (toks[0], Array::None),
            Some((ty, rest)) => {
                let inner = rest.strip_suffix(']').unwrap_or_else(|| panic!("{pkg}: bad array type {:?}", toks[0]));
                if inner.is_empty() {
                    (ty, Array::Unbounded)
                } else {
                    let n = inner.parse().unwrap_or_else(|_| {
                        panic!("{pkg}: unsupported array bound {:?} (bounded arrays not handled)", toks[0])
                    });
                    (ty, Array::Fixed(n))
                }
            }
        };
        assert!(!ty.contains('<'), "{pkg}: bounded strings not handled: {ty}");
        let base = if PRIMITIVES.contains(&ty) || ty.contains('/') {
            ty.to_string()
        } else if ty == "Header" {
            "std_msgs/Header".to_string()
        } else {
            format!("{pkg}/{ty}")
        };
        fields.push(Field { name: toks[1].to_string(), base, array });
    }
    fields
}

/// All definitions: standard ones, `.srv` halves (`pkg/Name_Request`,
/// `pkg/Name_Response`) and every `msg/*.msg` of this package.
fn defs() -> BTreeMap<String, Vec<Field>> {
    let mut d = BTreeMap::new();
    for (name, text) in STD_DEFS {
        let pkg = name.split('/').next().unwrap();
        d.insert(name.to_string(), parse_msg(pkg, text));
    }
    for (name, text) in STD_SRVS {
        let pkg = name.split('/').next().unwrap();
        let (req, resp) = text.split_once("---").expect("srv without ---");
        let mut req_fields = parse_msg(pkg, req);
        if req_fields.is_empty() {
            // rosidl gives every empty structure one member
            req_fields.push(Field {
                name: "structure_needs_at_least_one_member".into(),
                base: "uint8".into(),
                array: Array::None,
            });
        }
        d.insert(format!("{name}_Request"), req_fields);
        d.insert(format!("{name}_Response"), parse_msg(pkg, resp));
    }
    for (name, text) in own_msg_files() {
        d.insert(format!("gimbal_fsmc/{name}"), parse_msg("gimbal_fsmc", &text));
    }
    d
}

fn own_msg_files() -> Vec<(String, String)> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("msg");
    let mut v: Vec<(String, String)> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "msg"))
        .map(|p| {
            let name = p.file_stem().unwrap().to_str().unwrap().to_string();
            (name, std::fs::read_to_string(&p).unwrap())
        })
        .collect();
    v.sort();
    v
}

// ---------------------------------------------------------------------------
// sample values, key order, CDR size

/// A sample value per primitive that only round-trips through a Rust type of
/// the declared width, signedness and precision.
fn sample_primitive(base: &str) -> Value {
    match base {
        "bool" => json!(true),
        "byte" | "uint8" | "char" => json!(200),
        "int8" => json!(-100),
        "uint16" => json!(60000),
        "int16" => json!(-30000),
        "uint32" => json!(4_000_000_000u64),
        "int32" => json!(-2_000_000_000i64),
        "uint64" => json!(18_000_000_000_000_000_000u64),
        "int64" => json!(-5_000_000_000_000i64),
        "float32" => json!(0.5),
        "float64" => json!(0.1),
        "string" => json!("s\u{b7}t"),
        other => panic!("no sample for {other}"),
    }
}

fn sample(defs: &BTreeMap<String, Vec<Field>>, ty: &str) -> Value {
    let fields = defs.get(ty).unwrap_or_else(|| panic!("no definition for {ty}"));
    let mut m = serde_json::Map::new();
    for f in fields {
        let one = || {
            if PRIMITIVES.contains(&f.base.as_str()) { sample_primitive(&f.base) } else { sample(defs, &f.base) }
        };
        let v = match f.array {
            Array::None => one(),
            Array::Fixed(n) => Value::Array((0..n).map(|_| one()).collect()),
            Array::Unbounded => Value::Array(vec![one()]),
        };
        m.insert(f.name.clone(), v);
    }
    Value::Object(m)
}

/// All object keys of a sample in `.msg` order (depth first).
fn expected_keys(defs: &BTreeMap<String, Vec<Field>>, ty: &str, v: &Value, out: &mut Vec<String>) {
    for f in &defs[ty] {
        out.push(f.name.clone());
        if !PRIMITIVES.contains(&f.base.as_str()) {
            match &v[&f.name] {
                Value::Array(items) => items.iter().for_each(|it| expected_keys(defs, &f.base, it, out)),
                item => expected_keys(defs, &f.base, item, out),
            }
        }
    }
}

/// All object keys in the order they appear in a JSON text.
fn keys_in_text(json: &str) -> Vec<String> {
    let mut keys = Vec::new();
    let chars: Vec<char> = json.chars().collect();
    let mut i = 0;
    while i < chars.len() {
        if chars[i] == '"' {
            let mut s = String::new();
            i += 1;
            while chars[i] != '"' {
                if chars[i] == '\\' {
                    s.push(chars[i]);
                    i += 1;
                }
                s.push(chars[i]);
                i += 1;
            }
            i += 1;
            if chars.get(i) == Some(&':') {
                keys.push(s);
            }
        } else {
            i += 1;
        }
    }
    keys
}

fn prim_size(base: &str) -> usize {
    match base {
        "bool" | "byte" | "uint8" | "int8" | "char" => 1,
        "uint16" | "int16" => 2,
        "uint32" | "int32" | "float32" => 4,
        "uint64" | "int64" | "float64" => 8,
        other => panic!("not fixed size: {other}"),
    }
}

fn align(pos: usize, a: usize) -> usize {
    pos.div_ceil(a) * a
}

/// CDR (XCDR1, as ROS 2 uses) end position after writing sample `v` of type
/// `ty` at `pos` (offsets relative to the start of the payload).
fn cdr_end(defs: &BTreeMap<String, Vec<Field>>, ty: &str, v: &Value, mut pos: usize) -> usize {
    fn one(defs: &BTreeMap<String, Vec<Field>>, base: &str, v: &Value, pos: usize) -> usize {
        match base {
            "string" => align(pos, 4) + 4 + v.as_str().unwrap().len() + 1,
            b if PRIMITIVES.contains(&b) => align(pos, prim_size(b)) + prim_size(b),
            b => cdr_end(defs, b, v, pos),
        }
    }
    for f in &defs[ty] {
        let fv = &v[&f.name];
        match f.array {
            Array::None => pos = one(defs, &f.base, fv, pos),
            Array::Fixed(_) => {
                for it in fv.as_array().unwrap() {
                    pos = one(defs, &f.base, it, pos);
                }
            }
            Array::Unbounded => {
                pos = align(pos, 4) + 4;
                for it in fv.as_array().unwrap() {
                    pos = one(defs, &f.base, it, pos);
                }
            }
        }
    }
    pos
}

fn cdr_bytes<T: Serialize>(v: &T) -> Vec<u8> {
    use rustdds::no_key::SerializerAdapter;
    <rustdds::CDRSerializerAdapter<T> as SerializerAdapter<T>>::to_bytes(v).expect("CDR serialization").to_vec()
}

/// The three checks for one struct against definition `ty`.
fn check_struct<T>(defs: &BTreeMap<String, Vec<Field>>, ty: &str, rust_fields: &[(&str, &str)])
where
    T: Serialize + DeserializeOwned + Default + std::fmt::Debug,
{
    let def = defs.get(ty).unwrap_or_else(|| panic!("no .msg definition for {ty}"));
    // 1. FIELDS vs .msg
    let from_msg: Vec<(String, String)> = def.iter().map(|f| (f.name.clone(), f.type_string())).collect();
    let from_rust: Vec<(String, String)> = rust_fields.iter().map(|(n, t)| (n.to_string(), t.to_string())).collect();
    assert_eq!(from_rust, from_msg, "{ty}: FIELDS (left) differ from the .msg definition (right)");

    // 2. JSON round trip of a .msg-shaped sample, and key order
    let s = sample(defs, ty);
    let value: T = serde_json::from_value(s.clone())
        .unwrap_or_else(|e| panic!("{ty}: the Rust struct does not accept the .msg-shaped sample: {e}\n{s:#}"));
    let text = serde_json::to_string(&value).unwrap();
    let back: Value = serde_json::from_str(&text).unwrap();
    assert_eq!(back, s, "{ty}: JSON round trip through the Rust struct changed the sample");
    let mut want_keys = Vec::new();
    expected_keys(defs, ty, &s, &mut want_keys);
    assert_eq!(keys_in_text(&text), want_keys, "{ty}: serialized field order differs from the .msg");
    // 3. CDR length of the sample and of the default value
    let bytes = cdr_bytes(&value);
    assert_eq!(bytes.len(), cdr_end(defs, ty, &s, 0), "{ty}: CDR size of the sample differs from the .msg layout");
    let d = T::default();
    let dv: Value = serde_json::to_value(&d).unwrap();
    assert_eq!(
        cdr_bytes(&d).len(),
        cdr_end(defs, ty, &dv, 0),
        "{ty}: CDR size of Default differs from the .msg layout"
    );
}

fn check_msg<T>(defs: &BTreeMap<String, Vec<Field>>)
where
    T: RosMessage + Serialize + DeserializeOwned + Default + std::fmt::Debug,
{
    check_struct::<T>(defs, &format!("{}/{}", T::PACKAGE, T::NAME), T::FIELDS);
}

fn check_srv<S: RosService>(defs: &BTreeMap<String, Vec<Field>>)
where
    S::Request: Serialize + DeserializeOwned + Default + std::fmt::Debug,
    S::Response: Serialize + DeserializeOwned + Default + std::fmt::Debug,
{
    let base = format!("{}/{}", S::PACKAGE, S::NAME);
    check_struct::<S::Request>(defs, &format!("{base}_Request"), S::REQUEST_FIELDS);
    check_struct::<S::Response>(defs, &format!("{base}_Response"), S::RESPONSE_FIELDS);
}

/// Every message type, by its full name, with its check.
type Defs = BTreeMap<String, Vec<Field>>;

#[allow(clippy::type_complexity)]
fn registry() -> Vec<(&'static str, fn(&Defs))> {
    vec![
        ("builtin_interfaces/Time", check_msg::<Time>),
        ("std_msgs/Header", check_msg::<Header>),
        ("std_msgs/MultiArrayDimension", check_msg::<MultiArrayDimension>),
        ("std_msgs/MultiArrayLayout", check_msg::<MultiArrayLayout>),
        ("std_msgs/Float64MultiArray", check_msg::<Float64MultiArray>),
        ("geometry_msgs/Vector3", check_msg::<Vector3>),
        ("geometry_msgs/Quaternion", check_msg::<Quaternion>),
        ("geometry_msgs/Vector3Stamped", check_msg::<Vector3Stamped>),
        ("sensor_msgs/Imu", check_msg::<Imu>),
        ("sensor_msgs/JointState", check_msg::<JointState>),
        ("diagnostic_msgs/KeyValue", check_msg::<KeyValue>),
        ("diagnostic_msgs/DiagnosticStatus", check_msg::<DiagnosticStatus>),
        ("diagnostic_msgs/DiagnosticArray", check_msg::<DiagnosticArray>),
        ("rosgraph_msgs/Clock", check_msg::<Clock>),
        ("geometry_msgs/Transform", check_msg::<Transform>),
        ("geometry_msgs/TransformStamped", check_msg::<TransformStamped>),
        ("tf2_msgs/TFMessage", check_msg::<TFMessage>),
        ("lifecycle_msgs/State", check_msg::<LifecycleState>),
        ("lifecycle_msgs/Transition", check_msg::<LifecycleTransition>),
        ("lifecycle_msgs/TransitionDescription", check_msg::<TransitionDescription>),
        ("lifecycle_msgs/TransitionEvent", check_msg::<TransitionEvent>),
        ("gimbal_fsmc/ControllerState", check_msg::<ControllerState>),
        ("gimbal_fsmc/SimTruth", check_msg::<SimTruth>),
    ]
}

#[test]
fn every_message_matches_its_definition() {
    let defs = defs();
    for (name, check) in registry() {
        assert!(defs.contains_key(name), "{name}: no definition");
        check(&defs);
    }
}

#[test]
fn services_match_their_definitions() {
    let defs = defs();
    check_srv::<SetBool>(&defs);
    check_srv::<Trigger>(&defs);
    check_srv::<ChangeState>(&defs);
    check_srv::<GetState>(&defs);
    check_srv::<GetAvailableStates>(&defs);
    check_srv::<GetAvailableTransitions>(&defs);
    assert_eq!(SetBool::type_name().type_name(), "SetBool");
    assert_eq!(Trigger::type_name().package_name(), "std_srvs");
}

#[test]
fn every_own_msg_file_has_a_rust_type() {
    let registered: Vec<&str> = registry().iter().map(|(n, _)| *n).collect();
    let files = own_msg_files();
    assert!(!files.is_empty(), "msg/ has no .msg files");
    for (name, _) in files {
        let full = format!("gimbal_fsmc/{name}");
        assert!(
            registered.contains(&full.as_str()),
            "msg/{name}.msg has no Rust struct checked in tests/msg_layout.rs"
        );
    }
}

#[test]
fn type_names_for_ros2_client() {
    assert_eq!(Imu::type_name().dds_msg_type(), "sensor_msgs::msg::dds_::Imu_");
    assert_eq!(Clock::type_name().dds_msg_type(), "rosgraph_msgs::msg::dds_::Clock_");
    assert_eq!(ControllerState::type_name().dds_msg_type(), "gimbal_fsmc::msg::dds_::ControllerState_");
    assert_eq!(DiagnosticStatus::STALE, 3u8);
}

/// When the project's venv is there, the embedded copies must equal the
/// installed definitions (a newer distro changing a message shows up here).
#[test]
fn embedded_definitions_match_installed_ones_if_present() {
    let share = Path::new(env!("CARGO_MANIFEST_DIR")).join(".venv/share");
    if !share.is_dir() {
        eprintln!("skipped: no {}", share.display());
        return;
    }
    for (name, text) in STD_DEFS {
        let (pkg, ty) = name.split_once('/').unwrap();
        // No PyPI wheel carries tf2_msgs: its layout is checked by decoding
        // our /tf with rosbags' own definition (tests/interop/test_tf.py).
        if pkg == "tf2_msgs" {
            continue;
        }
        let path = share.join(pkg).join("msg").join(format!("{ty}.msg"));
        let installed = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        let a: Vec<String> = parse_msg(pkg, text).iter().map(|f| format!("{} {}", f.type_string(), f.name)).collect();
        let b: Vec<String> =
            parse_msg(pkg, &installed).iter().map(|f| format!("{} {}", f.type_string(), f.name)).collect();
        assert_eq!(a, b, "{name}: embedded copy differs from {}", path.display());
    }
    for (name, text) in STD_SRVS {
        let (pkg, ty) = name.split_once('/').unwrap();
        let path = share.join(pkg).join("srv").join(format!("{ty}.srv"));
        let installed = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        let norm = |t: &str| -> Vec<Vec<String>> {
            t.split("---")
                .map(|half| parse_msg(pkg, half).iter().map(|f| format!("{} {}", f.type_string(), f.name)).collect())
                .collect()
        };
        assert_eq!(norm(text), norm(&installed), "{name}: embedded copy differs from {}", path.display());
    }
}

/// The parser itself: comments, constants, defaults, arrays, qualification.
#[test]
fn parser_handles_msg_syntax() {
    let f = parse_msg(
        "pkg",
        "# comment\nbyte OK=0\nstring NAME = \"x\"\nfloat64 w 1  # default\nint32[3] a\nFoo[] foos\nstd_msgs/Header header\nHeader h2\n",
    );
    let got: Vec<String> = f.iter().map(|f| format!("{} {}", f.type_string(), f.name)).collect();
    assert_eq!(got, ["float64 w", "int32[3] a", "pkg/Foo[] foos", "std_msgs/Header header", "std_msgs/Header h2"]);
}
