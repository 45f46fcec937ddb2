//! `gimbal_mavlink`: the controller as a MAVLink gimbal protocol v2 gimbal
//! device, for PX4's and ArduPilot's gimbal managers (and through them
//! QGroundControl, missions and ROI), or as the gimbal manager and device in
//! one (`role: manager`), for an autopilot that forwards gimbal commands to
//! an external manager (PX4 `MNT_MODE_OUT` = 3) and for ground stations.
//!
//! A node of its own rather than a mode of `gimbal_controller`: the
//! controller's real-time loop stays free of a serial or UDP link, the
//! bridge can crash or be restarted in flight without touching
//! stabilization, and it talks to the controller only through the topics
//! and services any other client uses (so what it does can be watched with
//! `ros2 topic echo`). The MAVLink logic itself is [`gimbal_runtime::mavlink_device`].
//!
//! In: GIMBAL_DEVICE_SET_ATTITUDE (to `setpoint/attitude` or
//! `setpoint/rate`, the controller's `yaw_mode`, and `~/enable` for
//! retract), MAV_CMD_REQUEST_MESSAGE, AUTOPILOT_STATE_FOR_GIMBAL_DEVICE
//! (North), HEARTBEAT. Out: HEARTBEAT (MAV_TYPE_GIMBAL), GIMBAL_DEVICE_INFORMATION
//! on request, GIMBAL_DEVICE_ATTITUDE_STATUS at `status_rate_hz` from the
//! controller's `~/attitude`, `joint_states` and `/diagnostics`.
//!
//! As the manager ([`gimbal_runtime::mavlink_device::manager`]) it also
//! takes GIMBAL_MANAGER_SET_ATTITUDE, GIMBAL_MANAGER_SET_PITCHYAW,
//! GIMBAL_MANAGER_SET_MANUAL_CONTROL, MAV_CMD_DO_GIMBAL_MANAGER_PITCHYAW,
//! MAV_CMD_DO_GIMBAL_MANAGER_CONFIGURE and MAV_CMD_DO_SET_ROI_LOCATION /
//! _NONE (the region of interest becomes `setpoint/point`, from the
//! vehicle's GLOBAL_POSITION_INT and `vehicle/odometry`, which it reads),
//! ATTITUDE_QUATERNION (North), and sends GIMBAL_MANAGER_STATUS at
//! `manager_status_rate_hz` and GIMBAL_MANAGER_INFORMATION on request;
//! GIMBAL_DEVICE_SET_ATTITUDE is refused.
//!
//! Parameters are start-up only (`-p` or `--params-file`):
//! `mavlink_url` (`udpin:0.0.0.0:14570`; `udpout:HOST:PORT`,
//! `serial:/dev/ttyS1:921600` as the `mavlink` crate spells them),
//! `controller` (`/gimbal_controller`), `joints`, `system_id` (1),
//! `component_id` (154), `status_rate_hz` (10), `heartbeat_rate_hz` (1),
//! `roll_limits_deg` ([−45, 45]), `pitch_limits_deg` ([−90, 30], MAVLink
//! sign: up positive), `yaw_limits_deg` ([−180, 180]: infinite),
//! `manager_timeout_s` (3), `input_timeout_s` (0.5); `role` (`device` or
//! `manager`), and for the manager `manual_rate_deg_s` (30: a full
//! GIMBAL_MANAGER_SET_MANUAL_CONTROL rate), `manager_status_rate_hz` (5),
//! `position_timeout_s` (1: older vehicle positions are not used for a
//! region of interest), `vehicle_odometry` (`subscribe`: read it;
//! `publish`: make it from GLOBAL_POSITION_INT and ATTITUDE_QUATERNION,
//! frame `odom`, origin at the first fix).

use std::sync::{Arc, Mutex};
use std::thread;
use std::time::Duration;

use futures::{StreamExt, pin_mut};
use mavlink::dialects::common::MavMessage;
use mavlink::{MavConnection, MavHeader, MavlinkVersion};
use ros2_client::parameters::raw;
use ros2_client::rcl_interfaces::{SetParametersRequest, SetParametersResponse};
use ros2_client::{Client, NodeOptions, ServiceMapping, ServiceTypeName};
use tokio::sync::mpsc;

