//! `gimbal_controller`: the runtime of [`crate::runtime::controller`] on
//! ROS 2.
//!
//! Threads: the tokio runtime runs the spinner (parameter services,
//! `/parameter_events`), one task per subscription and service, and the
//! 1 Hz diagnostics; a dedicated control thread owns the
//! [`ControllerRuntime`] and steps it (absolute-deadline timer, or once per
//! complete sample); a publisher thread turns its outputs into messages.
//! The control thread shares no lock with the DDS threads: inputs and
//! outputs cross bounded lock-free channels, and messages (which allocate)
//! are built and published off it.

use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::thread;
use std::time::Duration;

use crossbeam_channel::{Receiver, RecvTimeoutError, Sender, TryRecvError, TrySendError, bounded};
use futures::{StreamExt, pin_mut};
use ros2_client::Publisher;

use super::common::{
    LiveParams, NodeClock, NodeError, Startup, mw, node_runtime, qos, server, shutdown, spawn_parameter_upkeep,
    wait_for_shutdown_signal, wall_ns,
};
use super::convert::{self, LoopTiming};
use super::msgs::{
    Clock, ControllerState, DiagnosticArray, DiagnosticStatus, Float64MultiArray, Header, Imu, JointState, KeyValue,
    QuaternionStamped, RosMessage, SetBool, SetBoolResponse, Time, Trigger as TriggerSrv, TriggerResponse,
    Vector3Stamped,
};
use crate::control::ControllerKind;
use crate::params::{self, ParamValue, Parameters};
use crate::rt::{self, Ticker};
use crate::runtime::controller::{Counters, ImuExtras, Status, StepOutput, Trigger, match_joint_state};
use crate::runtime::{ControllerNodeParams, ControllerRuntime, ns_to_s, s_to_ns};

/// Default node name.
pub const NODE_NAME: &str = "gimbal_controller";

/// A message for the control thread. Copy payloads only (no allocation, no
/// drop work on the control thread), except the rare parameter update.
#[derive(Debug)]
enum Input {
    Imu { stamp_ns: i64, rate: [f64; 3], extras: ImuExtras, rx_ns: i64 },
    Joints { stamp_ns: i64, pos: [f64; 3], vel: [f64; 3], rx_ns: i64 },
    JointsRejected,
    RateSetpoint { stamp_ns: i64, v: [f64; 3], rx_ns: i64 },
    AngleSetpoint { stamp_ns: i64, v: [f64; 3], rx_ns: i64 },
    AttitudeSetpoint { stamp_ns: i64, q: [f64; 4], rx_ns: i64 },
    Enable(bool),
    Reset,
    Params(Box<ControllerNodeParams>),
    Stop,
}

/// What the control thread hands to the publisher thread per step.
#[derive(Debug, Clone, Copy)]
struct Output {
    out: StepOutput,
    kind: ControllerKind,
    enabled: bool,
    /// Time since the previous step started (monotonic), s; 0 for the first.
    period_s: f64,
    /// Timer wake-up lateness, s (0 with the sample trigger).
    late_s: f64,
    counters: Counters,
    imu_age_s: f64,
    /// The same output again (the simulator re-sent a sample we answered).
    resend: bool,
    /// IMU rate measured from the stamps, Hz (NaN until two samples).
    sample_rate_hz: f64,
    /// `trigger: sample` and the measured rate is more than 10 % off `rate_hz`.
    sample_rate_warn: bool,
    /// Input messages dropped because the control thread's queue was full.
    dropped_inputs: u64,
    /// Outputs the control thread dropped because the publisher's queue was
    /// full (before this one).
    dropped_outputs: u64,
    /// Publish `~/sliding_surface` and `~/sigma` every this many steps
    /// (`debug_rate_hz` in force, against the step rate).
    debug_every: u64,
}

/// Loop-timing statistics over the whole run: a histogram of the measured
/// periods at 1 µs resolution up to 20 ms (longer ones count as 20 ms in
/// the percentiles; the maximum is exact).
#[derive(Debug, Clone)]
struct LoopStats {
    bins: Vec<u64>,
    count: u64,
    max_s: f64,
    misses: u64,
    nominal_s: f64,
}

const BIN_S: f64 = 1e-6;

impl LoopStats {
    fn new(nominal_s: f64) -> Self {
        Self { bins: vec![0; 20_001], count: 0, max_s: 0.0, misses: 0, nominal_s }
    }

    fn push(&mut self, period_s: f64, late_s: f64) {
        if period_s <= 0.0 {
            return;
        }
        let i = ((period_s / BIN_S).round() as usize).min(self.bins.len() - 1);
        self.bins[i] += 1;
        self.count += 1;
        self.max_s = self.max_s.max(period_s);
        // A deadline is missed when the step starts more than half a period late.
        self.misses += u64::from(late_s > 0.5 * self.nominal_s);
    }

    /// (p50, p99) of all periods so far, s.
    fn percentiles(&self) -> (f64, f64) {
        if self.count == 0 {
            return (0.0, 0.0);
        }
        let rank = |q: f64| ((q * self.count as f64).ceil() as u64).max(1);
        let (r50, r99) = (rank(0.5), rank(0.99));
        let (mut p50, mut p99, mut seen) = (None, None, 0u64);
        for (i, n) in self.bins.iter().enumerate() {
            seen += n;
            if p50.is_none() && seen >= r50 {
                p50 = Some(i as f64 * BIN_S);
            }
            if seen >= r99 {
                p99 = Some(i as f64 * BIN_S);
                break;
            }
        }
        (p50.unwrap_or(0.0), p99.unwrap_or(0.0))
    }
}

/// The latest state, for the diagnostics task. Handed over by value through
/// a bounded channel (see [`offer_snapshot`]): the publisher thread, which
/// may run `SCHED_FIFO`, shares no lock with the tokio task.
#[derive(Debug, Clone, Copy, Default)]
struct Snapshot {
    last: Option<Output>,
    p50_s: f64,
    p99_s: f64,
    max_s: f64,
    misses: u64,
    published: u64,
    publish_failures: u64,
}

