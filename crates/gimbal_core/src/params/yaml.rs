//! ROS 2 parameter YAML: the layout `--params-file` reads, and `-p` literals.
//!
//! # Layout
//!
//! ```yaml
//! /**:                       # wildcard: every node
//!   ros__parameters:
//!     use_sim_time: true
//! gimbal_controller:         # a node name (a leading '/' is optional)
//!   ros__parameters:
//!     rate_hz: 1000.0
//!     fsmc:                  # nested maps flatten to dotted names: fsmc.c
//!       c: [10.0, 10.0, 10.0]
//! robot:                     # keys before `ros__parameters` nest as a
//!   gimbal_sim:              # namespace: this section is for /robot/gimbal_sim
//!     ros__parameters: {seed: 7}
//! ```
//!
//! # Which sections apply to a node
//!
//! As rclcpp (`parameter_map_from` with a node name, Humble and later): every
//! section whose key matches the node's fully qualified name is applied, in
//! the order the keys first appear, later ones overwriting earlier ones. So a
//! `/**` section written *after* the node's own section wins over it: put
//! wildcards first. A key is matched after a leading `/` is added if missing;
//! the segment `*` matches exactly one name token and `**` any number
//! (including none), so `/**`, `/**/gimbal_controller`, `/ns/*` and `/ns/**`
//! all work (rclcpp itself rejects `/ns/**`; we accept it).
//!
//! Several files ([`ParamsDocument::merge`], [`load_ros_params_files`]) behave
//! as rcl's single parameter table: a node key seen again in a later file
//! updates the section where that key first appeared.
//!
//! # Value types (as rcl's `rcl_yaml_param_parser`)
//!
//! Quoted scalars are strings. Unquoted: `true/True/TRUE/yes/Yes/YES/y/Y/on/On/ON`
//! and their false counterparts are bools (YAML 1.1, as rcl); an integer in
//! C `strtol` base-0 syntax (`500`, `-3`, `0x1F`, and, like rcl, `010` = 8) is
//! an integer; a float (`0.5`, `1e-3`, `.inf`, `-.inf`, `.nan`) is a double
//! (non-finite doubles are kept: validators reject them); anything else is a
//! string. A sequence of one scalar type is that type's array.
//!
//! Deliberate differences from rcl, each stricter or friendlier, none silent:
//! - a sequence mixing integers and floats is a double array (rcl refuses it),
//!   because `[10, 10.5, 10]` obviously means doubles;
//! - an empty or null value (`key:`, `~`, `null`) is an error naming the key
//!   (rcl refuses the empty value and reads `~`/`null` as the *string*
//!   "~"/"null", which is never what a user meant);
//! - an empty sequence `[]` is an error naming the key: its element type is
//!   unknown (rclcpp fails on it too, with a less helpful message);
//! - a duplicate key in one mapping is an error (rcl silently overwrites);
//! - tags (`!!str`) are ignored, as rcl does.
//!
//! Sequences of maps or nested sequences, YAML aliases, and values outside
//! `ros__parameters` are layout errors naming the key and line.

use std::fs;
use std::path::{Path, PathBuf};

use yaml_rust2::parser::{Event, MarkedEventReceiver, Parser};
use yaml_rust2::scanner::{Marker, TScalarStyle};

use crate::params::{ParamSet, ParamValue};

/// The key that opens a node's parameters. rcl compares only this prefix.
const PARAMS_KEY: &str = "ros__parameters";

/// Why a parameter file could not be used. Every message names the file;
/// value and layout messages also name the key, the line and the value.
#[derive(Debug, thiserror::Error)]
pub enum ParamFileError {
    /// The file could not be read.
    #[error("cannot read parameter file '{}': {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// The text is not valid YAML.
    #[error("{}: invalid YAML: {message}", path.display())]
    Yaml {
        /// The file.
        path: PathBuf,
        /// Scanner message with line and column.
        message: String,
    },
    /// Valid YAML, but not the `node: ros__parameters: {...}` layout.
    #[error("{}: {message}", path.display())]
    Layout {
        /// The file.
        path: PathBuf,
        /// What is wrong, with the key and line.
        message: String,
    },
    /// A parameter's value cannot be typed.
    #[error("{}: parameter '{name}': {message}", path.display())]
    Value {
        /// The file.
        path: PathBuf,
        /// Dotted parameter name.
        name: String,
        /// What is wrong, with the line and the value.
        message: String,
    },
}

/// A position in the text, 1-based.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Pos {
    line: usize,
    col: usize,
}