use crate::common::{
    NodeError, Startup, mw, node_runtime, qos, service_qos, to_ros, wait_for_shutdown_signal, wall_ns,
};
use crate::convert;
use crate::msgs::{
    DiagnosticArray, JointState, Odometry, Point, PointStamped, Pose, PoseWithCovariance, QuaternionStamped,
    RosMessage, RosService, SetBool, SetBoolRequest, TwistWithCovariance, Vector3Stamped,
};
use crate::qos::{Reliability, TopicQos};
use gimbal_core::params::ParamValue;
use gimbal_runtime::mavlink_device::manager::Component;
use gimbal_runtime::mavlink_device::{Action, Device, DeviceConfig, Diagnosis, Manager, YawFrame};

mod params;

pub use params::{BridgeParams, Role};

/// Default node name.
pub const NODE_NAME: &str = "gimbal_mavlink";

/// The world frame of the odometry this node publishes (REP-105's `odom`).
const ODOMETRY_FRAME: &str = "odom";

type Mav = mavlink::Connection<MavMessage>;

/// The MAVLink side in its role (the manager boxed: one per process).
#[derive(Debug)]
#[allow(clippy::large_enum_variant)]
enum Gimbal {
    Device(Device),
    Manager(Box<Manager>),
}

impl Gimbal {
    fn device_mut(&mut self) -> &mut Device {
        match self {
            Self::Device(d) => d,
            Self::Manager(m) => m.device_mut(),
        }
    }

    fn on_message(&mut self, from: Component, msg: &MavMessage, now_ns: i64) -> (Vec<MavMessage>, Vec<Action>) {
        match self {
            Self::Device(d) => d.on_message(msg, now_ns),
            Self::Manager(m) => m.on_message(from, msg, now_ns),
        }
    }

    fn attitude_status(&mut self, now_ns: i64) -> MavMessage {
        match self {
            Self::Device(d) => d.attitude_status(now_ns),
            Self::Manager(m) => m.attitude_status(now_ns),
        }
    }

    fn heartbeat(&mut self, now_ns: i64) -> MavMessage {
        match self {
            Self::Device(d) => d.heartbeat(now_ns),
            Self::Manager(m) => m.heartbeat(now_ns),
        }
    }
}

/// The gimbal, whatever a panicked holder left (its state is plain data).
fn lock(d: &Mutex<Gimbal>) -> std::sync::MutexGuard<'_, Gimbal> {
    d.lock().unwrap_or_else(std::sync::PoisonError::into_inner)
}

fn header(p: &DeviceConfig, sequence: &Mutex<u8>) -> MavHeader {
    let mut s = sequence.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
    *s = s.wrapping_add(1);
    MavHeader { system_id: u32::from(p.system_id), component_id: p.component_id, sequence: *s }
}