/// Runs the node until SIGINT/SIGTERM. `args` excludes `argv[0]`.
///
/// # Errors
/// [`NodeError`] for bad arguments, files, parameters or environment
/// (before any DDS traffic), or a middleware failure.
pub fn run(args: Vec<String>) -> Result<(), NodeError> {
    let st = Startup::parse(args, NODE_NAME)?;
    let log_rx = st.init_logging();
    let mut overrides = st.overrides()?;
    let use_sim_time = match overrides.remove("use_sim_time") {
        Some(v) => params::as_bool("use_sim_time", &v)?,
        None => false,
    };
    let params = ControllerNodeParams::default().with(&overrides)?;
    let runtime = ControllerRuntime::new(params.clone())?;
    if params.lock_memory {
        match rt::lock_memory() {
            Ok(()) => log::info!("memory locked (mlockall)"),
            Err(e) => log::warn!("realtime.lock_memory refused ({e}); memory not locked"),
        }
    }
    log::info!(
        "{}: {} at {} Hz, trigger {}, joints {:?}, domain {}, discovery {:?}",
        st.fqn(),
        params.control.kind,
        params.rate_hz,
        params.trigger,
        params.joints,
        st.env.domain_id,
        st.env.discovery
    );

    let tokio_rt = node_runtime()?;
    let ctx = st.env.context()?;
    let (in_tx, in_rx) = bounded::<Input>(4096);
    let dropped_inputs = Arc::new(AtomicU64::new(0));
    let (norm_tx, norm_rx) = bounded::<(String, ParamValue)>(64);
    let live = LiveParams::new(params.clone());
    let opts = {
        let in_tx = in_tx.clone();
        live.node_options(
            use_sim_time,
            ControllerNodeParams::is_read_only,
            // Never block the spinner: a full queue refuses the set.
            move |p| match in_tx.try_send(Input::Params(Box::new(p))) {
                Ok(()) => Ok(()),
                Err(TrySendError::Full(_)) => Err("control thread input queue full; try again".into()),
                Err(TrySendError::Disconnected(_)) => Err("control thread stopped".into()),
            },
            move |n, v| {
                let _ = norm_tx.try_send((n, v));
            },
        )
    };
    let mut node = ctx.new_node(st.ros_node_name()?, opts).map_err(mw)?;
    live.start();

    let sensor_qos = qos(params.sensor_qos);
    let command_qos = qos(params.command_qos);
    let imu_sub = node
        .create_subscription::<Imu>(
            &node.create_topic(&st.name("imu")?, Imu::type_name(), &sensor_qos).map_err(mw)?,
            None,
        )
        .map_err(mw)?;
    let js_sub = node
        .create_subscription::<JointState>(
            &node.create_topic(&st.name("joint_states")?, JointState::type_name(), &sensor_qos).map_err(mw)?,
            None,
        )
        .map_err(mw)?;
    let rate_sub = node
        .create_subscription::<Vector3Stamped>(
            &node.create_topic(&st.name("setpoint/rate")?, Vector3Stamped::type_name(), &command_qos).map_err(mw)?,
            None,
        )
        .map_err(mw)?;
    let angle_sub = node
        .create_subscription::<Vector3Stamped>(
            &node.create_topic(&st.name("setpoint/angle")?, Vector3Stamped::type_name(), &command_qos).map_err(mw)?,
            None,
        )
        .map_err(mw)?;
    let attitude_sub = node
        .create_subscription::<QuaternionStamped>(
            &node
                .create_topic(&st.name("setpoint/attitude")?, QuaternionStamped::type_name(), &command_qos)
                .map_err(mw)?,
            None,
        )
        .map_err(mw)?;
    let clock_qos = qos(crate::runtime::controller::TopicQos {
        reliability: crate::runtime::controller::Reliability::BestEffort,
        depth: 1,
    });
    let clock_sub = node
        .create_subscription::<Clock>(
            &node.create_topic(&st.name("/clock")?, Clock::type_name(), &clock_qos).map_err(mw)?,
            None,
        )
        .map_err(mw)?;

    let pubs = Publishers {
        effort: node
            .create_publisher(
                &node.create_topic(&st.name("effort")?, JointState::type_name(), &command_qos).map_err(mw)?,
                None,
            )
            .map_err(mw)?,
        effort_commands: node
            .create_publisher(
                &node
                    .create_topic(&st.name("effort_commands")?, Float64MultiArray::type_name(), &command_qos)
                    .map_err(mw)?,
                None,
            )
            .map_err(mw)?,
        state: node
            .create_publisher(
                &node.create_topic(&st.name("~/state")?, ControllerState::type_name(), &command_qos).map_err(mw)?,
                None,
            )
            .map_err(mw)?,
        sliding_surface: node
            .create_publisher(
                &node
                    .create_topic(&st.name("~/sliding_surface")?, Vector3Stamped::type_name(), &command_qos)
                    .map_err(mw)?,
                None,
            )
            .map_err(mw)?,
        sigma: node
            .create_publisher(
                &node.create_topic(&st.name("~/sigma")?, Vector3Stamped::type_name(), &command_qos).map_err(mw)?,
                None,
            )
            .map_err(mw)?,
        attitude: node
            .create_publisher(
                &node
                    .create_topic(&st.name("~/attitude")?, QuaternionStamped::type_name(), &command_qos)
                    .map_err(mw)?,
                None,
            )
            .map_err(mw)?,
    };
    let diag_pub: Publisher<DiagnosticArray> = node
        .create_publisher(
            &node.create_topic(&st.name("/diagnostics")?, DiagnosticArray::type_name(), &command_qos).map_err(mw)?,
            None,
        )
        .map_err(mw)?;
    let enable_srv = server::<SetBool>(&mut node, &st, "~/enable")?;
    let reset_srv = server::<TriggerSrv>(&mut node, &st, "~/reset")?;
    let spinner = node.spinner().map_err(mw)?;
    let logging = node.logging_handle();
    let node = Arc::new(node);
    let clock = NodeClock::new(use_sim_time);

    let _guard = tokio_rt.enter();
    let spin_task = tokio_rt.spawn(spinner.spin());
    let mut tasks = Vec::new();
    if let Some(rx) = log_rx {
        tasks.push(tokio_rt.spawn(super::common::forward_rosout(logging, rx)));
    }
    {
        let (tx, clock, dropped) = (in_tx.clone(), clock.clone(), Arc::clone(&dropped_inputs));
        tasks.push(tokio_rt.spawn(async move {
            let s = imu_sub.async_stream();
            pin_mut!(s);
            while let Some(r) = s.next().await {
                match r {
                    Ok((m, _)) => {
                        let v = m.angular_velocity;
                        let input = Input::Imu {
                            stamp_ns: m.header.stamp.to_nanos(),
                            rate: [v.x, v.y, v.z],
                            extras: convert::imu_extras(&m),
                            rx_ns: clock.now_ns(),
                        };
                        offer(&tx, input, "imu", &dropped);
                    }
                    Err(e) => log::warn!("imu: receive error {e:?}"),
                }
            }
        }));
    }
    {
        let (tx, clock, joints) = (in_tx.clone(), clock.clone(), params.joints.clone());
        let dropped = Arc::clone(&dropped_inputs);
        tasks.push(tokio_rt.spawn(async move {
            let s = js_sub.async_stream();
            pin_mut!(s);
            let mut rejected = 0u64;
            while let Some(r) = s.next().await {
                match r {
                    Ok((m, _)) => match match_joint_state(&joints, &m.name, &m.position, &m.velocity) {
                        Ok((pos, vel)) => {
                            let stamp_ns = m.header.stamp.to_nanos();
                            let input = Input::Joints { stamp_ns, pos, vel, rx_ns: clock.now_ns() };
                            offer(&tx, input, "joint_states", &dropped);
                        }
                        Err(e) => {
                            rejected += 1;
                            if rejected.is_power_of_two() {
                                log::warn!("rejected joint_states ({rejected} so far): {e}");
                            }
                            offer(&tx, Input::JointsRejected, "joint_states", &dropped);
                        }
                    },
                    Err(e) => log::warn!("joint_states: receive error {e:?}"),
                }
            }
        }));
    }
    for (sub, angle) in [(rate_sub, false), (angle_sub, true)] {
        let (tx, clock, dropped) = (in_tx.clone(), clock.clone(), Arc::clone(&dropped_inputs));
        tasks.push(tokio_rt.spawn(async move {
            let s = sub.async_stream();
            pin_mut!(s);
            while let Some(r) = s.next().await {
                match r {
                    Ok((m, _)) => {
                        let (stamp_ns, v) = (m.header.stamp.to_nanos(), [m.vector.x, m.vector.y, m.vector.z]);
                        let rx_ns = clock.now_ns();
                        let input = if angle {
                            Input::AngleSetpoint { stamp_ns, v, rx_ns }
                        } else {
                            Input::RateSetpoint { stamp_ns, v, rx_ns }
                        };
                        offer(&tx, input, "setpoint", &dropped);
                    }
                    Err(e) => log::warn!("setpoint: receive error {e:?}"),
                }
            }
        }));
    }
    {
        let (tx, clock, dropped) = (in_tx.clone(), clock.clone(), Arc::clone(&dropped_inputs));
        tasks.push(tokio_rt.spawn(async move {
            let s = attitude_sub.async_stream();
            pin_mut!(s);
            while let Some(r) = s.next().await {
                match r {
                    Ok((m, _)) => {
                        let o = m.quaternion;
                        let input = Input::AttitudeSetpoint {
                            stamp_ns: m.header.stamp.to_nanos(),
                            q: [o.x, o.y, o.z, o.w],
                            rx_ns: clock.now_ns(),
                        };
                        offer(&tx, input, "setpoint/attitude", &dropped);
                    }
                    Err(e) => log::warn!("setpoint/attitude: receive error {e:?}"),
                }
            }
        }));
    }
    {
        let clock = clock.clone();
        tasks.push(tokio_rt.spawn(async move {
            let s = clock_sub.async_stream();
            pin_mut!(s);
            while let Some(r) = s.next().await {
                if let Ok((m, _)) = r {
                    clock.set_sim_ns(m.clock.to_nanos());
                }
            }
        }));
    }
    {
        let (tx, dropped) = (in_tx.clone(), Arc::clone(&dropped_inputs));
        tasks.push(tokio_rt.spawn(async move {
            let reqs = enable_srv.receive_request_stream();
            pin_mut!(reqs);
            while let Some(r) = reqs.next().await {
                if let Ok((id, req)) = r {
                    let ok = offer(&tx, Input::Enable(req.data), "~/enable", &dropped);
                    let message = match (ok, req.data) {
                        (false, _) => "refused: control thread input queue full",
                        (true, true) => "enabled",
                        (true, false) => "disabled: zero effort, adaptation frozen",
                    };
                    let resp = SetBoolResponse { success: ok, message: message.into() };
                    if let Err(e) = enable_srv.async_send_response(id, resp).await {
                        log::warn!("~/enable: response failed: {e:?}");
                    }
                    log::info!("~/enable({}): {message}", req.data);
                }
            }
        }));
    }
    {
        let (tx, dropped) = (in_tx.clone(), Arc::clone(&dropped_inputs));
        tasks.push(tokio_rt.spawn(async move {
            let reqs = reset_srv.receive_request_stream();
            pin_mut!(reqs);
            while let Some(r) = reqs.next().await {
                if let Ok((id, _)) = r {
                    let ok = offer(&tx, Input::Reset, "~/reset", &dropped);
                    let message = if ok {
                        "adaptive gains and integrators back to their initial values"
                    } else {
                        "refused: control thread input queue full"
                    };
                    let resp = TriggerResponse { success: ok, message: message.into() };
                    if let Err(e) = reset_srv.async_send_response(id, resp).await {
                        log::warn!("~/reset: response failed: {e:?}");
                    }
                    log::info!("~/reset");
                }
            }
        }));
    }
    tasks.push(spawn_parameter_upkeep(&tokio_rt, Arc::clone(&node), norm_rx, Some(clock.clone())));
    let (snap_tx, snap_rx) = bounded::<Snapshot>(SNAPSHOT_QUEUE);
    {
        let (clock, name) = (clock.clone(), format!("{}: control", st.node_name));
        let rate_hz = params.rate_hz;
        tasks.push(tokio_rt.spawn(async move {
            let mut tick = tokio::time::interval(Duration::from_secs(1));
            let mut snap = Snapshot::default();
            loop {
                tick.tick().await;
                // try_recv only: a receiver that never blocks never
                // registers a waker, so the sender takes no lock either.
                while let Ok(s) = snap_rx.try_recv() {
                    snap = s;
                }
                let msg = diagnostics(&name, rate_hz, &snap, clock.now_ns());
                if let Err(e) = diag_pub.async_publish(msg).await {
                    log::debug!("/diagnostics publish failed: {e:?}");
                }
            }
        }));
    }

    let (out_tx, out_rx) = bounded::<Output>(4096);
    let control = {
        let clock = clock.clone();
        thread::Builder::new()
            .name("control".into())
            .spawn(move || control_loop(runtime, &in_rx, &out_tx, &clock, &dropped_inputs))
            .map_err(|e| NodeError::Runtime(e.to_string()))?
    };
    let publisher = {
        let joints = params.joints.to_vec();
        let nominal = params.period_s();
        let prio = params.fifo_priority;
        thread::Builder::new()
            .name("publish".into())
            .spawn(move || {
                // The effort must not wait behind ordinary threads either.
                if prio > 0
                    && let Err(e) = rt::set_fifo_priority((prio - 1).max(1) as i32)
                {
                    log::warn!("publisher thread: SCHED_FIFO refused ({e})");
                }
                publish_loop(&out_rx, &pubs, &joints, nominal, &snap_tx)
            })
            .map_err(|e| NodeError::Runtime(e.to_string()))?
    };

    wait_for_shutdown_signal(&tokio_rt);
    log::info!("{}: shutting down", st.fqn());
    let _ = in_tx.send(Input::Stop);
    let _ = control.join();
    let _ = publisher.join();
    shutdown(&tokio_rt, tasks, node, spin_task, ctx);
    Ok(())
}

