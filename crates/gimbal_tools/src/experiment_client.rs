//! `gimbal_experiment --transport ros`: drives a running `gimbal_sim`
//! (lockstep) and `gimbal_controller` (`trigger: sample`) through the
//! protocol over ROS 2, with the nodes' own parameter services and
//! services, and computes the metrics from the simulator's truth topic with
//! the same [`Accumulator`] as the in-process run.
//!
//! Per controller: set its gains (`controller`, `fsmc.*`, `pi.*`,
//! `effort_limit_nm`, `setpoint_sync`). Per experiment: set the simulator's
//! scenario and sensors exactly as [`Protocol::sim_params`] gives them,
//! `~/reset` the controller, then `~/run` the simulator, which answers when
//! the run is over; every sample's truth and state (with the effort as
//! published) are collected on the way.

use std::collections::HashMap;
use std::sync::{Arc, Mutex};
use std::time::Duration;

use futures::{StreamExt, pin_mut};
use ros2_client::parameters::raw;
use ros2_client::rcl_interfaces::{
    GetParametersRequest, GetParametersResponse, SetParametersRequest, SetParametersResponse,
};
use ros2_client::{Client, Node, NodeOptions, ServiceMapping, ServiceTypeName};

use crate::experiment::isolation::{self, IsolationAccumulator, IsolationPlan, IsolationPoint};
use crate::experiment::protocol::Protocol;
use crate::experiment::{Accumulator, RunResult};
use gimbal_core::Axis;
use gimbal_core::control::ControllerConfig;
use gimbal_core::params::{ParamValue, Parameters};
use gimbal_core::time::s_to_ns;
use gimbal_plant::PlantParams;
use gimbal_plant::SimNodeParams;
use gimbal_ros::common::{Environment, NodeError, mw, qos, service_qos, to_ros, until_matched};
use gimbal_ros::msgs::{ControllerState, RosMessage, RosService, SimTruth, Trigger as TriggerSrv, TriggerRequest};
use gimbal_ros::qos::{Reliability, TopicQos};

/// Where the two nodes are.
#[derive(Debug, Clone)]
pub struct RosTargets {
    /// Fully qualified name of the simulator node.
    pub sim: String,
    /// Fully qualified name of the controller node.
    pub controller: String,
    /// Real time (simulator `mode: realtime`, controller `trigger: timer`)
    /// instead of lockstep.
    pub realtime: bool,
}

impl Default for RosTargets {
    fn default() -> Self {
        Self { sim: "/gimbal_sim".into(), controller: "/gimbal_controller".into(), realtime: false }
    }
}

type SetClient = Client<SetParametersRequest, SetParametersResponse>;
type GetClient = Client<GetParametersRequest, GetParametersResponse>;
type TriggerClient = Client<TriggerRequest, <TriggerSrv as RosService>::Response>;

#[derive(Default)]
struct Collected {
    truth: HashMap<i64, [f64; 3]>,
    /// Per truth sample (real time): the age, when applied, of the sensor
    /// sample the effort over the period before it was computed from, s
    /// (negative: no effort applied).
    effort_age_s: HashMap<i64, f64>,
    state: HashMap<i64, ControllerState>,
}

fn name(s: &str) -> Result<ros2_client::Name, NodeError> {
    ros2_client::Name::parse(s).map_err(mw)
}

/// Runs the protocol over ROS 2 for each controller configuration.
///
/// # Errors
/// A message naming what failed: a node not found, a parameter refused
/// (with the node's reason), a run that did not finish, missing samples.
pub fn run_ros(
    protocol: &Protocol,
    plant: &PlantParams,
    configs: &[ControllerConfig],
    targets: &RosTargets,
    progress: &mut dyn FnMut(String),
) -> Result<Vec<RunResult>, NodeError> {
    let runs = |_: &ControllerConfig| -> Vec<(String, SimNodeParams)> {
        protocol.axes.iter().map(|&axis| (axis.to_string(), protocol.sim_params(plant, axis))).collect()
    };
    let plan = Plan { controller_settings: Vec::new(), runs: &runs };
    let per_config = drive(protocol, configs, targets, progress, &plan, &mut |_, ri, _, g| {
        let n = protocol.steps();
        if !targets.realtime && (g.truth.len() as u64) < n {
            // Lockstep is deterministic: a run whose truth lost a sample for
            // good (seen on a loaded machine: the reliable stream skipped
            // 13 of 10 000) is run again rather than failing the experiment.
            log::warn!("{}: {} of {n} truth samples received", protocol.axes[ri], g.truth.len());
            return Ok(None);
        }
        metrics(protocol, protocol.axes[ri], g, targets.realtime).map(Some)
    })?;
    Ok(configs
        .iter()
        .zip(per_config)
        .map(|(config, experiments)| RunResult {
            controller: config.kind,
            transport: "ros".into(),
            duration_s: protocol.duration_s,
            experiments,
        })
        .collect())
}