impl Pos {
    fn from_marker(m: &Marker) -> Self {
        Self { line: m.line(), col: m.col() + 1 }
    }
}

/// A YAML node with its position, as far as parameter files need.
#[derive(Debug, Clone)]
enum YNode {
    Scalar { text: String, quoted: bool, pos: Pos },
    Seq { items: Vec<YNode>, pos: Pos },
    Map { entries: Vec<(YNode, YNode)>, pos: Pos },
    Alias { pos: Pos },
}

impl YNode {
    fn pos(&self) -> Pos {
        match self {
            Self::Scalar { pos, .. } | Self::Seq { pos, .. } | Self::Map { pos, .. } | Self::Alias { pos } => *pos,
        }
    }
}

enum Open {
    Seq(Vec<YNode>, Pos),
    Map(Vec<YNode>, Pos),
}

/// Builds [`YNode`] trees from yaml-rust2's events (which, unlike its `Yaml`
/// tree, keep the scalar style and the position).
#[derive(Default)]
struct TreeBuilder {
    stack: Vec<Open>,
    docs: Vec<YNode>,
}

impl TreeBuilder {
    fn push(&mut self, node: YNode) {
        match self.stack.last_mut() {
            Some(Open::Seq(children, _) | Open::Map(children, _)) => children.push(node),
            None => self.docs.push(node),
        }
    }
}

impl MarkedEventReceiver for TreeBuilder {
    fn on_event(&mut self, ev: Event, mark: Marker) {
        let pos = Pos::from_marker(&mark);
        match ev {
            Event::Scalar(text, style, _, _) => self.push(YNode::Scalar {
                text,
                quoted: matches!(style, TScalarStyle::SingleQuoted | TScalarStyle::DoubleQuoted),
                pos,
            }),
            Event::Alias(_) => self.push(YNode::Alias { pos }),
            Event::SequenceStart(..) => self.stack.push(Open::Seq(Vec::new(), pos)),
            Event::MappingStart(..) => self.stack.push(Open::Map(Vec::new(), pos)),
            Event::SequenceEnd | Event::MappingEnd => {
                let node = match self.stack.pop() {
                    Some(Open::Seq(items, pos)) => YNode::Seq { items, pos },
                    Some(Open::Map(children, pos)) => {
                        let mut entries = Vec::with_capacity(children.len() / 2);
                        let mut it = children.into_iter();
                        while let (Some(k), Some(v)) = (it.next(), it.next()) {
                            entries.push((k, v));
                        }
                        YNode::Map { entries, pos }
                    }
                    // The parser never closes what it did not open.
                    None => return,
                };
                self.push(node);
            }
            Event::Nothing | Event::StreamStart | Event::StreamEnd | Event::DocumentStart | Event::DocumentEnd => {}
        }
    }
}

/// Parses `text` into documents; the error is the scanner's message with
/// line and column.
fn parse_yaml(text: &str) -> Result<Vec<YNode>, String> {
    let mut builder = TreeBuilder::default();
    Parser::new_from_str(text)
        .load(&mut builder, true)
        .map_err(|e| format!("{} at line {} column {}", e.info(), e.marker().line(), e.marker().col() + 1))?;
    Ok(builder.docs)
}

/// A failure while typing one value: layout (structure) or value (typing).
enum ValueError {
    Layout(String),
    Value(String),
}

fn is_null_plain(text: &str) -> bool {
    matches!(text, "" | "~" | "null" | "Null" | "NULL")
}

