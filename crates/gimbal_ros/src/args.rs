//! The standard ROS 2 command line (`--ros-args … --`), parsed as rcl does,
//! and ROS name resolution with remapping. Pure parsing: no `ros2_client`.
//!
//! ```
//! use gimbal_ros::args::parse_command_line;
//!
//! let argv = ["--verbose", "--ros-args", "-r", "__ns:=/robot", "-r", "imu:=/sensors/imu",
//!             "-p", "rate_hz:=500", "--", "extra"];
//! let cl = parse_command_line(argv.map(String::from), "gimbal_controller").unwrap();
//! assert_eq!(cl.user_args, ["--verbose", "extra"]);
//! let ns = cl.ros.namespace_or_root();
//! assert_eq!(ns, "/robot");
//! assert_eq!(cl.ros.resolve_name("imu", "gimbal_controller", ns).unwrap(), "/sensors/imu");
//! assert_eq!(cl.ros.resolve_name("~/state", "gimbal_controller", ns).unwrap(),
//!            "/robot/gimbal_controller/state");
//! ```
//!
//! # Behaviour (rcl's `arguments.c`, `remap.c`, `expand_topic_name.c`)
//!
//! - Everything outside `--ros-args … [--]` sections is the program's own
//!   (returned in [`CommandLine::user_args`], in order); there may be several
//!   sections; `--ros-args` inside a section is ignored.
//! - Remap rules (`-r`/`--remap`): `[node:]from:=to`, `[node:]__node:=name`
//!   (alias `__name`), `[node:]__ns:=/ns`, and `rostopic://`/`rosservice://`
//!   prefixes on `from` limiting a rule to topics or services. Wildcards and
//!   back-references are refused (rcl has not implemented them either). For
//!   the node name and namespace, and for each remapped name, the **first**
//!   matching rule wins, as in rcl. A `node:` prefix makes `__node` apply only
//!   to a node created under that name, `__ns` and name remaps only to a node
//!   whose (possibly remapped) name it is.
//! - `-p`/`--param [node:]name:=value`: the value is YAML, typed as in
//!   parameter files ([`parse_param_literal`]). A `node:` prefix applies it
//!   only to that node name. (rclcpp compares the prefix with the fully
//!   qualified name `/node`, so in rclcpp a prefixed `-p` never reaches a node
//!   inside a namespace; we compare with the node's name, which is what the
//!   prefix is meant to say.)
//! - `--params-file FILE` (repeatable): paths are only stored;
//!   [`RosArgs::load_parameter_overrides`] loads them once the node's name is
//!   known.
//! - `--log-level LEVEL` or `--log-level logger:=LEVEL`, LEVEL one of debug,
//!   info, warn, error, fatal (any case; fatal maps to `LevelFilter::Error`);
//!   the last plain one wins.
//! - `--enable-`/`--disable-` `rosout-logs`, `stdout-logs`,
//!   `external-lib-logs`; `--log-config-file FILE`, `--log-file-name NAME`,
//!   `-e`/`--enclave /PATH`: accepted and stored.
//! - Anything else inside a section, a flag without its value, or a malformed
//!   value is an [`ArgsError`] naming the argument and the value (rclcpp
//!   refuses unknown ROS arguments too).

use std::path::{Path, PathBuf};

use log::LevelFilter;

use gimbal_core::params::{ParamFileError, ParamSet, ParamValue, ParamsDocument, parse_param_literal};

/// Why a command line or a name was refused. Messages name the argument and
/// the value.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ArgsError {
    /// An argument inside `--ros-args` that ROS 2 does not define.
    #[error("unknown ROS argument '{arg}' (after --ros-args; end the ROS section with '--')")]
    UnknownArgument {
        /// The argument as given.
        arg: String,
    },
    /// A flag that takes a value was last.
    #[error("ROS argument '{flag}' needs a value")]
    MissingValue {
        /// The flag, e.g. `-r`.
        flag: String,
    },
    /// A malformed remap rule.
    #[error("invalid remap rule '{flag} {value}': {reason}")]
    InvalidRemap {
        /// `-r` or `--remap`.
        flag: String,
        /// The rule as given.
        value: String,
        /// What is wrong.
        reason: String,
    },
    /// A malformed parameter rule.
    #[error("invalid parameter rule '{flag} {value}': {reason}")]
    InvalidParam {
        /// `-p` or `--param`.
        flag: String,
        /// The rule as given.
        value: String,
        /// What is wrong.
        reason: String,
    },
    /// An unknown log level.
    #[error(
        "invalid log level '{flag} {value}': expected debug, info, warn, error or fatal \
         (any case), optionally as logger_name:=level"
    )]
    InvalidLogLevel {
        /// `--log-level`.
        flag: String,
        /// The value as given.
        value: String,
    },
    /// Any other malformed flag value (e.g. an enclave not starting with '/').
    #[error("invalid value for '{flag}': '{value}': {reason}")]
    InvalidValue {
        /// The flag.
        flag: String,
        /// The value as given.
        value: String,
        /// What is wrong.
        reason: String,
    },
    /// A node name, namespace or topic/service name that breaks the ROS 2
    /// naming rules.
    #[error("invalid ROS name '{name}': {reason}")]
    InvalidName {
        /// The name.
        name: String,
        /// Which rule it breaks.
        reason: String,
    },
}

