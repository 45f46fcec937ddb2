//! The control thread: owns the [`ControllerRuntime`], applies the inputs
//! the subscription and service tasks queue ([`Input`]), steps it (an
//! absolute-deadline timer, or once per complete sample) and hands each
//! step's [`Output`] to the publisher thread. It shares no lock with the DDS
//! threads and allocates nothing per step (`tests/no_alloc.rs`).

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::Duration;

use crossbeam_channel::{Receiver, RecvTimeoutError, Sender, TryRecvError, TrySendError};
use ros2_client::{Publisher, Subscription};
use rustdds::mio1;

use super::params::ControllerNodeParams;
use crate::common::NodeClock;
use crate::controller_node::endpoints::Subscriptions;
use crate::convert;
use crate::msgs::{Header, JointState, Time, Vector3Stamped};
use gimbal_core::control::ControllerKind;
use gimbal_core::edges::EnableRefused;
use gimbal_core::time::{ns_to_s, s_to_ns};
use gimbal_runtime::ControllerRuntime;
use gimbal_runtime::controller::{Counters, ImuExtras, Status, StepOutput, Trigger, match_joint_state};
use gimbal_runtime::realtime::{self, Ticker};

/// A message for the control thread. Copy payloads only (no allocation, no
/// drop work on the control thread), except the rare parameter update.
#[derive(Debug)]
pub(crate) enum Input {
    Imu {
        stamp_ns: i64,
        rate: [f64; 3],
        extras: ImuExtras,
        rx_ns: i64,
    },
    Joints {
        stamp_ns: i64,
        pos: [f64; 3],
        vel: [f64; 3],
        rx_ns: i64,
    },
    JointsRejected,
    RateSetpoint {
        stamp_ns: i64,
        v: [f64; 3],
        rx_ns: i64,
    },
    AngleSetpoint {
        stamp_ns: i64,
        v: [f64; 3],
        rx_ns: i64,
    },
    AttitudeSetpoint {
        stamp_ns: i64,
        q: [f64; 4],
        rx_ns: i64,
    },
    /// `~/enable`: on/off, and where the runtime's answer goes (enabling
    /// may be refused: stale inputs, calibration, a moving payload).
    Enable(bool, futures::channel::oneshot::Sender<Result<(), EnableRefused>>),
    Reset,
    Params(Box<ControllerNodeParams>),
    Stop,
}

/// What the control thread hands to the publisher thread per step.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Output {
    pub(crate) out: StepOutput,
    pub(crate) kind: ControllerKind,
    pub(crate) enabled: bool,
    /// Time since the previous step started (monotonic), s; 0 for the first.
    pub(crate) period_s: f64,
    /// Timer wake-up lateness, s (0 with the sample trigger).
    pub(crate) late_s: f64,
    pub(crate) counters: Counters,
    pub(crate) imu_age_s: f64,
    /// The same output again (the simulator re-sent a sample we answered).
    pub(crate) resend: bool,
    /// IMU rate measured from the stamps, Hz (NaN until two samples).
    pub(crate) sample_rate_hz: f64,
    /// `trigger: sample` and the measured rate is more than 10 % off `rate_hz`.
    pub(crate) sample_rate_warn: bool,
    /// Input messages dropped because the control thread's queue was full.
    pub(crate) dropped_inputs: u64,
    /// Outputs the control thread dropped because the publisher's queue was
    /// full (before this one).
    pub(crate) dropped_outputs: u64,
    /// Publish `~/sliding_surface` and `~/sigma` every this many steps
    /// (`debug_rate_hz` in force, against the step rate).
    pub(crate) debug_every: u64,
    /// Phase lag of the gyro filter chain per joint axis at
    /// `gyro_filter.crossover_hz`, rad (0 with the filter off).
    pub(crate) gyro_filter_lag_rad: [f64; 3],
    /// The frequency that lag is taken at, Hz.
    pub(crate) gyro_filter_crossover_hz: f64,
}

