//! `gimbal_sim`: the simulator runtime of [`gimbal_plant::runtime`] on ROS 2.
//!
//! A simulation thread owns the [`SimRuntime`] and publishes directly.
//! In lockstep it publishes `/clock`, the scenario setpoint, `joint_states`,
//! `imu` and the truth for sample k, then waits for the `effort` stamped
//! with sample k's time before integrating one period: the run is
//! deterministic whatever the scheduling. An unanswered sample is
//! published again every `resend_period_s` (best-effort IMU packets may be
//! lost; the controller answers a repeated sample with its previous
//! effort, it does not step twice), and after `effort_timeout_s` the run
//! stops with an error naming the sample.

use std::sync::Arc;
use std::thread;
use std::time::{Duration, Instant};

use crossbeam_channel::{Receiver, TryRecvError, TrySendError, bounded};
use ros2_client::{Publisher, Subscription};
use rustdds::mio1;
use tokio::sync::oneshot;

use crate::common::{
    NodeError, NodeStart, mw, node_options, node_runtime, publisher, qos, shutdown, start_node, subscription,
    wait_for_shutdown_signal, wall_ns,
};
use crate::convert::{self, match_effort};
use crate::msgs::{
    Clock, Imu, JointState, Odometry, PointStamped, QuaternionStamped, SimTruth, Time, Trigger as TriggerSrv,
    TriggerResponse, Vector3Stamped,
};
use crate::param_server::ParamServer;
use crate::qos::{Reliability, TopicQos};
use crate::service::Server;
use gimbal_core::params::ParamValue;
use gimbal_core::time::{ns_to_s, s_to_ns};
use gimbal_plant::runtime::{SimMode, SimSample};
use gimbal_plant::{SimNodeParams, SimRuntime};
use gimbal_runtime::realtime::{self, Ticker};

/// Default node name.
pub const NODE_NAME: &str = "gimbal_sim";

enum Command {
    Run(Option<oneshot::Sender<Result<String, String>>>),
    Reset,
    Params(Box<SimNodeParams>),
    Stop,
}

struct SimPublishers {
    clock: Publisher<Clock>,
    setpoint: Publisher<Vector3Stamped>,
    joint_states: Publisher<JointState>,
    imu: Publisher<Imu>,
    /// `vehicle/imu`: the vehicle's attitude, rate and specific force.
    vehicle_imu: Publisher<Imu>,
    /// `vehicle/odometry`: the vehicle's attitude and rate, as an autopilot bridge gives them.
    vehicle_odometry: Publisher<Odometry>,
    /// `~/truth`: the whole truth of a sample in one message.
    truth: Publisher<SimTruth>,
    truth_payload: Publisher<Vector3Stamped>,
    truth_base: Publisher<Vector3Stamped>,
    truth_joints: Publisher<JointState>,
    truth_payload_attitude: Publisher<QuaternionStamped>,
    truth_base_attitude: Publisher<QuaternionStamped>,
    /// `~/truth/camera_axis`: the payload's x axis in the world frame.
    truth_camera_axis: Publisher<Vector3Stamped>,
    /// `~/truth/vehicle_position`: the vehicle's position in the world frame.
    truth_vehicle_position: Publisher<PointStamped>,
    /// Fully qualified names of the seven per-field truth topics.
    truth_topics: [String; 7],
    /// Which of them have a subscriber, and when that was last looked up.
    truth_listened: std::cell::Cell<([bool; 7], Option<Instant>)>,
}

/// How often the simulator looks up the subscribers of the per-field truth topics.
const LISTENED_REFRESH: Duration = Duration::from_millis(100);