/// What the `--ros-args` sections say, already resolved for this node
/// (targeted rules for other nodes are dropped).
#[derive(Debug, Clone, PartialEq)]
pub struct RosArgs {
    /// The node name from `-r __node:=name`, if remapped.
    pub node_name: Option<String>,
    /// The namespace from `-r __ns:=/ns` (absolute), if remapped.
    pub namespace: Option<String>,
    /// Topic/service remap rules `(from, to)` that apply to this node, in
    /// order (first match wins). `from` keeps a `rostopic://` or
    /// `rosservice://` prefix if one was given; node prefixes are removed.
    pub remaps: Vec<(String, String)>,
    /// `-p` overrides that apply to this node, in order (later wins).
    pub params: Vec<(String, ParamValue)>,
    /// `--params-file` paths, in order.
    pub params_files: Vec<PathBuf>,
    /// `--log-level LEVEL` (last wins).
    pub log_level: Option<LevelFilter>,
    /// `--log-level logger:=LEVEL`, in order.
    pub logger_levels: Vec<(String, LevelFilter)>,
    /// Log to `/rosout` (default true).
    pub rosout_logs: bool,
    /// Log to the console (default true).
    pub stdout_logs: bool,
    /// Let the external logging library log (default true; accepted, unused).
    pub external_lib_logs: bool,
    /// `--log-config-file FILE` (accepted, unused).
    pub log_config_file: Option<PathBuf>,
    /// `--log-file-name NAME` (accepted, unused).
    pub log_file_name: Option<String>,
    /// `-e`/`--enclave` security enclave (accepted, unused).
    pub enclave: Option<String>,
}

impl Default for RosArgs {
    fn default() -> Self {
        Self {
            node_name: None,
            namespace: None,
            remaps: Vec::new(),
            params: Vec::new(),
            params_files: Vec::new(),
            log_level: None,
            logger_levels: Vec::new(),
            rosout_logs: true,
            stdout_logs: true,
            external_lib_logs: true,
            log_config_file: None,
            log_file_name: None,
            enclave: None,
        }
    }
}

/// A command line split into the program's own arguments and the ROS ones.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct CommandLine {
    /// Arguments outside `--ros-args` sections, in order (without argv\[0\]).
    pub user_args: Vec<String>,
    /// The ROS arguments, resolved for this node.
    pub ros: RosArgs,
}

/// Which names a remap rule applies to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum RuleKind {
    Topic,
    Service,
    Both,
}

fn split_rule_kind(from: &str) -> (RuleKind, &str) {
    if let Some(rest) = from.strip_prefix("rostopic://") {
        (RuleKind::Topic, rest)
    } else if let Some(rest) = from.strip_prefix("rosservice://") {
        (RuleKind::Service, rest)
    } else {
        (RuleKind::Both, from)
    }
}

/// One parsed `-r` rule before node targeting is resolved.
enum Rule {
    Node(Option<String>, String),
    Namespace(Option<String>, String),
    Name(Option<String>, String, String),
}

/// A name token as rcl's lexer reads it: a letter or `_` first, then letters,
/// digits and `_`, never two `_` in a row.
fn is_lexer_token(s: &str) -> bool {
    let mut chars = s.chars();
    chars.next().is_some_and(|c| c.is_ascii_alphabetic() || c == '_')
        && chars.all(|c| c.is_ascii_alphanumeric() || c == '_')
        && !s.contains("__")
}

/// rmw's node-name rule: letters, digits, `_`; not empty, not starting with a
/// digit, at most 255 characters.
fn validate_node_name(name: &str) -> Result<(), String> {
    if name.is_empty() {
        return Err("a node name must not be empty".into());
    }
    if name.len() > 255 {
        return Err("a node name must be at most 255 characters".into());
    }
    if let Some(c) = name.chars().find(|c| !(c.is_ascii_alphanumeric() || *c == '_')) {
        return Err(format!("a node name may only contain letters, digits and '_' (found '{c}')"));
    }
    if name.starts_with(|c: char| c.is_ascii_digit()) {
        return Err("a node name must not start with a digit".into());
    }
    Ok(())
}

/// Checks the tokens of an absolute name (namespace or fully qualified name)
/// after the leading `/`.
fn validate_absolute_tokens(body: &str, what: &str) -> Result<(), String> {
    for token in body.split('/') {
        if token.is_empty() {
            return Err(format!("a {what} must not contain '//' or end with '/'"));
        }
        if let Some(c) = token.chars().find(|c| !(c.is_ascii_alphanumeric() || *c == '_')) {
            return Err(format!("a {what} may only contain letters, digits, '_' and '/' (found '{c}')"));
        }
        if token.starts_with(|c: char| c.is_ascii_digit()) {
            return Err(format!("a {what} token must not start with a digit ('{token}')"));
        }
    }
    Ok(())
}

/// rmw's namespace rule: absolute; `/` alone or `/tok(/tok)*`.
fn validate_namespace(ns: &str) -> Result<(), String> {
    let Some(body) = ns.strip_prefix('/') else {
        return Err("a namespace must be absolute (start with '/')".into());
    };
    if body.is_empty() {
        return Ok(());
    }
    validate_absolute_tokens(body, "namespace")
}

