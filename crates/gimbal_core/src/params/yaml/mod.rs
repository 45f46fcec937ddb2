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

use crate::params::ParamSet;

mod scalar;
mod tree;

pub use scalar::parse_param_literal;
use scalar::{ValueError, is_null_plain, scalar_value, seq_value};
use tree::{Pos, YNode, parse_yaml};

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
mod tests;
