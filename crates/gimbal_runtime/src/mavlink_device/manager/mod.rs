//! A MAVLink gimbal protocol v2 **gimbal manager** in front of the
//! [`Device`]: the role PX4's and ArduPilot's own gimbal managers play, for
//! an autopilot that forwards gimbal commands to an external manager (PX4
//! `MNT_MODE_OUT` = 3) or a ground station talking to the gimbal directly.
//! Pure logic, like the device: MAVLink messages and the sender in,
//! messages to send and [`Action`]s for the controller out.
//!
//! - **Commands**: GIMBAL_MANAGER_SET_ATTITUDE, GIMBAL_MANAGER_SET_PITCHYAW,
//!   GIMBAL_MANAGER_SET_MANUAL_CONTROL, MAV_CMD_DO_GIMBAL_MANAGER_PITCHYAW,
//!   MAV_CMD_DO_SET_ROI_LOCATION, MAV_CMD_DO_SET_ROI_NONE (COMMAND_LONG or
//!   COMMAND_INT). Angles and rates in MAVLink's signs (pitch positive up,
//!   yaw positive right); the yaw frame from the flags (YAW_IN_EARTH_FRAME
//!   or YAW_LOCK: from North; otherwise relative to the vehicle), the same
//!   rules as the device's GIMBAL_DEVICE_SET_ATTITUDE, which the attitude
//!   commands become. A NaN angle keeps the last angle commanded on that
//!   axis; with both angles NaN the rates are a rate command (pitch about
//!   the payload's horizontal axis, yaw about the vertical). Manual control
//!   is unitless: ±1 is the hardware limit for angles and
//!   [`ManagerConfig::manual_rate_rad_s`] for rates.
//! - **Control**: commands are taken from the primary control only
//!   (MAV_CMD_DO_GIMBAL_MANAGER_CONFIGURE sets it, from any sender, as PX4
//!   does; while nobody holds it, the first sender of a command takes it).
//!   A command from anyone else is refused (COMMAND_ACK DENIED, or a
//!   counted, logged refusal for a message).
//! - **Region of interest**: a place given as latitude, longitude and
//!   altitude becomes a `setpoint/point` in the world frame of the
//!   controller's `vehicle/odometry`. The vehicle's GLOBAL_POSITION_INT and
//!   its odometry position at the same moment tie the two together: the
//!   target's world position is the vehicle's plus the east-north-up offset
//!   from the vehicle to the place ([`geo::enu_offset`]), so the odometry's
//!   world frame must be ENU-aligned (REP-103), its origin anywhere. The
//!   estimate is smoothed over successive fixes (a first-order filter,
//!   weight [`ROI_SMOOTHING`] per fix) and re-sent at most every
//!   [`POINT_PERIOD_NS`].
//! - **Reports**: GIMBAL_MANAGER_INFORMATION on request,
//!   GIMBAL_MANAGER_STATUS at [`ManagerConfig::status_rate_hz`] (flags in
//!   force, primary and secondary control), and the device's own
//!   GIMBAL_DEVICE_ATTITUDE_STATUS and HEARTBEAT (this component is both).
//! - The vehicle's ATTITUDE_QUATERNION (from its own system) gives North
//!   for earth-frame yaw, as AUTOPILOT_STATE_FOR_GIMBAL_DEVICE does for the
//!   device; GIMBAL_DEVICE_SET_ATTITUDE is refused (it would bypass control).

use mavlink::dialects::common::{
    COMMAND_ACK_DATA, GIMBAL_DEVICE_SET_ATTITUDE_DATA, GimbalDeviceFlags, GimbalManagerFlags, MavCmd, MavFrame,
    MavMessage, MavResult,
};
use nalgebra::{Quaternion, UnitQuaternion, Vector3};

use gimbal_core::geometry::attitude;

use super::{Action, Device, DeviceConfigError, YawFrame, autopilot_attitude};

mod commands;
mod control;
pub mod geo;
mod odometry;
mod report;

#[cfg(test)]
mod tests;

pub use control::{Component, ConfigureError, Control};
pub use geo::{AltitudeFrame, Geo};
pub use odometry::VehicleOdometry;

/// GIMBAL_MANAGER_INFORMATION's message id.
pub const MSG_ID_GIMBAL_MANAGER_INFORMATION: u32 = 280;
/// GIMBAL_MANAGER_STATUS's message id.
pub const MSG_ID_GIMBAL_MANAGER_STATUS: u32 = 281;