/// rmw's fully-qualified topic name rule.
fn validate_full_name(name: &str) -> Result<(), String> {
    match name.strip_prefix('/') {
        Some(body) if !body.is_empty() => validate_absolute_tokens(body, "name"),
        _ => Err("a fully qualified name must be '/' followed by at least one token".into()),
    }
}

/// rcl's rule for a topic or service name as a node writes it (relative,
/// private `~/…`, or absolute; `{node}`, `{ns}`, `{namespace}` substitutions).
fn validate_topic_name(name: &str) -> Result<(), String> {
    if name.is_empty() {
        return Err("a name must not be empty".into());
    }
    if name.ends_with('/') {
        return Err("a name must not end with '/'".into());
    }
    if name.contains("//") {
        return Err("a name must not contain '//'".into());
    }
    let mut in_braces = false;
    let mut token_start = true;
    for (i, c) in name.char_indices() {
        match c {
            '~' => {
                if i != 0 || !(name.len() == 1 || name[1..].starts_with('/')) {
                    return Err("'~' is only allowed first, as '~' or '~/…'".into());
                }
            }
            '{' if !in_braces => in_braces = true,
            '}' if in_braces => in_braces = false,
            '{' | '}' => return Err("unbalanced '{' '}' substitution".into()),
            '/' if !in_braces => {
                token_start = true;
                continue;
            }
            c if c.is_ascii_alphanumeric() || c == '_' => {
                if token_start && !in_braces && c.is_ascii_digit() {
                    return Err("a name token must not start with a digit".into());
                }
            }
            c => {
                return Err(format!(
                    "a name may only contain letters, digits, '_', '/', a leading '~' and \
                     {{substitutions}} (found '{c}')"
                ));
            }
        }
        token_start = false;
    }
    if in_braces {
        return Err("unbalanced '{' '}' substitution".into());
    }
    Ok(())
}

fn join_ns(ns: &str, rest: &str) -> String {
    if ns == "/" { format!("/{rest}") } else { format!("{ns}/{rest}") }
}

/// rcl's `rcl_expand_topic_name`: substitutions, then `~` → `ns/node`, then
/// relative → `ns/name`; the result must be a valid fully qualified name.
fn expand_name(name: &str, node: &str, ns: &str) -> Result<String, String> {
    validate_topic_name(name)?;
    let mut out = String::with_capacity(name.len() + ns.len() + node.len());
    let mut rest = name;
    while let Some(open) = rest.find('{') {
        out.push_str(&rest[..open]);
        let after = &rest[open + 1..];
        let close = after.find('}').ok_or("unbalanced '{' '}' substitution")?;
        match &after[..close] {
            "node" => out.push_str(node),
            "ns" | "namespace" => out.push_str(ns),
            other => {
                return Err(format!("unknown substitution '{{{other}}}' (known: {{node}}, {{ns}}, {{namespace}})"));
            }
        }
        rest = &after[close + 1..];
    }
    out.push_str(rest);
    let expanded = if let Some(after_tilde) = out.strip_prefix('~') {
        format!("{}{after_tilde}", join_ns(ns, node))
    } else if out.starts_with('/') {
        out
    } else {
        join_ns(ns, &out)
    };
    validate_full_name(&expanded)?;
    Ok(expanded)
}

/// The syntax rcl's remap parser accepts for a name: `[/|~/]tok(/tok)*`.
fn check_remap_name(name: &str) -> Result<(), String> {
    if name.contains('*') {
        return Err("wildcards '*' and '**' are not implemented in ROS 2 remapping".into());
    }
    if name.contains('\\') {
        return Err("back-references are not implemented in ROS 2 remapping".into());
    }
    let body = name.strip_prefix("~/").or_else(|| name.strip_prefix('/')).unwrap_or(name);
    if body.is_empty() {
        return Err("a name must have at least one token".into());
    }
    for token in body.split('/') {
        if !is_lexer_token(token) {
            return Err(format!(
                "'{token}' is not a name token (a letter or '_' first, then letters, digits, \
                 '_', no '__'; names are token/token, optionally after '/' or '~/')"
            ));
        }
    }
    Ok(())
}

