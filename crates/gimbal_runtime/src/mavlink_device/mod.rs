//! A MAVLink gimbal protocol v2 **gimbal device**: the low-level role that
//! PX4's and ArduPilot's gimbal managers talk to, as pure logic (no sockets,
//! no ROS). [`Device`] takes the MAVLink messages a manager sends and the
//! controller's observed state, and answers with MAVLink messages to send
//! and [`Action`]s for the controller (setpoints, yaw mode, enable); the
//! `gimbal_mavlink` node (`gimbal_ros::mavlink_bridge`) only moves them.
//!
//! # Frames
//!
//! MAVLink's gimbal quaternions are FRD/NED (x forward, y right, z down;
//! pitch positive up, yaw positive to the right); ours are REP-103 FLU
//! (z up; pitch positive nose *down*, yaw positive to the left). Both
//! frames differ by a half turn about x, so a quaternion converts by
//! (w, x, y, z) → (w, x, −y, −z) and a vector by (x, y, z) → (x, −y, −z)
//! ([`flip_frd_flu`], [`flip_vector`]); MAVLink's pitch −90° (down) is our
//! pitch +90°.
//!
//! - **Vehicle frame** (yaw relative to the vehicle's heading, roll and
//!   pitch to the horizon) is what the controller's `yaw_mode: follow`
//!   means by its setpoint's yaw; **earth frame** (yaw from North) is
//!   `yaw_mode: lock` in the controller's reference frame, whose yaw zero is
//!   the vehicle's nose at start. North enters through the autopilot's
//!   AUTOPILOT_STATE_FOR_GIMBAL_DEVICE (its attitude is NED): the device
//!   keeps the yaw of its reference frame from North, 0 until the
//!   autopilot has told it.
//! - Roll and pitch are always stabilized to the horizon (ROLL_LOCK and
//!   PITCH_LOCK are reported, and their absence in a command changes
//!   nothing): that is what the controller does.
//! - With a quaternion, the command's angular velocity is a feed-forward
//!   the controller does not take; it is used only when the quaternion is
//!   NaN (a rate command, converted to payload axes).

use mavlink::dialects::common::{MavAutopilot, MavMessage, MavType};
use nalgebra::{Quaternion, UnitQuaternion, Vector3};

use gimbal_core::geometry::{attitude, kinematics};

mod commands;
mod config;
mod frames;
pub mod manager;
mod report;

#[cfg(test)]
mod tests;

pub use commands::SetAttitudeError;
pub use config::{DeviceConfig, DeviceConfigError};
pub use frames::{YawFrame, flip_frd_flu, flip_vector, ned_frd_to_enu_flu};
pub use manager::{Manager, ManagerConfig};

/// MAV_COMP_ID_GIMBAL: the component id of the first gimbal.
pub const MAV_COMP_ID_GIMBAL: u8 = 154;

/// GIMBAL_DEVICE_INFORMATION's message id (what MAV_CMD_REQUEST_MESSAGE asks for).
pub const MSG_ID_GIMBAL_DEVICE_INFORMATION: u32 = 283;

/// GIMBAL_DEVICE_ATTITUDE_STATUS's message id.
pub const MSG_ID_GIMBAL_DEVICE_ATTITUDE_STATUS: u32 = 285;

/// The message id of HEARTBEAT.
pub const MSG_ID_HEARTBEAT: u32 = 0;

/// What the controller is asked to do, in its own terms.
#[derive(Debug, Clone, PartialEq)]
pub enum Action {
    /// Set the controller's `yaw_mode` (`follow` or `lock`).
    YawMode(YawFrame),
    /// Publish on `setpoint/attitude`: payload → reference, FLU, (x, y, z, w);
    /// the yaw is relative to the vehicle in follow mode.
    Attitude([f64; 4]),
    /// Publish on `setpoint/rate`: payload axes, rad/s.
    Rate([f64; 3]),
    /// Call the controller's `~/enable` (false: retract, zero effort).
    Enable(bool),
    /// Publish on `vehicle/odometry`: the autopilot's attitude of the
    /// vehicle (`AUTOPILOT_STATE_FOR_GIMBAL_DEVICE`), FLU body → ENU earth
    /// (REP-103), (x, y, z, w), for `attitude.heading_source: vehicle`.
    VehicleAttitude([f64; 4]),
    /// Publish on `setpoint/point`: a place (x, y, z), m, in the world frame
    /// of `vehicle/odometry` (the manager's region of interest).
    Point([f64; 3]),
    /// Publish on `vehicle/odometry` (`odom` → `base_link`): the vehicle's
    /// pose and twist from the autopilot (the manager's `publish_odometry`).
    VehicleOdometry(manager::VehicleOdometry),
}