/// The control thread's input queue, with the doorbell that wakes it when it
/// waits on its DDS readers (`trigger: sample` in the node) rather than on
/// the queue.
#[derive(Clone)]
pub(crate) struct Inbox {
    tx: Sender<Input>,
    waker: Option<Arc<mio1::Waker>>,
}

impl Inbox {
    /// The queue `tx`, rung through `waker` when given.
    pub(crate) fn new(tx: Sender<Input>, waker: Option<Arc<mio1::Waker>>) -> Self {
        Self { tx, waker }
    }

    /// Queues without blocking, then rings.
    pub(crate) fn try_send(&self, input: Input) -> Result<(), TrySendError<Input>> {
        let r = self.tx.try_send(input);
        if r.is_ok() {
            self.ring();
        }
        r
    }

    /// Queues, waiting for room, then rings (shutdown only).
    pub(crate) fn send(&self, input: Input) {
        if self.tx.send(input).is_ok() {
            self.ring();
        }
    }

    fn ring(&self) {
        if let Some(w) = &self.waker {
            let _ = w.wake();
        }
    }
}

/// mio token of the IMU reader.
pub(crate) const IMU_TOKEN: mio1::Token = mio1::Token(0);
/// mio token of the joint-state reader (in the wake-up poll while `joint_state_sync`).
pub(crate) const JOINTS_TOKEN: mio1::Token = mio1::Token(1);
/// mio token of the [`Inbox`] doorbell.
pub(crate) const INBOX_TOKEN: mio1::Token = mio1::Token(2);
/// mio tokens of the setpoint readers (in the wake-up poll while
/// `setpoint_sync`, else in the check poll).
const RATE_TOKEN: mio1::Token = mio1::Token(3);
const ANGLE_TOKEN: mio1::Token = mio1::Token(4);
const ATTITUDE_TOKEN: mio1::Token = mio1::Token(5);

/// The DDS endpoints the node's control thread serves itself (none in
/// `test_support`): it takes every subscription's samples from its reader
/// in the wake-up that steps (no tokio task, no queue between) and
/// publishes `effort` right after the step (no publisher-thread hop). The
/// readers allocate as they deserialize and the writer as it serializes:
/// the middleware's allocations, outside the control step proper, which
/// allocates nothing (`tests/no_alloc.rs`).
pub(crate) struct DirectIo {
    pub(crate) readers: Subscriptions,
    pub(crate) effort: Publisher<JointState>,
    /// Joint names of the effort message and for matching joint states.
    pub(crate) joints: [String; 3],
    /// With `trigger: sample`: waits on the IMU reader (the joint-state and
    /// setpoint readers while their sync option is on) and the inbox
    /// doorbell. `/clock` never wakes the thread ([`Readers`]).
    pub(crate) poll: Option<mio1::Poll>,
    /// Effort publications refused by the middleware.
    pub(crate) effort_failures: Arc<AtomicU64>,
    /// The publisher thread, woken per output only while one of its topics
    /// has a subscriber (`eager`); otherwise it drains its queue on its own
    /// every [`crate::controller_node::publisher::LAZY_PERIOD`].
    pub(crate) publisher: Option<PublisherWake>,
}

/// The publisher thread and its `eager` flag ([`DirectIo::publisher`]).
pub(crate) type PublisherWake = (std::thread::Thread, Arc<AtomicBool>);