/// Runs the bridge until SIGINT/SIGTERM. `args` excludes `argv[0]`.
///
/// # Errors
/// A message naming the bad argument, parameter or the link that cannot be opened.
pub fn run(args: Vec<String>) -> Result<(), NodeError> {
    let st = Startup::parse(args, NODE_NAME)?;
    let _log_rx = st.init_logging();
    let params = BridgeParams::from_overrides(&st.overrides()?)?;
    let mut conn: Mav = mavlink::connect::<MavMessage>(&params.mavlink_url)
        .map_err(|e| NodeError::Runtime(format!("mavlink_url = {:?}: cannot open: {e}", params.mavlink_url)))?;
    conn.set_protocol_version(MavlinkVersion::V2);
    conn.set_allow_recv_any_version(true);
    let conn = Arc::new(conn);
    log::info!(
        "{}: MAVLink gimbal {} {}/{} on {}, for {}, domain {}",
        st.fqn(),
        match params.role {
            Role::Device => "device",
            Role::Manager => "manager and device",
        },
        params.device.system_id,
        params.device.component_id,
        params.mavlink_url,
        params.controller,
        st.env.domain_id
    );

    let rt = node_runtime()?;
    let ctx = st.context()?;
    let mut node = ctx.new_node(st.ros_node_name()?, NodeOptions::new().enable_rosout(true)).map_err(mw)?;
    let command_qos = qos(TopicQos { reliability: Reliability::Reliable, depth: 10 });
    let sensor_qos = qos(TopicQos { reliability: Reliability::BestEffort, depth: 5 });
    let ctl = |rel: &str| format!("{}/{rel}", params.controller);
    let topic = |node: &mut ros2_client::Node, name: &str, ty, q: &ros2_client::QosProfile| {
        node.create_topic(&st.name(name)?, ty, q).map_err(mw)
    };
    let t = topic(&mut node, &ctl("attitude"), QuaternionStamped::type_name(), &command_qos)?;
    let attitude_sub = node.create_subscription::<QuaternionStamped>(&t, None).map_err(mw)?;
    let t = topic(&mut node, "joint_states", JointState::type_name(), &sensor_qos)?;
    let joints_sub = node.create_subscription::<JointState>(&t, None).map_err(mw)?;
    let t = topic(&mut node, "/diagnostics", DiagnosticArray::type_name(), &command_qos)?;
    let diag_sub = node.create_subscription::<DiagnosticArray>(&t, None).map_err(mw)?;
    let t = topic(&mut node, "setpoint/attitude", QuaternionStamped::type_name(), &command_qos)?;
    let attitude_pub = node.create_publisher::<QuaternionStamped>(&t, None).map_err(mw)?;
    let t = topic(&mut node, "setpoint/rate", Vector3Stamped::type_name(), &command_qos)?;
    let rate_pub = node.create_publisher::<Vector3Stamped>(&t, None).map_err(mw)?;
    let t = topic(&mut node, "vehicle/odometry", Odometry::type_name(), &sensor_qos)?;
    // The device publishes the autopilot's attitude on vehicle/odometry.
    // The manager reads it (the world frame a region of interest is put
    // in) or, with vehicle_odometry: publish, makes it from the autopilot's.
    let (odometry_pub, odometry_sub) = match params.role {
        Role::Manager if !params.manager.publish_odometry => {
            (None, Some(node.create_subscription::<Odometry>(&t, None).map_err(mw)?))
        }
        _ => (Some(node.create_publisher::<Odometry>(&t, None).map_err(mw)?), None),
    };
    let point_pub = match params.role {
        Role::Device => None,
        Role::Manager => {
            let t = topic(&mut node, "setpoint/point", PointStamped::type_name(), &command_qos)?;
            Some(node.create_publisher::<PointStamped>(&t, None).map_err(mw)?)
        }
    };
    let odometry_frame =
        Arc::new(Mutex::new(if params.manager.publish_odometry { ODOMETRY_FRAME.to_owned() } else { String::new() }));
    let set_client: Client<SetParametersRequest, SetParametersResponse> = node
        .create_client(
            ServiceMapping::Enhanced,
            &st.service_name(&ctl("set_parameters"))?,
            &ServiceTypeName::new("rcl_interfaces", "SetParameters"),
            service_qos(),
            service_qos(),
        )
        .map_err(mw)?;
    let enable_client: Client<SetBoolRequest, <SetBool as RosService>::Response> = node
        .create_client(
            ServiceMapping::Enhanced,
            &st.service_name(&ctl("enable"))?,
            &SetBool::type_name(),
            service_qos(),
            service_qos(),
        )
        .map_err(mw)?;

    let d = Device::new(params.device.clone(), wall_ns()).map_err(|e| NodeError::Runtime(e.to_string()))?;
    let device = Arc::new(Mutex::new(match params.role {
        Role::Device => Gimbal::Device(d),
        Role::Manager => Gimbal::Manager(Box::new(
            Manager::new(d, params.manager.clone()).map_err(|e| NodeError::Runtime(e.to_string()))?,
        )),
    }));
    let sequence = Arc::new(Mutex::new(0u8));
    let (action_tx, mut action_rx) = mpsc::channel::<Action>(64);

    // MAVLink in: a blocking reader thread (the crate's API is blocking).
    {
        let (conn, device, sequence, cfg) = (conn.clone(), device.clone(), sequence.clone(), params.device.clone());
        thread::Builder::new()
            .name("mavlink-rx".into())
            .spawn(move || {
                loop {
                    match conn.recv() {
                        Ok((h, msg)) => {
                            if h.system_id == u32::from(cfg.system_id) && h.component_id == cfg.component_id {
                                continue; // our own echo on a broadcast link
                            }
                            #[allow(clippy::cast_possible_truncation)]
                            let from = (h.system_id as u8, h.component_id);
                            let (replies, actions) = lock(&device).on_message(from, &msg, wall_ns());
                            for r in replies {
                                if let Err(e) = conn.send(&header(&cfg, &sequence), &r) {
                                    log::warn!("MAVLink send failed: {e}");
                                }
                            }
                            for a in actions {
                                if action_tx.blocking_send(a).is_err() {
                                    return;
                                }
                            }
                        }
                        Err(mavlink::error::MessageReadError::Io(e))
                            if e.kind() == std::io::ErrorKind::UnexpectedEof =>
                        {
                            log::error!("MAVLink link closed");
                            return;
                        }
                        Err(e) => {
                            log::debug!("MAVLink receive: {e}");
                            thread::sleep(Duration::from_millis(1));
                        }
                    }
                }
            })
            .map_err(|e| NodeError::Runtime(e.to_string()))?;
    }

    // MAVLink out: status and heartbeat.
    {
        let (conn, device, sequence, cfg) = (conn.clone(), device.clone(), sequence.clone(), params.device.clone());
        let (is_manager, manager_rate_hz) = (params.role == Role::Manager, params.manager.status_rate_hz);
        rt.spawn(async move {
            let mut status = tokio::time::interval(Duration::from_secs_f64(1.0 / cfg.status_rate_hz));
            let mut beat = tokio::time::interval(Duration::from_secs_f64(1.0 / cfg.heartbeat_rate_hz));
            let mut manager = tokio::time::interval(Duration::from_secs_f64(1.0 / manager_rate_hz));
            loop {
                let msg = tokio::select! {
                    _ = status.tick() => lock(&device).attitude_status(wall_ns()),
                    _ = beat.tick() => lock(&device).heartbeat(wall_ns()),
                    _ = manager.tick(), if is_manager => match &*lock(&device) {
                        Gimbal::Manager(m) => m.status(wall_ns()),
                        Gimbal::Device(_) => continue,
                    },
                };
                if let Err(e) = conn.send(&header(&cfg, &sequence), &msg) {
                    log::debug!("MAVLink send: {e}");
                }
            }
        });
    }

    // The controller's side: actions out, observations in.
    {
        let controller = params.controller.clone();
        let odometry_frame = odometry_frame.clone();
        rt.spawn(async move {
            while let Some(a) = action_rx.recv().await {
                let now = wall_ns();
                match a {
                    Action::Attitude(xyzw) => {
                        let q = nalgebra::UnitQuaternion::new_normalize(nalgebra::Quaternion::new(
                            xyzw[3], xyzw[0], xyzw[1], xyzw[2],
                        ));
                        let m = QuaternionStamped {
                            header: convert::header(now, "gimbal_reference"),
                            quaternion: convert::quaternion(&q),
                        };
                        if let Err(e) = attitude_pub.async_publish(m).await {
                            log::warn!("setpoint/attitude: publish failed: {e:?}");
                        }
                    }
                    Action::Rate(w) => {
                        let m =
                            Vector3Stamped { header: convert::header(now, "gimbal_payload"), vector: convert::vec3(w) };
                        if let Err(e) = rate_pub.async_publish(m).await {
                            log::warn!("setpoint/rate: publish failed: {e:?}");
                        }
                    }
                    Action::VehicleAttitude(xyzw) => {
                        // Only the attitude: AUTOPILOT_STATE's velocities are
                        // NED earth-frame, the twist would be in body axes,
                        // and of the body rates it gives only the yaw rate:
                        // the twist is marked unknown (covariance[0] −1), so
                        // the frame-motion feed-forward does not take it.
                        let o = crate::msgs::Quaternion { x: xyzw[0], y: xyzw[1], z: xyzw[2], w: xyzw[3] };
                        let m = odometry(now, Pose { orientation: o, ..Pose::default() }, None);
                        if let Some(p) = &odometry_pub
                            && let Err(e) = p.async_publish(m).await
                        {
                            log::warn!("vehicle/odometry: publish failed: {e:?}");
                        }
                    }
                    Action::VehicleOdometry(v) => {
                        let [x, y, z, w] = v.orientation_xyzw;
                        let pose = Pose {
                            position: Point { x: v.position_m[0], y: v.position_m[1], z: v.position_m[2] },
                            orientation: crate::msgs::Quaternion { x, y, z, w },
                        };
                        let twist = crate::msgs::Twist {
                            linear: convert::vec3(v.velocity_body_m_s),
                            angular: convert::vec3(v.rate_body_rad_s),
                        };
                        let m = odometry(now, pose, Some(twist));
                        if let Some(p) = &odometry_pub
                            && let Err(e) = p.async_publish(m).await
                        {
                            log::warn!("vehicle/odometry: publish failed: {e:?}");
                        }
                    }
                    Action::Point(xyz) => {
                        let frame = odometry_frame.lock().unwrap_or_else(std::sync::PoisonError::into_inner).clone();
                        let m = PointStamped {
                            header: convert::header(now, &frame),
                            point: Point { x: xyz[0], y: xyz[1], z: xyz[2] },
                        };
                        if let Some(p) = &point_pub
                            && let Err(e) = p.async_publish(m).await
                        {
                            log::warn!("setpoint/point: publish failed: {e:?}");
                        }
                    }
                    Action::YawMode(frame) => set_yaw_mode(&set_client, &controller, frame).await,
                    Action::Enable(on) => match call(&enable_client, SetBoolRequest { data: on }).await {
                        Ok(r) if r.success => log::info!("{controller}: enable({on}): {}", r.message),
                        Ok(r) => log::warn!("{controller}: enable({on}) refused: {}", r.message),
                        Err(e) => log::warn!("{controller}: enable({on}): {e}"),
                    },
                }
            }
        });
    }
    {
        let device = device.clone();
        rt.spawn(async move {
            let s = attitude_sub.async_stream();
            pin_mut!(s);
            while let Some(r) = s.next().await {
                if let Ok((m, _)) = r {
                    let q = m.quaternion;
                    lock(&device).device_mut().on_attitude([q.x, q.y, q.z, q.w], wall_ns());
                }
            }
        });
    }
    {
        let (device, names) = (device.clone(), params.joints.clone());
        rt.spawn(async move {
            let s = joints_sub.async_stream();
            pin_mut!(s);
            while let Some(r) = s.next().await {
                if let Ok((m, _)) = r {
                    let pos = names.clone().map(|n| {
                        m.name.iter().position(|x| *x == n).and_then(|i| m.position.get(i).copied()).unwrap_or(f64::NAN)
                    });
                    lock(&device).device_mut().on_joints(pos);
                }
            }
        });
    }
    {
        let (device, controller) = (device.clone(), params.controller.clone());
        rt.spawn(async move {
            let s = diag_sub.async_stream();
            pin_mut!(s);
            while let Some(r) = s.next().await {
                let Ok((m, _)) = r else { continue };
                for d in m.status.into_iter().filter(|d| is_controller_status(&d.name, &controller)) {
                    let enabled = d.values.iter().find(|kv| kv.key == "enabled").map(|kv| kv.value == "true");
                    lock(&device).device_mut().on_diagnosis(Diagnosis {
                        level: d.level,
                        message: d.message,
                        enabled,
                        received_ns: wall_ns(),
                    });
                }
            }
        });
    }
    if let Some(sub) = odometry_sub {
        let (device, frame) = (device.clone(), odometry_frame.clone());
        rt.spawn(async move {
            let s = sub.async_stream();
            pin_mut!(s);
            while let Some(r) = s.next().await {
                let Ok((m, _)) = r else { continue };
                let p = m.pose.pose.position;
                let velocity = crate::controller_node::vehicle_input::odometry_velocity_world(&m);
                if let Gimbal::Manager(g) = &mut *lock(&device) {
                    g.on_vehicle_odometry([p.x, p.y, p.z], velocity, wall_ns());
                }
                let mut f = frame.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
                if *f != m.header.frame_id {
                    log::info!("vehicle/odometry: world frame {:?}", m.header.frame_id);
                    f.clone_from(&m.header.frame_id);
                }
            }
        });
    }
    wait_for_shutdown_signal(&rt);
    log::info!("{}: stopping", st.fqn());
    drop(node);
    rt.shutdown_timeout(Duration::from_secs(1));
    Ok(())
}