/// Queues `input` for the control thread without blocking (this runs on a
/// tokio worker or the spinner); a full queue drops it, counted in
/// `dropped`. Returns whether it was queued.
fn offer(tx: &Sender<Input>, input: Input, topic: &str, dropped: &AtomicU64) -> bool {
    match tx.try_send(input) {
        Ok(()) => true,
        Err(TrySendError::Full(_)) => {
            let n = dropped.fetch_add(1, Ordering::Relaxed) + 1;
            if n.is_power_of_two() {
                log::warn!("{topic}: control thread input queue full, message dropped ({n} inputs dropped so far)");
            }
            false
        }
        Err(TrySendError::Disconnected(_)) => false,
    }
}

/// Capacity of the publisher → diagnostics snapshot queue (offers every
/// 0.5 s, read every 1 s).
const SNAPSHOT_QUEUE: usize = 4;

/// How often the publisher thread offers a snapshot.
const SNAPSHOT_PERIOD: Duration = Duration::from_millis(500);

/// Hands a snapshot to the diagnostics task: no lock, no allocation, never
/// blocks; when the queue is full (the task is behind) this one is skipped
/// and the next offer, 0.5 s later, carries the news.
impl Snapshot {
    /// The publisher's view after `published` steps, with the loop percentiles given.
    fn of(last: Output, p50_s: f64, p99_s: f64, stats: &LoopStats, published: u64, publish_failures: u64) -> Self {
        Snapshot {
            last: Some(last),
            p50_s,
            p99_s,
            max_s: stats.max_s,
            misses: stats.misses,
            published,
            publish_failures,
        }
    }
}