/// The readers half of [`DirectIo`], owned by the loop.
///
/// Every `take` of a ros2-client reader costs a system call (it drains the
/// reader's notification socket) and an allocation, even when the reader is
/// empty; so only the IMU and joint-state readers (a sample per step) are
/// taken from in every wake-up. The others (setpoints, `/clock`) sit in
/// `check`, polled without waiting once per wake-up (one system call for
/// all of them), and are taken from only when it reports them ready — or,
/// while `setpoint_sync` asks for a wake-up per setpoint, in `poll`.
struct Readers {
    r: Subscriptions,
    joints: [String; 3],
    /// The wake-up poll (`trigger: sample`): IMU, inbox, and the readers
    /// whose sync option is on.
    poll: Option<mio1::Poll>,
    events: mio1::Events,
    /// The quiet readers not in `poll`, polled with a zero timeout.
    check: Option<mio1::Poll>,
    check_events: mio1::Events,
    /// Whether the setpoint readers / the joint-state reader are in `poll`
    /// (they are while `setpoint_sync` / `joint_state_sync`).
    registered: (bool, bool),
    /// Messages the readers refused to hand over (deserialization).
    receive_errors: u64,
}

/// mio token of `/clock` in the check poll.
const CLOCK_TOKEN: mio1::Token = mio1::Token(6);

impl Readers {
    /// Registers the IMU reader with the wake-up poll and the quiet readers
    /// with the check poll.
    fn register_initial(&mut self) -> std::io::Result<()> {
        if let Some(p) = &self.poll {
            p.registry().register(&mut self.r.imu, IMU_TOKEN, mio1::Interest::READABLE)?;
        }
        if let Some(c) = &self.check {
            let reg = c.registry();
            reg.register(&mut self.r.clock, CLOCK_TOKEN, mio1::Interest::READABLE)?;
            reg.register(&mut self.r.rate, RATE_TOKEN, mio1::Interest::READABLE)?;
            reg.register(&mut self.r.angle, ANGLE_TOKEN, mio1::Interest::READABLE)?;
            reg.register(&mut self.r.attitude, ATTITUDE_TOKEN, mio1::Interest::READABLE)?;
        }
        Ok(())
    }

    /// Keeps the setpoint and joint-state readers in the wake-up poll
    /// exactly while their sync option asks for a wake-up per message;
    /// otherwise the setpoints are in the check poll and the joint states
    /// are taken in the IMU's wake-up (no wake-up of their own).
    fn register_for(&mut self, setpoint_sync: bool, joint_state_sync: bool) {
        let (Some(p), Some(c)) = (&self.poll, &self.check) else { return };
        let (wake, check) = (p.registry(), c.registry());
        let moved = |to_wake: bool, src: &mut dyn mio1::event::Source, token: mio1::Token| {
            let (from, to) = if to_wake { (check, wake) } else { (wake, check) };
            if let Err(e) = from.deregister(src).and_then(|()| to.register(src, token, mio1::Interest::READABLE)) {
                log::error!("control thread: moving the reader of token {token:?} between polls failed: {e}");
            }
        };
        if self.registered.0 != setpoint_sync {
            moved(setpoint_sync, &mut self.r.rate, RATE_TOKEN);
            moved(setpoint_sync, &mut self.r.angle, ANGLE_TOKEN);
            moved(setpoint_sync, &mut self.r.attitude, ATTITUDE_TOKEN);
            self.registered.0 = setpoint_sync;
        }
        if self.registered.1 != joint_state_sync {
            let r = if joint_state_sync {
                wake.register(&mut self.r.joint_states, JOINTS_TOKEN, mio1::Interest::READABLE)
            } else {
                wake.deregister(&mut self.r.joint_states)
            };
            if let Err(e) = r {
                log::error!("control thread: mio (de)registration of the joint-state reader failed: {e}");
            }
            self.registered.1 = joint_state_sync;
        }
    }

    /// Which quiet readers to take from in this wake-up: (clock, setpoints).
    /// Everything after a failed check poll (it costs system calls, not samples).
    fn ready_quiet(&mut self) -> (bool, bool) {
        let Some(c) = self.check.as_mut() else { return (true, true) };
        if let Err(e) = c.poll(&mut self.check_events, Some(Duration::ZERO)) {
            if e.kind() != std::io::ErrorKind::Interrupted {
                log::warn!("control thread: check poll failed ({e})");
            }
            return (true, true);
        }
        let (mut clock, mut setpoints) = (false, self.registered.0);
        for ev in &self.check_events {
            match ev.token() {
                CLOCK_TOKEN => clock = true,
                RATE_TOKEN | ANGLE_TOKEN | ATTITUDE_TOKEN => setpoints = true,
                _ => {}
            }
        }
        (clock, setpoints)
    }