/// The vehicle's odometry this node publishes (`odom` → `base_link`) at
/// `now_ns`; without a twist, the twist is marked unknown (`covariance[0]`
/// −1), so the controller's frame-motion feed-forward does not take it.
fn odometry(now_ns: i64, pose: Pose, twist: Option<crate::msgs::Twist>) -> Odometry {
    let mut covariance = [0.0; 36];
    if twist.is_none() {
        covariance[0] = -1.0;
    }
    Odometry {
        header: convert::header(now_ns, ODOMETRY_FRAME),
        child_frame_id: "base_link".into(),
        pose: PoseWithCovariance { pose, ..Default::default() },
        twist: TwistWithCovariance { twist: twist.unwrap_or_default(), covariance },
    }
}

/// Whether a DiagnosticStatus name is the controller's: its full name, or
/// `<node name>: <part>` as the controller names its status (`gimbal_controller: control`).
fn is_controller_status(status_name: &str, controller_fqn: &str) -> bool {
    let node = controller_fqn.rsplit('/').next().unwrap_or(controller_fqn);
    status_name == controller_fqn || status_name.strip_prefix(node).is_some_and(|rest| rest.starts_with(':'))
}

/// Why a service call to the controller got no response.
#[derive(Debug, thiserror::Error)]
enum CallError {
    /// ros2-client could not send the request or read the response.
    #[error("service call failed: {0:?}")]
    Failed(ros2_client::service::CallServiceError<()>),
    /// No response within the bounded wait.
    #[error("no answer in 3 s")]
    Timeout,
}