fn offer_snapshot(tx: &Sender<Snapshot>, s: Snapshot) {
    let _ = tx.try_send(s);
}

struct Publishers {
    effort: Publisher<JointState>,
    effort_commands: Publisher<Float64MultiArray>,
    state: Publisher<ControllerState>,
    sliding_surface: Publisher<Vector3Stamped>,
    sigma: Publisher<Vector3Stamped>,
    attitude: Publisher<QuaternionStamped>,
}

fn apply(rt: &mut ControllerRuntime, input: Input, rejected_log: &mut u64, now_ns: i64) -> bool {
    let result = match input {
        Input::Imu { stamp_ns, rate, extras, rx_ns } => rt.on_imu_full(stamp_ns, rate, extras, rx_ns),
        Input::Joints { stamp_ns, pos, vel, rx_ns } => rt.on_joint_arrays(stamp_ns, pos, vel, rx_ns),
        Input::JointsRejected => {
            rt.count_rejected_joint_state();
            Ok(())
        }
        Input::RateSetpoint { stamp_ns, v, rx_ns } => rt.on_rate_setpoint(stamp_ns, v, rx_ns),
        Input::AngleSetpoint { stamp_ns, v, rx_ns } => rt.on_angle_setpoint(stamp_ns, v, rx_ns),
        Input::AttitudeSetpoint { stamp_ns, q, rx_ns } => rt.on_attitude_setpoint(stamp_ns, q, rx_ns),
        Input::Enable(on) => {
            if let Err(e) = rt.set_enabled(on, now_ns) {
                log::warn!("~/enable refused: {e}");
            }
            Ok(())
        }
        Input::Reset => {
            rt.reset();
            Ok(())
        }
        Input::Params(p) => {
            if let Err(e) = rt.retune(*p) {
                log::error!("parameter update refused by the runtime: {e}");
            }
            Ok(())
        }
        Input::Stop => return false,
    };
    if let Err(e) = result {
        *rejected_log += 1;
        // Logging allocates: keep it rare on the control thread.
        if rejected_log.is_power_of_two() {
            log::warn!("rejected input ({} so far): {e}", *rejected_log);
        }
    }
    true
}