    /// Takes `/clock` (into `clock`), then feeds every setpoint, every joint
    /// state and every IMU sample waiting in the readers to `handle` (false:
    /// stop). In that order: a sample's setpoint and joint state precede its
    /// IMU message. The quiet readers only when [`Readers::ready_quiet`] says.
    fn drain(&mut self, clock: &NodeClock, handle: &mut dyn FnMut(Input) -> bool) -> bool {
        let (clock_ready, setpoints_ready) = self.ready_quiet();
        let (r, joints, errors) = (&self.r, &self.joints, &mut self.receive_errors);
        if clock_ready {
            take_each(&r.clock, "/clock", errors, |m| {
                clock.set_sim_ns(m.clock.to_nanos());
                true
            });
        }
        if setpoints_ready {
            let vector = |m: &Vector3Stamped| (m.header.stamp.to_nanos(), [m.vector.x, m.vector.y, m.vector.z]);
            let ok = take_each(&r.rate, "setpoint/rate", errors, |m| {
                let (stamp_ns, v) = vector(&m);
                handle(Input::RateSetpoint { stamp_ns, v, rx_ns: clock.now_ns() })
            }) && take_each(&r.angle, "setpoint/angle", errors, |m| {
                let (stamp_ns, v) = vector(&m);
                handle(Input::AngleSetpoint { stamp_ns, v, rx_ns: clock.now_ns() })
            }) && take_each(&r.attitude, "setpoint/attitude", errors, |m| {
                let o = m.quaternion;
                handle(Input::AttitudeSetpoint {
                    stamp_ns: m.header.stamp.to_nanos(),
                    q: [o.x, o.y, o.z, o.w],
                    rx_ns: clock.now_ns(),
                })
            });
            if !ok {
                return false;
            }
        }
        take_each(&r.joint_states, "joint_states", errors, |m| {
            handle(match match_joint_state(joints, &m.name, &m.position, &m.velocity) {
                Ok((pos, vel)) => {
                    Input::Joints { stamp_ns: m.header.stamp.to_nanos(), pos, vel, rx_ns: clock.now_ns() }
                }
                Err(_) => Input::JointsRejected,
            })
        }) && take_each(&r.imu, "imu", errors, |m| {
            let v = m.angular_velocity;
            handle(Input::Imu {
                stamp_ns: m.header.stamp.to_nanos(),
                rate: [v.x, v.y, v.z],
                extras: convert::imu_extras(&m),
                rx_ns: clock.now_ns(),
            })
        })
    }
}

/// Feeds every sample waiting in `sub` to `f` until it is empty or `f`
/// says stop (false, returned). Samples the reader cannot hand over are
/// counted in `errors` and logged at powers of two.
fn take_each<M: 'static + serde::de::DeserializeOwned>(
    sub: &Subscription<M>,
    topic: &str,
    errors: &mut u64,
    mut f: impl FnMut(M) -> bool,
) -> bool {
    loop {
        match sub.take() {
            Ok(Some((m, _))) => {
                if !f(m) {
                    return false;
                }
            }
            Ok(None) => return true,
            Err(e) => {
                *errors += 1;
                if errors.is_power_of_two() {
                    log::warn!("{topic}: receive error {e:?} ({errors} so far)");
                }
            }
        }
    }
}

/// The effort half of [`DirectIo`], shared by the loop's output hand-off.
struct EffortOut {
    effort: Publisher<JointState>,
    joints: [String; 3],
    failures: Arc<AtomicU64>,
}

