//! The DDS endpoints the control thread serves itself: its subscription
//! readers (polled with mio in the wake-up that steps) and the `effort`
//! writer.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::Duration;

use ros2_client::{Publisher, Subscription};
use rustdds::mio1;

use super::control::Input;
use super::vehicle_input::{self, VehicleSource};
use crate::common::NodeClock;
use crate::controller_node::endpoints::Subscriptions;
use crate::convert;
use crate::msgs::{Header, JointState, Time, Vector3Stamped};
use gimbal_runtime::controller::match_joint_state;

/// mio token of the IMU reader.
pub(crate) const IMU_TOKEN: mio1::Token = mio1::Token(0);
/// mio token of the joint-state reader (in the wake-up poll while `joint_state_sync`).
pub(crate) const JOINTS_TOKEN: mio1::Token = mio1::Token(1);
/// mio token of the [`Inbox`] doorbell.
pub(crate) const INBOX_TOKEN: mio1::Token = mio1::Token(2);
/// mio tokens of the setpoint readers (in the wake-up poll while
/// `setpoint_sync`, else in the check poll).
pub(super) const RATE_TOKEN: mio1::Token = mio1::Token(3);
pub(super) const ANGLE_TOKEN: mio1::Token = mio1::Token(4);
pub(super) const ATTITUDE_TOKEN: mio1::Token = mio1::Token(5);
/// mio token of `setpoint/point`.
pub(super) const POINT_TOKEN: mio1::Token = mio1::Token(7);
/// mio token of `joy` (always in the check poll: a joystick never wakes the loop).
pub(super) const JOY_TOKEN: mio1::Token = mio1::Token(8);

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
pub(super) struct Readers {
    pub(super) r: Subscriptions,
    pub(super) joints: [String; 3],
    /// The wake-up poll (`trigger: sample`): IMU, inbox, and the readers
    /// whose sync option is on.
    pub(super) poll: Option<mio1::Poll>,
    pub(super) events: mio1::Events,
    /// The quiet readers not in `poll`, polled with a zero timeout.
    pub(super) check: Option<mio1::Poll>,
    pub(super) check_events: mio1::Events,
    /// Whether the setpoint readers / the joint-state reader are in `poll`
    /// (they are while `setpoint_sync` / `joint_state_sync`).
    pub(super) registered: (bool, bool),
    /// Messages the readers refused to hand over (deserialization).
    pub(super) receive_errors: u64,
}

/// mio token of `/clock` in the check poll.
pub(super) const CLOCK_TOKEN: mio1::Token = mio1::Token(6);

impl Readers {
    /// Registers the IMU reader with the wake-up poll and the quiet readers
    /// with the check poll.
    pub(super) fn register_initial(&mut self) -> std::io::Result<()> {
        if let Some(p) = &self.poll {
            p.registry().register(&mut self.r.imu, IMU_TOKEN, mio1::Interest::READABLE)?;
        }
        if let Some(c) = &self.check {
            let reg = c.registry();
            reg.register(&mut self.r.clock, CLOCK_TOKEN, mio1::Interest::READABLE)?;
            reg.register(&mut self.r.rate, RATE_TOKEN, mio1::Interest::READABLE)?;
            reg.register(&mut self.r.angle, ANGLE_TOKEN, mio1::Interest::READABLE)?;
            reg.register(&mut self.r.attitude, ATTITUDE_TOKEN, mio1::Interest::READABLE)?;
            reg.register(&mut self.r.point, POINT_TOKEN, mio1::Interest::READABLE)?;
            if let Some(joy) = &mut self.r.joy {
                reg.register(joy, JOY_TOKEN, mio1::Interest::READABLE)?;
            }
        }
        Ok(())
    }

    /// Keeps the setpoint and joint-state readers in the wake-up poll
    /// exactly while their sync option asks for a wake-up per message;
    /// otherwise the setpoints are in the check poll and the joint states
    /// are taken in the IMU's wake-up (no wake-up of their own).
    pub(super) fn register_for(&mut self, setpoint_sync: bool, joint_state_sync: bool) {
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
            moved(setpoint_sync, &mut self.r.point, POINT_TOKEN);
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
    pub(super) fn ready_quiet(&mut self) -> (bool, bool) {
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
                RATE_TOKEN | ANGLE_TOKEN | ATTITUDE_TOKEN | POINT_TOKEN | JOY_TOKEN => setpoints = true,
                _ => {}
            }
        }
        (clock, setpoints)
    }

    /// Takes `/clock` (into `clock`), then feeds every setpoint, every joint
    /// state and every IMU sample waiting in the readers to `handle` (false:
    /// stop). In that order: a sample's setpoint and joint state precede its
    /// IMU message. The quiet readers only when [`Readers::ready_quiet`] says.
    pub(super) fn drain(&mut self, clock: &NodeClock, handle: &mut dyn FnMut(Input) -> bool) -> bool {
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
            }) && take_each(&r.point, "setpoint/point", errors, |m| {
                let p = m.point;
                handle(Input::PointSetpoint {
                    stamp_ns: m.header.stamp.to_nanos(),
                    target: [p.x, p.y, p.z],
                    frame: m.header.frame_id,
                    rx_ns: clock.now_ns(),
                })
            }) && r.joy.as_ref().is_none_or(|joy| {
                take_each(joy, "joy", errors, |m| handle(Input::Joy { axes: m.axes, rx_ns: clock.now_ns() }))
            });
            if !ok {
                return false;
            }
        }
        // Only the chosen vehicle topic is taken from (a take costs a system call).
        let vehicle = match r.vehicle_source {
            VehicleSource::Imu => take_each(&r.vehicle_imu, "vehicle/imu", errors, |m| {
                handle(vehicle_input::from_imu(&m, clock.now_ns()))
            }),
            VehicleSource::Odometry => take_each(&r.vehicle_odometry, "vehicle/odometry", errors, |m| {
                handle(vehicle_input::from_odometry(m, clock.now_ns()))
            }),
        };
        vehicle
            && take_each(&r.joint_states, "joint_states", errors, |m| {
                handle(match match_joint_state(joints, &m.name, &m.position, &m.velocity) {
                    Ok((pos, vel)) => {
                        let velocity_given = !m.velocity.is_empty();
                        Input::Joints {
                            stamp_ns: m.header.stamp.to_nanos(),
                            pos,
                            vel,
                            velocity_given,
                            rx_ns: clock.now_ns(),
                        }
                    }
                    Err(_) => Input::JointsRejected,
                })
            })
            && take_each(&r.imu, "imu", errors, |m| {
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
pub(super) fn take_each<M: 'static + serde::de::DeserializeOwned>(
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
pub(super) struct EffortOut {
    pub(super) effort: Publisher<JointState>,
    pub(super) joints: [String; 3],
    pub(super) failures: Arc<AtomicU64>,
}

impl EffortOut {
    pub(super) fn publish(&self, stamp_ns: i64, effort_nm: [f64; 3]) {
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
pub(super) fn split(io: Option<DirectIo>) -> (Option<Readers>, Option<EffortOut>, Option<PublisherWake>) {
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