/// Runs the node until SIGINT/SIGTERM. `args` excludes `argv[0]`.
///
/// # Errors
/// [`NodeError`] for bad arguments, files, parameters or environment
/// (before any DDS traffic), or a middleware failure.
pub fn run(args: Vec<String>) -> Result<(), NodeError> {
    let Some(NodeStart { st, params, use_sim_time, log_rx }) = start_node(args, NODE_NAME, SimNodeParams::default())?
    else {
        return Ok(());
    };
    // The simulator owns time; it never follows another /clock.
    if use_sim_time.is_some_and(|v| v != ParamValue::Bool(false)) {
        log::warn!("use_sim_time is ignored by gimbal_sim: it is the clock");
    }
    let runtime = SimRuntime::new(params.clone())?;
    log::info!(
        "{}: {} at {} Hz, {} substeps, joints {:?}, domain {}, discovery {:?}",
        st.fqn(),
        params.mode,
        params.rate_hz,
        params.physics_substeps,
        params.joints,
        st.env.domain_id,
        st.env.discovery
    );

    let tokio_rt = node_runtime()?;
    let ctx = st.context()?;
    let (cmd_tx, cmd_rx) = bounded::<Command>(64);
    let mut node = ctx.new_node(st.ros_node_name()?, node_options()).map_err(mw)?;
    let param_server = {
        let cmd_tx = cmd_tx.clone();
        ParamServer::new(
            &mut node,
            &ctx,
            &st,
            params.clone(),
            false,
            None,
            // A service task must not block on a full queue: the set is refused instead.
            Box::new(move |p| match cmd_tx.try_send(Command::Params(Box::new(p))) {
                Ok(()) => Ok(()),
                Err(TrySendError::Full(_)) => Err("simulator command queue full; try again".into()),
                Err(TrySendError::Disconnected(_)) => Err("simulator stopped".into()),
            }),
        )?
    };

    let sensor_qos = qos(TopicQos { reliability: Reliability::BestEffort, depth: 5 });
    let reliable = qos(TopicQos { reliability: Reliability::Reliable, depth: 10 });
    // Truth feeds the experiment's metrics: every sample must arrive.
    let truth_qos = reliable.clone().history(ros2_client::qos::History::KeepAll);
    let pubs = SimPublishers {
        truth: publisher(&mut node, &st, "~/truth", &truth_qos)?,
        clock: publisher(&mut node, &st, "/clock", &reliable)?,
        setpoint: publisher(&mut node, &st, "setpoint/rate", &reliable)?,
        joint_states: publisher(&mut node, &st, "joint_states", &sensor_qos)?,
        imu: publisher(&mut node, &st, "imu", &sensor_qos)?,
        vehicle_imu: publisher(&mut node, &st, "vehicle/imu", &sensor_qos)?,
        vehicle_odometry: publisher(&mut node, &st, "vehicle/odometry", &sensor_qos)?,
        truth_payload: publisher(&mut node, &st, "~/truth/payload_rate", &truth_qos)?,
        truth_base: publisher(&mut node, &st, "~/truth/base_rate", &truth_qos)?,
        truth_joints: publisher(&mut node, &st, "~/truth/joint_states", &truth_qos)?,
        truth_payload_attitude: publisher(&mut node, &st, "~/truth/payload_attitude", &truth_qos)?,
        truth_base_attitude: publisher(&mut node, &st, "~/truth/base_attitude", &truth_qos)?,
        truth_camera_axis: publisher(&mut node, &st, "~/truth/camera_axis", &truth_qos)?,
        truth_vehicle_position: publisher(&mut node, &st, "~/truth/vehicle_position", &truth_qos)?,
        truth_topics: [
            st.name("~/truth/payload_rate")?.to_string(),
            st.name("~/truth/base_rate")?.to_string(),
            st.name("~/truth/joint_states")?.to_string(),
            st.name("~/truth/payload_attitude")?.to_string(),
            st.name("~/truth/base_attitude")?.to_string(),
            st.name("~/truth/camera_axis")?.to_string(),
            st.name("~/truth/vehicle_position")?.to_string(),
        ],
        truth_listened: std::cell::Cell::new(([false; 7], None)),
    };
    // In real time the newest effort is the only one worth applying: a
    // reliable reader would hold every later effort back until a lost one is
    // repaired (RustDDS delivers in order), so one lost packet stalls the
    // torque. A best-effort reader also matches a reliable writer. Lockstep
    // waits for every sample's effort, so it keeps the reliable reader.
    let effort_qos = if params.mode == SimMode::Realtime { sensor_qos.clone() } else { reliable.clone() };
    let effort_sub = subscription::<JointState>(&mut node, &st, "effort", &effort_qos)?;
    let run_srv = Server::of::<TriggerSrv>(&mut node, &ctx, &st, "~/run")?;
    let reset_srv = Server::of::<TriggerSrv>(&mut node, &ctx, &st, "~/reset")?;

    let _guard = tokio_rt.enter();
    let mut tasks = param_server.spawn(&tokio_rt, &mut node, &ctx, &st)?;
    // The tasks hold it now; it must be gone before the context (shutdown).
    drop(param_server);
    let logging = node.logging_handle();
    if let Some(rx) = log_rx {
        tasks.push(tokio_rt.spawn(crate::common::forward_rosout(logging, rx)));
    }
    // The simulation thread takes the efforts from the reader itself (no
    // task, no queue between): in lockstep it waits on it.
    let mut effort_in = EffortIn::new(effort_sub, params.joints.clone())?;
    {
        let tx = cmd_tx.clone();
        tasks.push(tokio_rt.spawn(async move {
            // Answered when the run has ended (or failed).
            run_srv
                .serve(|_| {
                    let (done_tx, done_rx) = oneshot::channel();
                    let sent = tx.send(Command::Run(Some(done_tx))).is_ok();
                    async move {
                        if !sent {
                            return TriggerResponse { success: false, message: "simulation thread has stopped".into() };
                        }
                        match done_rx.await {
                            Ok(Ok(m)) => TriggerResponse { success: true, message: m },
                            Ok(Err(m)) => TriggerResponse { success: false, message: m },
                            Err(_) => TriggerResponse { success: false, message: "run interrupted".into() },
                        }
                    }
                })
                .await;
        }));
    }
    {
        let tx = cmd_tx.clone();
        tasks.push(tokio_rt.spawn(async move {
            reset_srv
                .serve(|_| {
                    let ok = tx.send(Command::Reset).is_ok();
                    std::future::ready(TriggerResponse { success: ok, message: "simulation back to t = 0".into() })
                })
                .await;
        }));
    }

    // Shared with the threads that look subscriber counts up; back to
    // one owner once they are joined.
    let node = Arc::new(node);
    let sim_node = Arc::clone(&node);
    let sim = thread::Builder::new()
        .name("sim".into())
        .spawn(move || match runtime.params().mode {
            SimMode::Lockstep => lockstep_loop(runtime, &cmd_rx, &mut effort_in, &pubs, &sim_node),
            SimMode::Realtime => realtime_loop(runtime, &cmd_rx, &mut effort_in, &pubs, &sim_node),
        })
        .map_err(|e| NodeError::Runtime(e.to_string()))?;

    wait_for_shutdown_signal(&tokio_rt);
    log::info!("{}: shutting down", st.fqn());
    let _ = cmd_tx.send(Command::Stop);
    let _ = sim.join();
    match Arc::try_unwrap(node) {
        Ok(node) => shutdown(&tokio_rt, tasks, node, ctx),
        Err(_) => log::warn!("node still shared at shutdown; leaving its endpoints to the process exit"),
    }
    Ok(())
}

