//! Typing YAML values as rcl does: scalars (plain ones by their form, quoted
//! ones as strings), flow sequences of one type, and `-p` literals.

#[allow(unused_imports)]
use crate::prelude::*;

use super::tree::{YNode, parse_yaml};
use crate::params::ParamValue;

/// A failure while typing one value: layout (structure) or value (typing).
pub(super) enum ValueError {
    Layout(String),
    Value(String),
}

pub(super) fn is_null_plain(text: &str) -> bool {
    matches!(text, "" | "~" | "null" | "Null" | "NULL")
}

/// rcl's `strtol(value, &end, 0)` accepting the whole text: optional sign,
/// then `0x` hex, leading-`0` octal, or decimal. Out of range is not an
/// integer (rcl then tries a double).
pub(super) fn parse_c_integer(text: &str) -> Option<i64> {
    let (negative, digits) = match text.as_bytes().first() {
        Some(b'-') => (true, &text[1..]),
        Some(b'+') => (false, &text[1..]),
        _ => (false, text),
    };
    let (radix, body) = if let Some(hex) = digits.strip_prefix("0x").or_else(|| digits.strip_prefix("0X")) {
        (16, hex)
    } else if digits.len() > 1 && digits.starts_with('0') {
        (8, &digits[1..])
    } else {
        (10, digits)
    };
    if body.is_empty() || !body.chars().all(|c| c.is_digit(radix)) {
        return None;
    }
    // Parse with the sign attached so that i64::MIN is representable.
    let signed = if negative { format!("-{body}") } else { body.to_owned() };
    i64::from_str_radix(&signed, radix).ok()
}

/// rcl's double rule: the YAML special forms, or what `strtod` reads in full.
fn parse_c_double(text: &str) -> Option<f64> {
    match text {
        ".nan" | ".NaN" | ".NAN" => Some(f64::NAN),
        ".inf" | ".Inf" | ".INF" | "+.inf" | "+.Inf" | "+.INF" => Some(f64::INFINITY),
        "-.inf" | "-.Inf" | "-.INF" => Some(f64::NEG_INFINITY),
        _ => text.parse::<f64>().ok(),
    }
}

/// Types one scalar as rcl's `get_value` does (see the module docs).
pub(super) fn scalar_value(text: &str, quoted: bool) -> Result<ParamValue, String> {
    if quoted {
        return Ok(ParamValue::String(text.to_owned()));
    }
    if is_null_plain(text) {
        return Err(format!(
            "no value ({}); write a value, or quote it ('') for an empty string",
            if text.is_empty() { "empty".to_owned() } else { format!("'{text}' is null") }
        ));
    }
    match text {
        "true" | "True" | "TRUE" | "yes" | "Yes" | "YES" | "y" | "Y" | "on" | "On" | "ON" => {
            return Ok(ParamValue::Bool(true));
        }
        "false" | "False" | "FALSE" | "no" | "No" | "NO" | "n" | "N" | "off" | "Off" | "OFF" => {
            return Ok(ParamValue::Bool(false));
        }
        _ => {}
    }
    if let Some(i) = parse_c_integer(text) {
        return Ok(ParamValue::Integer(i));
    }
    if let Some(x) = parse_c_double(text) {
        return Ok(ParamValue::Double(x));
    }
    Ok(ParamValue::String(text.to_owned()))
}