/// The isolation sweep ([`crate::experiment::isolation`]) over ROS 2 in
/// lockstep: per controller and frequency the simulator gets exactly
/// [`isolation::sim_params`], the controller holds a zero rate (no
/// setpoints: `setpoint_sync` off), and the isolation degree comes from
/// the truth topic through the same accumulator as in-process.
///
/// # Errors
/// As [`run_ros`].
pub fn run_ros_isolation(
    protocol: &Protocol,
    plant: &PlantParams,
    configs: &[ControllerConfig],
    iso: &IsolationPlan,
    targets: &RosTargets,
    progress: &mut dyn FnMut(String),
) -> Result<Vec<IsolationPoint>, NodeError> {
    iso.validate(protocol.control_rate_hz).map_err(|e| NodeError::Runtime(e.to_string()))?;
    let runs = |_: &ControllerConfig| -> Vec<(String, SimNodeParams)> {
        iso.freqs_hz
            .iter()
            .map(|&f| (format!("isolation {f:.3} Hz"), isolation::sim_params(protocol, plant, iso, f)))
            .collect()
    };
    let plan = Plan { controller_settings: vec![("setpoint_sync".into(), ParamValue::Bool(false))], runs: &runs };
    let per_config = drive(protocol, configs, targets, progress, &plan, &mut |ci, ri, sp, g| {
        let f = iso.freqs_hz[ri];
        let base = sp.scenario.base_motion();
        let mut acc = IsolationAccumulator::new(isolation::point_timing_s(f).0);
        let n = (sp.scenario.duration_s * sp.rate_hz).round() as u64;
        for k in 0..n {
            let t = k as f64 * sp.period_s();
            let Some(w) = g.truth.get(&s_to_ns(t)) else {
                log::warn!("isolation {f} Hz: truth sample {k} (t = {t} s) missing: {} of {n} received", g.truth.len());
                return Ok(None);
            };
            let (wb, _) = base.rate_and_acceleration(t);
            acc.push(t, *w, [wb[0], wb[1], wb[2]]);
        }
        Ok(Some(acc.finish(configs[ci].kind, f)))
    })?;
    Ok(per_config.into_iter().flatten().collect())
}

/// What [`drive`] runs: extra controller settings, and per controller the
/// simulator runs (a label and the parameters each).
struct Plan<'a> {
    controller_settings: Vec<(String, ParamValue)>,
    runs: &'a dyn Fn(&ControllerConfig) -> Vec<(String, SimNodeParams)>,
}

/// Turns one run's samples into a result: (controller index, run index,
/// the simulator's parameters, the samples).
/// `Ok(None)`: samples are missing, run it again (a lockstep run is
/// deterministic, so a rerun gives the same samples).
type OnRun<'a, T> = dyn FnMut(usize, usize, &SimNodeParams, &Collected) -> Result<Option<T>, NodeError> + 'a;

/// Runs of a plan that lose samples on the way are repeated this many times at most.
const RUN_ATTEMPTS: usize = 3;