/// The `effort` reader, served by the simulation thread itself.
struct EffortIn {
    sub: Subscription<JointState>,
    joints: [String; 3],
    poll: mio1::Poll,
    events: mio1::Events,
    rejected: u64,
}

impl EffortIn {
    fn new(mut sub: Subscription<JointState>, joints: [String; 3]) -> Result<Self, NodeError> {
        let poll = mio1::Poll::new().map_err(|e| NodeError::Runtime(format!("mio poll: {e}")))?;
        poll.registry()
            .register(&mut sub, mio1::Token(0), mio1::Interest::READABLE)
            .map_err(|e| NodeError::Runtime(format!("mio register: {e}")))?;
        Ok(Self { sub, joints, poll, events: mio1::Events::with_capacity(4), rejected: 0 })
    }

    /// The next valid effort waiting in the reader (stamp ns, N·m in
    /// `joints` order); invalid ones are counted and logged, then skipped.
    fn next(&mut self) -> Option<(i64, [f64; 3])> {
        loop {
            match self.sub.take() {
                Ok(Some((m, _))) => match match_effort(&self.joints, &m.name, &m.effort) {
                    Ok(e) => return Some((m.header.stamp.to_nanos(), e)),
                    Err(e) => {
                        self.rejected += 1;
                        if self.rejected.is_power_of_two() {
                            log::warn!("rejected effort ({} so far): {e}", self.rejected);
                        }
                    }
                },
                Ok(None) => return None,
                Err(e) => log::warn!("effort: receive error {e:?}"),
            }
        }
    }