/// The weight of each new fix in the region of interest's world position.
pub const ROI_SMOOTHING: f64 = 0.2;

/// The shortest interval between two `setpoint/point` for a region of interest, ns.
pub const POINT_PERIOD_NS: i64 = 100_000_000;

/// The manager's own settings (the device's are in [`super::DeviceConfig`]).
#[derive(Debug, Clone, PartialEq)]
pub struct ManagerConfig {
    /// The rate of a full manual-control stick (±1), rad/s.
    pub manual_rate_rad_s: f64,
    /// GIMBAL_MANAGER_STATUS rate, Hz (MAVLink suggests about 5 Hz).
    pub status_rate_hz: f64,
    /// A vehicle position (GLOBAL_POSITION_INT or odometry) older than
    /// this is not used for a region of interest, s.
    pub position_timeout_s: f64,
    /// Make the vehicle's odometry from its GLOBAL_POSITION_INT and
    /// ATTITUDE_QUATERNION ([`Action::VehicleOdometry`]) rather than read it.
    pub publish_odometry: bool,
}

impl Default for ManagerConfig {
    fn default() -> Self {
        Self {
            manual_rate_rad_s: 30f64.to_radians(),
            status_rate_hz: 5.0,
            position_timeout_s: 1.0,
            publish_odometry: false,
        }
    }
}

impl ManagerConfig {
    /// Checks every field.
    ///
    /// # Errors
    /// The first field out of range, with its value.
    pub fn validate(&self) -> Result<(), DeviceConfigError> {
        let err = |field, value: f64, reason| Err(DeviceConfigError { field, value: format!("{value}"), reason });
        if !(self.manual_rate_rad_s.is_finite() && self.manual_rate_rad_s > 0.0 && self.manual_rate_rad_s <= 20.0) {
            return err("manual_rate_rad_s", self.manual_rate_rad_s, "must be finite, > 0 and at most 20 rad/s");
        }
        if !(self.status_rate_hz.is_finite() && self.status_rate_hz > 0.0 && self.status_rate_hz <= 100.0) {
            return err("manager_status_rate_hz", self.status_rate_hz, "must be finite, > 0 and at most 100 Hz");
        }
        if !(self.position_timeout_s.is_finite() && self.position_timeout_s > 0.0) {
            return err("position_timeout_s", self.position_timeout_s, "must be finite and > 0");
        }
        Ok(())
    }
}

#[derive(Debug, Clone, Copy)]
struct Roi {
    place: Geo,
    frame: AltitudeFrame,
}

#[derive(Debug, Clone, Copy)]
struct VehicleFix {
    /// Latitude, longitude and altitude above mean sea level.
    msl: Geo,
    /// Altitude above home, m.
    above_home_m: f64,
    received_ns: i64,
}

#[derive(Debug, Clone, Copy)]
struct Odometry {
    position_m: [f64; 3],
    velocity_m_s: Option<[f64; 3]>,
    received_ns: i64,
}

/// The manager: control, the region of interest, and the device it drives.
#[derive(Debug, Clone)]
pub struct Manager {
    device: Device,
    config: ManagerConfig,
    control: Control,
    /// The last angles commanded (pitch up, yaw right), rad.
    pitch_yaw_rad: [f64; 2],
    roi: Option<Roi>,
    fix: Option<VehicleFix>,
    odometry: Option<Odometry>,
    roi_world_m: Option<[f64; 3]>,
    last_point_ns: Option<i64>,
    /// The autopilot's last ATTITUDE_QUATERNION (for `publish_odometry`).
    attitude: Option<odometry::AutopilotAttitude>,
    /// The first fix: the odometry's origin (for `publish_odometry`).
    origin: Option<Geo>,
    refused: u64,
    last_refusal: Option<String>,
}

fn ack(c: MavCmd, result: MavResult, to: Component) -> MavMessage {
    MavMessage::COMMAND_ACK(COMMAND_ACK_DATA {
        command: c,
        result,
        target_system: to.0,
        target_component: to.1,
        ..Default::default()
    })
}

/// A COMMAND_LONG or COMMAND_INT, with COMMAND_INT's x and y as given
/// (latitude and longitude in 1e-7 degrees for a location).
struct Command {
    command: MavCmd,
    params: [f64; 7],
    /// COMMAND_INT's frame; None for COMMAND_LONG.
    frame: Option<MavFrame>,
}

