//! The node's subscriptions. The control thread takes their samples from
//! the readers itself ([`crate::controller_node::control`]): no task, no queue between.

use ros2_client::Subscription;

use super::params::ControllerNodeParams;
use super::vehicle_input::VehicleSource;
use crate::common::{NodeError, Startup, qos, subscription};
use crate::msgs::{Clock, Imu, JointState, Joy, Odometry, PointStamped, QuaternionStamped, Vector3Stamped};
use crate::qos::{Reliability, TopicQos};

/// Everything `gimbal_controller` subscribes to.
pub(crate) struct Subscriptions {
    pub(crate) imu: Subscription<Imu>,
    pub(crate) joint_states: Subscription<JointState>,
    pub(crate) rate: Subscription<Vector3Stamped>,
    pub(crate) angle: Subscription<Vector3Stamped>,
    pub(crate) attitude: Subscription<QuaternionStamped>,
    /// `setpoint/point`: a place to look at, in the odometry's world frame.
    pub(crate) point: Subscription<PointStamped>,
    /// `joy`: a joystick, for manual control (`manual.*`); None when the
    /// middleware refused it (a security policy without `joy`: the node runs
    /// without manual control).
    pub(crate) joy: Option<Subscription<Joy>>,
    /// `vehicle/imu`: the vehicle's attitude (its orientation), for `attitude.heading_source: vehicle`.
    pub(crate) vehicle_imu: Subscription<Imu>,
    /// `vehicle/odometry`: the same from the autopilot's odometry.
    pub(crate) vehicle_odometry: Subscription<Odometry>,
    /// Which of the two is read (`vehicle.source`).
    pub(crate) vehicle_source: VehicleSource,
    pub(crate) clock: Subscription<Clock>,
}

impl Subscriptions {
    /// Sensors with `qos.sensor.*`, setpoints with `qos.command.*`,
    /// `/clock` best effort, keep last 1, `joy` best effort, keep last 10.
    pub(super) fn create(
        node: &mut ros2_client::Node,
        st: &Startup,
        p: &ControllerNodeParams,
    ) -> Result<Self, NodeError> {
        let (sensor, command) = (qos(p.sensor_qos()), qos(p.command_qos()));
        let clock_qos = qos(TopicQos { reliability: Reliability::BestEffort, depth: 1 });
        // Best effort matches a joystick publisher of either kind (joy_node
        // publishes reliable, others with the sensor profile); the newest
        // reading is all that matters.
        let joy_qos = qos(TopicQos { reliability: Reliability::BestEffort, depth: 10 });
        Ok(Self {
            imu: subscription(node, st, "imu", &sensor)?,
            joint_states: subscription(node, st, "joint_states", &sensor)?,
            rate: subscription(node, st, "setpoint/rate", &command)?,
            angle: subscription(node, st, "setpoint/angle", &command)?,
            attitude: subscription(node, st, "setpoint/attitude", &command)?,
            point: subscription(node, st, "setpoint/point", &command)?,
            joy: match subscription(node, st, "joy", &joy_qos) {
                Ok(s) => Some(s),
                Err(e) => {
                    log::warn!("joy: not subscribed ({e}): no manual control");
                    None
                }
            },
            vehicle_imu: subscription(node, st, "vehicle/imu", &sensor)?,
            vehicle_odometry: subscription(node, st, "vehicle/odometry", &sensor)?,
            vehicle_source: p.vehicle_source,
            clock: subscription(node, st, "/clock", &clock_qos)?,
        })
    }
}
