//! The six ROS 2 parameter services and `/parameter_events`, served by us
//! from a component's parameter table, with rclcpp's semantics:
//!
//! - `list_parameters`: prefixes and depth as rclcpp (a name is listed when
//!   no prefix is given and it has fewer than `depth` dots, or when it is a
//!   prefix or lies below one within `depth`; 0 = any depth), with the
//!   prefixes of the names listed;
//! - `get_parameters`, `get_parameter_types`: per name, `NOT_SET` for an
//!   unknown one (as rclpy);
//! - `set_parameters`: each parameter on its own, one result per parameter
//!   with the refusal reason; `set_parameters_atomically`: all or nothing,
//!   one result naming the first refused parameter;
//! - `describe_parameters`: the table's description, unit and rule
//!   (`additional_constraints`), `floating_point_range` /
//!   `integer_range` (step 0) where the rule has one, and `read_only` for
//!   start-up parameters;
//! - `/parameter_events`: all parameters as `new_parameters` at start,
//!   then one message per accepted set with the values as stored (an
//!   integer given for a double is stored, reported and read back as a
//!   double).
//!
//! `use_sim_time` is a parameter of the node as in rcl: a bool, false by
//! default, settable at run time; the node's clock follows it.
//!
//! Every set goes through the same code as the start-up values: the
//! table's type conversion and [`Parameters::with`]'s validation.

use std::sync::{Arc, Mutex};

use ros2_client::parameters::raw;
use ros2_client::rcl_interfaces::{
    DescribeParametersRequest, DescribeParametersResponse, GetParameterTypesRequest, GetParameterTypesResponse,
    GetParametersRequest, GetParametersResponse, ListParametersRequest, ListParametersResponse, ListParametersResult,
    SetParametersAtomicallyResponse, SetParametersRequest, SetParametersResponse,
};
use tokio::task::JoinHandle;

use crate::common::{NodeClock, NodeError, Startup, wall_ns};
use crate::service::Server;
use gimbal_core::params::{ParamDescriptor, ParamError, ParamSet, ParamValue, Parameters};

/// The node-level parameter every ROS 2 node has.
pub const USE_SIM_TIME: &str = "use_sim_time";

/// `on_change(new)` runs for each valid set with the new table; an
/// `Err(reason)` refuses the set, which then changes nothing.
pub type OnChange<T> = Box<dyn Fn(T) -> Result<(), String> + Send + Sync>;

struct State<T> {
    table: T,
    use_sim_time: bool,
}

/// The parameters of one node, served live.
pub struct ParamServer<T: Parameters + Send + 'static> {
    state: Mutex<State<T>>,
    node_fqn: String,
    events: ros2_client::Publisher<raw::ParameterEvent>,
    on_change: OnChange<T>,
    clock: Option<NodeClock>,
}

/// ROS → ours (`None` for NOT_SET and byte arrays, which no table uses).
#[must_use]
pub fn from_raw(v: &raw::ParameterValue) -> Option<ParamValue> {
    use raw::ParameterType as P;
    Some(match v.ptype {
        P::BOOL => ParamValue::Bool(v.boolean_value),
        P::INTEGER => ParamValue::Integer(v.int_value),
        P::DOUBLE => ParamValue::Double(v.double_value),
        P::STRING => ParamValue::String(v.string_value.clone()),
        P::BOOL_ARRAY => ParamValue::BoolArray(v.bool_array.clone()),
        P::INTEGER_ARRAY => ParamValue::IntegerArray(v.int_array.clone()),
        P::DOUBLE_ARRAY => ParamValue::DoubleArray(v.double_array.clone()),
        P::STRING_ARRAY => ParamValue::StringArray(v.string_array.clone()),
        _ => return None,
    })
}

fn not_set() -> raw::ParameterValue {
    raw::ParameterValue {
        ptype: raw::ParameterType::NOT_SET,
        boolean_value: false,
        int_value: 0,
        double_value: 0.0,
        string_value: String::new(),
        byte_array: Vec::new(),
        bool_array: Vec::new(),
        int_array: Vec::new(),
        double_array: Vec::new(),
        string_array: Vec::new(),
    }
}