impl Manager {
    /// A manager in front of `device`.
    ///
    /// # Errors
    /// The first manager setting out of range.
    pub fn new(device: Device, config: ManagerConfig) -> Result<Self, DeviceConfigError> {
        config.validate()?;
        Ok(Self {
            device,
            config,
            control: Control::default(),
            pitch_yaw_rad: [0.0; 2],
            roi: None,
            fix: None,
            odometry: None,
            roi_world_m: None,
            last_point_ns: None,
            attitude: None,
            origin: None,
            refused: 0,
            last_refusal: None,
        })
    }

    /// The device behind the manager (its observations come in through it).
    pub fn device_mut(&mut self) -> &mut Device {
        &mut self.device
    }

    /// The device behind the manager.
    #[must_use]
    pub fn device(&self) -> &Device {
        &self.device
    }

    /// The settings.
    #[must_use]
    pub fn config(&self) -> &ManagerConfig {
        &self.config
    }

    /// Who holds control.
    #[must_use]
    pub fn control(&self) -> Control {
        self.control
    }

    /// Commands refused so far (by the manager and the device), and the last reason.
    #[must_use]
    pub fn refusals(&self) -> (u64, Option<&str>) {
        let (d, dr) = self.device.refusals();
        (self.refused + d, self.last_refusal.as_deref().or(dr))
    }

    /// The region of interest's position in the odometry's world frame, m,
    /// once known.
    #[must_use]
    pub fn roi_world_m(&self) -> Option<[f64; 3]> {
        self.roi.and(self.roi_world_m)
    }

    pub(super) fn refuse(&mut self, reason: String) {
        log::warn!("gimbal manager: {reason}");
        self.refused += 1;
        self.last_refusal = Some(reason);
    }

    pub(super) fn ours(&self, device_id: u8) -> bool {
        device_id == 0 || device_id == 1 || device_id == self.device.config.component_id
    }

    /// The vehicle's position in the world frame of the controller's
    /// odometry, m, and its velocity there, m/s, when known.
    pub fn on_vehicle_odometry(&mut self, position_m: [f64; 3], velocity_m_s: Option<[f64; 3]>, now_ns: i64) {
        if position_m.iter().all(|x| x.is_finite()) {
            let velocity_m_s = velocity_m_s.filter(|v| v.iter().all(|x| x.is_finite() && x.abs() < 1000.0));
            self.odometry = Some(Odometry { position_m, velocity_m_s, received_ns: now_ns });
        }
    }

