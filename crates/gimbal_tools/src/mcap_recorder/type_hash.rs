//! The REP-2011 type hash (`RIHS01`), as `rosidl_generator_type_description`
//! computes it from the type description of a `.msg` and its dependencies.

use std::fmt::Write as _;

use sha2::{Digest, Sha256};

use super::definition::{decls, definition_text, dependency_closure, qualify, split_type};

/// `type_description_interfaces/msg/FieldType` id of a `.msg` type token, with
/// its capacity and string capacity.
fn field_type(ty: &str, pkg: &str) -> Option<(u8, u64, u64, String)> {
    let (elem, array) = match ty.find('[') {
        Some(i) => (&ty[..i], Some(ty[i + 1..].strip_suffix(']')?)),
        None => (ty, None),
    };
    let (base, string_capacity) = match elem.split_once("<=") {
        Some((b, n)) => (b, n.parse::<u64>().ok()?),
        None => (elem, 0),
    };
    let (mut id, nested) = match base {
        "int8" => (2, ""),
        "uint8" | "char" => (3, ""),
        "int16" => (4, ""),
        "uint16" => (5, ""),
        "int32" => (6, ""),
        "uint32" => (7, ""),
        "int64" => (8, ""),
        "uint64" => (9, ""),
        "float32" => (10, ""),
        "float64" => (11, ""),
        "bool" => (15, ""),
        "byte" => (16, ""),
        "string" if string_capacity == 0 => (17, ""),
        "wstring" if string_capacity == 0 => (18, ""),
        "string" => (21, ""),
        "wstring" => (22, ""),
        other => (1, other),
    };
    let nested = if nested.is_empty() {
        String::new()
    } else {
        let q = qualify(nested, pkg);
        let (p, n) = split_type(&q)?;
        format!("{p}/msg/{n}")
    };
    let capacity = match array {
        None => 0,
        Some("") => {
            id += 144;
            0
        }
        Some(b) if b.starts_with("<=") => {
            id += 96;
            b[2..].parse().ok()?
        }
        Some(n) => {
            id += 48;
            n.parse().ok()?
        }
    };
    Some((id, capacity, string_capacity, nested))
}

/// `{"type_name": …, "fields": [...]}` of one type, default values left out
/// (the hash ignores them); also returns the nested type names.
fn individual_description(ros_type: &str) -> Option<(String, Vec<String>)> {
    let (pkg, name) = split_type(ros_type)?;
    let text = definition_text(ros_type)?;
    let mut fields = Vec::new();
    let mut nested = Vec::new();
    for d in decls(text).filter(|d| !d.constant) {
        let (id, capacity, string_capacity, nested_name) = field_type(d.ty, pkg)?;
        fields.push(format!(
            "{{\"name\": {}, \"type\": {{\"type_id\": {id}, \"capacity\": {capacity}, \"string_capacity\": \
             {string_capacity}, \"nested_type_name\": {}}}}}",
            serde_json::Value::String(d.name.to_string()),
            serde_json::Value::String(nested_name.clone())
        ));
        if !nested_name.is_empty() {
            nested.push(nested_name);
        }
    }
    let json = format!("{{\"type_name\": \"{pkg}/msg/{name}\", \"fields\": [{}]}}", fields.join(", "));
    Some((json, nested))
}

/// The REP-2011 type hash `RIHS01_<sha256 hex>` of `ros_type`, computed from
/// the embedded definitions as `rosidl_generator_type_description` does (the
/// value rosbag2 records as `topic_type_hash` and Kilted/Jazzy nodes announce
/// in discovery). `None` if a definition is not embedded.
pub fn type_hash(ros_type: &str) -> Option<String> {
    let (top, _) = individual_description(ros_type)?;
    let mut referenced = Vec::new();
    for dep in dependency_closure(ros_type)? {
        referenced.push(individual_description(&dep)?.0);
    }
    let json =
        format!("{{\"type_description\": {top}, \"referenced_type_descriptions\": [{}]}}", referenced.join(", "));
    Some(format!("RIHS01_{}", sha256_hex(json.as_bytes())))
}

/// SHA-256 as lowercase hex.
fn sha256_hex(data: &[u8]) -> String {
    Sha256::digest(data).iter().fold(String::with_capacity(64), |mut s, b| {
        let _ = write!(s, "{b:02x}");
        s
    })
}