/// The `rcl_interfaces/msg/ParameterType` of a value.
#[must_use]
pub fn type_code(v: &ParamValue) -> u8 {
    use raw::ParameterType as P;
    match v {
        ParamValue::Bool(_) => P::BOOL,
        ParamValue::Integer(_) => P::INTEGER,
        ParamValue::Double(_) => P::DOUBLE,
        ParamValue::String(_) => P::STRING,
        ParamValue::BoolArray(_) => P::BOOL_ARRAY,
        ParamValue::IntegerArray(_) => P::INTEGER_ARRAY,
        ParamValue::DoubleArray(_) => P::DOUBLE_ARRAY,
        ParamValue::StringArray(_) => P::STRING_ARRAY,
    }
}

/// Ours → ROS.
#[must_use]
pub fn to_raw(v: &ParamValue) -> raw::ParameterValue {
    let mut r = not_set();
    r.ptype = type_code(v);
    match v {
        ParamValue::Bool(b) => r.boolean_value = *b,
        ParamValue::Integer(i) => r.int_value = *i,
        ParamValue::Double(d) => r.double_value = *d,
        ParamValue::String(s) => r.string_value.clone_from(s),
        ParamValue::BoolArray(a) => r.bool_array.clone_from(a),
        ParamValue::IntegerArray(a) => r.int_array.clone_from(a),
        ParamValue::DoubleArray(a) => r.double_array.clone_from(a),
        ParamValue::StringArray(a) => r.string_array.clone_from(a),
    }
    r
}

/// The `rcl_interfaces/msg/ParameterDescriptor` of a table entry.
#[must_use]
pub fn descriptor(d: &ParamDescriptor) -> raw::ParameterDescriptor {
    let m = &d.meta;
    let mut constraints = Vec::new();
    if !m.unit.is_empty() {
        constraints.push(format!("unit: {}", m.unit));
    }
    let rule = m.rule.text();
    if !rule.is_empty() {
        constraints.push(if d.value.is_array() { format!("each element {rule}") } else { rule });
    }
    if m.read_only {
        constraints.push("start-up only (--params-file or -p)".to_owned());
    }
    let unit = if m.unit.is_empty() { String::new() } else { format!(" [{}]", m.unit) };
    raw::ParameterDescriptor {
        name: d.name.clone(),
        r#type: type_code(&d.value),
        description: format!("{}{unit}", m.description),
        additional_constraints: constraints.join("; "),
        read_only: m.read_only,
        dynamic_typing: false,
        floating_point_range: m
            .rule
            .float_range()
            .filter(|_| matches!(d.value, ParamValue::Double(_) | ParamValue::DoubleArray(_)))
            .map(|(from_value, to_value)| raw::FloatingPointRange { from_value, to_value, step: 0.0 })
            .into_iter()
            .collect(),
        integer_range: m
            .rule
            .integer_range()
            .map(|(from_value, to_value)| raw::IntegerRange { from_value, to_value, step: 0 })
            .into_iter()
            .collect(),
    }
}

fn use_sim_time_descriptor() -> raw::ParameterDescriptor {
    raw::ParameterDescriptor {
        name: USE_SIM_TIME.into(),
        r#type: raw::ParameterType::BOOL,
        description: "take the time from /clock (rosgraph_msgs/msg/Clock)".into(),
        additional_constraints: String::new(),
        read_only: false,
        dynamic_typing: false,
        floating_point_range: Vec::new(),
        integer_range: Vec::new(),
    }
}

/// rclcpp's `list_parameters` selection over `names`.
#[must_use]
pub fn list(names: &[String], prefixes: &[String], depth: u64) -> ListParametersResult {
    let dots = |s: &str| s.matches('.').count() as u64;
    let within = |s: &str| depth == 0 || dots(s) < depth;
    let mut out = ListParametersResult { names: Vec::new(), prefixes: Vec::new() };
    for name in names {
        let get_all = prefixes.is_empty() && within(name);
        let prefix_matches =
            prefixes.iter().any(|p| name == p || (name.starts_with(&format!("{p}.")) && within(&name[p.len()..])));
        if get_all || prefix_matches {
            out.names.push(name.clone());
            if let Some(i) = name.rfind('.') {
                let prefix = name[..i].to_owned();
                if !out.prefixes.contains(&prefix) {
                    out.prefixes.push(prefix);
                }
            }
        }
    }
    out
}