/// Splits an optional `node:` prefix off the left side of a rule (never the
/// colon of `rostopic://`).
fn split_node_prefix(lhs: &str) -> Result<(Option<String>, &str), String> {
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

fn parse_remap(value: &str) -> Result<Rule, String> {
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

fn parse_param_rule(value: &str) -> Result<(Option<String>, String, ParamValue), String> {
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

fn parse_level(text: &str) -> Option<LevelFilter> {
    match text.to_ascii_lowercase().as_str() {
        "debug" => Some(LevelFilter::Debug),
        "info" => Some(LevelFilter::Info),
        "warn" => Some(LevelFilter::Warn),
        // `log` has no level above error.
        "error" | "fatal" => Some(LevelFilter::Error),
        _ => None,
    }
}

/// Parses a node's command line (without argv\[0\]) as ROS 2 does; see the
/// module docs. `default_node_name` is the name the node is created with; it
/// decides which `node:`-prefixed `__node` rules apply.
///
/// # Errors
/// [`ArgsError`] for an unknown ROS argument, a flag without a value, or a
/// malformed rule, log level or name.
pub fn parse_command_line<I: IntoIterator<Item = String>>(
    args: I,
    default_node_name: &str,
) -> Result<CommandLine, ArgsError> {
    validate_node_name(default_node_name)
        .map_err(|reason| ArgsError::InvalidName { name: default_node_name.to_owned(), reason })?;
    let mut user_args = Vec::new();
    let mut raw = RawRosArgs::default();
    let mut in_ros = false;
    let mut it = args.into_iter();
    while let Some(arg) = it.next() {
        if in_ros {
            in_ros = raw.take(arg, &mut it)?;
        } else if arg == "--ros-args" {
            in_ros = true;
        } else {
            user_args.push(arg);
        }
    }
    Ok(CommandLine { user_args, ros: raw.resolve(default_node_name) })
}

/// The ROS arguments as given, before node targeting is resolved.
#[derive(Default)]
struct RawRosArgs {
    ros: RosArgs,
    rules: Vec<Rule>,
    params: Vec<(Option<String>, String, ParamValue)>,
}

impl RawRosArgs {
    /// Takes one argument inside a ROS section (and its value from `rest`);
    /// returns whether the section continues.
    fn take(&mut self, arg: String, rest: &mut impl Iterator<Item = String>) -> Result<bool, ArgsError> {
        let mut value = |flag: &str| rest.next().ok_or_else(|| ArgsError::MissingValue { flag: flag.to_owned() });
        let ros = &mut self.ros;
        match arg.as_str() {
            "--ros-args" => {}
            "--" => return Ok(false),
            "-r" | "--remap" => {
                let v = value(&arg)?;
                let rule = parse_remap(&v).map_err(|reason| ArgsError::InvalidRemap {
                    flag: arg.clone(),
                    value: v.clone(),
                    reason,
                })?;
                self.rules.push(rule);
            }
            "-p" | "--param" => {
                let v = value(&arg)?;
                let rule = parse_param_rule(&v).map_err(|reason| ArgsError::InvalidParam {
                    flag: arg.clone(),
                    value: v.clone(),
                    reason,
                })?;
                self.params.push(rule);
            }
            "--params-file" => ros.params_files.push(PathBuf::from(value(&arg)?)),
            "--log-level" => {
                let v = value(&arg)?;
                let bad = || ArgsError::InvalidLogLevel { flag: arg.clone(), value: v.clone() };
                match v.split_once(":=") {
                    Some((logger, level)) => {
                        if logger.is_empty() {
                            return Err(bad());
                        }
                        let level = parse_level(level).ok_or_else(bad)?;
                        ros.logger_levels.push((logger.to_owned(), level));
                    }
                    None => ros.log_level = Some(parse_level(&v).ok_or_else(bad)?),
                }
            }
            "--log-config-file" => ros.log_config_file = Some(PathBuf::from(value(&arg)?)),
            "--log-file-name" => ros.log_file_name = Some(value(&arg)?),
            "-e" | "--enclave" => {
                let v = value(&arg)?;
                validate_namespace(&v).map_err(|reason| ArgsError::InvalidValue {
                    flag: arg.clone(),
                    value: v.clone(),
                    reason,
                })?;
                ros.enclave = Some(v);
            }
            "--enable-rosout-logs" => ros.rosout_logs = true,
            "--disable-rosout-logs" => ros.rosout_logs = false,
            "--enable-stdout-logs" => ros.stdout_logs = true,
            "--disable-stdout-logs" => ros.stdout_logs = false,
            "--enable-external-lib-logs" => ros.external_lib_logs = true,
            "--disable-external-lib-logs" => ros.external_lib_logs = false,
            _ => return Err(ArgsError::UnknownArgument { arg }),
        }
        Ok(true)
    }

    /// Applies node targeting. rcl: the first matching rule wins; `__node`
    /// targets the name the node is created with, everything else the
    /// (remapped) name.
    fn resolve(self, default_node_name: &str) -> RosArgs {
        let Self { mut ros, rules, params } = self;
        let applies = |target: &Option<String>, name: &str| target.as_deref().is_none_or(|t| t == name);
        ros.node_name = rules.iter().find_map(|r| match r {
            Rule::Node(t, n) if applies(t, default_node_name) => Some(n.clone()),
            _ => None,
        });
        let node_name = ros.node_name.clone().unwrap_or_else(|| default_node_name.to_owned());
        ros.namespace = rules.iter().find_map(|r| match r {
            Rule::Namespace(t, ns) if applies(t, &node_name) => Some(ns.clone()),
            _ => None,
        });
        ros.remaps = rules
            .into_iter()
            .filter_map(|r| match r {
                Rule::Name(t, from, to) if applies(&t, &node_name) => Some((from, to)),
                _ => None,
            })
            .collect();
        ros.params =
            params.into_iter().filter_map(|(t, name, v)| applies(&t, &node_name).then_some((name, v))).collect();
        ros
    }
}

/// A `--params-file` with no section that applies to the node.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FileWithoutSection {
    /// The file.
    pub path: PathBuf,
    /// The node keys it has, as written.
    pub keys: Vec<String>,
}

impl RosArgs {
    /// The node name: the remapped one, else `default`.
    #[must_use]
    pub fn node_name_or<'a>(&'a self, default: &'a str) -> &'a str {
        self.node_name.as_deref().unwrap_or(default)
    }

    /// The namespace: the remapped one, else `/`.
    #[must_use]
    pub fn namespace_or_root(&self) -> &str {
        self.namespace.as_deref().unwrap_or("/")
    }

    /// The node's fully qualified name, e.g. `/robot/gimbal_controller`.
    #[must_use]
    pub fn node_fqn(&self, default_node_name: &str) -> String {
        join_ns(self.namespace_or_root(), self.node_name_or(default_node_name))
    }

    /// Resolves a topic name as written by the node (`imu`, `~/state`,
    /// `/diagnostics`, `{node}/x`) against `namespace` and `node_name`, then
    /// applies the first remap rule whose expanded `from` equals it (rules
    /// without a prefix or with `rostopic://`). Returns the fully qualified
    /// name.
    ///
    /// # Errors
    /// [`ArgsError::InvalidName`] if the name, node name, namespace or the
    /// remapped result breaks the ROS 2 naming rules.
    pub fn resolve_name(&self, name: &str, node_name: &str, namespace: &str) -> Result<String, ArgsError> {
        self.resolve(name, node_name, namespace, RuleKind::Topic)
    }

    /// As [`RosArgs::resolve_name`], for a service name (rules without a
    /// prefix or with `rosservice://`).
    ///
    /// # Errors
    /// As [`RosArgs::resolve_name`].
    pub fn resolve_service_name(&self, name: &str, node_name: &str, namespace: &str) -> Result<String, ArgsError> {
        self.resolve(name, node_name, namespace, RuleKind::Service)
    }

    fn resolve(&self, name: &str, node_name: &str, namespace: &str, kind: RuleKind) -> Result<String, ArgsError> {
        let invalid = |name: &str, reason: String| ArgsError::InvalidName { name: name.to_owned(), reason };
        validate_node_name(node_name).map_err(|r| invalid(node_name, r))?;
        validate_namespace(namespace).map_err(|r| invalid(namespace, r))?;
        let fqn = expand_name(name, node_name, namespace).map_err(|r| invalid(name, r))?;
        for (from, to) in &self.remaps {
            let (rule_kind, from_name) = split_rule_kind(from);
            if rule_kind != RuleKind::Both && rule_kind != kind {
                continue;
            }
            // rcl skips a rule whose match side cannot be expanded.
            if expand_name(from_name, node_name, namespace).is_ok_and(|m| m == fqn) {
                return expand_name(to, node_name, namespace).map_err(|r| invalid(to, r));
            }
        }
        Ok(fqn)
    }

    /// The start-up parameter overrides for the node `node_fqn`: the
    /// `--params-file` files (merged as rcl does, see
    /// [`gimbal_core::params::yaml`]), then every `-p` in order. Unlike rclcpp,
    /// whose result depends on the order of `-p` and `--params-file` on the
    /// command line, a `-p` always wins over a file.
    ///
    /// # Errors
    /// The first file that cannot be read or parsed.
    pub fn load_parameter_overrides(&self, node_fqn: &str) -> Result<ParamSet, ParamFileError> {
        Ok(self.load_parameter_overrides_with_report(node_fqn)?.0)
    }

    /// As [`RosArgs::load_parameter_overrides`], plus the files that have
    /// no section for `node_fqn` with the node keys they do have: a file
    /// keyed `gimbal_controller:` silently gives nothing to the node at
    /// `/gimbal/gimbal_controller` otherwise.
    ///
    /// # Errors
    /// The first file that cannot be read or parsed.
    pub fn load_parameter_overrides_with_report(
        &self,
        node_fqn: &str,
    ) -> Result<(ParamSet, Vec<FileWithoutSection>), ParamFileError> {
        let mut doc = ParamsDocument::default();
        let mut unmatched = Vec::new();
        for path in &self.params_files {
            let file = ParamsDocument::load(Path::new(path))?;
            let keys = file.node_names();
            if !keys.iter().any(|k| gimbal_core::params::node_pattern_matches(k, node_fqn)) {
                unmatched.push(FileWithoutSection { path: path.clone(), keys });
            }
            doc.merge(file);
        }
        let mut set = doc.for_node(node_fqn);
        for (name, value) in &self.params {
            set.insert(name.clone(), value.clone());
        }
        Ok((set, unmatched))
    }

    /// The level for a named logger: its `--log-level name:=level` (last
    /// wins), else the plain `--log-level`.
    #[must_use]
    pub fn log_level_for(&self, logger: &str) -> Option<LevelFilter> {
        self.logger_levels.iter().rev().find(|(name, _)| name == logger).map(|(_, level)| *level).or(self.log_level)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const NODE: &str = "gimbal_controller";

    fn parse(args: &[&str]) -> Result<CommandLine, ArgsError> {
        parse_command_line(args.iter().map(|s| (*s).to_owned()), NODE)
    }

    fn ros(args: &[&str]) -> RosArgs {
        let mut all = vec!["--ros-args"];
        all.extend_from_slice(args);
        match parse(&all) {
            Ok(cl) => cl.ros,
            Err(e) => panic!("unexpected error: {e}"),
        }
    }

    fn error(args: &[&str]) -> ArgsError {
        let mut all = vec!["--ros-args"];
        all.extend_from_slice(args);
        match parse(&all) {
            Ok(cl) => panic!("expected an error, got {cl:?}"),
            Err(e) => e,
        }
    }

    #[test]
    fn no_ros_args_keeps_everything() {
        let cl = parse(&["a", "-r", "--", "x:=y"]).unwrap_or_default();
        assert_eq!(cl.user_args, ["a", "-r", "--", "x:=y"]);
        assert_eq!(cl.ros, RosArgs::default());
    }

    #[test]
    fn user_args_around_several_sections() {
        let cl = parse(&[
            "first",
            "--ros-args",
            "-p",
            "a:=1",
            "--",
            "middle",
            "--ros-args",
            "-p",
            "b:=2",
            "--ros-args",
            "-p",
            "c:=3",
        ])
        .unwrap_or_default();
        assert_eq!(cl.user_args, ["first", "middle"]);
        let names: Vec<&str> = cl.ros.params.iter().map(|(n, _)| n.as_str()).collect();
        assert_eq!(names, ["a", "b", "c"]);
    }

    #[test]
    fn remap_short_and_long() {
        let r = ros(&["-r", "imu:=/sensors/imu", "--remap", "effort:=cmd"]);
        assert_eq!(r.remaps, [("imu".to_owned(), "/sensors/imu".to_owned()), ("effort".to_owned(), "cmd".to_owned())]);
    }

    #[test]
    fn node_targeted_remap_applies_only_to_that_node() {
        let r = ros(&["-r", "gimbal_controller:imu:=a", "-r", "gimbal_sim:imu:=b"]);
        assert_eq!(r.remaps, [("imu".to_owned(), "a".to_owned())]);
    }

    #[test]
    fn node_targeted_remap_uses_the_remapped_name() {
        let r = ros(&["-r", "__node:=ctrl", "-r", "ctrl:imu:=a", "-r", "gimbal_controller:imu:=b"]);
        assert_eq!(r.remaps, [("imu".to_owned(), "a".to_owned())]);
    }

    #[test]
    fn node_name_remap_and_alias() {
        assert_eq!(ros(&["-r", "__node:=ctrl"]).node_name.as_deref(), Some("ctrl"));
        assert_eq!(ros(&["-r", "__name:=ctrl"]).node_name.as_deref(), Some("ctrl"));
        // First match wins, as rcl.
        assert_eq!(ros(&["-r", "__node:=a", "-r", "__node:=b"]).node_name.as_deref(), Some("a"));
        // Targeted at another node: ignored.
        assert_eq!(ros(&["-r", "gimbal_sim:__node:=x"]).node_name, None);
        assert_eq!(ros(&["-r", "gimbal_controller:__node:=x"]).node_name.as_deref(), Some("x"));
    }

    #[test]
    fn namespace_remap() {
        let r = ros(&["-r", "__ns:=/robot/left"]);
        assert_eq!(r.namespace.as_deref(), Some("/robot/left"));
        assert_eq!(r.node_fqn(NODE), "/robot/left/gimbal_controller");
        assert_eq!(ros(&["-r", "__ns:=/"]).namespace.as_deref(), Some("/"));
        assert_eq!(ros(&["-r", "__ns:=/"]).node_fqn(NODE), "/gimbal_controller");
    }

    #[test]
    fn namespace_must_be_absolute_and_valid() {
        for bad in ["__ns:=robot", "__ns:=/robot/", "__ns:=/1robot", "__ns:=/a//b", "__ns:=/a-b"] {
            let e = error(&["-r", bad]);
            assert!(matches!(e, ArgsError::InvalidRemap { ref value, .. } if value == bad), "{e}");
        }
        let e = error(&["-r", "__ns:=robot"]);
        assert!(e.to_string().contains("__ns:=robot") && e.to_string().contains("absolute"));
    }

    #[test]
    fn invalid_node_names_are_rejected() {
        for bad in ["__node:=1abc", "__node:=a-b", "__node:=a/b", "__node:=a__b", "__node:=~"] {
            let e = error(&["-r", bad]);
            assert!(matches!(e, ArgsError::InvalidRemap { .. }), "{bad}: {e}");
        }
    }

    #[test]
    fn malformed_remaps_are_rejected() {
        for bad in
            ["imu", ":=x", "imu:=", "imu:=a b", "1imu:=x", "a/*:=b", "a:=b\\1", "imu/:=x", "bad-node:imu:=x", "n:=:=x"]
        {
            let e = error(&["-r", bad]);
            assert!(matches!(e, ArgsError::InvalidRemap { ref value, .. } if value == bad), "{bad}: {e}");
        }
        let e = error(&["-r", "imu"]);
        assert_eq!(e.to_string(), "invalid remap rule '-r imu': expected from:=to");
    }

    #[test]
    fn params_typed_as_yaml() {
        let r = ros(&[
            "-p",
            "rate_hz:=500",
            "--param",
            "fsmc.c:=[10, 10.5, 10]",
            "-p",
            "controller:=pi",
            "-p",
            "use_sim_time:=true",
            "-p",
            "joints:=[a, b, c]",
        ]);
        assert_eq!(
            r.params,
            [
                ("rate_hz".to_owned(), ParamValue::Integer(500)),
                ("fsmc.c".to_owned(), ParamValue::DoubleArray(vec![10.0, 10.5, 10.0])),
                ("controller".to_owned(), ParamValue::String("pi".into())),
                ("use_sim_time".to_owned(), ParamValue::Bool(true)),
                ("joints".to_owned(), ParamValue::StringArray(vec!["a".into(), "b".into(), "c".into()])),
            ]
        );
    }

    #[test]
    fn node_targeted_params() {
        let r = ros(&["-p", "gimbal_controller:a:=1", "-p", "gimbal_sim:b:=2"]);
        assert_eq!(r.params, [("a".to_owned(), ParamValue::Integer(1))]);
    }

    #[test]
    fn malformed_params_are_rejected() {
        for bad in ["rate_hz", ":=1", "rate hz:=1", "a..b:=1", "a:b:c:=1", "x:={a: 1}", "x:=[]", "x:="] {
            let e = error(&["-p", bad]);
            assert!(matches!(e, ArgsError::InvalidParam { ref value, .. } if value == bad), "{bad}: {e}");
        }
    }

    #[test]
    fn params_files_are_stored_in_order() {
        let r = ros(&["--params-file", "a.yaml", "--params-file", "/b.yaml"]);
        assert_eq!(r.params_files, [PathBuf::from("a.yaml"), PathBuf::from("/b.yaml")]);
    }

    #[test]
    fn log_levels() {
        assert_eq!(ros(&["--log-level", "debug"]).log_level, Some(LevelFilter::Debug));
        assert_eq!(ros(&["--log-level", "INFO"]).log_level, Some(LevelFilter::Info));
        assert_eq!(ros(&["--log-level", "Warn"]).log_level, Some(LevelFilter::Warn));
        assert_eq!(ros(&["--log-level", "error"]).log_level, Some(LevelFilter::Error));
        assert_eq!(ros(&["--log-level", "FATAL"]).log_level, Some(LevelFilter::Error));
        assert_eq!(ros(&["--log-level", "info", "--log-level", "warn"]).log_level, Some(LevelFilter::Warn));
    }

    #[test]
    fn named_logger_levels() {
        let r = ros(&["--log-level", "rustdds:=warn", "--log-level", "debug"]);
        assert_eq!(r.logger_levels, [("rustdds".to_owned(), LevelFilter::Warn)]);
        assert_eq!(r.log_level_for("rustdds"), Some(LevelFilter::Warn));
        assert_eq!(r.log_level_for("other"), Some(LevelFilter::Debug));
    }

    #[test]
    fn bad_log_levels_are_rejected() {
        for bad in ["verbose", "", ":=debug", "x:=loud"] {
            let e = error(&["--log-level", bad]);
            assert!(matches!(e, ArgsError::InvalidLogLevel { ref value, .. } if value == bad), "{bad}: {e}");
        }
    }

    #[test]
    fn logging_switches() {
        let r = ros(&["--disable-rosout-logs", "--disable-stdout-logs", "--disable-external-lib-logs"]);
        assert!(!r.rosout_logs && !r.stdout_logs && !r.external_lib_logs);
        let r = ros(&[
            "--disable-rosout-logs",
            "--enable-rosout-logs",
            "--disable-stdout-logs",
            "--enable-stdout-logs",
            "--enable-external-lib-logs",
        ]);
        assert!(r.rosout_logs && r.stdout_logs && r.external_lib_logs);
    }

    #[test]
    fn other_accepted_flags() {
        let r = ros(&["--log-config-file", "log.conf", "--log-file-name", "ctl", "-e", "/gimbal"]);
        assert_eq!(r.log_config_file, Some(PathBuf::from("log.conf")));
        assert_eq!(r.log_file_name.as_deref(), Some("ctl"));
        assert_eq!(r.enclave.as_deref(), Some("/gimbal"));
        assert!(matches!(error(&["--enclave", "gimbal"]), ArgsError::InvalidValue { .. }));
    }

    #[test]
    fn unknown_flag_is_rejected() {
        let e = error(&["--frobnicate"]);
        assert_eq!(e, ArgsError::UnknownArgument { arg: "--frobnicate".into() });
        // A user argument after the section without `--` is a ROS argument.
        assert!(matches!(error(&["-p", "a:=1", "--verbose"]), ArgsError::UnknownArgument { .. }));
    }

    #[test]
    fn flag_without_value_is_rejected() {
        for flag in [
            "-r",
            "--remap",
            "-p",
            "--param",
            "--params-file",
            "--log-level",
            "--log-config-file",
            "--log-file-name",
            "-e",
            "--enclave",
        ] {
            assert_eq!(error(&[flag]), ArgsError::MissingValue { flag: flag.into() }, "{flag}");
        }
    }

    #[test]
    fn invalid_default_node_name_is_rejected() {
        let e = parse_command_line(Vec::new(), "9node");
        assert!(matches!(e, Err(ArgsError::InvalidName { .. })));
    }

    #[test]
    fn resolve_relative_private_and_absolute() {
        let r = RosArgs::default();
        let ok = |name: &str, ns: &str| r.resolve_name(name, NODE, ns).unwrap_or_default();
        assert_eq!(ok("imu", "/"), "/imu");
        assert_eq!(ok("imu", "/robot"), "/robot/imu");
        assert_eq!(ok("setpoint/rate", "/robot"), "/robot/setpoint/rate");
        assert_eq!(ok("~/state", "/"), "/gimbal_controller/state");
        assert_eq!(ok("~/state", "/robot"), "/robot/gimbal_controller/state");
        assert_eq!(ok("~", "/robot"), "/robot/gimbal_controller");
        assert_eq!(ok("/diagnostics", "/robot"), "/diagnostics");
        assert_eq!(ok("{node}/x", "/robot"), "/robot/gimbal_controller/x");
    }

    #[test]
    fn resolve_rejects_invalid_names() {
        let r = RosArgs::default();
        for bad in ["", "a//b", "a/", "1imu", "a/1b", "a~", "~x", "a b", "{nope}/x", "{node"] {
            assert!(matches!(r.resolve_name(bad, NODE, "/"), Err(ArgsError::InvalidName { .. })), "{bad:?}");
        }
        assert!(r.resolve_name("imu", NODE, "robot").is_err());
        assert!(r.resolve_name("imu", "bad-node", "/").is_err());
    }

    #[test]
    fn remap_matches_relative_rule_against_fqn() {
        let r = ros(&["-r", "__ns:=/robot", "-r", "imu:=/sensors/imu"]);
        let ns = r.namespace_or_root().to_owned();
        assert_eq!(r.resolve_name("imu", NODE, &ns).ok().as_deref(), Some("/sensors/imu"));
        // A relative name written differently but resolving the same matches.
        assert_eq!(r.resolve_name("/robot/imu", NODE, &ns).ok().as_deref(), Some("/sensors/imu"));
        assert_eq!(r.resolve_name("joint_states", NODE, &ns).ok().as_deref(), Some("/robot/joint_states"));
    }

    #[test]
    fn remap_with_fully_qualified_from_and_relative_to() {
        let r = ros(&["-r", "/robot/effort_commands:=controller/commands"]);
        assert_eq!(
            r.resolve_name("effort_commands", NODE, "/robot").ok().as_deref(),
            Some("/robot/controller/commands")
        );
        // In another namespace the fully qualified rule does not match.
        assert_eq!(r.resolve_name("effort_commands", NODE, "/other").ok().as_deref(), Some("/other/effort_commands"));
    }

    #[test]
    fn remap_private_names() {
        let r = ros(&["-r", "~/state:=/tuning/state", "-r", "~/enable:=~/on"]);
        assert_eq!(r.resolve_name("~/state", NODE, "/").ok().as_deref(), Some("/tuning/state"));
        assert_eq!(r.resolve_service_name("~/enable", NODE, "/r").ok().as_deref(), Some("/r/gimbal_controller/on"));
    }

    #[test]
    fn remap_first_match_wins() {
        let r = ros(&["-r", "imu:=first", "-r", "imu:=second"]);
        assert_eq!(r.resolve_name("imu", NODE, "/").ok().as_deref(), Some("/first"));
    }

    #[test]
    fn remap_topic_and_service_prefixes() {
        let r = ros(&["-r", "rostopic://x:=t", "-r", "rosservice://x:=s"]);
        assert_eq!(r.resolve_name("x", NODE, "/").ok().as_deref(), Some("/t"));
        assert_eq!(r.resolve_service_name("x", NODE, "/").ok().as_deref(), Some("/s"));
    }

    #[test]
    fn load_parameter_overrides_cli_wins_over_file() {
        let dir = std::env::temp_dir().join(format!("gimbal_fsmc_args_{}", std::process::id()));
        let _ = std::fs::create_dir_all(&dir);
        let file = dir.join("p.yaml");
        let text = "/**:\n  ros__parameters: {a: 1, b: 1}\n\
                    gimbal_controller:\n  ros__parameters: {a: 2}\n\
                    gimbal_sim:\n  ros__parameters: {c: 3}\n";
        if let Err(e) = std::fs::write(&file, text) {
            panic!("cannot write {}: {e}", file.display());
        }
        let file_arg = file.to_string_lossy().into_owned();
        let r = ros(&["-p", "b:=5", "--params-file", &file_arg]);
        let set = match r.load_parameter_overrides(&r.node_fqn(NODE)) {
            Ok(set) => set,
            Err(e) => panic!("{e}"),
        };
        let _ = std::fs::remove_dir_all(&dir);
        assert_eq!(set.get("a"), Some(&ParamValue::Integer(2)));
        assert_eq!(set.get("b"), Some(&ParamValue::Integer(5)));
        assert!(!set.contains("c"));
    }

    #[test]
    fn load_parameter_overrides_reports_missing_file() {
        let r = ros(&["--params-file", "/nonexistent/x.yaml"]);
        assert!(matches!(r.load_parameter_overrides("/gimbal_controller"), Err(ParamFileError::Io { .. })));
    }
}