/// Drives the two nodes: per controller its gains, per run the simulator's
/// parameters, `~/reset`, `~/run`; `on_run(controller index, run index,
/// sim parameters, samples)` turns each run's samples into a result.
fn drive<T>(
    protocol: &Protocol,
    configs: &[ControllerConfig],
    targets: &RosTargets,
    progress: &mut dyn FnMut(String),
    plan: &Plan<'_>,
    on_run: &mut OnRun<'_, T>,
) -> Result<Vec<Vec<T>>, NodeError> {
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .map_err(|e| NodeError::Runtime(e.to_string()))?;
    let env = Environment::from_env()?;
    let ctx = env.context("/gimbal_experiment")?;
    let mut node = ctx
        .new_node(
            ros2_client::NodeName::new("/", "gimbal_experiment").map_err(mw)?,
            NodeOptions::new().enable_rosout(false),
        )
        .map_err(mw)?;
    let svc = |n: &mut Node, path: String, pkg: &str, ty: &str| -> Result<SetClient, NodeError> {
        n.create_client(
            ServiceMapping::Enhanced,
            &name(&path)?,
            &ServiceTypeName::new(pkg, ty),
            service_qos(),
            service_qos(),
        )
        .map_err(mw)
    };
    let sim_set = svc(&mut node, format!("{}/set_parameters", targets.sim), "rcl_interfaces", "SetParameters")?;
    let ctl_set = svc(&mut node, format!("{}/set_parameters", targets.controller), "rcl_interfaces", "SetParameters")?;
    let get = |n: &mut Node, path: String| -> Result<GetClient, NodeError> {
        n.create_client(
            ServiceMapping::Enhanced,
            &name(&path)?,
            &ServiceTypeName::new("rcl_interfaces", "GetParameters"),
            service_qos(),
            service_qos(),
        )
        .map_err(mw)
    };
    let ctl_get = get(&mut node, format!("{}/get_parameters", targets.controller))?;
    let sim_get = get(&mut node, format!("{}/get_parameters", targets.sim))?;
    let trig = |n: &mut Node, path: String| -> Result<TriggerClient, NodeError> {
        n.create_client(ServiceMapping::Enhanced, &name(&path)?, &TriggerSrv::type_name(), service_qos(), service_qos())
            .map_err(mw)
    };
    let ctl_reset = trig(&mut node, format!("{}/reset", targets.controller))?;
    let sim_run = trig(&mut node, format!("{}/run", targets.sim))?;

    let reliable = qos(TopicQos { reliability: Reliability::Reliable, depth: 10 });
    let keep_all = reliable.clone().history(ros2_client::qos::History::KeepAll);
    let truth_sub = node
        .create_subscription::<SimTruth>(
            &node
                .create_topic(&name(&format!("{}/truth", targets.sim))?, SimTruth::type_name(), &keep_all)
                .map_err(mw)?,
            None,
        )
        .map_err(mw)?;
    let state_sub = node
        .create_subscription::<ControllerState>(
            &node
                .create_topic(&name(&format!("{}/state", targets.controller))?, ControllerState::type_name(), &keep_all)
                .map_err(mw)?,
            None,
        )
        .map_err(mw)?;
    let spinner = node.spinner().map_err(mw)?;
    let _g = rt.enter();
    let spin = rt.spawn(spinner.spin());
    // The run must not start before our readers are matched to the nodes'
    // writers, or its first samples are lost.
    let wait = Duration::from_secs(20);
    let discovery_started = std::time::Instant::now();
    let (truth_matched, state_matched) = rt.block_on(async {
        let truth = until_matched(wait, || truth_sub.wait_for_publisher(&node)).await;
        let state = until_matched(wait, || state_sub.wait_for_publisher(&node)).await;
        (truth, state)
    });
    if !(truth_matched && state_matched) {
        let seen = |topic: &str, matched: usize| {
            format!("{topic}: {} writer(s) discovered, {matched} matched", node.publisher_count(topic))
        };
        return Err(NodeError::Runtime(format!(
            "the truth and state topics of {} and {} were not matched within {} s (are both nodes running on ROS_DOMAIN_ID={}?); seen: {}; {}",
            targets.sim,
            targets.controller,
            wait.as_secs(),
            env.domain_id,
            seen(&format!("{}/truth", targets.sim), truth_sub.get_publisher_count(&node)),
            seen(&format!("{}/state", targets.controller), state_sub.get_publisher_count(&node)),
        )));
    }
    let collected = Arc::new(Mutex::new(Collected::default()));
    let mut tasks = Vec::new();
    {
        let c = Arc::clone(&collected);
        tasks.push(rt.spawn(async move {
            let s = truth_sub.async_stream();
            pin_mut!(s);
            while let Some(r) = s.next().await {
                let Ok((m, _)) = r.inspect_err(|e| log::warn!("truth: {e:?}")) else { continue };
                if let Ok(mut g) = c.lock() {
                    let stamp = m.header.stamp.to_nanos();
                    g.truth.insert(stamp, m.payload_rate);
                    g.effort_age_s.insert(stamp, m.effort_sample_age);
                }
            }
        }));
    }
    {
        let c = Arc::clone(&collected);
        tasks.push(rt.spawn(async move {
            let s = state_sub.async_stream();
            pin_mut!(s);
            while let Some(r) = s.next().await {
                let Ok((m, _)) = r.inspect_err(|e| log::warn!("state: {e:?}")) else { continue };
                if let Ok(mut g) = c.lock() {
                    g.state.insert(m.header.stamp.to_nanos(), m);
                }
            }
        }));
    }

    let result = rt.block_on(async {
        progress("waiting for gimbal_sim and gimbal_controller services".into());
        let domain = env.domain_id;
        service_found(&sim_run, &node, "gimbal_sim ~/run", domain).await?;
        service_found(&sim_set, &node, "gimbal_sim set_parameters", domain).await?;
        service_found(&ctl_set, &node, "gimbal_controller set_parameters", domain).await?;
        service_found(&ctl_get, &node, "gimbal_controller get_parameters", domain).await?;
        service_found(&ctl_reset, &node, "gimbal_controller ~/reset", domain).await?;
        service_found(&sim_get, &node, "gimbal_sim get_parameters", domain).await?;
        log::info!(
            "discovery: every writer and service of both nodes matched {:.0} ms after the readers were created",
            discovery_started.elapsed().as_secs_f64() * 1e3
        );
        // The controller must step once per sample for lockstep.
        let got =
            call(&ctl_get, GetParametersRequest { names: vec!["trigger".into(), "rate_hz".into()] }, 10.0).await?;
        let trigger = got.values.first().map(|v| v.string_value.clone()).unwrap_or_default();
        let rate =
            got.values.get(1).map_or(f64::NAN, |v| if v.ptype == 2 { v.int_value as f64 } else { v.double_value });
        // Lockstep needs one step per sample; real time runs on either
        // trigger (`sample` when the IMU comes at the control rate).
        let (want_trigger, want_mode) = if targets.realtime { ("sample", "realtime") } else { ("sample", "lockstep") };
        if trigger != want_trigger && !(targets.realtime && trigger == "timer") {
            return Err(NodeError::Runtime(format!(
                "{} has trigger = {trigger:?}: start it with --ros-args -p trigger:={want_trigger} for {want_mode}",
                targets.controller
            )));
        }
        let got = call(&sim_get, GetParametersRequest { names: vec!["mode".into()] }, 10.0).await?;
        let mode = got.values.first().map(|v| v.string_value.clone()).unwrap_or_default();
        if mode != want_mode {
            return Err(NodeError::Runtime(format!(
                "{} has mode = {mode:?}: start it with --ros-args -p mode:={want_mode}",
                targets.sim
            )));
        }
        if rate != protocol.control_rate_hz {
            return Err(NodeError::Runtime(format!(
                "{} runs at rate_hz = {rate}, the protocol at {} Hz: start it with -p rate_hz:={}",
                targets.controller, protocol.control_rate_hz, protocol.control_rate_hz
            )));
        }
        let mut out = Vec::with_capacity(configs.len());
        for (ci, config) in configs.iter().enumerate() {
            let mut cp = config.describe();
            cp.retain(|d| !d.read_only());
            let mut set: Vec<(String, ParamValue)> = cp.into_iter().map(|d| (d.name, d.value)).collect();
            set.extend(protocol.controller_node_settings());
            set.extend(plan.controller_settings.iter().cloned());
            set_params(&ctl_set, &targets.controller, &set).await?;
            let mut results = Vec::new();
            for (ri, (label, sp)) in (plan.runs)(config).into_iter().enumerate() {
                let mut result = None;
                for attempt in 1..=RUN_ATTEMPTS {
                    let set: Vec<(String, ParamValue)> =
                        sp.describe().into_iter().filter(|d| !d.read_only()).map(|d| (d.name, d.value)).collect();
                    set_params(&sim_set, &targets.sim, &set).await?;
                    let r = call(&ctl_reset, TriggerRequest::default(), 10.0).await?;
                    if !r.success {
                        return Err(NodeError::Runtime(format!("{}/reset refused: {}", targets.controller, r.message)));
                    }
                    if let Ok(mut g) = collected.lock() {
                        *g = Collected::default();
                    }
                    progress(format!("{} {label}: running", config.kind));
                    let duration_s = sp.scenario.duration_s;
                    let budget = 60.0 + 30.0 * duration_s;
                    let r = call(&sim_run, TriggerRequest::default(), budget).await?;
                    if !r.success {
                        return Err(NodeError::Runtime(format!("{}/run failed: {}", targets.sim, r.message)));
                    }
                    let n = (duration_s * sp.rate_hz).round() as u64;
                    wait_complete(n, sp.period_s(), &collected, targets.realtime).await;
                    let g = collected.lock().map_err(|_| NodeError::Runtime("collector poisoned".into()))?;
                    result = on_run(ci, ri, &sp, &g)?;
                    if result.is_some() {
                        break;
                    }
                    progress(format!(
                        "{} {label}: samples lost (attempt {attempt} of {RUN_ATTEMPTS}), running it again",
                        config.kind
                    ));
                }
                results.push(result.ok_or_else(|| {
                    NodeError::Runtime(format!("{} {label}: samples lost in {RUN_ATTEMPTS} runs", config.kind))
                })?);
            }
            out.push(results);
        }
        Ok(out)
    });
    for t in &tasks {
        t.abort();
    }
    rt.block_on(async {
        for t in tasks {
            let _ = t.await;
        }
    });
    drop((sim_set, ctl_set, ctl_get, sim_get, ctl_reset, sim_run));
    drop(node);
    rt.block_on(async {
        let _ = tokio::time::timeout(Duration::from_secs(2), spin).await;
    });
    drop(ctx);
    result
}