/// rcl's `strtol(value, &end, 0)` accepting the whole text: optional sign,
/// then `0x` hex, leading-`0` octal, or decimal. Out of range is not an
/// integer (rcl then tries a double).
fn parse_c_integer(text: &str) -> Option<i64> {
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
fn scalar_value(text: &str, quoted: bool) -> Result<ParamValue, String> {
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
fn seq_value(items: &[YNode]) -> Result<ParamValue, ValueError> {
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

/// `true` if a node key of a parameter file (`gimbal_controller`, `/**`,
/// `/ns/*`, `/**/gimbal_controller`, …) applies to the node with fully
/// qualified name `node_fqn` (a leading `/` is added to either if missing).
/// `*` matches one name token, `**` any number of tokens, as rclcpp's regex.
#[must_use]
pub fn node_pattern_matches(pattern: &str, node_fqn: &str) -> bool {
    let pattern: Vec<&str> = pattern.trim_start_matches('/').split('/').collect();
    let fqn: Vec<&str> = node_fqn.trim_start_matches('/').split('/').collect();
    match_segments(&pattern, &fqn)
}

fn match_segments(pattern: &[&str], name: &[&str]) -> bool {
    match pattern.split_first() {
        None => name.is_empty(),
        Some((&"**", rest)) => (0..=name.len()).any(|skip| match_segments(rest, &name[skip..])),
        Some((&seg, rest)) => match name.split_first() {
            Some((&first, tail)) => (seg == "*" || seg == first) && match_segments(rest, tail),
            None => false,
        },
    }
}

fn is_name_token(s: &str) -> bool {
    let mut chars = s.chars();
    chars.next().is_some_and(|c| c.is_ascii_alphabetic() || c == '_')
        && chars.all(|c| c.is_ascii_alphanumeric() || c == '_')
}

/// Checks a node key as rcl's `__validate_name` (plus our `**` anywhere).
fn validate_node_key(key: &str) -> Result<(), String> {
    let body = key.strip_prefix('/').unwrap_or(key);
    for seg in body.split('/') {
        if seg == "*" || seg == "**" || is_name_token(seg) {
            continue;
        }
        return Err(if seg.is_empty() {
            "has an empty name segment ('//' or a trailing '/')".to_owned()
        } else {
            format!(
                "segment '{seg}' is not a ROS name token (letters, digits, '_', not starting \
                 with a digit) nor '*' or '**'"
            )
        });
    }
    Ok(())
}

/// A parsed parameter file: the node sections in order of first appearance.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ParamsDocument {
    sections: Vec<(String, ParamSet)>,
}

impl ParamsDocument {
    /// Parses the text of a parameter file; `path_for_errors` only names the
    /// file in messages.
    ///
    /// # Errors
    /// [`ParamFileError::Yaml`], [`ParamFileError::Layout`] or
    /// [`ParamFileError::Value`], naming the file, key, line and value.
    pub fn parse(text: &str, path_for_errors: &Path) -> Result<Self, ParamFileError> {
        let path = path_for_errors;
        let docs = parse_yaml(text).map_err(|message| ParamFileError::Yaml { path: path.to_owned(), message })?;
        let mut doc = Self::default();
        for root in docs {
            match root {
                YNode::Map { entries, .. } => {
                    let mut seen = Vec::new();
                    for (k, v) in entries {
                        doc.node_level(k, v, &mut Vec::new(), &mut seen, path)?;
                    }
                }
                // An empty document (only comments, or `---`).
                YNode::Scalar { ref text, quoted, .. } if !quoted && is_null_plain(text) => {}
                other => {
                    return Err(layout(
                        path,
                        format!(
                            "line {}: the top level must map node names to \
                             `{PARAMS_KEY}: {{...}}`",
                            other.pos().line
                        ),
                    ));
                }
            }
        }
        Ok(doc)
    }

    /// Reads and parses a parameter file.
    ///
    /// # Errors
    /// [`ParamFileError::Io`] if it cannot be read, else as
    /// [`ParamsDocument::parse`].
    pub fn load(path: &Path) -> Result<Self, ParamFileError> {
        let text = fs::read_to_string(path).map_err(|source| ParamFileError::Io { path: path.to_owned(), source })?;
        Self::parse(&text, path)
    }

    /// One key/value at node level: either `ros__parameters` (a section for
    /// the names in `ns`) or one more node-name component.
    fn node_level(
        &mut self,
        key: YNode,
        value: YNode,
        ns: &mut Vec<String>,
        seen: &mut Vec<String>,
        path: &Path,
    ) -> Result<(), ParamFileError> {
        let (key, pos) = scalar_key(key, path)?;
        if seen.contains(&key) {
            return Err(layout(path, format!("line {}: duplicate key '{key}'", pos.line)));
        }
        seen.push(key.clone());
        if key.starts_with(PARAMS_KEY) {
            if ns.is_empty() {
                return Err(layout(
                    path,
                    format!(
                        "line {}: `{PARAMS_KEY}` needs a node name above it \
                         (e.g. `/**:` or `gimbal_controller:`)",
                        pos.line
                    ),
                ));
            }
            let node = ns.join("/");
            validate_node_key(&node).map_err(|m| layout(path, format!("line {}: node name '{node}' {m}", pos.line)))?;
            let mut set = ParamSet::new();
            match value {
                YNode::Map { entries, .. } => flatten(entries, "", &mut set, path)?,
                YNode::Scalar { ref text, quoted, .. } if !quoted && is_null_plain(text) => {}
                other => {
                    return Err(layout(
                        path,
                        format!(
                            "line {}: `{PARAMS_KEY}` of node '{node}' must be a map of \
                             parameters",
                            other.pos().line
                        ),
                    ));
                }
            }
            self.add_section(node, set);
            return Ok(());
        }
        match value {
            YNode::Map { entries, .. } => {
                let component = if ns.is_empty() { key } else { key.trim_start_matches('/').to_owned() };
                ns.push(component);
                let mut inner_seen = Vec::new();
                for (k, v) in entries {
                    self.node_level(k, v, ns, &mut inner_seen, path)?;
                }
                ns.pop();
                Ok(())
            }
            other => Err(layout(
                path,
                format!(
                    "line {}: key '{key}' is outside any `{PARAMS_KEY}`; a node name must hold \
                     `{PARAMS_KEY}: {{...}}` (or nested node names)",
                    other.pos().line
                ),
            )),
        }
    }

    /// Adds a section; a node key seen before is updated in place (rcl keeps
    /// one entry per node key, at its first position).
    fn add_section(&mut self, node: String, params: ParamSet) {
        if let Some((_, existing)) = self.sections.iter_mut().find(|(n, _)| *n == node) {
            existing.merge(params);
        } else {
            self.sections.push((node, params));
        }
    }

    /// Adds all sections of `later` (e.g. the next `--params-file`), later
    /// values winning, with rcl's one-entry-per-node-key order.
    pub fn merge(&mut self, later: ParamsDocument) {
        for (node, params) in later.sections {
            self.add_section(node, params);
        }
    }

    /// The node keys as written (nested keys joined with `/`), in order.
    #[must_use]
    pub fn node_names(&self) -> Vec<String> {
        self.sections.iter().map(|(n, _)| n.clone()).collect()
    }

    /// The sections: node key and its flattened parameters, in order.
    pub fn sections(&self) -> impl Iterator<Item = (&str, &ParamSet)> {
        self.sections.iter().map(|(n, p)| (n.as_str(), p))
    }

    /// The parameters that apply to `node_fqn` (e.g. `/gimbal_controller` or
    /// `/ns/gimbal_controller`; a missing leading `/` is added): every
    /// matching section merged in order, later winning.
    #[must_use]
    pub fn for_node(&self, node_fqn: &str) -> ParamSet {
        let mut out = ParamSet::new();
        for (pattern, params) in &self.sections {
            if node_pattern_matches(pattern, node_fqn) {
                out.merge(params.clone());
            }
        }
        out
    }
}

fn layout(path: &Path, message: String) -> ParamFileError {
    ParamFileError::Layout { path: path.to_owned(), message }
}

fn scalar_key(key: YNode, path: &Path) -> Result<(String, Pos), ParamFileError> {
    match key {
        YNode::Scalar { text, pos, .. } if !text.is_empty() => Ok((text, pos)),
        YNode::Scalar { pos, .. } => Err(layout(path, format!("line {}: empty key", pos.line))),
        other => Err(layout(
            path,
            format!("line {}: a key must be a plain name, not a sequence, map or alias", other.pos().line),
        )),
    }
}

/// Flattens a `ros__parameters` map: nested maps join with `.`.
fn flatten(entries: Vec<(YNode, YNode)>, prefix: &str, out: &mut ParamSet, path: &Path) -> Result<(), ParamFileError> {
    for (k, v) in entries {
        let (key, key_pos) = scalar_key(k, path)?;
        let name = if prefix.is_empty() { key } else { format!("{prefix}.{key}") };
        let value_err = |message: String| ParamFileError::Value { path: path.to_owned(), name: name.clone(), message };
        let value = match v {
            YNode::Map { entries, .. } => {
                flatten(entries, &name, out, path)?;
                continue;
            }
            // The key's line: an empty value's mark is already on the next line.
            YNode::Scalar { text, quoted, .. } => {
                scalar_value(&text, quoted).map_err(|m| value_err(format!("line {}: {m}", key_pos.line)))?
            }
            YNode::Seq { items, .. } => seq_value(&items).map_err(|e| match e {
                ValueError::Value(m) => value_err(format!("line {}: {m}", key_pos.line)),
                ValueError::Layout(m) => layout(path, format!("line {}: parameter '{name}': {m}", key_pos.line)),
            })?,
            YNode::Alias { pos } => {
                return Err(layout(
                    path,
                    format!(
                        "line {}: parameter '{name}': YAML aliases are not supported \
                         (rcl rejects them too)",
                        pos.line
                    ),
                ));
            }
        };
        if out.insert(name.clone(), value).is_some() {
            return Err(layout(path, format!("line {}: parameter '{name}' is given twice", key_pos.line)));
        }
    }
    Ok(())
}

/// Parses a ROS 2 parameter YAML text and returns the parameters for the node
/// `node_fqn` (see the module docs for matching and typing).
///
/// # Errors
/// As [`ParamsDocument::parse`].
pub fn parse_ros_params_yaml(text: &str, path_for_errors: &Path, node_fqn: &str) -> Result<ParamSet, ParamFileError> {
    Ok(ParamsDocument::parse(text, path_for_errors)?.for_node(node_fqn))
}

/// Reads a ROS 2 parameter file and returns the parameters for `node_fqn`.
///
/// # Errors
/// As [`ParamsDocument::load`].
pub fn load_ros_params_file(path: &Path, node_fqn: &str) -> Result<ParamSet, ParamFileError> {
    Ok(ParamsDocument::load(path)?.for_node(node_fqn))
}

/// Reads several parameter files (in `--params-file` order) as rcl does and
/// returns the parameters for `node_fqn`.
///
/// # Errors
/// The first file's error.
pub fn load_ros_params_files<P: AsRef<Path>>(paths: &[P], node_fqn: &str) -> Result<ParamSet, ParamFileError> {
    let mut doc = ParamsDocument::default();
    for p in paths {
        doc.merge(ParamsDocument::load(p.as_ref())?);
    }
    Ok(doc.for_node(node_fqn))
}

/// The node keys of a parameter file, as written (nested keys joined with
/// `/`), in order: e.g. `["gimbal_controller", "gimbal_sim"]`.
///
/// # Errors
/// As [`ParamsDocument::parse`].
pub fn list_nodes_in_params_yaml(text: &str, path_for_errors: &Path) -> Result<Vec<String>, ParamFileError> {
    Ok(ParamsDocument::parse(text, path_for_errors)?.node_names())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn p() -> &'static Path {
        Path::new("test.yaml")
    }

    fn parse(text: &str, node: &str) -> ParamSet {
        match parse_ros_params_yaml(text, p(), node) {
            Ok(set) => set,
            Err(e) => panic!("unexpected error: {e}"),
        }
    }

    fn err(text: &str) -> String {
        match ParamsDocument::parse(text, p()) {
            Ok(doc) => panic!("expected an error, got {doc:?}"),
            Err(e) => e.to_string(),
        }
    }

    #[test]
    fn nested_maps_flatten_to_dotted_names() {
        let set = parse(
            "gimbal_controller:\n  ros__parameters:\n    rate_hz: 1000.0\n    fsmc:\n      \
             c: [10.0, 10.0, 10.0]\n      fuzzy:\n        phi: 0.5\n",
            "/gimbal_controller",
        );
        assert_eq!(set.get("rate_hz"), Some(&ParamValue::Double(1000.0)));
        assert_eq!(set.get("fsmc.c"), Some(&ParamValue::DoubleArray(vec![10.0; 3])));
        assert_eq!(set.get("fsmc.fuzzy.phi"), Some(&ParamValue::Double(0.5)));
        assert_eq!(set.len(), 3);
    }

    #[test]
    fn wildcard_applies_to_every_node() {
        let text = "/**:\n  ros__parameters:\n    use_sim_time: true\n";
        for node in ["/gimbal_controller", "/a/b/gimbal_sim", "gimbal_sim"] {
            assert_eq!(parse(text, node).get("use_sim_time"), Some(&ParamValue::Bool(true)), "{node}");
        }
    }

    #[test]
    fn leading_slash_and_bare_node_names_both_match() {
        let text = "/gimbal_controller:\n  ros__parameters: {a: 1}\n\
                    gimbal_controller2:\n  ros__parameters: {b: 2}\n";
        assert_eq!(parse(text, "/gimbal_controller").len(), 1);
        assert_eq!(parse(text, "/gimbal_controller2").get("b"), Some(&ParamValue::Integer(2)));
    }

    #[test]
    fn namespace_qualified_node_matches_only_in_that_namespace() {
        let text = "/robot/gimbal_controller:\n  ros__parameters: {a: 1}\n";
        assert_eq!(parse(text, "/robot/gimbal_controller").len(), 1);
        assert!(parse(text, "/gimbal_controller").is_empty());
        assert!(parse(text, "/other/gimbal_controller").is_empty());
    }

    #[test]
    fn nested_node_keys_form_the_namespace() {
        let text = "robot:\n  gimbal_sim:\n    ros__parameters: {seed: 7}\n";
        assert_eq!(parse(text, "/robot/gimbal_sim").get("seed"), Some(&ParamValue::Integer(7)));
        assert!(parse(text, "/gimbal_sim").is_empty());
        assert_eq!(list_nodes_in_params_yaml(text, p()).ok(), Some(vec!["robot/gimbal_sim".to_owned()]));
    }

    #[test]
    fn namespace_wildcards_match() {
        let text = "/ns/*:\n  ros__parameters: {one: 1}\n\
                    /ns/**:\n  ros__parameters: {many: 2}\n\
                    /**/gimbal_sim:\n  ros__parameters: {sim: 3}\n";
        let direct = parse(text, "/ns/gimbal_sim");
        assert_eq!(direct.len(), 3);
        let deep = parse(text, "/ns/deep/gimbal_sim");
        assert!(!deep.contains("one"));
        assert!(deep.contains("many") && deep.contains("sim"));
        let other = parse(text, "/gimbal_sim");
        assert_eq!(other.names().collect::<Vec<_>>(), vec!["sim"]);
    }

    #[test]
    fn non_matching_node_is_ignored() {
        let text = "gimbal_sim:\n  ros__parameters:\n    seed: 1\n";
        assert!(parse(text, "/gimbal_controller").is_empty());
    }

    #[test]
    fn sections_apply_in_file_order_later_wins() {
        let specific_last = "/**:\n  ros__parameters: {x: 1}\n\
                             gimbal_controller:\n  ros__parameters: {x: 2}\n";
        assert_eq!(parse(specific_last, "/gimbal_controller").get("x"), Some(&ParamValue::Integer(2)));
        let wildcard_last = "gimbal_controller:\n  ros__parameters: {x: 2}\n\
                             /**:\n  ros__parameters: {x: 1}\n";
        assert_eq!(parse(wildcard_last, "/gimbal_controller").get("x"), Some(&ParamValue::Integer(1)));
    }

    #[test]
    fn later_file_updates_the_first_section_of_a_node_key() {
        let mut doc = ParamsDocument::parse(
            "/**:\n  ros__parameters: {x: 1}\ngimbal_controller:\n  ros__parameters: {x: 2}\n",
            p(),
        )
        .unwrap_or_default();
        let later = ParamsDocument::parse("/**:\n  ros__parameters: {x: 3, y: 4}\n", p()).unwrap_or_default();
        doc.merge(later);
        let set = doc.for_node("/gimbal_controller");
        // As rcl: `/**` keeps its first position, so the node section still wins.
        assert_eq!(set.get("x"), Some(&ParamValue::Integer(2)));
        assert_eq!(set.get("y"), Some(&ParamValue::Integer(4)));
    }

    #[test]
    fn both_nodes_listed_from_one_file() {
        let text = "gimbal_controller:\n  ros__parameters: {a: 1}\n\
                    gimbal_sim:\n  ros__parameters: {b: 2}\n";
        assert_eq!(
            list_nodes_in_params_yaml(text, p()).ok(),
            Some(vec!["gimbal_controller".to_owned(), "gimbal_sim".to_owned()])
        );
    }

    #[test]
    fn scalar_types_follow_rcl() {
        let set = parse(
            "n:\n  ros__parameters:\n    i: 500\n    d: 0.5\n    e: 1e-3\n    b: true\n    \
             y: yes\n    off: off\n    s: hello\n    q: '500'\n    h: 0x10\n    o: 010\n    \
             neg: -3\n    inf: .inf\n    nan: .nan\n",
            "/n",
        );
        assert_eq!(set.get("i"), Some(&ParamValue::Integer(500)));
        assert_eq!(set.get("d"), Some(&ParamValue::Double(0.5)));
        assert_eq!(set.get("e"), Some(&ParamValue::Double(1e-3)));
        assert_eq!(set.get("b"), Some(&ParamValue::Bool(true)));
        assert_eq!(set.get("y"), Some(&ParamValue::Bool(true)));
        assert_eq!(set.get("off"), Some(&ParamValue::Bool(false)));
        assert_eq!(set.get("s"), Some(&ParamValue::String("hello".into())));
        assert_eq!(set.get("q"), Some(&ParamValue::String("500".into())));
        assert_eq!(set.get("h"), Some(&ParamValue::Integer(16)));
        assert_eq!(set.get("o"), Some(&ParamValue::Integer(8)));
        assert_eq!(set.get("neg"), Some(&ParamValue::Integer(-3)));
        assert_eq!(set.get("inf"), Some(&ParamValue::Double(f64::INFINITY)));
        assert!(matches!(set.get("nan"), Some(ParamValue::Double(x)) if x.is_nan()));
    }

    #[test]
    fn sequences_become_typed_arrays() {
        let set = parse(
            "n:\n  ros__parameters:\n    ints: [1, 2]\n    mixed: [1, 2.5]\n    \
             names: [azimuth_joint, roll_joint]\n    flags: [true, false]\n    \
             block:\n      - 1.0\n      - 2.0\n",
            "/n",
        );
        assert_eq!(set.get("ints"), Some(&ParamValue::IntegerArray(vec![1, 2])));
        assert_eq!(set.get("mixed"), Some(&ParamValue::DoubleArray(vec![1.0, 2.5])));
        assert_eq!(set.get("names"), Some(&ParamValue::StringArray(vec!["azimuth_joint".into(), "roll_joint".into()])));
        assert_eq!(set.get("flags"), Some(&ParamValue::BoolArray(vec![true, false])));
        assert_eq!(set.get("block"), Some(&ParamValue::DoubleArray(vec![1.0, 2.0])));
    }

    #[test]
    fn empty_sequence_is_an_error_naming_the_key() {
        let e = err("n:\n  ros__parameters:\n    fsmc:\n      c: []\n");
        assert!(e.contains("test.yaml") && e.contains("'fsmc.c'") && e.contains("empty"), "{e}");
        assert!(e.contains("line 4"), "{e}");
    }

    #[test]
    fn mixed_string_and_number_sequence_is_an_error() {
        let e = err("n:\n  ros__parameters:\n    joints: [a, 2]\n");
        assert!(e.contains("'joints'") && e.contains("integer and string"), "{e}");
    }

    #[test]
    fn sequence_of_maps_is_a_layout_error_naming_the_key() {
        let e = err("n:\n  ros__parameters:\n    gains:\n      - {kp: 1}\n");
        assert!(e.contains("'gains'") && e.contains("map"), "{e}");
        let e = err("n:\n  ros__parameters:\n    m: [[1, 2], [3]]\n");
        assert!(e.contains("'m'") && e.contains("sequence"), "{e}");
    }

    #[test]
    fn null_value_is_an_error_naming_the_key() {
        let e = err("n:\n  ros__parameters:\n    rate_hz:\n    x: 1\n");
        assert!(e.contains("'rate_hz'") && e.contains("no value"), "{e}");
    }

    #[test]
    fn malformed_yaml_error_has_file_and_line() {
        let e = err("n:\n  ros__parameters:\n    c: [1, 2\n    d: 3\n  e: : :\n");
        assert!(e.starts_with("test.yaml: invalid YAML:"), "{e}");
        assert!(e.contains("line "), "{e}");
        let bad_indent = err("n:\n  ros__parameters:\n    a: 1\n   b: 2\n");
        assert!(bad_indent.contains("line 4"), "{bad_indent}");
    }

    #[test]
    fn value_outside_ros_parameters_is_a_layout_error() {
        let e = err("gimbal_controller:\n  rate_hz: 5\n");
        assert!(e.contains("'rate_hz'") && e.contains("line 2"), "{e}");
        let e = err("ros__parameters:\n  a: 1\n");
        assert!(e.contains("node name"), "{e}");
        let e = err("- a\n- b\n");
        assert!(e.contains("top level"), "{e}");
    }

    #[test]
    fn duplicate_keys_are_errors() {
        let e = err("n:\n  ros__parameters:\n    a: 1\n    a: 2\n");
        assert!(e.contains("'a'") && e.contains("line 4"), "{e}");
        let e = err("n:\n  ros__parameters: {a: 1}\nn:\n  ros__parameters: {b: 1}\n");
        assert!(e.contains("duplicate key 'n'"), "{e}");
    }

    #[test]
    fn invalid_node_key_is_rejected() {
        let e = err("9lives:\n  ros__parameters: {a: 1}\n");
        assert!(e.contains("'9lives'"), "{e}");
    }

    #[test]
    fn aliases_are_rejected() {
        let e = err("n:\n  ros__parameters:\n    a: &x 1\n    b: *x\n");
        assert!(e.contains("'b'") && e.contains("alias"), "{e}");
    }

    #[test]
    fn empty_file_and_empty_section_are_fine() {
        assert!(parse("", "/n").is_empty());
        assert!(parse("# only a comment\n", "/n").is_empty());
        assert!(parse("n:\n  ros__parameters: {}\n", "/n").is_empty());
        assert!(parse("n:\n  ros__parameters:\n", "/n").is_empty());
    }

    #[test]
    fn missing_file_is_an_io_error_naming_it() {
        let e = load_ros_params_file(Path::new("/nonexistent/dir/params.yaml"), "/n");
        match e {
            Err(ParamFileError::Io { path, .. }) => {
                assert_eq!(path, Path::new("/nonexistent/dir/params.yaml"));
            }
            other => panic!("expected Io error, got {other:?}"),
        }
    }

    #[test]
    fn shipped_default_params_file_parses_for_both_nodes() {
        let path = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../../params/default.yaml"));
        let doc = match ParamsDocument::load(path) {
            Ok(doc) => doc,
            Err(e) => panic!("{e}"),
        };
        let nodes = doc.node_names();
        // Keyed to match the nodes in any namespace.
        assert!(nodes.iter().any(|n| n == "/**/gimbal_controller"), "{nodes:?}");
        assert!(nodes.iter().any(|n| n == "/**/gimbal_sim"), "{nodes:?}");
        assert!(!doc.for_node("/gimbal_controller").is_empty());
        assert!(!doc.for_node("/gimbal_sim").is_empty());
        assert_eq!(doc.for_node("/uav1/gimbal/gimbal_controller"), doc.for_node("/gimbal_controller"));
    }

    #[test]
    fn literal_parsing_matches_rcl() {
        assert_eq!(parse_param_literal("500"), Ok(ParamValue::Integer(500)));
        assert_eq!(parse_param_literal("0.5"), Ok(ParamValue::Double(0.5)));
        assert_eq!(parse_param_literal("true"), Ok(ParamValue::Bool(true)));
        assert_eq!(parse_param_literal("[1, 2.5]"), Ok(ParamValue::DoubleArray(vec![1.0, 2.5])));
        assert_eq!(parse_param_literal("[a, b]"), Ok(ParamValue::StringArray(vec!["a".into(), "b".into()])));
        assert_eq!(parse_param_literal("'500'"), Ok(ParamValue::String("500".into())));
        assert_eq!(parse_param_literal("fsmc"), Ok(ParamValue::String("fsmc".into())));
        assert_eq!(parse_param_literal("''"), Ok(ParamValue::String(String::new())));
        assert_eq!(parse_param_literal("hello world"), Ok(ParamValue::String("hello world".into())));
        assert_eq!(parse_param_literal("-1e3"), Ok(ParamValue::Double(-1000.0)));
    }

    #[test]
    fn literal_errors() {
        assert!(parse_param_literal("").is_err());
        assert!(parse_param_literal("{a: 1}").is_err());
        assert!(parse_param_literal("[]").is_err());
        assert!(parse_param_literal("[1, a]").is_err());
        assert!(parse_param_literal("[1, [2]]").is_err());
        assert!(parse_param_literal("[1, 2").is_err());
    }

    #[test]
    fn c_integer_rules() {
        assert_eq!(parse_c_integer("0"), Some(0));
        assert_eq!(parse_c_integer("-0x1F"), Some(-31));
        assert_eq!(parse_c_integer("+7"), Some(7));
        assert_eq!(parse_c_integer("-9223372036854775808"), Some(i64::MIN));
        assert_eq!(parse_c_integer("9223372036854775808"), None);
        assert_eq!(parse_c_integer("08"), None);
        assert_eq!(parse_c_integer("1.0"), None);
        assert_eq!(parse_c_integer("-"), None);
        assert_eq!(parse_c_integer("0x"), None);
    }

    #[test]
    fn pattern_matching() {
        assert!(node_pattern_matches("/**", "/a"));
        assert!(node_pattern_matches("/**", "/a/b/c"));
        assert!(node_pattern_matches("a", "/a"));
        assert!(node_pattern_matches("/a", "a"));
        assert!(!node_pattern_matches("/a", "/ns/a"));
        assert!(node_pattern_matches("/ns/*", "/ns/a"));
        assert!(!node_pattern_matches("/ns/*", "/ns/x/a"));
        assert!(node_pattern_matches("/**/a", "/a"));
        assert!(node_pattern_matches("/**/a", "/x/y/a"));
        assert!(!node_pattern_matches("/**/a", "/x/y/b"));
        assert!(node_pattern_matches("/**/*", "/b"));
    }
}
