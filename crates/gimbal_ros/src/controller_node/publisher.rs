//! The publisher thread: turns each [`Output`] of the control thread into
//! the messages (`effort`, `effort_commands`, `~/state`, and at
//! `debug_rate_hz` `~/sliding_surface`, `~/sigma`, `~/attitude`), keeps the
//! loop-timing statistics, and hands a [`Snapshot`] to the 1 Hz
//! `/diagnostics` task.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::Duration;

use crossbeam_channel::{Receiver, RecvTimeoutError, Sender, TryRecvError};
use ros2_client::Publisher;

use super::params::ControllerNodeParams;
use crate::common::{NodeClock, NodeError, Startup, publisher, wall_ns};
use crate::controller_node::control::Output;
use crate::convert::{self, LoopTiming};
use crate::msgs::{
    ControllerState, DiagnosticArray, DiagnosticStatus, Float64MultiArray, Header, JointState, KeyValue,
    QuaternionStamped, TFMessage, Time, Vector3Stamped,
};
use crate::service::STATS;
use gimbal_core::edges::CalibrationState;
use gimbal_core::time::s_to_ns;
use gimbal_runtime::controller::Status;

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
pub(super) struct Snapshot {
    last: Option<Output>,
    p50_s: f64,
    p99_s: f64,
    max_s: f64,
    misses: u64,
    published: u64,
    publish_failures: u64,
}

/// Capacity of the publisher → diagnostics snapshot queue (offers every
/// 0.5 s, read every 1 s).
pub(super) const SNAPSHOT_QUEUE: usize = 4;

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

/// What the publisher thread publishes on.
pub(super) struct Publishers {
    /// `None` once the control thread took it ([`Publishers::take_effort`]).
    effort: Option<Publisher<JointState>>,
    effort_commands: Publisher<Float64MultiArray>,
    state: Publisher<ControllerState>,
    sliding_surface: Publisher<Vector3Stamped>,
    sigma: Publisher<Vector3Stamped>,
    attitude: Publisher<QuaternionStamped>,
    /// Fully qualified names of effort_commands, ~/state, ~/sliding_surface,
    /// ~/sigma, ~/attitude, for their subscriber counts.
    topics: [String; 5],
    /// `/tf` (reliable, depth 100, as tf2's broadcaster), when `tf.publish`.
    tf: Option<Publisher<TFMessage>>,
}

impl Publishers {
    /// All with `qos.command.*`.
    pub(super) fn create(
        node: &mut ros2_client::Node,
        st: &Startup,
        p: &ControllerNodeParams,
    ) -> Result<Self, NodeError> {
        let q = crate::common::qos(p.command_qos());
        Ok(Self {
            effort: Some(publisher(node, st, "effort", &q)?),
            effort_commands: publisher(node, st, "effort_commands", &q)?,
            state: publisher(node, st, "~/state", &q)?,
            sliding_surface: publisher(node, st, "~/sliding_surface", &q)?,
            sigma: publisher(node, st, "~/sigma", &q)?,
            attitude: publisher(node, st, "~/attitude", &q)?,
            topics: [
                st.name("effort_commands")?.to_string(),
                st.name("~/state")?.to_string(),
                st.name("~/sliding_surface")?.to_string(),
                st.name("~/sigma")?.to_string(),
                st.name("~/attitude")?.to_string(),
            ],
            tf: if p.tf_publish {
                let tf_qos = crate::common::qos(crate::qos::TopicQos {
                    reliability: crate::qos::Reliability::Reliable,
                    depth: 100,
                });
                Some(publisher(node, st, "/tf", &tf_qos)?)
            } else {
                None
            },
        })
    }
}

impl Publishers {
    /// The `effort` writer, for the control thread to publish on itself.
    pub(super) fn take_effort(&mut self) -> Option<Publisher<JointState>> {
        self.effort.take()
    }
}

/// How long the publisher thread sleeps between drains of its queue while
/// none of its topics has a subscriber (it keeps the loop statistics and
/// the diagnostics snapshot); with a subscriber the control thread wakes it
/// per output.
pub(crate) const LAZY_PERIOD: Duration = Duration::from_millis(100);