    /// A message from `from` (its header's system and component id);
    /// returns what to send back and what the controller must do.
    pub fn on_message(&mut self, from: Component, msg: &MavMessage, now_ns: i64) -> (Vec<MavMessage>, Vec<Action>) {
        match msg {
            MavMessage::GIMBAL_MANAGER_SET_ATTITUDE(d)
                if self.device.addressed(d.target_system, d.target_component) && self.ours(d.gimbal_device_id) =>
            {
                let w = [d.angular_velocity_x, d.angular_velocity_y, d.angular_velocity_z];
                let device = self.device_set(device_flags(d.flags), d.q, w);
                let r = self.admitted(from, "GIMBAL_MANAGER_SET_ATTITUDE").and_then(|()| {
                    let q = d.q.map(f64::from);
                    if q.iter().all(|x| x.is_finite()) {
                        let [_, p, y] =
                            attitude::to_euler(&UnitQuaternion::new_normalize(Quaternion::new(q[0], q[1], q[2], q[3])));
                        self.pitch_yaw_rad = [p, y];
                    }
                    self.device_command(&device, "GIMBAL_MANAGER_SET_ATTITUDE")
                });
                (Vec::new(), self.finish(r))
            }
            MavMessage::GIMBAL_MANAGER_SET_PITCHYAW(d)
                if self.device.addressed(d.target_system, d.target_component) && self.ours(d.gimbal_device_id) =>
            {
                let r = self.admitted(from, "GIMBAL_MANAGER_SET_PITCHYAW").and_then(|()| {
                    self.pitch_yaw(
                        d.flags,
                        [d.pitch, d.yaw].map(f64::from),
                        [d.pitch_rate, d.yaw_rate].map(f64::from),
                        "GIMBAL_MANAGER_SET_PITCHYAW",
                    )
                });
                (Vec::new(), self.finish(r))
            }
            MavMessage::GIMBAL_MANAGER_SET_MANUAL_CONTROL(d)
                if self.device.addressed(d.target_system, d.target_component) && self.ours(d.gimbal_device_id) =>
            {
                let what = "GIMBAL_MANAGER_SET_MANUAL_CONTROL";
                let r = self.admitted(from, what).and_then(|()| {
                    let u = [d.pitch, d.yaw, d.pitch_rate, d.yaw_rate].map(f64::from);
                    if let Some(bad) = u.iter().find(|x| !x.is_nan() && !(-1.0..=1.0).contains(*x)) {
                        return Err(format!("{what} refused: {bad} is not within [-1, 1] (or NaN)"));
                    }
                    let c = &self.device.config;
                    let scale = |x: f64, lo: f64, hi: f64| if x >= 0.0 { x * hi } else { -x * lo };
                    let yaw_half = (c.yaw_limits_rad[1] - c.yaw_limits_rad[0]).min(std::f64::consts::TAU) / 2.0;
                    let angles = [scale(u[0], c.pitch_limits_rad[0], c.pitch_limits_rad[1]), u[1] * yaw_half];
                    let rates = [u[2], u[3]].map(|x| x * self.config.manual_rate_rad_s);
                    self.pitch_yaw(d.flags, angles, rates, what)
                });
                (Vec::new(), self.finish(r))
            }
            MavMessage::COMMAND_LONG(c) if self.device.addressed(c.target_system, c.target_component) => {
                let cmd = Command {
                    command: c.command,
                    params: [c.param1, c.param2, c.param3, c.param4, c.param5, c.param6, c.param7].map(f64::from),
                    frame: None,
                };
                self.command(from, &cmd, now_ns)
            }
            MavMessage::COMMAND_INT(c) if self.device.addressed(c.target_system, c.target_component) => {
                let cmd = Command {
                    command: c.command,
                    params: [
                        f64::from(c.param1),
                        f64::from(c.param2),
                        f64::from(c.param3),
                        f64::from(c.param4),
                        f64::from(c.x),
                        f64::from(c.y),
                        f64::from(c.z),
                    ],
                    frame: Some(c.frame),
                };
                self.command(from, &cmd, now_ns)
            }
            MavMessage::GLOBAL_POSITION_INT(g) if from.0 == self.device.config.system_id => {
                let msl = Geo {
                    lat_deg: f64::from(g.lat) * 1e-7,
                    lon_deg: f64::from(g.lon) * 1e-7,
                    alt_m: f64::from(g.alt) * 1e-3,
                };
                if msl.is_valid() {
                    self.fix =
                        Some(VehicleFix { msl, above_home_m: f64::from(g.relative_alt) * 1e-3, received_ns: now_ns });
                    let v = [g.vx, g.vy, g.vz].map(|x| f64::from(x) * 0.01);
                    let odometry = self.odometry_from_fix(&msl, v, now_ns);
                    (Vec::new(), odometry.into_iter().chain(self.roi_update(now_ns)).collect())
                } else {
                    (Vec::new(), Vec::new())
                }
            }
            MavMessage::ATTITUDE_QUATERNION(a) if from.0 == self.device.config.system_id => {
                if let Some(q) = autopilot_attitude([a.q1, a.q2, a.q3, a.q4].map(f64::from)) {
                    self.device.on_autopilot_attitude(&q);
                    self.on_autopilot_attitude_quaternion(
                        &q,
                        [a.rollspeed, a.pitchspeed, a.yawspeed].map(f64::from),
                        now_ns,
                    );
                }
                (Vec::new(), Vec::new())
            }
            MavMessage::GIMBAL_DEVICE_SET_ATTITUDE(d) if self.device.addressed(d.target_system, d.target_component) => {
                self.refuse(format!(
                    "GIMBAL_DEVICE_SET_ATTITUDE from {}/{} refused: this gimbal is its own manager (role: manager); \
                     send GIMBAL_MANAGER_SET_ATTITUDE",
                    from.0, from.1
                ));
                (Vec::new(), Vec::new())
            }
            _ => {
                // The vehicle's attitude is not published from here: in this
                // role vehicle/odometry comes from elsewhere (it is read).
                let (replies, actions) = self.device.on_message(msg, now_ns);
                (replies, actions.into_iter().filter(|a| !matches!(a, Action::VehicleAttitude(_))).collect())
            }
        }
    }

    pub(super) fn admitted(&mut self, from: Component, what: &str) -> Result<(), String> {
        if self.control.admit(from) {
            Ok(())
        } else {
            let p = self.control.primary;
            Err(format!(
                "{what} from {}/{} refused: primary control is held by {}/{} (MAV_CMD_DO_GIMBAL_MANAGER_CONFIGURE hands it over)",
                from.0, from.1, p.0, p.1
            ))
        }
    }