async fn call<Req: ros2_client::Message + Clone + 'static, Resp: ros2_client::Message + 'static>(
    c: &Client<Req, Resp>,
    req: Req,
    timeout_s: f64,
) -> Result<Resp, NodeError> {
    match tokio::time::timeout(Duration::from_secs_f64(timeout_s), gimbal_ros::service::call_service(c, req)).await {
        Ok(Ok(r)) => Ok(r),
        Ok(Err(e)) => Err(NodeError::Middleware(format!("service call failed: {e:?}"))),
        Err(_) => Err(NodeError::Runtime(format!("service call timed out after {timeout_s} s"))),
    }
}

async fn set_params(c: &SetClient, node: &str, set: &[(String, ParamValue)]) -> Result<(), NodeError> {
    let parameter: Vec<raw::Parameter> = set
        .iter()
        .map(|(n, v)| raw::Parameter::from(ros2_client::Parameter { name: n.clone(), value: to_ros(v) }))
        .collect();
    let r = call(c, SetParametersRequest { parameter }, 20.0).await?;
    for ((n, v), res) in set.iter().zip(&r.results) {
        if !res.successful {
            return Err(NodeError::Runtime(format!("{node}: parameter {n} = {v} refused: {}", res.reason)));
        }
    }
    if r.results.len() != set.len() {
        return Err(NodeError::Runtime(format!(
            "{node}: set_parameters answered {} of {} results",
            r.results.len(),
            set.len()
        )));
    }
    Ok(())
}