async fn call<Req, Resp>(c: &Client<Req, Resp>, req: Req) -> Result<Resp, CallError>
where
    Req: ros2_client::Message + 'static,
    Resp: ros2_client::Message + 'static,
{
    // The controller may be restarting: a bounded wait, then the next command retries.
    match tokio::time::timeout(Duration::from_secs(3), crate::service::call_service(c, req)).await {
        Ok(Ok(r)) => Ok(r),
        Ok(Err(e)) => Err(CallError::Failed(e)),
        Err(_) => Err(CallError::Timeout),
    }
}

async fn set_yaw_mode(c: &Client<SetParametersRequest, SetParametersResponse>, controller: &str, frame: YawFrame) {
    let parameter = vec![raw::Parameter::from(ros2_client::Parameter {
        name: "yaw_mode".into(),
        value: to_ros(&ParamValue::String(frame.yaw_mode().into())),
    })];
    match call(c, SetParametersRequest { parameter }).await {
        Ok(r) if r.results.first().is_some_and(|x| x.successful) => {
            log::info!("{controller}: yaw_mode = {}", frame.yaw_mode());
        }
        Ok(r) => log::warn!(
            "{controller}: yaw_mode = {} refused: {}",
            frame.yaw_mode(),
            r.results.first().map_or("no result", |x| x.reason.as_str())
        ),
        Err(e) => log::warn!("{controller}: yaw_mode = {}: {e}", frame.yaw_mode()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_controllers_status_is_found_by_its_node_name() {
        assert!(is_controller_status("gimbal_controller: control", "/gimbal_controller"));
        assert!(is_controller_status("gimbal_controller: control", "/gimbal/gimbal_controller"));
        assert!(is_controller_status("/gimbal_controller", "/gimbal_controller"));
        assert!(!is_controller_status("gimbal_controller_2: control", "/gimbal_controller"));
        assert!(!is_controller_status("gimbal_sim: run", "/gimbal_controller"));
    }
}
