//! What both nodes need: environment, command line, logging, the DDS
//! context, names, QoS, live parameters, and the clock.

use std::net::{IpAddr, Ipv4Addr};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicI64, Ordering};

use ros2_client::{Context, Name, NodeName, NodeOptions, ParameterValue as RosValue, QosProfile};
use rustdds::DomainParticipantBuilder;

use crate::args::{ArgsError, CommandLine, RosArgs, parse_command_line};
use crate::qos::{Reliability, TopicQos};
use crate::security::{self, Plan, SecurityEnv};
use gimbal_core::params::{ParamError, ParamFileError, ParamSet, ParamValue, Parameters};

/// Why a node could not start. Each names the offending input.
#[derive(Debug, thiserror::Error)]
pub enum NodeError {
    /// Bad command line.
    #[error(transparent)]
    Args(#[from] ArgsError),
    /// Bad parameter file.
    #[error(transparent)]
    File(#[from] ParamFileError),
    /// Bad parameter value.
    #[error(transparent)]
    Param(#[from] ParamError),
    /// Bad environment variable.
    #[error("environment variable {name}={value:?}: {reason}")]
    Env {
        /// The variable.
        name: &'static str,
        /// Its value.
        value: String,
        /// What is wrong.
        reason: &'static str,
    },
    /// Unexpected arguments before `--ros-args`.
    #[error("unexpected argument {0:?} (node options go after --ros-args, e.g. --ros-args -p rate_hz:=500.0)")]
    UserArg(String),
    /// DDS or ros2-client failed.
    #[error("ROS 2 middleware: {0}")]
    Middleware(String),
    /// Security asked for and not possible (`ROS_SECURITY_STRATEGY=Enforce`).
    #[error("security: {0}")]
    Security(String),
    /// A run-time failure.
    #[error("{0}")]
    Runtime(String),
}

/// Maps any displayable middleware error.
pub fn mw<E: std::fmt::Debug>(e: E) -> NodeError {
    NodeError::Middleware(format!("{e:?}"))
}

/// `ROS_AUTOMATIC_DISCOVERY_RANGE` (and the older `ROS_LOCALHOST_ONLY`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DiscoveryRange {
    /// Default: the subnet (RustDDS's default behaviour).
    Subnet,
    /// Confined to loopback: DDS uses 127.0.0.1 only.
    Localhost,
    /// No discovery at all.
    Off,
}

/// Where and how the node joins the ROS 2 graph.
#[derive(Debug, Clone, PartialEq)]
pub struct Environment {
    /// `ROS_DOMAIN_ID`, default 0.
    pub domain_id: u16,
    /// Discovery range.
    pub discovery: DiscoveryRange,
    /// The `ROS_SECURITY_*` variables ([`crate::security`]).
    pub security: SecurityEnv,
}

impl Environment {
    /// Reads the environment.
    ///
    /// # Errors
    /// [`NodeError::Env`] naming the variable and the value.
    pub fn from_env() -> Result<Self, NodeError> {
        Self::from_lookup(|k| std::env::var(k).ok())
    }

    /// Reads variables through `get` (tests pass a map).
    ///
    /// # Errors
    /// [`NodeError::Env`] naming the variable and the value.
    pub fn from_lookup(get: impl Fn(&str) -> Option<String>) -> Result<Self, NodeError> {
        let domain_id = match get("ROS_DOMAIN_ID").filter(|s| !s.trim().is_empty()) {
            None => 0,
            Some(v) => match v.trim().parse::<u16>() {
                // rmw's limit for the default port mapping.
                Ok(d) if d <= 232 => d,
                _ => {
                    return Err(NodeError::Env {
                        name: "ROS_DOMAIN_ID",
                        value: v,
                        reason: "must be an integer in 0..=232",
                    });
                }
            },
        };
        let discovery = match get("ROS_AUTOMATIC_DISCOVERY_RANGE").filter(|s| !s.is_empty()) {
            Some(v) => match v.as_str() {
                "SUBNET" | "SYSTEM_DEFAULT" => DiscoveryRange::Subnet,
                "LOCALHOST" => DiscoveryRange::Localhost,
                "OFF" => DiscoveryRange::Off,
                _ => {
                    return Err(NodeError::Env {
                        name: "ROS_AUTOMATIC_DISCOVERY_RANGE",
                        value: v,
                        reason: "must be one of SUBNET, LOCALHOST, OFF, SYSTEM_DEFAULT",
                    });
                }
            },
            None => match get("ROS_LOCALHOST_ONLY").as_deref() {
                Some("1") => DiscoveryRange::Localhost,
                _ => DiscoveryRange::Subnet,
            },
        };
        Ok(Self { domain_id, discovery, security: SecurityEnv::from_lookup(&get)? })
    }

    /// An unsecured environment on `domain_id` (tools and tests).
    #[must_use]
    pub fn unsecured(domain_id: u16, discovery: DiscoveryRange) -> Self {
        Self { domain_id, discovery, security: SecurityEnv::default() }
    }

    /// A DDS context honouring the domain, the discovery range and the
    /// `ROS_SECURITY_*` variables, whose enclave is `default_enclave` (the
    /// node's full name, or its `--enclave`) unless overridden.
    ///
    /// # Errors
    /// [`NodeError::Security`] under `ROS_SECURITY_STRATEGY=Enforce`
    /// without a usable enclave; [`NodeError::Middleware`] if DDS cannot start.
    pub fn context(&self, default_enclave: &str) -> Result<Context, NodeError> {
        if let Ok(peers) = std::env::var("ROS_STATIC_PEERS")
            && !peers.trim().is_empty()
        {
            // RustDDS 0.15 sends SPDP only to multicast and to 127.0.0.1; it has
            // no way to add unicast discovery peers (README "Across hosts").
            log::warn!(
                "ROS_STATIC_PEERS={peers:?} is ignored: RustDDS cannot discover by unicast peers; discovery needs multicast on the link"
            );
        }
        let plan = self.security.plan(default_enclave)?;
        let plan = match plan {
            Plan::Secured { name, dir } => match self.secured_participant(&name, &dir) {
                Ok(dp) => {
                    log::info!("security: joined domain {} with enclave {name} ({})", self.domain_id, dir.display());
                    security::record(&Plan::Secured { name, dir });
                    return Context::from_domain_participant(dp).map_err(mw);
                }
                Err(why) => self.security.without(format!("enclave {name} ({}): {why}", dir.display()))?,
            },
            other => other,
        };
        if let Plan::Fallback(why) = &plan {
            log::warn!("security: {why}; ROS_SECURITY_STRATEGY=Permissive: running unsecured");
        }
        security::record(&plan);
        let dp = self.builder().build().map_err(mw)?;
        Context::from_domain_participant(dp).map_err(mw)
    }

    /// A participant with RustDDS's builtin security plugins loaded from the
    /// enclave's folder, or why not.
    #[cfg(feature = "security")]
    fn secured_participant(&self, _name: &str, dir: &std::path::Path) -> Result<rustdds::DomainParticipant, String> {
        // SROS2 keys are not encrypted: no password.
        let files = rustdds::DomainParticipantSecurityConfigFiles::with_ros_default_names(dir, String::new());
        self.builder().builtin_security(files).build().map_err(|e| format!("{e:?}"))
    }

    /// Built without the `security` feature: no plugins to load.
    #[cfg(not(feature = "security"))]
    fn secured_participant(&self, _name: &str, _dir: &std::path::Path) -> Result<rustdds::DomainParticipant, String> {
        Err("this build has no DDS Security (built without the security feature)".into())
    }

    /// A participant builder for the domain and discovery range.
    fn builder(&self) -> DomainParticipantBuilder {
        let mut b = DomainParticipantBuilder::new(self.domain_id);
        match self.discovery {
            DiscoveryRange::Subnet => {}
            DiscoveryRange::Localhost => b = b.with_only_networks([IpAddr::V4(Ipv4Addr::LOCALHOST)]),
            // No interface for multicast and no same-host announcements: nothing is discovered.
            DiscoveryRange::Off => b = b.with_only_networks(Vec::<IpAddr>::new()).same_host_loopback(false),
        }
        b
    }
}

/// The parsed command line plus the resolved node identity.
#[derive(Debug, Clone)]
pub struct Startup {
    /// ROS arguments.
    pub ros: RosArgs,
    /// Node name after `__node` remapping.
    pub node_name: String,
    /// Namespace after `__ns` remapping ("/" by default).
    pub namespace: String,
    /// Environment.
    pub env: Environment,
}

impl Startup {
    /// Parses `args` (without `argv[0]`) for a node called `default_name` by
    /// default. Arguments outside `--ros-args` are refused.
    ///
    /// # Errors
    /// [`NodeError`] naming the argument or variable.
    pub fn parse(args: Vec<String>, default_name: &str) -> Result<Self, NodeError> {
        let CommandLine { user_args, ros } = parse_command_line(args, default_name)?;
        if let Some(a) = user_args.first() {
            return Err(NodeError::UserArg(a.clone()));
        }
        let node_name = ros.node_name_or(default_name).to_owned();
        let namespace = ros.namespace_or_root().to_owned();
        Ok(Self { ros, node_name, namespace, env: Environment::from_env()? })
    }

    /// The node's DDS context: [`Environment::context`] with the enclave
    /// given by `--ros-args --enclave`, else the node's full name.
    ///
    /// # Errors
    /// As [`Environment::context`].
    pub fn context(&self) -> Result<Context, NodeError> {
        let fqn = self.fqn();
        self.env.context(self.ros.enclave.as_deref().unwrap_or(&fqn))
    }

    /// `/ns/name`.
    #[must_use]
    pub fn fqn(&self) -> String {
        if self.namespace == "/" {
            format!("/{}", self.node_name)
        } else {
            format!("{}/{}", self.namespace, self.node_name)
        }
    }

    /// Parameter values from `--params-file` and `-p`, for this node. A
    /// file without a section for this node is reported with a warning
    /// naming the node's full name and the keys the file has.
    ///
    /// # Errors
    /// [`NodeError::File`] for unreadable or malformed files.
    pub fn overrides(&self) -> Result<ParamSet, NodeError> {
        let fqn = self.fqn();
        let (set, unmatched) = self.ros.load_parameter_overrides_with_report(&fqn)?;
        for f in unmatched {
            log::warn!(
                "{}: no section for node {fqn} (node keys found: {}); its parameters are not applied. \
                 Key the section /**/{} to match the node in any namespace",
                f.path.display(),
                if f.keys.is_empty() { "none".to_owned() } else { f.keys.join(", ") },
                self.node_name
            );
        }
        Ok(set)
    }

    /// Sets up `log` → stderr at `--log-level` (default info; `RUST_LOG`
    /// refines it) and, unless `--disable-rosout-logs`, a copy of this
    /// crate's records at info and above for `/rosout` (see [`forward_rosout`]).
    pub fn init_logging(&self) -> Option<LogReceiver> {
        let level = self.ros.log_level.unwrap_or(log::LevelFilter::Info);
        let mut b = env_logger::Builder::new();
        b.format(crate::console::format);
        b.filter_level(level);
        // RustDDS and ros2-client are chatty at info; keep them at warn unless debugging.
        let quiet = if level >= log::LevelFilter::Debug { level } else { log::LevelFilter::Warn };
        b.filter_module("rustdds", quiet);
        b.filter_module("ros2_client", quiet);
        // Known noise: large discovery datagrams.
        b.filter_module(
            "rustdds::network::udp_sender",
            log::LevelFilter::Error.max(quiet.min(log::LevelFilter::Error)),
        );
        if level < log::LevelFilter::Debug {
            b.filter_module("rustdds::discovery::discovery_db", log::LevelFilter::Off);
        }
        if let Ok(spec) = std::env::var("RUST_LOG") {
            b.parse_filters(&spec);
        }
        let inner = b.build();
        let max = inner.filter();
        let (tx, rx) = if self.ros.rosout_logs {
            let (tx, rx) = tokio::sync::mpsc::channel(256);
            (Some(tx), Some(rx))
        } else {
            (None, None)
        };
        let logger = Forwarder { inner, tx, stdout: self.ros.stdout_logs };
        if log::set_boxed_logger(Box::new(logger)).is_ok() {
            log::set_max_level(max);
            rx
        } else {
            None
        }
    }

    /// The ros2-client node name.
    ///
    /// # Errors
    /// [`NodeError::Middleware`] if ros2-client refuses the name.
    pub fn ros_node_name(&self) -> Result<NodeName, NodeError> {
        NodeName::new(&self.namespace, &self.node_name).map_err(mw)
    }

    /// A topic or service name as the node writes it (`imu`, `~/state`,
    /// `/diagnostics`), resolved against namespace and node and remapped.
    ///
    /// # Errors
    /// [`NodeError`] for a name ROS 2 refuses.
    pub fn name(&self, written: &str) -> Result<Name, NodeError> {
        let fq = self.ros.resolve_name(written, &self.node_name, &self.namespace)?;
        Name::parse(&fq).map_err(mw)
    }

    /// A service name, resolved and remapped like [`Self::name`].
    ///
    /// # Errors
    /// [`NodeError`] for a name ROS 2 refuses.
    pub fn service_name(&self, written: &str) -> Result<Name, NodeError> {
        let fq = self.ros.resolve_service_name(written, &self.node_name, &self.namespace)?;
        Name::parse(&fq).map_err(mw)
    }
}

/// What a node starts from: identity, logging, its parameter table
/// (compiled-in defaults, then `--params-file`, then `-p`, validated by the
/// table) and `use_sim_time` (taken out of the overrides: it is the node's,
/// not the component's).
pub struct NodeStart<T> {
    /// Identity, command line and environment.
    pub st: Startup,
    /// The validated parameters.
    pub params: T,
    /// `use_sim_time` as given (file or `-p`), if it was.
    pub use_sim_time: Option<ParamValue>,
    /// Our log records for `/rosout`, unless `--disable-rosout-logs`.
    pub log_rx: Option<LogReceiver>,
}

/// The flag that prints the parameter table (with the values the rest of
/// the command line gives) and exits: `gimbal_controller --list-parameters
/// [--ros-args ...]`.
pub const LIST_PARAMETERS: &str = "--list-parameters";

/// Parses the command line, starts logging and loads the parameters of a
/// node called `default_name` by default, starting from `defaults`. With
/// [`LIST_PARAMETERS`] before `--ros-args`, prints the table as Markdown
/// to stdout and returns `None`.
///
/// # Errors
/// [`NodeError`] naming the argument, file, parameter or variable.
pub fn start_node<T: Parameters>(
    mut args: Vec<String>,
    default_name: &str,
    defaults: T,
) -> Result<Option<NodeStart<T>>, NodeError> {
    let ros_args_at = args.iter().position(|a| a == "--ros-args").unwrap_or(args.len());
    let list = args[..ros_args_at].iter().position(|a| a == LIST_PARAMETERS);
    if let Some(i) = list {
        args.remove(i);
    }
    let st = Startup::parse(args, default_name)?;
    let log_rx = st.init_logging();
    gimbal_runtime::realtime::cap_malloc_arenas();
    if gimbal_runtime::alloc_count::enable_from_env().map_err(|_| NodeError::Env {
        name: gimbal_runtime::alloc_count::ENV,
        value: std::env::var(gimbal_runtime::alloc_count::ENV).unwrap_or_default(),
        reason: "must be 1 (count allocations) or 0",
    })? {
        log::info!("counting heap allocations ({}=1)", gimbal_runtime::alloc_count::ENV);
    }
    let mut overrides = st.overrides()?;
    let use_sim_time = overrides.remove("use_sim_time");
    let params = defaults.with(&overrides)?;
    if list.is_some() {
        print!("{}", gimbal_core::params::markdown(&params));
        return Ok(None);
    }
    Ok(Some(NodeStart { st, params, use_sim_time, log_rx }))
}

/// `log` → stderr (env_logger), plus a copy of our records for `/rosout`.
struct Forwarder {
    inner: env_logger::Logger,
    tx: Option<tokio::sync::mpsc::Sender<(log::Level, String)>>,
    stdout: bool,
}

impl log::Log for Forwarder {
    fn enabled(&self, m: &log::Metadata<'_>) -> bool {
        self.inner.enabled(m)
    }

    fn log(&self, record: &log::Record<'_>) {
        if !self.inner.matches(record) {
            return;
        }
        if self.stdout {
            self.inner.log(record);
        }
        // Only our own records: forwarding the middleware's would feed back.
        if let Some(tx) = &self.tx
            && record.level() <= log::Level::Info
            && record.target().starts_with("gimbal_fsmc")
        {
            let _ = tx.try_send((record.level(), record.args().to_string()));
        }
    }

    fn flush(&self) {
        self.inner.flush();
    }
}

/// Publishes forwarded log records on `/rosout` through ros2-client.
/// Waits on the channel (no polling: an idle node's logger wakes nothing).
pub async fn forward_rosout(handle: ros2_client::NodeLoggingHandle, mut rx: LogReceiver) {
    use ros2_client::log::LogLevel;
    while let Some((level, msg)) = rx.recv().await {
        let lvl = match level {
            log::Level::Error => LogLevel::Error,
            log::Level::Warn => LogLevel::Warn,
            log::Level::Info => LogLevel::Info,
            log::Level::Debug | log::Level::Trace => LogLevel::Debug,
        };
        ros2_client::rosout!(handle, lvl, "{}", msg);
    }
}

/// Our log records on their way to `/rosout` ([`forward_rosout`]).
pub type LogReceiver = tokio::sync::mpsc::Receiver<(log::Level, String)>;

/// The ros2-client QoS profile for a [`TopicQos`] (volatile, keep last).
#[must_use]
pub fn qos(q: TopicQos) -> QosProfile {
    let depth = usize::try_from(q.depth).unwrap_or(1).max(1);
    let p = QosProfile::publisher_default().history(ros2_client::qos::History::KeepLast { depth });
    match q.reliability {
        Reliability::BestEffort => p.reliability_best_effort(),
        Reliability::Reliable => p.reliability_reliable(ros2_client::qos::WhenFull::DEFAULT),
    }
}

/// A publisher of `M` on `written` (e.g. `effort`, `~/state`), resolved and
/// remapped like every other name.
///
/// # Errors
/// [`NodeError`] for a bad name or a middleware failure.
pub fn publisher<M: crate::msgs::RosMessage>(
    node: &mut ros2_client::Node,
    st: &Startup,
    written: &str,
    qos: &QosProfile,
) -> Result<ros2_client::Publisher<M>, NodeError> {
    let topic = node.create_topic(&st.name(written)?, M::type_name(), qos).map_err(mw)?;
    node.create_publisher(&topic, None).map_err(mw)
}

/// A subscription to `M` on `written`, resolved and remapped like every
/// other name.
///
/// # Errors
/// [`NodeError`] for a bad name or a middleware failure.
pub fn subscription<M: crate::msgs::RosMessage>(
    node: &mut ros2_client::Node,
    st: &Startup,
    written: &str,
    qos: &QosProfile,
) -> Result<ros2_client::Subscription<M>, NodeError> {
    let topic = node.create_topic(&st.name(written)?, M::type_name(), qos).map_err(mw)?;
    node.create_subscription(&topic, None).map_err(mw)
}

/// The services' QoS (reliable, keep last 10, as rmw's services default).
#[must_use]
pub fn service_qos() -> QosProfile {
    QosProfile::publisher_default().history(ros2_client::qos::History::KeepLast { depth: 10 })
}

/// Ours → ros2-client.
#[must_use]
pub fn to_ros(v: &ParamValue) -> RosValue {
    match v {
        ParamValue::Bool(b) => RosValue::Boolean(*b),
        ParamValue::Integer(i) => RosValue::Integer(*i),
        ParamValue::Double(d) => RosValue::Double(*d),
        ParamValue::String(s) => RosValue::String(s.clone()),
        ParamValue::BoolArray(a) => RosValue::BooleanArray(a.clone()),
        ParamValue::IntegerArray(a) => RosValue::IntegerArray(a.clone()),
        ParamValue::DoubleArray(a) => RosValue::DoubleArray(a.clone()),
        ParamValue::StringArray(a) => RosValue::StringArray(a.clone()),
    }
}

/// The node's notion of "now": wall clock, or the last `/clock` message
/// when `use_sim_time` is on.
#[derive(Debug, Clone, Default)]
pub struct NodeClock {
    use_sim: Arc<AtomicBool>,
    sim_ns: Arc<AtomicI64>,
}

impl NodeClock {
    /// A wall clock unless `use_sim_time`.
    #[must_use]
    pub fn new(use_sim_time: bool) -> Self {
        let c = Self::default();
        c.use_sim.store(use_sim_time, Ordering::SeqCst);
        c
    }

    /// Switches between wall and sim time.
    pub fn set_use_sim_time(&self, on: bool) {
        self.use_sim.store(on, Ordering::SeqCst);
    }

    /// Whether sim time is in use.
    #[must_use]
    pub fn uses_sim_time(&self) -> bool {
        self.use_sim.load(Ordering::SeqCst)
    }

    /// A `/clock` message arrived.
    pub fn set_sim_ns(&self, ns: i64) {
        self.sim_ns.store(ns, Ordering::SeqCst);
    }

    /// ROS time now, ns.
    #[must_use]
    pub fn now_ns(&self) -> i64 {
        if self.uses_sim_time() { self.sim_ns.load(Ordering::SeqCst) } else { wall_ns() }
    }
}

/// System (ROS wall) time, ns since the epoch.
#[must_use]
pub fn wall_ns() -> i64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| i64::try_from(d.as_nanos()).unwrap_or(i64::MAX))
}