/// Waits (up to 5 s) for the last of `n` samples `period_s` apart: the
/// run's answer may overtake the last truth and state samples. A reliable
/// reader hands samples over in order, so once the last is in, an earlier
/// one still missing was given up by the middleware (counted by the caller).
async fn wait_complete(n: u64, period_s: f64, c: &Mutex<Collected>, realtime: bool) {
    let last_stamp = s_to_ns(n.saturating_sub(1) as f64 * period_s);
    for _ in 0..200 {
        let done = c
            .lock()
            .map(|g| g.truth.contains_key(&last_stamp) && (realtime || g.state.contains_key(&last_stamp)))
            .unwrap_or(false);
        if done {
            break;
        }
        tokio::time::sleep(Duration::from_millis(25)).await;
    }
}

/// Metrics from the collected samples. In real time the controller stamps
/// its outputs with wall time, so effort and state cannot be matched to
/// simulation samples: saturation is then not counted and the final gains
/// are those of the newest state received.
fn metrics(
    protocol: &Protocol,
    axis: Axis,
    g: &Collected,
    realtime: bool,
) -> Result<crate::experiment::ExperimentResult, NodeError> {
    let n = protocol.steps();
    let period = protocol.period_s();
    let last_stamp = s_to_ns((n - 1) as f64 * period);
    let scenario = protocol.sim_params(&PlantParams::default(), axis).scenario;
    let command = scenario.command();
    let mut acc = Accumulator::new(axis, period, protocol.window_s, protocol.record);
    let mut missing = 0u64;
    for k in 0..n {
        let t = k as f64 * period;
        let stamp = s_to_ns(t);
        let rate = match g.truth.get(&stamp) {
            Some(r) => *r,
            // Real time cannot wait for a lost sample: it is left out of the
            // metrics and counted (a reliable writer drops a sample when its
            // send window stays full for 100 ms on a loaded machine).
            None if realtime => {
                missing += 1;
                continue;
            }
            None => {
                return Err(NodeError::Runtime(format!(
                    "{axis}: truth sample {k} (t = {t} s) missing: {} of {n} received",
                    g.truth.len()
                )));
            }
        };
        let cmd = command.as_ref().map_or([0.0; 3], |c| [c[0].value(t), c[1].value(t), c[2].value(t)]);
        // The effort as published is in the state of the same step.
        let state = g.state.get(&stamp);
        let effort = state.map_or([f64::NAN; 3], |s| s.effort);
        let saturated = state.is_some_and(|s| s.saturated.iter().any(|&x| x));
        acc.push(t, cmd, rate, effort, saturated);
    }
    let last_state =
        if realtime { g.state.iter().max_by_key(|(k, _)| **k).map(|(_, v)| v) } else { g.state.get(&last_stamp) };
    let (f, sigma) = last_state.map_or(([f64::NAN; 9], [f64::NAN; 3]), |s| (s.f, s.sigma));
    if realtime {
        let line = loop_delay_line(&g.effort_age_s, period);
        eprintln!("  {axis}: {line}");
    }
    if missing > 0 {
        log::warn!("{axis}: {missing} of {n} truth samples lost in real time; the metrics leave them out");
        eprintln!("  {axis}: {missing} of {n} truth samples lost in real time (left out of the metrics)");
    }
    if !realtime && g.state.len() as u64 != n {
        log::warn!("{axis}: {} of {n} controller states received; saturation counts may be low", g.state.len());
    }
    Ok(acc.finish(f, sigma))
}