/// Steps per `~/sliding_surface` / `~/sigma` message: the step rate
/// (`rate_hz`, or the measured sample rate with `trigger: sample`) over the
/// `debug_rate_hz` in force, at least 1.
fn debug_every(rt: &ControllerRuntime) -> u64 {
    let p = rt.params();
    let step_hz = match p.trigger {
        Trigger::Timer => p.rate_hz,
        Trigger::Sample => rt.measured_sample_rate_hz().unwrap_or(p.rate_hz),
    };
    (step_hz / p.debug_rate_hz).round().max(1.0) as u64
}

/// With sim time, a `/clock` that advances by up to this many periods at
/// once is caught up step by step; a larger leap resynchronizes.
const SIM_CATCH_UP_PERIODS: i64 = 100;

fn control_loop(
    mut rt: ControllerRuntime,
    inputs: &Receiver<Input>,
    outputs: &Sender<Output>,
    clock: &NodeClock,
    dropped_inputs: &AtomicU64,
) {
    if !rt::minimize_timer_slack() {
        log::warn!("could not reduce the control thread's timer slack; wake-ups may be up to 50 µs late");
    }
    let prio = rt.params().fifo_priority;
    if prio > 0 {
        match rt::set_fifo_priority(prio as i32) {
            Ok(()) => log::info!("control thread runs SCHED_FIFO at priority {prio}"),
            Err(e) => log::warn!("realtime.fifo_priority = {prio} refused ({e}); normal scheduling"),
        }
    }
    let period_ns = s_to_ns(rt.params().period_s());
    let mut rejected = 0u64;
    let mut last_start: Option<i64> = None;
    let dropped_outputs = std::cell::Cell::new(0u64);
    let emit =
        |rt: &ControllerRuntime, out: StepOutput, start: i64, late_ns: i64, resend: bool, last: &mut Option<i64>| {
            let period_s = if resend { 0.0 } else { last.map_or(0.0, |l| ns_to_s(start - l)) };
            if !resend {
                *last = Some(start);
            }
            let o = Output {
                out,
                kind: rt.controller().kind(),
                enabled: rt.enabled(),
                period_s,
                late_s: ns_to_s(late_ns),
                counters: *rt.counters(),
                imu_age_s: rt.imu_age_s(clock.now_ns()).unwrap_or(f64::NAN),
                resend,
                sample_rate_hz: rt.measured_sample_rate_hz().unwrap_or(f64::NAN),
                sample_rate_warn: rt.params().trigger == Trigger::Sample && rt.sample_rate_mismatch(),
                dropped_inputs: dropped_inputs.load(Ordering::Relaxed),
                dropped_outputs: dropped_outputs.get(),
                debug_every: debug_every(rt),
            };
            if outputs.try_send(o).is_err() {
                dropped_outputs.set(dropped_outputs.get() + 1);
            }
        };
    let stale_check_ns = (s_to_ns(rt.params().imu_timeout_s) / 4).clamp(1_000_000, 100_000_000);
    let mut next_stale_check = rt::monotonic_ns() + stale_check_ns;
    match rt.params().trigger {
        Trigger::Timer => {
            // With sim time the deadlines follow /clock, checked every 100 µs;
            // the ticker is rebuilt when `use_sim_time` changes at run time.
            let ticker_for = |sim: bool| Ticker::new(if sim { 100_000 } else { period_ns });
            let mut sim_mode = clock.uses_sim_time();
            let mut ticker = ticker_for(sim_mode);
            let mut sim_next: Option<i64> = None;
            loop {
                let (start, late) = ticker.wait();
                loop {
                    match inputs.try_recv() {
                        Ok(i) => {
                            if !apply(&mut rt, i, &mut rejected, clock.now_ns()) {
                                return;
                            }
                        }
                        Err(TryRecvError::Empty) => break,
                        Err(TryRecvError::Disconnected) => return,
                    }
                }
                if clock.uses_sim_time() != sim_mode {
                    sim_mode = clock.uses_sim_time();
                    ticker = ticker_for(sim_mode);
                    sim_next = None;
                    continue;
                }
                let now = clock.now_ns();
                if sim_mode {
                    let next = *sim_next.get_or_insert(now);
                    // A reset backwards or a leap far ahead resynchronizes;
                    // a /clock coarser than the period is caught up step by
                    // step (as many steps as periods elapsed, dt = period).
                    if now + 2 * period_ns < next || now > next + SIM_CATCH_UP_PERIODS * period_ns {
                        sim_next = Some(now);
                        continue;
                    }
                    let mut next = next;
                    while next <= now {
                        let out = rt.step_timer(now);
                        emit(&rt, out, start, 0, false, &mut last_start);
                        next += period_ns;
                    }
                    sim_next = Some(next);
                } else {
                    let out = rt.step_timer(now);
                    emit(&rt, out, start, late, false, &mut last_start);
                }
            }
        }
        Trigger::Sample => loop {
            // The IMU's freshness is checked a few times per imu_timeout_s
            // between samples: an IMU that stops gets zero effort, as with
            // the timer trigger. In lockstep (a sync option on) the
            // simulator owns time and may run slower than the wall clock, so
            // there only sim time (/clock stops with the samples) counts.
            let now_mono = rt::monotonic_ns();
            let lockstep = rt.params().setpoint_sync || rt.params().joint_state_sync;
            if now_mono >= next_stale_check && (clock.uses_sim_time() || !lockstep) {
                next_stale_check = now_mono + stale_check_ns;
                if let Some(out) = rt.step_sample_stale(clock.now_ns()) {
                    emit(&rt, out, now_mono, 0, false, &mut last_start);
                }
            }
            let wait = Duration::from_nanos((next_stale_check - now_mono).clamp(0, stale_check_ns) as u64);
            match inputs.recv_timeout(wait) {
                Ok(i) => {
                    let duplicate = matches!(i, Input::Imu { stamp_ns, .. } if Some(stamp_ns) == rt.last_sample_ns());
                    if !apply(&mut rt, i, &mut rejected, clock.now_ns()) {
                        return;
                    }
                    let start = rt::monotonic_ns();
                    while let Some(out) = rt.step_sample() {
                        emit(&rt, out, start, 0, false, &mut last_start);
                    }
                    if duplicate {
                        emit(
                            &rt,
                            StepOutput { status: rt.status(), ..last_output_placeholder() },
                            start,
                            0,
                            true,
                            &mut last_start,
                        );
                    }
                }
                Err(RecvTimeoutError::Timeout) => {}
                Err(RecvTimeoutError::Disconnected) => return,
            }
        },
    }
}