/// The tokio runtime of a node: two workers (spinner, subscriptions, services).
///
/// # Errors
/// [`NodeError::Runtime`] if the OS refuses threads.
pub fn node_runtime() -> Result<tokio::runtime::Runtime, NodeError> {
    tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .map_err(|e| NodeError::Runtime(e.to_string()))
}

/// Blocks until SIGINT or SIGTERM.
pub fn wait_for_shutdown_signal(rt: &tokio::runtime::Runtime) {
    rt.block_on(async {
        let mut term = tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate()).ok();
        tokio::select! {
            _ = tokio::signal::ctrl_c() => {}
            _ = async { if let Some(t) = term.as_mut() { t.recv().await; } else { std::future::pending::<()>().await } } => {}
        }
    });
}

/// The ros2-client node options of our nodes: `/rosout`, and nothing of
/// ros2-client's own parameter handling (no parameter services, no
/// spinner): [`crate::param_server::ParamServer`] serves the parameters.
pub fn node_options() -> NodeOptions {
    NodeOptions::new().enable_rosout(true).start_parameter_services(false)
}

/// Clean shutdown in the order RustDDS needs (docs/ros2-notes.md §3): tasks
/// (and the entities they own) first, then the node, then the context.
pub fn shutdown(
    rt: &tokio::runtime::Runtime,
    tasks: Vec<tokio::task::JoinHandle<()>>,
    node: ros2_client::Node,
    ctx: Context,
) {
    for t in &tasks {
        t.abort();
    }
    rt.block_on(async {
        for t in tasks {
            let _ = t.await;
        }
    });
    drop(node);
    drop(ctx);
}