/// What a set would do: the new table (if any table parameter is set), the
/// values as stored, `use_sim_time` if given.
#[derive(Debug)]
pub struct Plan<T> {
    /// The table after the set, `None` if it sets no table parameter.
    pub table: Option<T>,
    /// Name and value as stored (an integer given for a double is a double).
    pub stored: Vec<(String, ParamValue)>,
    /// `use_sim_time`, if the set gives it.
    pub use_sim_time: Option<bool>,
}

/// Checks `set` against `table` all or nothing, by the same code as the
/// start-up values ([`Parameters::with`]: the table's types and rules);
/// start-up-only names are refused unless the value is unchanged.
///
/// # Errors
/// The reason, naming the first refused parameter (and value).
pub fn plan<T: Parameters>(table: &T, set: &[(String, raw::ParameterValue)]) -> Result<Plan<T>, String> {
    let mut table_set = ParamSet::new();
    let mut use_sim_time = None;
    for (name, raw_value) in set {
        let Some(v) = from_raw(raw_value) else {
            return Err(format!("parameter '{name}': cannot be unset or a byte array"));
        };
        if name == USE_SIM_TIME {
            use_sim_time = Some(gimbal_core::params::as_bool(name, &v).map_err(|e| e.to_string())?);
            continue;
        }
        let Some(current) = table.get(name) else {
            return Err(ParamError::Unknown { name: name.clone() }.to_string());
        };
        if table.is_read_only(name) {
            // The same value again is not a change (a whole file re-applied).
            let mut one = ParamSet::new();
            one.insert(name.clone(), v.clone());
            if table.with(&one).ok().and_then(|t| t.get(name)) != Some(current) {
                return Err(format!(
                    "parameter '{name}' is read-only at run time; set it at start-up \
                     (--ros-args -p {name}:=... or --params-file)"
                ));
            }
            continue;
        }
        table_set.insert(name.clone(), v);
    }
    let mut stored = Vec::new();
    let next = if table_set.is_empty() {
        None
    } else {
        let next = table.with(&table_set).map_err(|e| e.to_string())?;
        stored.extend(table_set.names().filter_map(|n| next.get(n).map(|v| (n.to_owned(), v))));
        Some(next)
    };
    if let Some(b) = use_sim_time {
        stored.push((USE_SIM_TIME.into(), ParamValue::Bool(b)));
    }
    Ok(Plan { table: next, stored, use_sim_time })
}

fn result(r: Result<(), String>) -> raw::SetParametersResult {
    match r {
        Ok(()) => raw::SetParametersResult { successful: true, reason: String::new() },
        Err(reason) => raw::SetParametersResult { successful: false, reason },
    }
}