    /// Waits up to `timeout` for the reader to have data.
    fn wait(&mut self, timeout: Duration) -> std::io::Result<()> {
        match self.poll.poll(&mut self.events, Some(timeout)) {
            Err(e) if e.kind() != std::io::ErrorKind::Interrupted => Err(e),
            _ => Ok(()),
        }
    }
}

/// Publishes the sensor topics (and the setpoint) of `s` stamped `stamp_ns`.
fn publish_sensors(p: &SimPublishers, params: &SimNodeParams, s: &SimSample, stamp_ns: i64, applied: [f64; 3]) {
    let m = convert::sensor_messages(params, s, stamp_ns, applied);
    if let Some(sp) = m.setpoint {
        let _ = p.setpoint.publish(sp);
    }
    let _ = p.joint_states.publish(m.joint_states);
    let _ = p.imu.publish(m.imu);
    if params.publishes_vehicle(s.index) {
        let _ = p.vehicle_imu.publish(convert::vehicle_imu(s, stamp_ns));
        let _ = p.vehicle_odometry.publish(convert::vehicle_odometry(s, stamp_ns));
    }
}

/// Publishes `msg` (rebuilt by `make` after a refusal); in lockstep, where
/// time waits for us, a full reliable send window is retried for up to 5 s,
/// since the experiment's metrics need every truth sample.
fn publish_retrying<M: serde::Serialize + std::fmt::Debug>(
    publisher: &Publisher<M>,
    topic: &str,
    index: u64,
    lockstep: bool,
    make: impl Fn() -> M,
) {
    let mut tries = if lockstep { 50 } else { 1 };
    while let Err(e) = publisher.publish(make()) {
        tries -= 1;
        if tries == 0 {
            log::warn!("{topic}: sample {index} not sent: {e:?}");
            return;
        }
    }
}

/// The truth of sample `s`: `~/truth` always, each per-field topic only while
/// it has a subscriber. `effort_nm` is the torque held over the period that ended
/// at this sample, `effort_sample_age_s` the age, when it was applied, of
/// the sensor sample it was computed from (−1: none, or lockstep).
fn publish_truth(
    p: &SimPublishers,
    node: &ros2_client::Node,
    params: &SimNodeParams,
    s: &SimSample,
    stamp_ns: i64,
    effort_nm: [f64; 3],
    effort_sample_age_s: f64,
) {
    let lockstep = params.mode == SimMode::Lockstep;
    publish_retrying(&p.truth, "~/truth", s.index, lockstep, || {
        convert::sim_truth(s, stamp_ns, effort_nm, effort_sample_age_s)
    });
    // Readers discovered on each topic, looked up every LISTENED_REFRESH
    // (the participant's discovered readers are copied out).
    let (mut wanted, at) = p.truth_listened.get();
    if at.is_none_or(|t| t.elapsed() >= LISTENED_REFRESH) {
        wanted = std::array::from_fn(|i| node.subscription_count(&p.truth_topics[i]) > 0);
        p.truth_listened.set((wanted, Some(Instant::now())));
    }
    if !wanted.contains(&true) || !params.publishes_truth_topics(s.index) {
        return;
    }
    let m = convert::truth_messages(params, s, stamp_ns);
    if wanted[0] {
        publish_retrying(&p.truth_payload, "~/truth/payload_rate", s.index, lockstep, || m.payload_rate.clone());
    }
    if wanted[1] {
        let _ = p.truth_base.publish(m.base_rate);
    }
    if wanted[2] {
        let _ = p.truth_joints.publish(m.joint_states);
    }
    if wanted[3] {
        let _ = p.truth_payload_attitude.publish(m.payload_attitude);
    }
    if wanted[4] {
        let _ = p.truth_base_attitude.publish(m.base_attitude);
    }
    if wanted[5] {
        let _ = p.truth_camera_axis.publish(m.camera_axis);
    }
    if wanted[6] {
        let _ = p.truth_vehicle_position.publish(m.vehicle_position);
    }
}