    fn finish(&mut self, r: Result<Vec<Action>, String>) -> Vec<Action> {
        match r {
            Ok(a) => a,
            Err(e) => {
                self.refuse(e);
                Vec::new()
            }
        }
    }

    /// An attitude command through the device; it ends a region of interest.
    pub(super) fn device_command(
        &mut self,
        d: &GIMBAL_DEVICE_SET_ATTITUDE_DATA,
        what: &str,
    ) -> Result<Vec<Action>, String> {
        let actions = self.device.set_attitude(d).map_err(|e| format!("{what} refused: {}", e.0))?;
        self.roi = None;
        Ok(actions)
    }

    /// A device command to this gimbal: `flags`, the quaternion and rates
    /// (NaN: not commanded).
    pub(super) fn device_set(
        &self,
        flags: GimbalDeviceFlags,
        q: [f32; 4],
        w: [f32; 3],
    ) -> GIMBAL_DEVICE_SET_ATTITUDE_DATA {
        GIMBAL_DEVICE_SET_ATTITUDE_DATA {
            target_system: self.device.config.system_id,
            target_component: self.device.config.component_id,
            flags,
            q,
            angular_velocity_x: w[0],
            angular_velocity_y: w[1],
            angular_velocity_z: w[2],
        }
    }

    /// Pitch and yaw (MAVLink signs, rad and rad/s): angles, or rates when
    /// both angles are NaN.
    pub(super) fn pitch_yaw(
        &mut self,
        flags: GimbalManagerFlags,
        angles: [f64; 2],
        rates: [f64; 2],
        what: &str,
    ) -> Result<Vec<Action>, String> {
        let mut d = self.device_set(device_flags(flags), [f32::NAN; 4], [f32::NAN; 3]);
        let special =
            GimbalManagerFlags::GIMBAL_MANAGER_FLAGS_RETRACT | GimbalManagerFlags::GIMBAL_MANAGER_FLAGS_NEUTRAL;
        if flags.intersects(special) {
            return self.device_command(&d, what);
        }
        if let Some(bad) = angles.iter().chain(&rates).find(|x| x.is_infinite()) {
            return Err(format!("{what} refused: {bad} is not finite (NaN means: not commanded)"));
        }
        if angles.iter().any(|x| x.is_finite()) {
            for (k, a) in angles.into_iter().enumerate() {
                if a.is_finite() {
                    if a.abs() > std::f64::consts::TAU {
                        return Err(format!("{what} refused: angle {a} rad is beyond ±2π"));
                    }
                    self.pitch_yaw_rad[k] = a;
                }
            }
            let [p, y] = self.pitch_yaw_rad;
            let q = attitude::from_euler(0.0, p, y);
            #[allow(clippy::cast_possible_truncation)]
            {
                d.q = [q.w as f32, q.i as f32, q.j as f32, q.k as f32];
            }
            return self.device_command(&d, what);
        }
        if rates.iter().all(|x| x.is_nan()) {
            return Err(format!("{what} refused: angles and rates are all NaN: nothing to do"));
        }
        let [pr, yr] = rates.map(|x| if x.is_nan() { 0.0 } else { x });
        if pr.abs() > 20.0 || yr.abs() > 20.0 {
            return Err(format!("{what} refused: rates [{pr}, {yr}] rad/s must be within ±20 rad/s"));
        }
        let Some((q_ref, _)) = self.device.attitude else {
            return Err(format!(
                "{what} refused: a rate command needs the controller's attitude (~/attitude), none yet"
            ));
        };
        // FLU: pitch up is a negative rotation about the payload's y axis
        // (horizontal: roll is held level), yaw right a negative one about
        // the reference frame's vertical.
        let w = Vector3::new(0.0, -pr, 0.0) + q_ref.inverse() * Vector3::new(0.0, 0.0, -yr);
        let mut actions = Vec::new();
        if self.device.retracted {
            self.device.retracted = false;
            actions.push(Action::Enable(true));
        }
        self.device.neutral = false;
        self.device.limited = [false; 3];
        self.device.set_frame(YawFrame::of(device_flags(flags)), &mut actions);
        actions.push(Action::Rate([w[0], w[1], w[2]]));
        self.roi = None;
        Ok(actions)
    }
}

/// A manager's flags as the device's (bits 0-6 mean the same).
fn device_flags(f: GimbalManagerFlags) -> GimbalDeviceFlags {
    #[allow(clippy::cast_possible_truncation)]
    GimbalDeviceFlags::from_bits_truncate((f.bits() & 0x7f) as u16)
}