/// A resend carries no new output: the publisher repeats its last one.
fn last_output_placeholder() -> StepOutput {
    StepOutput {
        stamp_ns: 0,
        effort_nm: [0.0; 3],
        report: crate::control::StepReport::default(),
        status: Status::Running,
        joint_limited: [false; 3],
        attitude_xyzw: [0.0, 0.0, 0.0, 1.0],
        gyro_bias_rad_s: [0.0; 3],
        jacobian_condition: 0.0,
        jacobian_damped: false,
        kinematics: crate::runtime::controller::Kinematics::Paper,
    }
}

fn header(stamp_ns: i64) -> Header {
    Header { stamp: Time::from_nanos(stamp_ns), frame_id: String::new() }
}

fn log_final(stats: &LoopStats, last: Option<&Output>) {
    let (a, b) = stats.percentiles();
    log::info!(
        "loop period over the run ({} steps): p50 {:.1} µs, p99 {:.1} µs, max {:.1} µs, {} deadline misses",
        stats.count,
        a * 1e6,
        b * 1e6,
        stats.max_s * 1e6,
        stats.misses
    );
    if let Some(o) = last {
        let c = &o.counters;
        log::info!(
            "inputs over the run: {} late or dropped IMU samples, {} stale steps, {} rejected inputs, {} recoveries, {} saturated steps",
            c.late_samples,
            c.stale_steps,
            c.rejected(),
            c.recoveries,
            c.saturated_steps
        );
    }
}

fn publish_loop(
    outputs: &Receiver<Output>,
    pubs: &Publishers,
    joints: &[String],
    nominal_s: f64,
    snapshot: &Sender<Snapshot>,
) {
    let mut stats = LoopStats::new(nominal_s);
    let mut last: Option<Output> = None;
    let mut n = 0u64;
    let mut failures = 0u64;
    let mut last_snapshot_ns = 0i64;
    let mut snapshot_n = 0u64;
    let mut since_debug = 0u64;
    let (mut p50, mut p99) = (0.0, 0.0);
    loop {
        let o = match outputs.recv_timeout(SNAPSHOT_PERIOD) {
            Ok(o) => o,
            // Idle (a lockstep run ended, the IMU stopped in sample mode):
            // the diagnostics still get the last step's counts.
            Err(RecvTimeoutError::Timeout) => {
                if let Some(o) = last
                    && snapshot_n != n
                {
                    (p50, p99) = stats.percentiles();
                    snapshot_n = n;
                    offer_snapshot(snapshot, Snapshot::of(o, p50, p99, &stats, n, failures));
                }
                continue;
            }
            Err(RecvTimeoutError::Disconnected) => break,
        };
        let o = if o.resend {
            match last {
                Some(l) => l,
                None => continue,
            }
        } else {
            stats.push(o.period_s, o.late_s);
            o
        };
        last = Some(o);
        let timing =
            LoopTiming { period_s: o.period_s, p50_s: p50, p99_s: p99, max_s: stats.max_s, misses: stats.misses };
        let mut m = convert::controller_messages(&o.out, o.kind, o.enabled, joints, timing, o.counters.rejected());
        (m.state.dropped_inputs, m.state.dropped_outputs) = (o.dropped_inputs, o.dropped_outputs);
        failures += u64::from(pubs.effort.publish(m.effort).is_err());
        failures += u64::from(pubs.effort_commands.publish(m.effort_commands).is_err());
        if o.resend {
            continue;
        }
        n += 1;
        let now = wall_ns();
        if now - last_snapshot_ns > s_to_ns(SNAPSHOT_PERIOD.as_secs_f64()) {
            (p50, p99) = stats.percentiles();
            last_snapshot_ns = now;
            snapshot_n = n;
            offer_snapshot(snapshot, Snapshot::of(o, p50, p99, &stats, n, failures));
        }
        failures += u64::from(pubs.state.publish(m.state).is_err());
        if n == 1 || n.is_multiple_of(60_000) {
            let (a, b) = stats.percentiles();
            log::info!(
                "loop period over {} steps: p50 {:.1} µs, p99 {:.1} µs, max {:.1} µs, {} deadline misses",
                stats.count,
                a * 1e6,
                b * 1e6,
                stats.max_s * 1e6,
                stats.misses
            );
        }
        // The decimation follows debug_rate_hz live (it comes with each output).
        since_debug += 1;
        if since_debug >= o.debug_every {
            since_debug = 0;
            failures += u64::from(pubs.sliding_surface.publish(m.sliding_surface).is_err());
            failures += u64::from(pubs.sigma.publish(m.sigma).is_err());
            failures += u64::from(pubs.attitude.publish(m.attitude).is_err());
        }
    }
    log_final(&stats, last.as_ref());
}