fn lockstep_loop(
    mut rt: SimRuntime,
    cmds: &Receiver<Command>,
    efforts: &mut EffortIn,
    p: &SimPublishers,
    node: &ros2_client::Node,
) {
    let mut running = rt.params().autostart;
    let mut run_started = Instant::now();
    let mut reply: Option<oneshot::Sender<Result<String, String>>> = None;
    let mut applied = [0.0; 3];
    let finish = |reply: &mut Option<oneshot::Sender<Result<String, String>>>, r: Result<String, String>| {
        if let Some(tx) = reply.take() {
            let _ = tx.send(r);
        }
    };
    loop {
        // Commands: block while idle, poll while running.
        let next = if running {
            match cmds.try_recv() {
                Ok(c) => Some(c),
                Err(TryRecvError::Empty) => None,
                Err(TryRecvError::Disconnected) => return,
            }
        } else {
            match cmds.recv() {
                Ok(c) => Some(c),
                Err(_) => return,
            }
        };
        match next {
            Some(Command::Stop) => {
                finish(&mut reply, Err("simulator shutting down".into()));
                return;
            }
            Some(Command::Run(r)) => {
                finish(&mut reply, Err("interrupted by a new ~/run".into()));
                rt.restart();
                applied = [0.0; 3];
                while efforts.next().is_some() {}
                reply = r;
                running = true;
                run_started = Instant::now();
                log::info!("run started: {}", describe_run(rt.params()));
            }
            Some(Command::Reset) => {
                rt.restart();
                applied = [0.0; 3];
                while efforts.next().is_some() {}
            }
            Some(Command::Params(np)) => {
                if let Err(e) = rt.reconfigure(*np, !running) {
                    log::error!("parameter update refused by the runtime: {e}");
                }
            }
            None => {}
        }
        if !running {
            continue;
        }
        if rt.done() {
            running = false;
            let n = rt.sample().index;
            let wall_s = run_started.elapsed().as_secs_f64();
            log::info!("run finished: {n} samples in {wall_s:.3} s ({:.0} steps/s)", n as f64 / wall_s.max(1e-9));
            finish(&mut reply, Ok(format!("ran {n} samples ({} s)", ns_to_s(rt.sample().stamp_ns))));
            continue;
        }
        let s = *rt.sample();
        if s.dropped {
            // Sensor dropout: nothing to answer; the motors hold the last torque.
            let _ = p.clock.publish(Clock { clock: Time::from_nanos(s.stamp_ns) });
            publish_truth(p, node, rt.params(), &s, s.stamp_ns, applied, -1.0);
            if let Err(err) = rt.advance(applied) {
                log::error!("sample {}: {err}", s.index);
                finish(&mut reply, Err(err.to_string()));
                running = false;
            }
            continue;
        }
        // Sensors first: the controller computes while the truth goes out.
        publish_sensors(p, rt.params(), &s, s.stamp_ns, applied);
        let _ = p.clock.publish(Clock { clock: Time::from_nanos(s.stamp_ns) });
        publish_truth(p, node, rt.params(), &s, s.stamp_ns, applied, -1.0);
        let params = rt.params();
        let (resend_s, timeout_s) = (params.resend_period_s, params.effort_timeout_s);
        let started = Instant::now();
        let mut last_send = started;
        let resend = Duration::from_secs_f64(resend_s);
        let timeout = Duration::from_secs_f64(timeout_s);
        let effort = loop {
            let mut answer = None;
            // Earlier samples' answers (a resend's duplicates) are skipped.
            while let Some((stamp, e)) = efforts.next() {
                if stamp == s.stamp_ns {
                    answer = Some(e);
                    break;
                }
            }
            if answer.is_some() {
                break answer;
            }
            let wait = resend.saturating_sub(last_send.elapsed());
            if wait.is_zero() {
                if started.elapsed() >= timeout {
                    break None;
                }
                publish_sensors(p, rt.params(), &s, s.stamp_ns, applied);
                last_send = Instant::now();
                continue;
            }
            if let Err(e) = efforts.wait(wait) {
                log::error!("simulation thread: waiting for effort failed ({e}); stopping");
                finish(&mut reply, Err(format!("waiting for effort failed: {e}")));
                return;
            }
        };
        let Some(e) = effort else {
            let msg = format!(
                "no effort for sample {} (t = {} s) within effort_timeout_s = {} s: is gimbal_controller running with trigger:=sample and setpoint_sync:=true, on the same ROS_DOMAIN_ID?",
                s.index,
                ns_to_s(s.stamp_ns),
                timeout_s
            );
            log::error!("{msg}");
            finish(&mut reply, Err(msg));
            running = false;
            continue;
        };
        if let Err(err) = rt.advance(e) {
            let msg = format!("sample {} (t = {} s): {err}", s.index, ns_to_s(s.stamp_ns));
            log::error!("{msg}");
            finish(&mut reply, Err(msg));
            running = false;
            continue;
        }
        applied = rt.params().plant.torque_limit_nm;
        applied = std::array::from_fn(|i| e[i].clamp(-applied[i], applied[i]));
    }
}