impl<T: Parameters + Send + 'static> ParamServer<T> {
    /// Serves `initial` (and `use_sim_time`) for the node `st`; `clock`
    /// follows `use_sim_time`.
    ///
    /// # Errors
    /// [`NodeError::Middleware`] if `/parameter_events` cannot be created.
    pub fn new(
        node: &mut ros2_client::Node,
        ctx: &ros2_client::Context,
        st: &Startup,
        initial: T,
        use_sim_time: bool,
        clock: Option<NodeClock>,
        on_change: OnChange<T>,
    ) -> Result<Arc<Self>, NodeError> {
        let events = node.create_publisher(&ctx.get_parameter_events_topic(), None).map_err(crate::common::mw)?;
        let server = Arc::new(Self {
            state: Mutex::new(State { table: initial, use_sim_time }),
            node_fqn: st.fqn(),
            events,
            on_change,
            clock,
        });
        if let Some(c) = &server.clock {
            c.set_use_sim_time(use_sim_time);
        }
        Ok(server)
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, State<T>> {
        match self.state.lock() {
            Ok(g) => g,
            Err(p) => p.into_inner(),
        }
    }

    /// A copy of the table in force.
    #[must_use]
    pub fn snapshot(&self) -> T {
        self.lock().table.clone()
    }

    fn all(&self) -> Vec<(String, ParamValue)> {
        let s = self.lock();
        let mut v: Vec<(String, ParamValue)> = s.table.describe().into_iter().map(|d| (d.name, d.value)).collect();
        v.push((USE_SIM_TIME.into(), ParamValue::Bool(s.use_sim_time)));
        v
    }

    fn value(&self, name: &str) -> Option<ParamValue> {
        let s = self.lock();
        if name == USE_SIM_TIME { Some(ParamValue::Bool(s.use_sim_time)) } else { s.table.get(name) }
    }

    fn publish_event(&self, new: Vec<(String, ParamValue)>, changed: Vec<(String, ParamValue)>) {
        let p = |v: Vec<(String, ParamValue)>| -> Vec<raw::Parameter> {
            v.into_iter().map(|(name, value)| raw::Parameter { name, value: to_raw(&value) }).collect()
        };
        let now = self.clock.as_ref().map_or_else(wall_ns, NodeClock::now_ns);
        let msg = raw::ParameterEvent {
            stamp: ros2_client::builtin_interfaces::Time::from_nanos(now),
            node: self.node_fqn.clone(),
            new_parameters: p(new),
            changed_parameters: p(changed),
            deleted_parameters: Vec::new(),
        };
        if let Err(e) = self.events.publish(msg) {
            log::warn!("/parameter_events: publish failed: {e:?}");
        }
    }

    /// Applies `set` all or nothing (see [`plan`]), then `on_change`.
    /// Returns the values as stored.
    fn apply(&self, set: &[(String, raw::ParameterValue)]) -> Result<Vec<(String, ParamValue)>, String> {
        let mut s = self.lock();
        let Plan { table, stored, use_sim_time } = plan(&s.table, set)?;
        if let Some(t) = table {
            (self.on_change)(t.clone())?;
            s.table = t;
        }
        if let Some(b) = use_sim_time {
            s.use_sim_time = b;
            if let Some(c) = &self.clock {
                c.set_use_sim_time(b);
            }
        }
        Ok(stored)
    }

    fn set_and_report(&self, set: &[(String, raw::ParameterValue)]) -> Result<(), String> {
        let stored = self.apply(set)?;
        if !stored.is_empty() {
            self.publish_event(Vec::new(), stored);
        }
        Ok(())
    }

    /// Creates the six services and starts one task per service; publishes
    /// the start-up values on `/parameter_events`.
    ///
    /// # Errors
    /// [`NodeError`] for a middleware failure.
    pub fn spawn(
        self: &Arc<Self>,
        rt: &tokio::runtime::Runtime,
        node: &mut ros2_client::Node,
        ctx: &ros2_client::Context,
        st: &Startup,
    ) -> Result<Vec<JoinHandle<()>>, NodeError> {
        const PKG: &str = "rcl_interfaces";
        let mut tasks = Vec::new();
        let list_srv: Server<ListParametersRequest, ListParametersResponse> =
            Server::new(node, ctx, st, "~/list_parameters", PKG, "ListParameters")?;
        let get_srv: Server<GetParametersRequest, GetParametersResponse> =
            Server::new(node, ctx, st, "~/get_parameters", PKG, "GetParameters")?;
        let types_srv: Server<GetParameterTypesRequest, GetParameterTypesResponse> =
            Server::new(node, ctx, st, "~/get_parameter_types", PKG, "GetParameterTypes")?;
        let set_srv: Server<SetParametersRequest, SetParametersResponse> =
            Server::new(node, ctx, st, "~/set_parameters", PKG, "SetParameters")?;
        let atomic_srv: Server<SetParametersRequest, SetParametersAtomicallyResponse> =
            Server::new(node, ctx, st, "~/set_parameters_atomically", PKG, "SetParametersAtomically")?;
        let describe_srv: Server<DescribeParametersRequest, DescribeParametersResponse> =
            Server::new(node, ctx, st, "~/describe_parameters", PKG, "DescribeParameters")?;
        let me = Arc::clone(self);
        tasks.push(rt.spawn(async move {
            list_srv
                .serve(|req| {
                    let names: Vec<String> = me.all().into_iter().map(|(n, _)| n).collect();
                    let result = list(&names, &req.prefixes, req.depth);
                    async move { ListParametersResponse { result } }
                })
                .await;
        }));
        let me = Arc::clone(self);
        tasks.push(rt.spawn(async move {
            get_srv
                .serve(|req| {
                    let values = req.names.iter().map(|n| me.value(n).map_or_else(not_set, |v| to_raw(&v))).collect();
                    async move { GetParametersResponse { values } }
                })
                .await;
        }));
        let me = Arc::clone(self);
        tasks.push(rt.spawn(async move {
            types_srv
                .serve(|req| {
                    let values = req
                        .names
                        .iter()
                        .map(|n| me.value(n).map_or(raw::ParameterType::NOT_SET, |v| type_code(&v)))
                        .collect();
                    async move { GetParameterTypesResponse { values } }
                })
                .await;
        }));
        let me = Arc::clone(self);
        tasks.push(rt.spawn(async move {
            set_srv
                .serve(|req| {
                    let results = req
                        .parameter
                        .iter()
                        .map(|p| result(me.set_and_report(&[(p.name.clone(), p.value.clone())])))
                        .collect();
                    async move { SetParametersResponse { results } }
                })
                .await;
        }));
        let me = Arc::clone(self);
        tasks.push(rt.spawn(async move {
            atomic_srv
                .serve(|req| {
                    let set: Vec<(String, raw::ParameterValue)> =
                        req.parameter.iter().map(|p| (p.name.clone(), p.value.clone())).collect();
                    let r = result(me.set_and_report(&set));
                    async move { SetParametersAtomicallyResponse { result: r } }
                })
                .await;
        }));
        let me = Arc::clone(self);
        tasks.push(rt.spawn(async move {
            describe_srv
                .serve(|req| {
                    let all = me.snapshot().describe();
                    let values = req
                        .names
                        .iter()
                        .map(|n| {
                            if n == USE_SIM_TIME {
                                return use_sim_time_descriptor();
                            }
                            all.iter().find(|d| d.name == *n).map_or_else(
                                || raw::ParameterDescriptor {
                                    name: n.clone(),
                                    r#type: raw::ParameterType::NOT_SET,
                                    description: String::new(),
                                    additional_constraints: String::new(),
                                    read_only: false,
                                    dynamic_typing: false,
                                    floating_point_range: Vec::new(),
                                    integer_range: Vec::new(),
                                },
                                descriptor,
                            )
                        })
                        .collect();
                    async move { DescribeParametersResponse { values } }
                })
                .await;
        }));
        self.publish_event(self.all(), Vec::new());
        Ok(tasks)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn names(v: &[&str]) -> Vec<String> {
        v.iter().map(|s| (*s).to_owned()).collect()
    }

    #[test]
    fn list_follows_rclcpp_prefixes_and_depth() {
        let all = names(&["rate_hz", "fsmc.c", "fsmc.a", "qos.sensor.depth", "qos.command.depth", "use_sim_time"]);
        let r = list(&all, &[], 0);
        assert_eq!(r.names, all);
        assert_eq!(r.prefixes, names(&["fsmc", "qos.sensor", "qos.command"]));
        // depth 1: names without a dot only.
        assert_eq!(list(&all, &[], 1).names, names(&["rate_hz", "use_sim_time"]));
        assert_eq!(list(&all, &[], 2).names, names(&["rate_hz", "fsmc.c", "fsmc.a", "use_sim_time"]));
        // A prefix selects the names below it, within the depth below it
        // (rclcpp counts the dots from the prefix's end, its own separator
        // included: `.sensor.depth` has two).
        assert_eq!(list(&all, &names(&["qos"]), 0).names, names(&["qos.sensor.depth", "qos.command.depth"]));
        assert!(list(&all, &names(&["qos"]), 2).names.is_empty());
        assert_eq!(list(&all, &names(&["qos"]), 3).names.len(), 2);
        assert_eq!(list(&all, &names(&["qos.sensor"]), 2).names, names(&["qos.sensor.depth"]));
        assert_eq!(list(&all, &names(&["fsmc.c"]), 1).names, names(&["fsmc.c"]));
        assert!(list(&all, &names(&["fs"]), 0).names.is_empty(), "a prefix is a whole name segment");
    }

    fn p(name: &str, v: ParamValue) -> (String, raw::ParameterValue) {
        (name.to_owned(), to_raw(&v))
    }

    #[test]
    fn a_set_is_checked_by_the_table_all_or_nothing() {
        use crate::controller_node::ControllerNodeParams;
        let t = ControllerNodeParams::default();
        // An integer for a double is stored (and reported) as a double.
        let plan1 = plan(&t, &[p("imu_timeout_s", ParamValue::Integer(1))]).unwrap();
        assert_eq!(plan1.table.unwrap().runtime.imu_timeout_s, 1.0);
        assert_eq!(plan1.stored, vec![("imu_timeout_s".to_owned(), ParamValue::Double(1.0))]);
        // Read-only: refused, unless unchanged.
        let e = plan(&t, &[p("rate_hz", ParamValue::Double(500.0))]).unwrap_err();
        assert!(e.contains("read-only") && e.contains("rate_hz"), "{e}");
        let same = plan(&t, &[p("rate_hz", ParamValue::Integer(1000))]).unwrap();
        assert!(same.table.is_none() && same.stored.is_empty());
        // One bad value refuses the whole set, naming it.
        let set =
            [p("imu_timeout_s", ParamValue::Double(0.2)), p("fsmc.c", ParamValue::DoubleArray(vec![1.0, -1.0, 1.0]))];
        let e = plan(&t, &set).unwrap_err();
        assert!(e.contains("fsmc.c[1]") && e.contains("-1.0"), "{e}");
        let e = plan(&t, &[p("no_such", ParamValue::Double(1.0))]).unwrap_err();
        assert!(e.contains("unknown parameter 'no_such'"), "{e}");
        let e = plan(&t, &[("fsmc.c".to_owned(), not_set())]).unwrap_err();
        assert!(e.contains("fsmc.c"), "{e}");
        // use_sim_time is the node's.
        let sim = plan(&t, &[p(USE_SIM_TIME, ParamValue::Bool(true))]).unwrap();
        assert_eq!((sim.use_sim_time, sim.table.is_none()), (Some(true), true));
        assert!(plan(&t, &[p(USE_SIM_TIME, ParamValue::Integer(1))]).is_err());
    }

    #[test]
    fn values_round_trip_and_descriptors_carry_the_table() {
        for v in [
            ParamValue::Bool(true),
            ParamValue::Integer(-3),
            ParamValue::Double(0.5),
            ParamValue::String("x".into()),
            ParamValue::DoubleArray(vec![1.0, 2.0]),
            ParamValue::StringArray(vec!["a".into()]),
        ] {
            assert_eq!(from_raw(&to_raw(&v)), Some(v));
        }
        assert_eq!(from_raw(&not_set()), None);
        let d = crate::controller_node::ControllerNodeParams::default().describe();
        let rate = descriptor(d.iter().find(|d| d.name == "rate_hz").unwrap());
        assert!(rate.read_only && rate.description.contains("[Hz]"), "{rate:?}");
        assert_eq!(rate.floating_point_range[0].to_value, 20_000.0);
        assert!(rate.additional_constraints.contains("in (0, 20000]"));
        let prio = descriptor(d.iter().find(|d| d.name == "realtime.fifo_priority").unwrap());
        assert_eq!((prio.integer_range[0].from_value, prio.integer_range[0].to_value), (0, 99));
        let c = descriptor(d.iter().find(|d| d.name == "fsmc.c").unwrap());
        assert!(!c.read_only && c.additional_constraints.contains("each element > 0"), "{c:?}");
    }
}