/// Types a sequence: one scalar type → that array; integers and doubles →
/// double array; anything else is an error.
pub(super) fn seq_value(items: &[YNode]) -> Result<ParamValue, ValueError> {
    let mut scalars = Vec::with_capacity(items.len());
    for item in items {
        match item {
            YNode::Scalar { text, quoted, pos } => {
                let v = scalar_value(text, *quoted)
                    .map_err(|m| ValueError::Value(format!("element at line {}: {m}", pos.line)))?;
                scalars.push(v);
            }
            YNode::Seq { pos, .. } | YNode::Map { pos, .. } => {
                return Err(ValueError::Layout(format!(
                    "element at line {} is a {}; parameter arrays hold scalars only",
                    pos.line,
                    if matches!(item, YNode::Seq { .. }) { "sequence" } else { "map" }
                )));
            }
            YNode::Alias { pos } => {
                return Err(ValueError::Layout(format!(
                    "element at line {}: YAML aliases are not supported (rcl rejects them too)",
                    pos.line
                )));
            }
        }
    }
    if scalars.is_empty() {
        return Err(ValueError::Value(
            "empty sequence []: its element type is unknown; give at least one element".into(),
        ));
    }
    let all = |f: fn(&ParamValue) -> bool| scalars.iter().all(f);
    let value = if all(|v| matches!(v, ParamValue::Bool(_))) {
        ParamValue::BoolArray(
            scalars
                .iter()
                .filter_map(|v| match v {
                    ParamValue::Bool(b) => Some(*b),
                    _ => None,
                })
                .collect(),
        )
    } else if all(|v| matches!(v, ParamValue::Integer(_))) {
        ParamValue::IntegerArray(
            scalars
                .iter()
                .filter_map(|v| match v {
                    ParamValue::Integer(i) => Some(*i),
                    _ => None,
                })
                .collect(),
        )
    } else if all(|v| matches!(v, ParamValue::Integer(_) | ParamValue::Double(_))) {
        ParamValue::DoubleArray(
            scalars
                .iter()
                .filter_map(|v| match v {
                    #[allow(clippy::cast_precision_loss)]
                    ParamValue::Integer(i) => Some(*i as f64),
                    ParamValue::Double(x) => Some(*x),
                    _ => None,
                })
                .collect(),
        )
    } else if all(|v| matches!(v, ParamValue::String(_))) {
        ParamValue::StringArray(
            scalars
                .into_iter()
                .filter_map(|v| match v {
                    ParamValue::String(s) => Some(s),
                    _ => None,
                })
                .collect(),
        )
    } else {
        let mut kinds: Vec<&str> = scalars.iter().map(ParamValue::type_name).collect();
        kinds.sort_unstable();
        kinds.dedup();
        let shown: Vec<&str> = items
            .iter()
            .filter_map(|i| match i {
                YNode::Scalar { text, .. } => Some(text.as_str()),
                _ => None,
            })
            .collect();
        return Err(ValueError::Value(format!(
            "sequence [{}] mixes {} values; an array holds one type (quote every element \
             for strings)",
            shown.join(", "),
            kinds.join(" and ")
        )));
    };
    Ok(value)
}

/// Parses the value of `-p name:=value` as rcl does (a YAML scalar or flow
/// sequence, typed as in parameter files): `500` → `Integer`, `0.5` →
/// `Double`, `true` → `Bool`, `[1, 2.5]` → `DoubleArray`, `[a, b]` →
/// `StringArray`, `'500'` → `String`, anything else unquoted → `String`.
///
/// # Errors
/// A message for an empty value, invalid YAML, a mapping, a nested or
/// mixed-type sequence, or an empty sequence.
pub fn parse_param_literal(text: &str) -> Result<ParamValue, String> {
    let docs = parse_yaml(text).map_err(|m| format!("invalid YAML value {text:?}: {m}"))?;
    let mut docs = docs.into_iter();
    let (Some(doc), None) = (docs.next(), docs.next()) else {
        return Err(format!("value {text:?} must be one YAML scalar or flow sequence (empty? quote it: '')"));
    };
    match doc {
        YNode::Scalar { text: s, quoted, .. } => scalar_value(&s, quoted).map_err(|m| format!("value {text:?}: {m}")),
        YNode::Seq { items, .. } => seq_value(&items).map_err(|e| match e {
            ValueError::Layout(m) | ValueError::Value(m) => format!("value {text:?}: {m}"),
        }),
        YNode::Map { .. } => Err(format!("value {text:?} is a YAML map; a parameter value is a scalar or a sequence")),
        YNode::Alias { .. } => Err(format!("value {text:?}: YAML aliases are not supported")),
    }
}