/// How often [`until_matched`] starts a fresh wait.
pub const MATCH_RECHECK: std::time::Duration = std::time::Duration::from_millis(100);

/// Waits up to `timeout` for a match (`wait` makes one of ros2-client's
/// `wait_for_publisher` / `wait_for_subscription` / `wait_for_service`
/// futures); `true` once matched.
///
/// Each of those futures reads the node's match table once when it is made,
/// and after that only on the graph events the spinner sends it, through a
/// channel of eight that drops events while it is full. In a burst of
/// discovery (a node with services declares a dozen endpoints at once) the
/// one event that matters can be dropped, and the future then waits
/// forever although the match is in the table. So a fresh future is made
/// every [`MATCH_RECHECK`]: a match is seen within that time whatever
/// happened to the events.
pub async fn until_matched<F, Fut>(timeout: std::time::Duration, mut wait: F) -> bool
where
    F: FnMut() -> Fut,
    Fut: std::future::Future<Output = ()>,
{
    let deadline = tokio::time::Instant::now() + timeout;
    loop {
        let left = deadline.saturating_duration_since(tokio::time::Instant::now());
        if tokio::time::timeout(left.min(MATCH_RECHECK), wait()).await.is_ok() {
            return true;
        }
        if left <= MATCH_RECHECK {
            return false;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn env(pairs: &[(&str, &str)]) -> Result<Environment, NodeError> {
        let map: std::collections::HashMap<String, String> =
            pairs.iter().map(|(k, v)| ((*k).to_owned(), (*v).to_owned())).collect();
        Environment::from_lookup(|k| map.get(k).cloned())
    }

    #[test]
    fn environment_defaults_and_overrides() {
        assert_eq!(env(&[]).unwrap(), Environment::unsecured(0, DiscoveryRange::Subnet));
        let e = env(&[("ROS_DOMAIN_ID", "42"), ("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")]).unwrap();
        assert_eq!(e, Environment::unsecured(42, DiscoveryRange::Localhost));
        assert_eq!(env(&[("ROS_LOCALHOST_ONLY", "1")]).unwrap().discovery, DiscoveryRange::Localhost);
        assert_eq!(env(&[("ROS_AUTOMATIC_DISCOVERY_RANGE", "OFF")]).unwrap().discovery, DiscoveryRange::Off);
    }

    #[test]
    fn bad_environment_is_named() {
        let e = env(&[("ROS_DOMAIN_ID", "300")]).unwrap_err().to_string();
        assert!(e.contains("ROS_DOMAIN_ID") && e.contains("300"), "{e}");
        let e = env(&[("ROS_AUTOMATIC_DISCOVERY_RANGE", "LAN")]).unwrap_err().to_string();
        assert!(e.contains("ROS_AUTOMATIC_DISCOVERY_RANGE") && e.contains("LAN"), "{e}");
    }
}