impl EffortOut {
    fn publish(&self, stamp_ns: i64, effort_nm: [f64; 3]) {
        let m = JointState {
            header: Header { stamp: Time::from_nanos(stamp_ns), frame_id: String::new() },
            name: self.joints.to_vec(),
            position: Vec::new(),
            velocity: Vec::new(),
            effort: effort_nm.to_vec(),
        };
        if self.effort.publish(m).is_err() {
            self.failures.fetch_add(1, Ordering::Relaxed);
        }
    }
}

/// Splits `io` into what the loop reads from and what it publishes on.
fn split(io: Option<DirectIo>) -> (Option<Readers>, Option<EffortOut>, Option<PublisherWake>) {
    let Some(d) = io else { return (None, None, None) };
    let check = match mio1::Poll::new() {
        Ok(p) => Some(p),
        Err(e) => {
            log::warn!("control thread: no check poll ({e}); every reader is taken from in every wake-up");
            None
        }
    };
    let mut readers = Readers {
        r: d.readers,
        joints: d.joints.clone(),
        poll: d.poll,
        events: mio1::Events::with_capacity(8),
        check,
        check_events: mio1::Events::with_capacity(8),
        registered: (false, false),
        receive_errors: 0,
    };
    if let Err(e) = readers.register_initial() {
        log::error!(
            "control thread: mio registration of the readers failed: {e}; every reader is taken from in every wake-up"
        );
        readers.check = None;
    }
    (Some(readers), Some(EffortOut { effort: d.effort, joints: d.joints, failures: d.effort_failures }), d.publisher)
}

