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
//!   parameter files ([`parse_param_literal`](gimbal_core::params::parse_param_literal)). A `node:` prefix applies it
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

use gimbal_core::params::{ParamFileError, ParamSet, ParamValue, ParamsDocument};

use names::{expand_name, join_ns, validate_namespace, validate_node_name};
use rules::{Rule, RuleKind, parse_level, parse_param_rule, parse_remap, split_rule_kind};

mod names;
mod rules;
#[cfg(test)]
mod tests;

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