/// The controller's health as its `/diagnostics` status says it.
#[derive(Debug, Clone, PartialEq)]
pub struct Diagnosis {
    /// DiagnosticStatus level (0 OK, 1 WARN, 2 ERROR, 3 STALE).
    pub level: u8,
    /// Its message.
    pub message: String,
    /// Its `enabled` value.
    pub enabled: Option<bool>,
    /// Arrival time, ns.
    pub received_ns: i64,
}

/// The device: its settings, the manager's last demands and what it has
/// observed of the controller.
#[derive(Debug, Clone)]
pub struct Device {
    config: DeviceConfig,
    boot_ns: i64,
    yaw_frame: YawFrame,
    yaw_mode_sent: bool,
    retracted: bool,
    neutral: bool,
    limited: [bool; 3],
    north_yaw_rad: f64,
    north_known: bool,
    manager_ns: Option<i64>,
    attitude: Option<(UnitQuaternion<f64>, i64)>,
    previous_attitude: Option<(UnitQuaternion<f64>, i64)>,
    joints_rad: Option<[f64; 3]>,
    diagnosis: Option<Diagnosis>,
    refused: u64,
    last_refusal: Option<String>,
}

impl Device {
    /// A device with validated settings, booted at `now_ns`.
    ///
    /// # Errors
    /// The first setting out of range.
    pub fn new(config: DeviceConfig, now_ns: i64) -> Result<Self, DeviceConfigError> {
        config.validate()?;
        Ok(Self {
            config,
            boot_ns: now_ns,
            yaw_frame: YawFrame::Vehicle,
            yaw_mode_sent: false,
            retracted: false,
            neutral: false,
            limited: [false; 3],
            north_yaw_rad: 0.0,
            north_known: false,
            manager_ns: None,
            attitude: None,
            previous_attitude: None,
            joints_rad: None,
            diagnosis: None,
            refused: 0,
            last_refusal: None,
        })
    }

    /// The settings.
    #[must_use]
    pub fn config(&self) -> &DeviceConfig {
        &self.config
    }

    /// Commands refused so far, and the last reason.
    #[must_use]
    pub fn refusals(&self) -> (u64, Option<&str>) {
        (self.refused, self.last_refusal.as_deref())
    }

    /// Whether the manager asked for retract.
    #[must_use]
    pub fn retracted(&self) -> bool {
        self.retracted
    }

    /// The controller's attitude estimate (`~/attitude`, payload → reference, FLU).
    pub fn on_attitude(&mut self, xyzw: [f64; 4], now_ns: i64) {
        let q = Quaternion::new(xyzw[3], xyzw[0], xyzw[1], xyzw[2]);
        let n = q.norm();
        if !(n.is_finite() && (0.9..=1.1).contains(&n)) {
            return;
        }
        self.previous_attitude = self.attitude;
        self.attitude = Some((UnitQuaternion::new_normalize(q), now_ns));
    }

    /// The joint angles (azimuth, roll, pitch), rad, from `joint_states`.
    pub fn on_joints(&mut self, position_rad: [f64; 3]) {
        if position_rad.iter().all(|x| x.is_finite()) {
            self.joints_rad = Some(position_rad);
        }
    }

    /// The controller's `/diagnostics` status.
    pub fn on_diagnosis(&mut self, d: Diagnosis) {
        self.diagnosis = Some(d);
    }

