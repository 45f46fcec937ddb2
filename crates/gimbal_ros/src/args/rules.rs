//! The rules of a `--ros-args` section: remap rules (`-r`), parameter rules
//! (`-p`) and log levels.

use log::LevelFilter;

use gimbal_core::params::{ParamValue, parse_param_literal};

use super::names::{check_remap_name, is_lexer_token, validate_namespace, validate_node_name};

/// Which names a remap rule applies to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum RuleKind {
    Topic,
    Service,
    Both,
}

pub(super) fn split_rule_kind(from: &str) -> (RuleKind, &str) {
    if let Some(rest) = from.strip_prefix("rostopic://") {
        (RuleKind::Topic, rest)
    } else if let Some(rest) = from.strip_prefix("rosservice://") {
        (RuleKind::Service, rest)
    } else {
        (RuleKind::Both, from)
    }
}

/// One parsed `-r` rule before node targeting is resolved.
pub(super) enum Rule {
    Node(Option<String>, String),
    Namespace(Option<String>, String),
    Name(Option<String>, String, String),
}

/// Splits an optional `node:` prefix off the left side of a rule (never the
/// colon of `rostopic://`).
pub(super) fn split_node_prefix(lhs: &str) -> Result<(Option<String>, &str), String> {
    if lhs.starts_with("rostopic://") || lhs.starts_with("rosservice://") {
        return Ok((None, lhs));
    }
    match lhs.split_once(':') {
        None => Ok((None, lhs)),
        Some((node, rest)) => {
            if !is_lexer_token(node) {
                return Err(format!(
                    "node prefix '{node}' is not a valid node name (letters, digits, '_', not \
                     starting with a digit)"
                ));
            }
            Ok((Some(node.to_owned()), rest))
        }
    }
}

pub(super) fn parse_remap(value: &str) -> Result<Rule, String> {
    let Some((lhs, rhs)) = value.split_once(":=") else {
        return Err("expected from:=to".into());
    };
    if lhs.is_empty() {
        return Err("the name before ':=' is empty".into());
    }
    if rhs.is_empty() {
        return Err("the name after ':=' is empty".into());
    }
    let (target, from) = split_node_prefix(lhs)?;
    match from {
        "" => Err("the name after the node prefix is empty".into()),
        "__node" | "__name" => {
            if !is_lexer_token(rhs) {
                return Err(format!(
                    "'{rhs}' is not a valid node name (letters, digits, '_', not starting with a \
                     digit, no '__')"
                ));
            }
            validate_node_name(rhs)?;
            Ok(Rule::Node(target, rhs.to_owned()))
        }
        "__ns" => {
            validate_namespace(rhs)?;
            Ok(Rule::Namespace(target, rhs.to_owned()))
        }
        _ => {
            let (_, name) = split_rule_kind(from);
            check_remap_name(name).map_err(|e| format!("'{from}': {e}"))?;
            check_remap_name(rhs).map_err(|e| format!("'{rhs}': {e}"))?;
            Ok(Rule::Name(target, from.to_owned(), rhs.to_owned()))
        }
    }
}

pub(super) fn parse_param_rule(value: &str) -> Result<(Option<String>, String, ParamValue), String> {
    let Some((lhs, yaml)) = value.split_once(":=") else {
        return Err("expected name:=value".into());
    };
    let (target, name) = match lhs.split_once(':') {
        Some((node, name)) => {
            if !is_lexer_token(node) {
                return Err(format!("node prefix '{node}' is not a valid node name"));
            }
            (Some(node.to_owned()), name)
        }
        None => (None, lhs),
    };
    if name.is_empty() {
        return Err("the parameter name is empty".into());
    }
    if let Some(bad) = name.split('.').find(|t| !is_lexer_token(t)) {
        return Err(format!(
            "'{name}' is not a parameter name: '{bad}' is not a token (tokens are a letter or \
             '_' then letters, digits, '_', joined by '.')"
        ));
    }
    let v = parse_param_literal(yaml)?;
    Ok((target, name.to_owned(), v))
}

pub(super) fn parse_level(text: &str) -> Option<LevelFilter> {
    match text.to_ascii_lowercase().as_str() {
        "debug" => Some(LevelFilter::Debug),
        "info" => Some(LevelFilter::Info),
        "warn" => Some(LevelFilter::Warn),
        // `log` has no level above error.
        "error" | "fatal" => Some(LevelFilter::Error),
        _ => None,
    }
}