/// Queues `input` for the control thread without blocking (this runs on a
/// tokio worker or the spinner); a full queue drops it, counted in
/// `dropped`. Returns whether it was queued.
pub(super) fn offer(tx: &Inbox, input: Input, topic: &str, dropped: &AtomicU64) -> bool {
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

fn apply(
    rt: &mut ControllerRuntime,
    debug_rate_hz: &std::cell::Cell<f64>,
    input: Input,
    rejected_log: &mut u64,
    now_ns: i64,
) -> bool {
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
        Input::Enable(on, reply) => {
            // The service task may be gone (shut down): nothing to tell then.
            let _ = reply.send(rt.set_enabled(on, now_ns));
            Ok(())
        }
        Input::Reset => {
            rt.reset();
            Ok(())
        }
        Input::Params(p) => {
            debug_rate_hz.set(p.debug_rate_hz);
            if let Err(e) = rt.retune(p.runtime) {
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
fn debug_every(rt: &ControllerRuntime, debug_rate_hz: f64) -> u64 {
    let p = rt.params();
    let step_hz = match p.trigger {
        Trigger::Timer => p.rate_hz,
        Trigger::Sample => rt.measured_sample_rate_hz().unwrap_or(p.rate_hz),
    };
    (step_hz / debug_rate_hz).round().max(1.0) as u64
}

/// With sim time, a `/clock` that advances by up to this many periods at
/// once is caught up step by step; a larger leap resynchronizes.
const SIM_CATCH_UP_PERIODS: i64 = 100;

pub(super) fn control_loop(
    mut rt: ControllerRuntime,
    node: &ControllerNodeParams,
    inputs: &Receiver<Input>,
    outputs: &Sender<Output>,
    clock: &NodeClock,
    dropped_inputs: &AtomicU64,
    io: Option<DirectIo>,
) {
    if !realtime::minimize_timer_slack() {
        log::warn!("could not reduce the control thread's timer slack; wake-ups may be up to 50 µs late");
    }
    let prio = node.fifo_priority;
    // Live: a parameter update changes it.
    let debug_rate_hz = std::cell::Cell::new(node.debug_rate_hz);
    if prio > 0 {
        match realtime::set_fifo_priority(prio as i32) {
            Ok(()) => log::info!("control thread runs SCHED_FIFO at priority {prio}"),
            Err(e) => log::warn!("realtime.fifo_priority = {prio} refused ({e}); normal scheduling"),
        }
    }
    let period_ns = s_to_ns(rt.params().period_s());
    let mut rejected = 0u64;
    let mut last_start: Option<i64> = None;
    let dropped_outputs = std::cell::Cell::new(0u64);
    // The last effort published here (stamp, N·m), repeated for a resend.
    let last_effort = std::cell::Cell::new(None::<(i64, [f64; 3])>);
    let (mut readers, effort_out, wake_publisher) = split(io);
    let emit =
        |rt: &ControllerRuntime, out: StepOutput, start: i64, late_ns: i64, resend: bool, last: &mut Option<i64>| {
            if let Some(e) = &effort_out {
                let (stamp, effort) = if resend {
                    last_effort.get().unwrap_or((out.stamp_ns, out.effort_nm))
                } else {
                    (out.stamp_ns, out.effort_nm)
                };
                if !resend || last_effort.get().is_some() {
                    e.publish(stamp, effort);
                }
                if !resend {
                    last_effort.set(Some((stamp, effort)));
                }
            }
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
                debug_every: debug_every(rt, debug_rate_hz.get()),
                gyro_filter_lag_rad: rt.gyro_filter().phase_lag_at_crossover_rad(),
                gyro_filter_crossover_hz: rt.gyro_filter().crossover_hz(),
            };
            if outputs.try_send(o).is_err() {
                dropped_outputs.set(dropped_outputs.get() + 1);
            } else if let Some((t, eager)) = &wake_publisher
                && eager.load(Ordering::Relaxed)
            {
                t.unpark();
            }
        };
    let stale_check_ns = (s_to_ns(rt.params().imu_timeout_s) / 4).clamp(1_000_000, 100_000_000);
    let mut next_stale_check = realtime::monotonic_ns() + stale_check_ns;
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
                            if !apply(&mut rt, &debug_rate_hz, i, &mut rejected, clock.now_ns()) {
                                return;
                            }
                        }
                        Err(TryRecvError::Empty) => break,
                        Err(TryRecvError::Disconnected) => return,
                    }
                }
                // The node's IMU and joint states wait in their readers until
                // this tick: no wake-up of any thread per sample.
                if let Some(r) = readers.as_mut()
                    && !r.drain(clock, &mut |i| apply(&mut rt, &debug_rate_hz, i, &mut rejected, clock.now_ns()))
                {
                    return;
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
            if let Some(r) = readers.as_mut() {
                r.register_for(rt.params().setpoint_sync, rt.params().joint_state_sync);
            }
            let now_mono = realtime::monotonic_ns();
            let lockstep = rt.params().setpoint_sync || rt.params().joint_state_sync;
            let checks = clock.uses_sim_time() || !lockstep;
            if now_mono >= next_stale_check && checks {
                next_stale_check = now_mono + stale_check_ns;
                if let Some(out) = rt.step_sample_stale(clock.now_ns()) {
                    emit(&rt, out, now_mono, 0, false, &mut last_start);
                }
            }
            // Without a staleness check to make (lockstep on the wall clock),
            // sleep a whole check period: a zero wait would spin.
            let wait = if checks {
                Duration::from_nanos((next_stale_check - now_mono).clamp(0, stale_check_ns) as u64)
            } else {
                Duration::from_nanos(stale_check_ns as u64)
            };
            // One input: apply it, then step every sample it completes.
            let mut handle = |i: Input| -> bool {
                let duplicate = matches!(i, Input::Imu { stamp_ns, .. } if Some(stamp_ns) == rt.last_sample_ns());
                if !apply(&mut rt, &debug_rate_hz, i, &mut rejected, clock.now_ns()) {
                    return false;
                }
                let start = realtime::monotonic_ns();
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
                true
            };
            match readers.as_mut() {
                // The node: one wait for the IMU (the DDS thread wakes this
                // one directly), the joint states and setpoints with their
                // sync options, and the inbox's doorbell; no spinning.
                Some(r) if r.poll.is_some() => {
                    if let Some(poll) = r.poll.as_mut()
                        && let Err(e) = poll.poll(&mut r.events, Some(wait))
                        && e.kind() != std::io::ErrorKind::Interrupted
                    {
                        log::error!("control thread: poll failed ({e}); stopping");
                        return;
                    }
                    loop {
                        match inputs.try_recv() {
                            Ok(i) => {
                                if !handle(i) {
                                    return;
                                }
                            }
                            Err(TryRecvError::Empty) => break,
                            Err(TryRecvError::Disconnected) => return,
                        }
                    }
                    if !r.drain(clock, &mut handle) {
                        return;
                    }
                }
                _ => match inputs.recv_timeout(wait) {
                    Ok(i) => {
                        if !handle(i) {
                            return;
                        }
                    }
                    Err(RecvTimeoutError::Timeout) => {}
                    Err(RecvTimeoutError::Disconnected) => return,
                },
            }
        },
    }
}