fn describe_run(p: &SimNodeParams) -> String {
    format!(
        "command axis {}, duration {} s, gyro noise {} rad/s, seed {}",
        p.scenario.command_axis.map_or("none", |a| a.as_str()),
        p.scenario.duration_s,
        p.gyro_noise_rad_s,
        p.seed
    )
}

fn realtime_loop(
    mut rt: SimRuntime,
    cmds: &Receiver<Command>,
    efforts: &mut EffortIn,
    p: &SimPublishers,
    node: &ros2_client::Node,
) {
    if !realtime::minimize_timer_slack() {
        log::warn!("could not reduce the simulation thread's timer slack");
    }
    let mut ticker_period_ns = s_to_ns(rt.params().period_s());
    let mut ticker = Ticker::new(ticker_period_ns);
    let mut effort = [0.0; 3];
    let mut effort_at: Option<Instant> = None;
    // Stamp (wall ns) of the sensor sample the newest effort was computed from.
    let mut effort_stamp_ns: Option<i64> = None;
    // The torque over the period now ending and its sample's age when applied, s.
    let mut held: ([f64; 3], f64) = ([0.0; 3], -1.0);
    let mut stale_logged = false;
    let mut reply: Option<oneshot::Sender<Result<String, String>>> = None;
    // Allocation counting (GIMBAL_COUNT_ALLOCS=1): the steady state is from
    // step ALLOC_FROM on (start-up and discovery before).
    const ALLOC_FROM: u64 = 2000;
    let (mut steps, mut alloc_mark): (u64, Option<u64>) = (0, None);
    let log_allocs = |steps: u64, mark: Option<u64>| {
        if let (Some(n), Some(n0)) = (gimbal_runtime::alloc_count::count(), mark)
            && steps > ALLOC_FROM
        {
            log::info!(
                "heap allocations: {n} in all, {:.2} per step over the last {} steps",
                (n - n0) as f64 / (steps - ALLOC_FROM) as f64,
                steps - ALLOC_FROM
            );
        }
    };
    // A tick that comes k periods late (a stalled thread, a loaded or
    // stolen CPU) skips the k periods: the physics advances one period per
    // tick. Catching them up instead (k + 1 periods under the torque then
    // held) keeps the wall clock's pace, but caught up by as little as 3
    // periods the real-time loop through an rclpy relay went unstable on a
    // loaded VM (46-161 °/s, against 0.5-0.8 °/s without). So a starved
    // simulation runs slow while the sensors carry wall time, and a gyro
    // integrated over its stamps turns further than the payload did (60°
    // against 36° in a yaw slew at about half speed; docs/limits.md). The
    // periods skipped are counted and logged.
    let mut skipped_periods: u64 = 0;
    let mut skipped_logged_at: u64 = 0;
    loop {
        let (_, late_ns) = ticker.wait();
        let skipped = u64::try_from(late_ns / ticker_period_ns).unwrap_or(0);
        if skipped > 0 {
            skipped_periods += skipped;
            if skipped_periods >= skipped_logged_at.saturating_mul(2).max(1) {
                log::warn!(
                    "the simulation fell behind the wall clock: {skipped_periods} periods skipped in all \
                     (simulated time runs slower than the sensors' stamps)"
                );
                skipped_logged_at = skipped_periods;
            }
        }
        steps += 1;
        if steps == ALLOC_FROM {
            alloc_mark = gimbal_runtime::alloc_count::count();
        }
        loop {
            match cmds.try_recv() {
                Ok(Command::Stop) | Err(TryRecvError::Disconnected) => {
                    log_allocs(steps, alloc_mark);
                    return;
                }
                Ok(Command::Run(r)) => {
                    // A new run from t = 0; answered when its duration has elapsed.
                    rt.restart();
                    if let Some(old) = reply.take() {
                        let _ = old.send(Err("interrupted by a new ~/run".into()));
                    }
                    reply = r;
                    log::info!("real-time run started: {}", describe_run(rt.params()));
                }
                Ok(Command::Reset) => rt.restart(),
                Ok(Command::Params(np)) => {
                    if let Err(e) = rt.reconfigure(*np, false) {
                        log::error!("parameter update refused by the runtime: {e}");
                    }
                }
                Err(TryRecvError::Empty) => break,
            }
        }
        // A live rate_hz: the ticker follows.
        if s_to_ns(rt.params().period_s()) != ticker_period_ns {
            ticker_period_ns = s_to_ns(rt.params().period_s());
            ticker = Ticker::new(ticker_period_ns);
        }
        while let Some((stamp, e)) = efforts.next() {
            effort = e;
            effort_at = Some(Instant::now());
            effort_stamp_ns = Some(stamp);
        }
        let fresh = effort_at.is_some_and(|t| t.elapsed().as_secs_f64() <= rt.params().effort_stale_s);
        if !fresh {
            if !stale_logged && effort_at.is_some() {
                log::warn!("no effort for {} s: applying zero torque", rt.params().effort_stale_s);
            }
            stale_logged = effort_at.is_some();
            effort = [0.0; 3];
        } else {
            stale_logged = false;
        }
        let s = *rt.sample();
        // Borrowed, not cloned: a clone per step allocated (its strings).
        let params = rt.params();
        let lim = params.plant.torque_limit_nm;
        let applied: [f64; 3] = std::array::from_fn(|i| effort[i].clamp(-lim[i], lim[i]));
        // Sensors carry ROS (wall) time; the truth carries simulation time
        // since the run started, so runs can be compared sample by sample.
        let now_ns = wall_ns();
        let age_s = match effort_stamp_ns {
            Some(stamp) if fresh => ns_to_s(now_ns - stamp),
            _ => -1.0,
        };
        if !s.dropped {
            publish_sensors(p, params, &s, now_ns, applied);
        }
        publish_truth(p, node, params, &s, s.stamp_ns, held.0, held.1);
        held = (applied, age_s);
        if let Err(e) = rt.advance(effort) {
            log::error!("simulation stopped: {e}");
            return;
        }
        if rt.done()
            && let Some(tx) = reply.take()
        {
            let _ = tx.send(Ok(format!("ran {} samples in real time", s.index)));
        }
    }
}