fn diagnostics(name: &str, rate_hz: f64, snap: &Snapshot, now_ns: i64) -> DiagnosticArray {
    let (level, message) = match &snap.last {
        None => (DiagnosticStatus::STALE, "no control step yet".to_owned()),
        Some(o) => match o.out.status {
            Status::Stale => (DiagnosticStatus::STALE, "no fresh IMU data: zero effort, adaptation frozen".to_owned()),
            Status::StaleJointStates => {
                (DiagnosticStatus::STALE, "no fresh joint states: zero effort, adaptation frozen".to_owned())
            }
            Status::Running if o.out.joint_limited.iter().any(|&s| s) => (
                DiagnosticStatus::WARN,
                format!("running; effort limited near a soft joint limit {:?}", o.out.joint_limited),
            ),
            Status::Running if o.sample_rate_warn => (
                DiagnosticStatus::WARN,
                format!(
                    "running; IMU samples arrive at {:.1} Hz but rate_hz is {rate_hz}: the step uses the measured spacing, set rate_hz to the IMU rate",
                    o.sample_rate_hz
                ),
            ),
            Status::Disabled => (DiagnosticStatus::OK, "disabled: zero effort, adaptation frozen".to_owned()),
            Status::Calibrating => (
                DiagnosticStatus::OK,
                "calibrating the gyro bias (calibration.gyro_bias_s): zero effort, keep the payload still".to_owned(),
            ),
            Status::Running if o.out.jacobian_damped => (
                DiagnosticStatus::WARN,
                format!(
                    "running near the roll singularity (|roll joint| near 90 deg): Jacobian mapping damped, \
                     condition number {:.1}; one payload axis is weakly controlled",
                    o.out.jacobian_condition
                ),
            ),
            Status::Running if o.out.report.saturated.iter().any(|&s| s) => {
                (DiagnosticStatus::WARN, "running; effort saturated".to_owned())
            }
            Status::Running => (DiagnosticStatus::OK, "running".to_owned()),
        },
    };
    let mut values = vec![KeyValue::new("rate_hz", rate_hz)];
    if let Some(o) = &snap.last {
        let c = &o.counters;
        let r = &o.out.report;
        values.extend([
            KeyValue::new("controller", o.kind.as_str()),
            KeyValue::new("enabled", o.enabled),
            KeyValue::new("imu_age_s", o.imu_age_s),
            KeyValue::new("steps", c.steps),
            KeyValue::new("saturated_steps", c.saturated_steps),
            KeyValue::new("stale_steps", c.stale_steps),
            KeyValue::new("rejected_imu", c.imu_rejected),
            KeyValue::new("rejected_joint_states", c.joint_states_rejected),
            KeyValue::new("rejected_setpoints", c.setpoints_rejected),
            KeyValue::new("limited_steps", c.limited_steps),
            KeyValue::new("time_jumps", c.time_jumps),
            KeyValue::new("recoveries", c.recoveries),
            KeyValue::new("late_samples", c.late_samples),
            KeyValue::new("kinematics", o.out.kinematics.as_str()),
            KeyValue::new("jacobian_condition", o.out.jacobian_condition),
            KeyValue::new("jacobian_damped_steps", c.damped_steps),
            KeyValue::new("accel_ignored", c.accel_ignored),
            KeyValue::new("attitude_xyzw", format!("{:?}", o.out.attitude_xyzw)),
            KeyValue::new("gyro_bias_rad_s", format!("{:?}", o.out.gyro_bias_rad_s)),
            KeyValue::new("measured_sample_rate_hz", o.sample_rate_hz),
            KeyValue::new("dt_outliers", c.dt_outliers),
            KeyValue::new("stale_joint_state_steps", c.stale_joint_state_steps),
            KeyValue::new("dropped_inputs", o.dropped_inputs),
            KeyValue::new("dropped_outputs", o.dropped_outputs),
            KeyValue::new("imu_gaps", c.imu_gaps),
            KeyValue::new("effort_nm", format!("{:?}", o.out.effort_nm)),
            KeyValue::new("saturated", format!("{:?}", r.saturated)),
            KeyValue::new("sigma", format!("{:?}", r.sigma)),
            KeyValue::new("f_diagonal", format!("{:?}", [r.f[0][0], r.f[1][1], r.f[2][2]])),
        ]);
    }
    values.extend([
        KeyValue::new("loop_period_p50_s", snap.p50_s),
        KeyValue::new("loop_period_p99_s", snap.p99_s),
        KeyValue::new("loop_period_max_s", snap.max_s),
        KeyValue::new("deadline_misses", snap.misses),
        KeyValue::new("steps_published", snap.published),
        KeyValue::new("publish_failures", snap.publish_failures),
    ]);
    DiagnosticArray {
        header: header(now_ns),
        status: vec![DiagnosticStatus { level, name: name.into(), message, hardware_id: "gimbal".into(), values }],
    }
}

/// The real control thread (`control_loop` with its input handling and
/// output hand-off) on a thread of its own, driven through its channels:
/// what `tests/no_alloc.rs` counts allocations on. Not part of the API.
#[doc(hidden)]
pub mod test_support {
    use super::{Arc, AtomicU64, ControllerNodeParams, ControllerRuntime, Input, NodeClock, Output, bounded};
    use crossbeam_channel::{Receiver, Sender};
    use std::thread::JoinHandle;
    use std::time::Duration;

    /// A running control thread.
    pub struct ControlThread {
        tx: Sender<Input>,
        rx: Receiver<Output>,
        thread: Option<JoinHandle<()>>,
    }

    impl ControlThread {
        /// Starts `control_loop` for `params` on the wall clock; `on_start`
        /// runs first on that thread. Output queue of `output_capacity`.
        ///
        /// # Errors
        /// The parameters' validation error, as text.
        pub fn spawn(params: ControllerNodeParams, output_capacity: usize, on_start: fn()) -> Result<Self, String> {
            let rt = ControllerRuntime::new(params).map_err(|e| e.to_string())?;
            let (tx, in_rx) = bounded::<Input>(4096);
            let (out_tx, rx) = bounded::<Output>(output_capacity);
            let thread = std::thread::spawn(move || {
                on_start();
                super::control_loop(rt, &in_rx, &out_tx, &NodeClock::new(false), &Arc::new(AtomicU64::new(0)));
            });
            Ok(Self { tx, rx, thread: Some(thread) })
        }

        /// An IMU sample (rate x, y, z in rad/s), received at `rx_ns`.
        pub fn imu(&self, stamp_ns: i64, rate: [f64; 3], rx_ns: i64) {
            let extras = crate::runtime::controller::ImuExtras::default();
            let _ = self.tx.send(Input::Imu { stamp_ns, rate, extras, rx_ns });
        }