/// Starts the publisher thread (at `realtime.fifo_priority − 1` when that
/// is set: the effort must not wait behind ordinary threads either).
pub(super) fn spawn(
    outputs: Receiver<Output>,
    pubs: Publishers,
    p: &ControllerNodeParams,
    snapshots: Sender<Snapshot>,
    node: Arc<ros2_client::Node>,
    eager: Arc<AtomicBool>,
    effort_failures: Arc<AtomicU64>,
) -> Result<std::thread::JoinHandle<()>, NodeError> {
    let joints = p.runtime.joints.to_vec();
    let tf = (p.tf_frames.clone(), p.tf_camera_offset_m);
    let nominal = p.runtime.period_s();
    let prio = p.fifo_priority;
    std::thread::Builder::new()
        .name("publish".into())
        .spawn(move || {
            if prio > 0
                && let Err(e) = gimbal_runtime::realtime::set_fifo_priority((prio - 1).max(1) as i32)
            {
                log::warn!("publisher thread: SCHED_FIFO refused ({e})");
            }
            let wake = Wake { node, eager, effort_failures };
            publish_loop(&outputs, &pubs, &joints, &tf, nominal, &snapshots, &wake)
        })
        .map_err(|e| NodeError::Runtime(e.to_string()))
}

/// The 1 Hz `/diagnostics` task: the latest snapshot the publisher offered.
pub(super) fn spawn_diagnostics(
    rt: &tokio::runtime::Runtime,
    diag_pub: Publisher<DiagnosticArray>,
    snapshots: Receiver<Snapshot>,
    clock: NodeClock,
    name: String,
    rate_hz: f64,
) -> tokio::task::JoinHandle<()> {
    rt.spawn(async move {
        let mut tick = tokio::time::interval(Duration::from_secs(1));
        let mut snap = Snapshot::default();
        // (allocations, steps) at the last report, when counting.
        let mut counted: Option<(u64, u64)> = None;
        loop {
            tick.tick().await;
            // try_recv only: a receiver that never blocks never
            // registers a waker, so the sender takes no lock either.
            while let Ok(s) = snapshots.try_recv() {
                snap = s;
            }
            let mut msg = diagnostics(&name, rate_hz, &snap, clock.now_ns());
            if let Some(n) = gimbal_runtime::alloc_count::count() {
                let steps = snap.last.as_ref().map_or(0, |o| o.counters.steps);
                if let Some(st) = msg.status.first_mut() {
                    st.values.push(KeyValue::new("allocations", n));
                    if let Some((n0, s0)) = counted
                        && steps > s0
                    {
                        // The whole process's allocations over the last
                        // report's steps.
                        st.values.push(KeyValue::new("allocations_per_step", (n - n0) as f64 / (steps - s0) as f64));
                    }
                }
                counted = Some((n, steps));
            }
            if let Err(e) = diag_pub.async_publish(msg).await {
                log::debug!("/diagnostics publish failed: {e:?}");
            }
        }
    })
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

/// What the publisher thread needs to publish only what is listened to.
struct Wake {
    /// For the subscriber counts of its topics.
    node: Arc<ros2_client::Node>,
    /// Set while one of its topics has a subscriber: the control thread then
    /// wakes it per output.
    eager: Arc<AtomicBool>,
    /// Effort publications the control thread saw refused.
    effort_failures: Arc<AtomicU64>,
}

/// Which of the publisher thread's topics have a subscriber now.
#[derive(Clone, Copy, Default)]
struct Listened {
    effort_commands: bool,
    state: bool,
    sliding_surface: bool,
    sigma: bool,
    attitude: bool,
}

impl Listened {
    /// From the readers discovered on each topic (SEDP: any reader on the
    /// domain, matched or about to be).
    fn of(pubs: &Publishers, node: &ros2_client::Node) -> Self {
        let n = |i: usize| node.subscription_count(&pubs.topics[i]) > 0;
        Self { effort_commands: n(0), state: n(1), sliding_surface: n(2), sigma: n(3), attitude: n(4) }
    }

    fn any(self) -> bool {
        self.effort_commands || self.state || self.sliding_surface || self.sigma || self.attitude
    }
}

/// The next output: from the queue at once, else after sleeping (woken by
/// the control thread while `eager`, else after [`LAZY_PERIOD`]). No
/// spinning, no `sched_yield`: a parked thread costs nothing.
fn next_output(outputs: &Receiver<Output>, eager: bool) -> Result<Output, RecvTimeoutError> {
    match outputs.try_recv() {
        Ok(o) => Ok(o),
        Err(TryRecvError::Disconnected) => Err(RecvTimeoutError::Disconnected),
        Err(TryRecvError::Empty) => {
            std::thread::park_timeout(if eager { SNAPSHOT_PERIOD } else { LAZY_PERIOD });
            match outputs.try_recv() {
                Ok(o) => Ok(o),
                Err(TryRecvError::Disconnected) => Err(RecvTimeoutError::Disconnected),
                Err(TryRecvError::Empty) => Err(RecvTimeoutError::Timeout),
            }
        }
    }
}

fn publish_loop(
    outputs: &Receiver<Output>,
    pubs: &Publishers,
    joints: &[String],
    tf: &([String; 6], [f64; 3]),
    nominal_s: f64,
    snapshot: &Sender<Snapshot>,
    wake: &Wake,
) {
    let mut stats = LoopStats::new(nominal_s);
    let mut last: Option<Output> = None;
    let mut n = 0u64;
    let mut failures = 0u64;
    let mut last_snapshot_ns = 0i64;
    let mut snapshot_n = 0u64;
    let mut since_debug = 0u64;
    let (mut p50, mut p99) = (0.0, 0.0);
    let mut idle_since_ns = wall_ns();
    let mut listened = Listened::of(pubs, &wake.node);
    let mut listened_at_ns = wall_ns();
    loop {
        // Subscriber counts, refreshed every LAZY_PERIOD (the discovered
        // readers are copied out of the participant).
        if wall_ns() - listened_at_ns >= s_to_ns(LAZY_PERIOD.as_secs_f64()) {
            listened = Listened::of(pubs, &wake.node);
            listened_at_ns = wall_ns();
        }
        wake.eager.store(listened.any(), Ordering::Relaxed);
        let o = match next_output(outputs, listened.any()) {
            Ok(o) => o,
            // Idle (a lockstep run ended, the IMU stopped in sample mode):
            // the diagnostics still get the last step's counts.
            Err(RecvTimeoutError::Timeout) => {
                if let Some(o) = last
                    && snapshot_n != n
                    && wall_ns() - idle_since_ns > s_to_ns(SNAPSHOT_PERIOD.as_secs_f64())
                {
                    idle_since_ns = wall_ns();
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
        if let Some(e) = &pubs.effort {
            failures += u64::from(e.publish(m.effort).is_err());
        }
        if listened.effort_commands {
            failures += u64::from(pubs.effort_commands.publish(m.effort_commands).is_err());
        }
        if o.resend {
            continue;
        }
        n += 1;
        let now = wall_ns();
        if now - last_snapshot_ns > s_to_ns(SNAPSHOT_PERIOD.as_secs_f64()) {
            (p50, p99) = stats.percentiles();
            last_snapshot_ns = now;
            snapshot_n = n;
            let all_failures = failures + wake.effort_failures.load(Ordering::Relaxed);
            offer_snapshot(snapshot, Snapshot::of(o, p50, p99, &stats, n, all_failures));
        }
        if listened.state {
            failures += u64::from(pubs.state.publish(m.state).is_err());
        }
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
            if listened.sliding_surface {
                failures += u64::from(pubs.sliding_surface.publish(m.sliding_surface).is_err());
            }
            if listened.sigma {
                failures += u64::from(pubs.sigma.publish(m.sigma).is_err());
            }
            if listened.attitude {
                failures += u64::from(pubs.attitude.publish(m.attitude).is_err());
            }
            if let (Some(p), Some(j)) = (&pubs.tf, o.out.joint_position_rad) {
                let msg = convert::tf_message(&tf.0, tf.1, o.out.stamp_ns, j, o.out.attitude_xyzw);
                failures += u64::from(p.publish(msg).is_err());
            }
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
            Status::Running if o.vehicle_stale => (
                DiagnosticStatus::WARN,
                "running; attitude.heading_source is vehicle but no usable vehicle attitude (vehicle/imu with an orientation, within vehicle.timeout_s, not jumping beyond vehicle.max_jump_rad): heading gyro-integrated, horizon from the accelerometer".to_owned(),
            ),
            Status::Running if o.frame_feedforward_stale => (
                DiagnosticStatus::WARN,
                "running; feedforward.frame is on but no fresh vehicle rate (vehicle.source's topic with an angular velocity, within vehicle.timeout_s): running without the frame feed-forward".to_owned(),
            ),
            Status::Running if o.friction_feedforward && o.counters.joint_states_without_velocity > 0 => (
                DiagnosticStatus::WARN,
                format!(
                    "running; {} joint states came without velocities: the friction feed-forward takes their rates as zero",
                    o.counters.joint_states_without_velocity
                ),
            ),
            Status::Running if o.out.feedforward_limited => (
                DiagnosticStatus::WARN,
                format!(
                    "running; the feed-forward {:?} N·m hit feedforward.max_nm: check feedforward.friction.* and feedforward.frame.*",
                    o.out.feedforward_nm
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
            KeyValue::new("attitude_relevels", c.attitude_relevels),
            KeyValue::new("attitude_xyzw", format!("{:?}", o.out.attitude_xyzw)),
            KeyValue::new("gyro_bias_rad_s", format!("{:?}", o.out.gyro_bias_rad_s)),
            KeyValue::new(
                "calibration",
                match o.out.calibration {
                    CalibrationState::Off => "off".to_owned(),
                    CalibrationState::Collecting { still_s } => format!("collecting ({still_s:.2} s still)"),
                    CalibrationState::Done { .. } => "done".to_owned(),
                },
            ),
            KeyValue::new(
                "calibration.gyro_bias_rad_s",
                match o.out.calibration {
                    CalibrationState::Done { bias_rad_s } => format!("{bias_rad_s:?}"),
                    _ => "[0.0, 0.0, 0.0]".to_owned(),
                },
            ),
            KeyValue::new("measured_sample_rate_hz", o.sample_rate_hz),
            KeyValue::new("dt_outliers", c.dt_outliers),
            KeyValue::new("stale_joint_state_steps", c.stale_joint_state_steps),
            KeyValue::new("dropped_inputs", o.dropped_inputs),
            KeyValue::new("dropped_outputs", o.dropped_outputs),
            KeyValue::new("imu_gaps", c.imu_gaps),
            KeyValue::new("gyro_filter_crossover_hz", o.gyro_filter_crossover_hz),
            KeyValue::new(
                "gyro_filter_phase_lag_deg",
                format!("{:?}", o.gyro_filter_lag_rad.map(|x| (x.to_degrees() * 1000.0).round() / 1000.0)),
            ),
            KeyValue::new("effort_nm", format!("{:?}", o.out.effort_nm)),
            KeyValue::new("feedforward_nm", format!("{:?}", o.out.feedforward_nm)),
            KeyValue::new("feedforward_steps", c.feedforward_steps),
            KeyValue::new("manual_steps", c.manual_steps),
            KeyValue::new("feedforward_limited_steps", c.feedforward_limited_steps),
            KeyValue::new("frame_feedforward_steps", c.frame_feedforward_steps),
            KeyValue::new("vehicle_rate_bias_rad_s", format!("{:?}", o.vehicle_rate_bias_rad_s)),
            KeyValue::new("joint_states_without_velocity", c.joint_states_without_velocity),
            KeyValue::new("rejected_vehicle", c.vehicle_rejected),
            KeyValue::new("vehicle_attitude_steps", c.vehicle_attitude_steps),
            KeyValue::new("vehicle_stale_steps", c.vehicle_stale_steps),
            KeyValue::new("vehicle_jumps", c.vehicle_jumps),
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
        // Service replies (all services of the node, parameter services included).
        KeyValue::new("service_replies", STATS.replies.load(Ordering::Relaxed)),
        KeyValue::new("service_replies_waited_for_match", STATS.waited.load(Ordering::Relaxed)),
        KeyValue::new("service_replies_unmatched", STATS.unmatched.load(Ordering::Relaxed)),
        KeyValue::new("service_requests_cyclone", STATS.cyclone.load(Ordering::Relaxed)),
    ]);
    // DDS Security: how the node joined, and what the layer refused.
    let sec = rustdds::security_stats::security_counts();
    values.extend([
        KeyValue::new("security", crate::security::joined()),
        KeyValue::new("security_messages_rejected", sec.messages_rejected),
        KeyValue::new("security_submessages_rejected", sec.submessages_rejected),
        KeyValue::new("security_unprotected_rejected", sec.unprotected_rejected),
        KeyValue::new("duplicates_ignored", sec.duplicates_ignored),
    ]);
    DiagnosticArray {
        header: header(now_ns),
        status: vec![DiagnosticStatus { level, name: name.into(), message, hardware_id: "gimbal".into(), values }],
    }
}
