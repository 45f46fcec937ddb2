//! The node's subscriptions and the tasks that turn their messages into
//! [`Input`]s for the control thread (never blocking: a full queue drops
//! the message, counted).

use std::sync::Arc;
use std::sync::atomic::AtomicU64;

use futures::{StreamExt, pin_mut};
use ros2_client::Subscription;
use tokio::task::JoinHandle;

use super::super::common::{NodeClock, NodeError, Startup, qos, subscription};
use super::super::convert;
use super::super::msgs::{Clock, Imu, JointState, QuaternionStamped, Vector3Stamped};
use super::control::{Inbox, Input, offer};
use crate::runtime::ControllerNodeParams;
use crate::runtime::controller::{Reliability, TopicQos, match_joint_state};

/// Everything `gimbal_controller` subscribes to.
pub(super) struct Subscriptions {
    /// `None` once the control thread took it ([`Subscriptions::take_sensors`]).
    imu: Option<Subscription<Imu>>,
    joint_states: Option<Subscription<JointState>>,
    rate: Subscription<Vector3Stamped>,
    angle: Subscription<Vector3Stamped>,
    attitude: Subscription<QuaternionStamped>,
    clock: Subscription<Clock>,
}

impl Subscriptions {
    /// Sensors with `qos.sensor.*`, setpoints with `qos.command.*`,
    /// `/clock` best effort, keep last 1.
    pub(super) fn create(
        node: &mut ros2_client::Node,
        st: &Startup,
        p: &ControllerNodeParams,
    ) -> Result<Self, NodeError> {
        let (sensor, command) = (qos(p.sensor_qos), qos(p.command_qos));
        let clock_qos = qos(TopicQos { reliability: Reliability::BestEffort, depth: 1 });
        Ok(Self {
            imu: Some(subscription(node, st, "imu", &sensor)?),
            joint_states: Some(subscription(node, st, "joint_states", &sensor)?),
            rate: subscription(node, st, "setpoint/rate", &command)?,
            angle: subscription(node, st, "setpoint/angle", &command)?,
            attitude: subscription(node, st, "setpoint/attitude", &command)?,
            clock: subscription(node, st, "/clock", &clock_qos)?,
        })
    }

    /// The IMU and joint-state readers, for the control thread to take
    /// from itself: [`Subscriptions::spawn`] then starts no task for them.
    pub(super) fn take_sensors(&mut self) -> Option<(Subscription<Imu>, Subscription<JointState>)> {
        Some((self.imu.take()?, self.joint_states.take()?))
    }

    /// One task per subscription, forwarding to the control thread (`/clock`
    /// goes to `clock`). Stamps of arrival are `clock`'s.
    pub(super) fn spawn(
        self,
        rt: &tokio::runtime::Runtime,
        tx: &Inbox,
        clock: &NodeClock,
        joints: &[String; 3],
        dropped: &Arc<AtomicU64>,
    ) -> Vec<JoinHandle<()>> {
        let mut tasks = Vec::new();
        if let Some(sub) = self.imu {
            let (tx, clock, dropped) = (tx.clone(), clock.clone(), Arc::clone(dropped));
            tasks.push(rt.spawn(async move {
                let s = sub.async_stream();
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
        if let Some(sub) = self.joint_states {
            let (tx, clock, joints) = (tx.clone(), clock.clone(), joints.clone());
            let dropped = Arc::clone(dropped);
            tasks.push(rt.spawn(async move {
                let s = sub.async_stream();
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
        for (sub, angle) in [(self.rate, false), (self.angle, true)] {
            let (tx, clock, dropped) = (tx.clone(), clock.clone(), Arc::clone(dropped));
            tasks.push(rt.spawn(async move {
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
            let (tx, clock, dropped, sub) = (tx.clone(), clock.clone(), Arc::clone(dropped), self.attitude);
            tasks.push(rt.spawn(async move {
                let s = sub.async_stream();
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
            let (clock, sub) = (clock.clone(), self.clock);
            tasks.push(rt.spawn(async move {
                let s = sub.async_stream();
                pin_mut!(s);
                while let Some(r) = s.next().await {
                    if let Ok((m, _)) = r {
                        clock.set_sim_ns(m.clock.to_nanos());
                    }
                }
            }));
        }
        tasks
    }
}