        /// A joint state in `joints` order, rad and rad/s.
        pub fn joints(&self, stamp_ns: i64, pos: [f64; 3], vel: [f64; 3], rx_ns: i64) {
            let _ = self.tx.send(Input::Joints { stamp_ns, pos, vel, rx_ns });
        }

        /// A rate setpoint (x, y, z), rad/s.
        pub fn rate_setpoint(&self, stamp_ns: i64, v: [f64; 3], rx_ns: i64) {
            let _ = self.tx.send(Input::RateSetpoint { stamp_ns, v, rx_ns });
        }

        /// The next output's (stamp ns, effort N·m, dropped outputs so far).
        #[must_use]
        pub fn next_output(&self, timeout: Duration) -> Option<(i64, [f64; 3], u64)> {
            self.rx.recv_timeout(timeout).ok().map(|o| (o.out.stamp_ns, o.out.effort_nm, o.dropped_outputs))
        }
    }

    impl Drop for ControlThread {
        fn drop(&mut self) {
            let _ = self.tx.send(Input::Stop);
            if let Some(t) = self.thread.take() {
                let _ = t.join();
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::AdaptationLaw;
    use crate::runtime::controller::ImuExtras;

    const MS: i64 = 1_000_000;

    /// What the control thread shows over 400 steps from a live set at step
    /// 100 (as `Input::Params` applies it): outputs, counters, and the
    /// debug-topic decimation. The inputs reach near the soft limits, exceed
    /// some input limits, have gaps, and carry accelerometer and orientation.
    fn fingerprint(p: &ControllerNodeParams, change: Option<&ControllerNodeParams>) -> Vec<String> {
        let mut rt = ControllerRuntime::new(p.clone()).unwrap();
        let mut out = Vec::new();
        for k in 0..500_i64 {
            let t = k * MS;
            if k == 100
                && let Some(c) = change
            {
                rt.retune(c.clone()).unwrap();
            }
            let w = 0.3 * (k as f64 * 0.02).sin();
            let q = 0.48 * (k as f64 / 500.0);
            if !(350..380).contains(&k) {
                let _ = rt.on_joint_arrays(t, [0.2 * q, q, -q], [0.0, w, -w], t);
            }
            // Rate setpoints, then (from 200 ms) angle setpoints.
            match k {
                150 => drop(rt.on_rate_setpoint(t, [2.0, 0.0, 0.0], t)),
                210 => drop(rt.on_angle_setpoint(t, [1.2, 0.0, 0.0], t)),
                _ if k % 10 == 0 && k < 200 => drop(rt.on_rate_setpoint(t, [0.05, 0.0, 0.02], t)),
                _ if k % 10 == 0 => drop(rt.on_angle_setpoint(t, [0.1, -0.05, 0.3 + 0.001 * k as f64], t)),
                _ => {}
            }
            let extras = ImuExtras {
                accel_m_s2: Some([0.3 * w, -0.2, 9.81 + w]),
                orientation_xyzw: Some([0.01 * w, 0.0, 0.2 * q, 1.0]),
            };
            match k {
                300..370 => {}
                250 => drop(rt.on_imu_full(t, [20.0, 0.0, 0.0], extras, t)),
                260 => drop(rt.on_imu_full(t + 700 * MS, [w, 0.0, 0.0], extras, t)),
                _ => drop(rt.on_imu_full(t, [w, -0.5 * w, 0.3 * w], extras, t)),
            }
            let o = match p.trigger {
                Trigger::Timer => Some(rt.step_timer(t)),
                Trigger::Sample => rt.step_sample().or_else(|| rt.step_sample_stale(t)),
            };
            if k >= 100 {
                out.push(format!("{o:?} {:?} {}", rt.counters(), debug_every(&rt)));
            }
        }
        out
    }

    #[test]
    fn every_live_parameter_changes_what_the_control_thread_does() {
        let words = [
            "fsmc",
            "pi",
            "paper",
            "bounded",
            "jacobian",
            "gyro",
            "complementary",
            "imu_orientation",
            "follow",
            "lock",
            "best_effort",
            "reliable",
        ];
        let mut baselines = Vec::new();
        for trigger in [Trigger::Timer, Trigger::Sample] {
            for kind in [ControllerKind::Fsmc, ControllerKind::Pi] {
                for (adaptation, source) in [(AdaptationLaw::Bounded, "gyro"), (AdaptationLaw::Paper, "complementary")]
                {
                    let mut p = ControllerNodeParams {
                        trigger,
                        joint_lower_rad: [-0.5; 3],
                        joint_upper_rad: [0.5; 3],
                        ..ControllerNodeParams::default()
                    };
                    p.control.kind = kind;
                    p.control.fsmc.adaptation = adaptation;
                    p.set_one("attitude.source", &ParamValue::String(source.into())).unwrap();
                    p.validate().unwrap();
                    let reference = fingerprint(&p, None);
                    baselines.push((p, reference));
                }
            }
        }
        // Act only in states this 0.5 s scenario does not reach: the roll
        // singularity (damping) and a gyro-bias estimate at its clamp.
        const NOT_REACHED: [&str; 2] = ["jacobian.damping", "attitude.max_bias_rad_s"];
        let mut no_effect = Vec::new();
        let names = baselines[0].0.describe();
        for d in names.into_iter().filter(|d| !d.read_only && !NOT_REACHED.contains(&d.name.as_str())) {
            let shows = baselines.iter().any(|(base, reference)| {
                let value = base.describe().into_iter().find(|x| x.name == d.name).unwrap().value;
                params::candidate_values(&value, &words).into_iter().any(|v| {
                    let mut q = base.clone();
                    q.set_one(&d.name, &v).is_ok() && q.validate().is_ok() && fingerprint(base, Some(&q)) != *reference
                })
            });
            if !shows {
                no_effect.push(d.name);
            }
        }
        assert!(no_effect.is_empty(), "accepted live but no effect on the control thread: {no_effect:?}");
    }
}