    fn time_boot_ms(&self, now_ns: i64) -> u32 {
        u32::try_from(((now_ns - self.boot_ns).max(0) / 1_000_000) % (i64::from(u32::MAX) + 1)).unwrap_or(0)
    }

    /// The vehicle's heading in the reference frame (FLU, positive left),
    /// rad, from the payload's attitude and the joint angles.
    #[must_use]
    pub fn vehicle_yaw_rad(&self) -> Option<f64> {
        let (q, _) = self.attitude?;
        let j = self.joints_rad?;
        let base = q * kinematics::payload_in_base(&Vector3::from(j)).inverse();
        Some(attitude::to_euler(&base)[2])
    }

    /// A message from the manager (or the autopilot) addressed to anyone;
    /// returns what to send back and what the controller must do.
    pub fn on_message(&mut self, msg: &MavMessage, now_ns: i64) -> (Vec<MavMessage>, Vec<Action>) {
        match msg {
            MavMessage::GIMBAL_DEVICE_SET_ATTITUDE(d) if self.addressed(d.target_system, d.target_component) => {
                self.manager_ns = Some(now_ns);
                match self.set_attitude(d) {
                    Ok(actions) => (Vec::new(), actions),
                    Err(e) => {
                        self.refused += 1;
                        log::warn!("{e}");
                        self.last_refusal = Some(e.0);
                        (Vec::new(), Vec::new())
                    }
                }
            }
            MavMessage::COMMAND_LONG(c) if self.addressed(c.target_system, c.target_component) => {
                (self.command(c, now_ns), Vec::new())
            }
            MavMessage::AUTOPILOT_STATE_FOR_GIMBAL_DEVICE(a) if self.addressed(a.target_system, a.target_component) => {
                self.manager_ns = Some(now_ns);
                // The vehicle's attitude for the controller, and North from it.
                let q = autopilot_attitude(a.q.map(f64::from));
                if let Some(q) = &q {
                    self.on_autopilot_attitude(q);
                }
                let vehicle = q.map(|q| ned_frd_to_enu_flu(&q)).map(|r| Action::VehicleAttitude([r.i, r.j, r.k, r.w]));
                (Vec::new(), vehicle.into_iter().collect())
            }
            MavMessage::HEARTBEAT(h) if h.mavtype != MavType::MAV_TYPE_GIMBAL => {
                // A manager (autopilot or ground station) on the link.
                if h.autopilot != MavAutopilot::MAV_AUTOPILOT_INVALID || h.mavtype == MavType::MAV_TYPE_GCS {
                    self.manager_ns = Some(now_ns);
                }
                (Vec::new(), Vec::new())
            }
            _ => (Vec::new(), Vec::new()),
        }
    }

    fn addressed(&self, system: u8, component: u8) -> bool {
        (system == 0 || system == self.config.system_id) && (component == 0 || component == self.config.component_id)
    }

    /// North from the autopilot's attitude (w, x, y, z; NED): the yaw of our
    /// reference frame from North is the vehicle's NED heading plus its
    /// heading in our frame (FLU yaw is the negative of NED yaw).
    fn on_autopilot_attitude(&mut self, q: &UnitQuaternion<f64>) {
        let Some(vehicle_ref) = self.vehicle_yaw_rad() else { return };
        // The NED attitude's yaw, by the same Euler convention (z-y-x).
        let vehicle_ned = attitude::to_euler(q)[2];
        self.north_yaw_rad = wrap_pi(vehicle_ned + vehicle_ref);
        self.north_known = true;
    }
}

/// An autopilot attitude (w, x, y, z; FRD → NED), normalised; None unless
/// finite with a norm within 10 % of 1.
fn autopilot_attitude(wxyz: [f64; 4]) -> Option<UnitQuaternion<f64>> {
    let q = Quaternion::new(wxyz[0], wxyz[1], wxyz[2], wxyz[3]);
    let n = q.norm();
    (n.is_finite() && (0.9..=1.1).contains(&n)).then(|| UnitQuaternion::new_normalize(q))
}

fn wrap_pi(a: f64) -> f64 {
    let r = (a + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI;
    if r <= -std::f64::consts::PI { r + std::f64::consts::TAU } else { r }
}