/// The loop delay distribution of a real-time run, one line: per applied
/// effort, the age of the sensor sample it was computed from (sensor
/// publication to the simulator's tick that applies it), in ms and in
/// control periods of `period_s`, with the share of efforts one, two and
/// more periods old. One period is the least this simulator can give: a
/// torque computed from sample k is applied from tick k + 1 on.
fn loop_delay_line(ages_s: &HashMap<i64, f64>, period_s: f64) -> String {
    let mut a: Vec<f64> = ages_s.values().copied().filter(|x| *x >= 0.0).collect();
    let none = ages_s.len() - a.len();
    if a.is_empty() {
        return format!("loop delay: no applied effort reported ({none} samples without)");
    }
    a.sort_by(f64::total_cmp);
    let q = |p: f64| a[((p * a.len() as f64).ceil() as usize).clamp(1, a.len()) - 1];
    // Ages sit at whole periods (the simulator's ticks) plus tick jitter.
    let periods = |x: f64| (x / period_s).round().max(1.0);
    let share = |k: f64| 100.0 * a.iter().filter(|&&x| periods(x) == k).count() as f64 / a.len() as f64;
    let beyond = 100.0 * a.iter().filter(|&&x| periods(x) > 2.0).count() as f64 / a.len() as f64;
    format!(
        "loop delay (sensor sample to applied torque) over {} efforts: p50 {:.3} ms, p90 {:.3} ms, p99 {:.3} ms, max {:.3} ms ({:.2} / {:.2} / {:.2} / {:.2} periods); 1 period {:.1} %, 2 periods {:.1} %, more {:.1} %; {none} samples without effort",
        a.len(),
        1e3 * q(0.5),
        1e3 * q(0.9),
        1e3 * q(0.99),
        1e3 * q(1.0),
        q(0.5) / period_s,
        q(0.9) / period_s,
        q(0.99) / period_s,
        q(1.0) / period_s,
        share(1.0),
        share(2.0),
        beyond
    )
}

/// Waits up to 20 s for the server of `client` (`what` names it in the error).
async fn service_found<Req: ros2_client::Message + 'static, Resp: ros2_client::Message + 'static>(
    client: &Client<Req, Resp>,
    node: &Node,
    what: &str,
    domain: u16,
) -> Result<(), NodeError> {
    if until_matched(Duration::from_secs(20), || client.wait_for_service(node)).await {
        Ok(())
    } else {
        Err(NodeError::Runtime(format!(
            "{what}: service not found within 20 s (are both nodes running on ROS_DOMAIN_ID={domain}?)"
        )))
    }
}
