//! The control thread: owns the [`ControllerRuntime`], applies the inputs
//! the subscription and service tasks queue ([`Input`]), steps it (an
//! absolute-deadline timer, or once per complete sample) and hands each
//! step's [`Output`] to the publisher thread. It shares no lock with the DDS
//! threads and allocates nothing per step (`tests/no_alloc.rs`).

use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Duration;

use crossbeam_channel::{Receiver, RecvTimeoutError, Sender, TryRecvError, TrySendError};
use rustdds::mio1;

use super::direct_io::{DirectIo, split};
use super::params::ControllerNodeParams;
use super::point_action::{PointShared, PointState};
use crate::common::NodeClock;
use gimbal_core::control::ControllerKind;
use gimbal_core::edges::EnableRefused;
use gimbal_core::time::{ns_to_s, s_to_ns};
use gimbal_runtime::ControllerRuntime;
use gimbal_runtime::controller::{Counters, ImuExtras, Status, StepOutput, Trigger};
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
        /// The message had velocities (else `vel` is zero).
        velocity_given: bool,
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
    /// The vehicle's orientation and rate, from `vehicle/imu` or
    /// `vehicle/odometry` (None: the message had none).
    Vehicle {
        stamp_ns: i64,
        q: Option<[f64; 4]>,
        rate: Option<[f64; 3]>,
        /// The odometry's position (world frame), m, its velocity (world
        /// frame, m/s; None when marked unknown) and the world frame's name
        /// (`header.frame_id`); None from `vehicle/imu`.
        position: Option<([f64; 3], Option<[f64; 3]>, String)>,
        rx_ns: i64,
    },
    /// `joy`: a joystick's axes.
    Joy {
        axes: Vec<f32>,
        rx_ns: i64,
    },
    /// `setpoint/point`: a place (x, y, z), m, in `frame`.
    PointSetpoint {
        stamp_ns: i64,
        target: [f64; 3],
        frame: String,
        rx_ns: i64,
    },
    /// A `~/point_at` goal: checked (frame, reach), put in force, answered.
    PointGoal {
        token: u64,
        target: [f64; 3],
        frame: String,
        reply: futures::channel::oneshot::Sender<Result<(), String>>,
    },
    /// The `~/point_at` goal `token` was canceled: the command before it
    /// comes back, if the goal's command is still in force.
    PointGoalEnd {
        token: u64,
        /// Put the command before the goal back (canceled), or keep the
        /// pointing as a plain command (succeeded).
        restore: bool,
    },
    /// A `vehicle/odometry` whose frame `field` names axes we do not use.
    VehicleFrame {
        field: &'static str,
        frame: String,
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
    /// `feedforward.friction.enabled`.
    pub(crate) friction_feedforward: bool,
    /// `attitude.heading_source: vehicle` and no fresh vehicle attitude in the last step.
    pub(crate) vehicle_stale: bool,
    /// `feedforward.frame.enabled` and no fresh vehicle rate in the last
    /// step (the frame feed-forward faded out or fading).
    pub(crate) frame_feedforward_stale: bool,
    /// The estimated bias of the vehicle's rate, rad/s.
    pub(crate) vehicle_rate_bias_rad_s: [f64; 3],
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
    // An input travels by value through the bounded queue (176 bytes);
    // boxing its larger variants would allocate on the control thread,
    // which builds inputs from its own readers.
    #[allow(clippy::result_large_err)]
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
    point: &mut PointState,
) -> bool {
    // A setpoint on a topic ends a `~/point_at` goal in force.
    if matches!(
        input,
        Input::RateSetpoint { .. }
            | Input::AngleSetpoint { .. }
            | Input::AttitudeSetpoint { .. }
            | Input::PointSetpoint { .. }
    ) {
        point.replaced_by_setpoint();
    }
    let result = match input {
        Input::Imu { stamp_ns, rate, extras, rx_ns } => rt.on_imu_full(stamp_ns, rate, extras, rx_ns),
        Input::Joints { stamp_ns, pos, vel, velocity_given, rx_ns } => {
            rt.on_joint_arrays(stamp_ns, pos, vel, rx_ns).map(|()| {
                if !velocity_given {
                    rt.count_joint_state_without_velocity();
                }
            })
        }
        Input::JointsRejected => {
            rt.count_rejected_joint_state();
            Ok(())
        }
        Input::RateSetpoint { stamp_ns, v, rx_ns } => rt.on_rate_setpoint(stamp_ns, v, rx_ns),
        Input::AngleSetpoint { stamp_ns, v, rx_ns } => rt.on_angle_setpoint(stamp_ns, v, rx_ns),
        Input::AttitudeSetpoint { stamp_ns, q, rx_ns } => rt.on_attitude_setpoint(stamp_ns, q, rx_ns),
        Input::Vehicle { stamp_ns, q, rate, position, rx_ns } => {
            let position_taken = match position {
                Some((p, v, frame)) => {
                    point.world_frame(frame);
                    rt.on_vehicle_motion(stamp_ns, p, v, rx_ns)
                }
                None => Ok(()),
            };
            let rate_taken =
                position_taken.and_then(|()| rate.map_or(Ok(()), |w| rt.on_vehicle_rate(stamp_ns, w, rx_ns)));
            let attitude_taken = match q {
                Some(q) => rt.on_vehicle_attitude(stamp_ns, q, rx_ns),
                // Of no use without a rate, or when the heading needs the attitude.
                None if rate.is_none() || rt.wants_vehicle_attitude() => Err(rt.refuse_vehicle_without_orientation()),
                None => Ok(()),
            };
            rate_taken.and(attitude_taken)
        }
        Input::Joy { axes, rx_ns } => rt.on_joy(&axes, rx_ns),
        Input::PointSetpoint { stamp_ns, target, frame, rx_ns } => match point.check_frame(&frame) {
            Ok(()) => rt.on_point_setpoint(stamp_ns, target, rx_ns),
            Err(expected) => Err(rt.refuse_point_frame("setpoint/point", frame, expected)),
        },
        Input::PointGoal { token, target, frame, reply } => {
            let _ = reply.send(point.start_goal(rt, token, target, &frame, now_ns));
            Ok(())
        }
        Input::PointGoalEnd { token, restore } => {
            point.end_goal(rt, token, restore, now_ns);
            Ok(())
        }
        Input::VehicleFrame { field, frame } => {
            Err(rt.refuse_vehicle_frame("vehicle/odometry", field, frame, super::vehicle_input::NOT_REP103))
        }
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

// The control thread's whole world, each part from elsewhere in the node.
#[allow(clippy::too_many_arguments)]
pub(super) fn control_loop(
    mut rt: ControllerRuntime,
    node: &ControllerNodeParams,
    inputs: &Receiver<Input>,
    outputs: &Sender<Output>,
    clock: &NodeClock,
    dropped_inputs: &AtomicU64,
    io: Option<DirectIo>,
    point_shared: Arc<PointShared>,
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
    let mut point = PointState::new(Arc::clone(&point_shared));
    let emit =
        |rt: &ControllerRuntime, out: StepOutput, start: i64, late_ns: i64, resend: bool, last: &mut Option<i64>| {
            point_shared.after_step(rt);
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
                friction_feedforward: rt.params().feedforward.friction.enabled,
                vehicle_stale: rt.vehicle_stale(),
                frame_feedforward_stale: rt.frame_feedforward_stale(),
                vehicle_rate_bias_rad_s: rt.vehicle_rate_bias_rad_s(),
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
                            if !apply(&mut rt, &debug_rate_hz, i, &mut rejected, clock.now_ns(), &mut point) {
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
                    && !r.drain(clock, &mut |i| {
                        apply(&mut rt, &debug_rate_hz, i, &mut rejected, clock.now_ns(), &mut point)
                    })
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
                if !apply(&mut rt, &debug_rate_hz, i, &mut rejected, clock.now_ns(), &mut point) {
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
        feedforward_nm: [0.0; 3],
        feedforward_limited: false,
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
            // The vehicle's attitude at 50 Hz, with a gap.
            if k % 20 == 0 && !(400..450).contains(&k) {
                let _ = rt.on_vehicle_attitude(t, [0.02 * w, -0.01, 0.05 * q, 1.0], t);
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
            "vehicle",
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