/// A resend carries no new output: the publisher repeats its last one.
fn last_output_placeholder() -> StepOutput {
    StepOutput {
        stamp_ns: 0,
        effort_nm: [0.0; 3],
        report: gimbal_core::control::StepReport::default(),
        status: Status::Running,
        joint_limited: [false; 3],
        attitude_xyzw: [0.0, 0.0, 0.0, 1.0],
        gyro_bias_rad_s: [0.0; 3],
        jacobian_condition: 0.0,
        jacobian_damped: false,
        kinematics: gimbal_runtime::controller::Kinematics::Paper,
        joint_position_rad: None,
        calibration: gimbal_core::edges::CalibrationState::Off,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use gimbal_core::control::AdaptationLaw;
    use gimbal_core::params::{self, ParamValue, Parameters};
    use gimbal_runtime::controller::ImuExtras;

    const MS: i64 = 1_000_000;

    /// What the control thread shows over 400 steps from a live set at step
    /// 100 (as `Input::Params` applies it): outputs, counters, and the
    /// debug-topic decimation. The inputs reach near the soft limits, exceed
    /// some input limits, have gaps, and carry accelerometer and orientation.
    fn fingerprint(p: &ControllerNodeParams, change: Option<&ControllerNodeParams>) -> Vec<String> {
        let mut rt = ControllerRuntime::new(p.runtime.clone()).unwrap();
        let mut debug_rate_hz = p.debug_rate_hz;
        let mut out = Vec::new();
        for k in 0..500_i64 {
            let t = k * MS;
            if k == 100
                && let Some(c) = change
            {
                rt.retune(c.runtime.clone()).unwrap();
                debug_rate_hz = c.debug_rate_hz;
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
            let o = match p.runtime.trigger {
                Trigger::Timer => Some(rt.step_timer(t)),
                Trigger::Sample => rt.step_sample().or_else(|| rt.step_sample_stale(t)),
            };
            if k >= 100 {
                let lag = rt.gyro_filter().phase_lag_at_crossover_rad();
                out.push(format!("{o:?} {:?} {} {lag:?}", rt.counters(), debug_every(&rt, debug_rate_hz)));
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
                    let mut p = ControllerNodeParams::default();
                    let r = &mut p.runtime;
                    (r.trigger, r.joint_lower_rad, r.joint_upper_rad) = (trigger, [-0.5; 3], [0.5; 3]);
                    // Both gyro filter stages on, so their Q factors act.
                    r.gyro_filter.lowpass_hz = [150.0; 3];
                    r.gyro_filter.notch_hz = [200.0; 3];
                    r.control.kind = kind;
                    r.control.fsmc.adaptation = adaptation;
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
        for d in names.into_iter().filter(|d| !d.read_only() && !NOT_REACHED.contains(&d.name.as_str())) {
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
