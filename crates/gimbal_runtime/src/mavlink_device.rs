//! A MAVLink gimbal protocol v2 **gimbal device**: the low-level role that
//! PX4's and ArduPilot's gimbal managers talk to, as pure logic (no sockets,
//! no ROS). [`Device`] takes the MAVLink messages a manager sends and the
//! controller's observed state, and answers with MAVLink messages to send
//! and [`Action`]s for the controller (setpoints, yaw mode, enable); the
//! `gimbal_mavlink` node ([`gimbal_ros::mavlink_bridge`]) only moves them.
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

use mavlink::dialects::common::{
    COMMAND_ACK_DATA, COMMAND_LONG_DATA, GIMBAL_DEVICE_ATTITUDE_STATUS_DATA, GIMBAL_DEVICE_INFORMATION_DATA,
    GIMBAL_DEVICE_SET_ATTITUDE_DATA, GimbalDeviceCapFlags, GimbalDeviceCapFlagsU16, GimbalDeviceErrorFlags,
    GimbalDeviceFlags, HEARTBEAT_DATA, MavAutopilot, MavCmd, MavMessage, MavModeFlag, MavResult, MavState, MavType,
};
use mavlink::types::CharArray;
use nalgebra::{Quaternion, UnitQuaternion, Vector3};

use gimbal_core::geometry::{attitude, kinematics};

/// MAV_COMP_ID_GIMBAL: the component id of the first gimbal.
pub const MAV_COMP_ID_GIMBAL: u8 = 154;
/// GIMBAL_DEVICE_INFORMATION's message id (what MAV_CMD_REQUEST_MESSAGE asks for).
pub const MSG_ID_GIMBAL_DEVICE_INFORMATION: u32 = 283;
/// GIMBAL_DEVICE_ATTITUDE_STATUS's message id.
pub const MSG_ID_GIMBAL_DEVICE_ATTITUDE_STATUS: u32 = 285;
/// The message id of HEARTBEAT.
pub const MSG_ID_HEARTBEAT: u32 = 0;

/// A device setting refused, naming the field and the value.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{field} = {value}: {reason}")]
pub struct DeviceConfigError {
    /// The setting.
    pub field: &'static str,
    /// The value as given.
    pub value: String,
    /// Why it is refused.
    pub reason: &'static str,
}

/// A GIMBAL_DEVICE_SET_ATTITUDE that was not applied, and why.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("GIMBAL_DEVICE_SET_ATTITUDE refused: {0}")]
pub struct SetAttitudeError(pub String);

/// What the device is and how it reports.
#[derive(Debug, Clone, PartialEq)]
pub struct DeviceConfig {
    /// MAVLink system id (the vehicle's, normally 1).
    pub system_id: u8,
    /// MAVLink component id ([`MAV_COMP_ID_GIMBAL`] for the first gimbal).
    pub component_id: u8,
    /// GIMBAL_DEVICE_ATTITUDE_STATUS rate, Hz (MAVLink suggests about 5-10 Hz).
    pub status_rate_hz: f64,
    /// HEARTBEAT rate, Hz (1 Hz is the MAVLink norm).
    pub heartbeat_rate_hz: f64,
    /// Hardware roll range (MAVLink sign: positive rolling right), rad.
    pub roll_limits_rad: [f64; 2],
    /// Hardware pitch range (MAVLink sign: positive up, −π/2 is down), rad.
    pub pitch_limits_rad: [f64; 2],
    /// Hardware yaw range relative to the vehicle (positive right), rad;
    /// ±π or wider is reported as infinite yaw.
    pub yaw_limits_rad: [f64; 2],
    /// Without a message from a manager for this long, NO_MANAGER is
    /// reported, s.
    pub manager_timeout_s: f64,
    /// The controller's attitude or diagnostics older than this are a
    /// communication failure, s.
    pub input_timeout_s: f64,
}

impl Default for DeviceConfig {
    fn default() -> Self {
        Self {
            system_id: 1,
            component_id: MAV_COMP_ID_GIMBAL,
            status_rate_hz: 10.0,
            heartbeat_rate_hz: 1.0,
            roll_limits_rad: [-45f64.to_radians(), 45f64.to_radians()],
            pitch_limits_rad: [-90f64.to_radians(), 30f64.to_radians()],
            yaw_limits_rad: [-std::f64::consts::PI, std::f64::consts::PI],
            manager_timeout_s: 3.0,
            input_timeout_s: 0.5,
        }
    }
}

impl DeviceConfig {
    /// Checks every field.
    ///
    /// # Errors
    /// The first field out of range, with its value.
    pub fn validate(&self) -> Result<(), DeviceConfigError> {
        let err = |field, value: String, reason| Err(DeviceConfigError { field, value, reason });
        if self.system_id == 0 {
            return err("system_id", "0".into(), "must be 1..255 (0 is broadcast)");
        }
        if self.component_id == 0 {
            return err("component_id", "0".into(), "must be 1..255 (0 is broadcast)");
        }
        for (field, v) in [
            ("status_rate_hz", self.status_rate_hz),
            ("heartbeat_rate_hz", self.heartbeat_rate_hz),
            ("manager_timeout_s", self.manager_timeout_s),
            ("input_timeout_s", self.input_timeout_s),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return err(field, format!("{v}"), "must be finite and > 0");
            }
        }
        if self.status_rate_hz > 200.0 {
            return err("status_rate_hz", format!("{}", self.status_rate_hz), "must be at most 200 Hz");
        }
        for (field, [lo, hi], bound) in [
            ("roll_limits_rad", self.roll_limits_rad, std::f64::consts::PI),
            ("pitch_limits_rad", self.pitch_limits_rad, std::f64::consts::FRAC_PI_2),
            ("yaw_limits_rad", self.yaw_limits_rad, 1e9),
        ] {
            if !(lo.is_finite() && hi.is_finite() && lo < hi && lo >= -bound - 1e-12 && hi <= bound + 1e-12) {
                return err(field, format!("[{lo}, {hi}]"), "must be finite, lower < upper, within the axis' range");
            }
        }
        Ok(())
    }
}

/// The same rotation expressed between FRD and FLU frames (either way): a
/// half turn about x on both sides, (w, x, y, z) → (w, x, −y, −z).
#[must_use]
pub fn flip_frd_flu(q: &UnitQuaternion<f64>) -> UnitQuaternion<f64> {
    UnitQuaternion::new_unchecked(Quaternion::new(q.w, q.i, -q.j, -q.k))
}

/// A vector between FRD and FLU axes (either way): (x, y, z) → (x, −y, −z).
#[must_use]
pub fn flip_vector(v: [f64; 3]) -> [f64; 3] {
    [v[0], -v[1], -v[2]]
}

/// Which way the yaw of a command or report is meant.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum YawFrame {
    /// Relative to the vehicle's heading (the controller's `yaw_mode: follow`).
    Vehicle,
    /// Relative to North (the controller's `yaw_mode: lock`).
    Earth,
}

impl YawFrame {
    /// The controller's `yaw_mode` value for this frame.
    #[must_use]
    pub fn yaw_mode(self) -> &'static str {
        match self {
            Self::Vehicle => "follow",
            Self::Earth => "lock",
        }
    }
}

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
                self.on_autopilot_attitude([
                    f64::from(a.q[0]),
                    f64::from(a.q[1]),
                    f64::from(a.q[2]),
                    f64::from(a.q[3]),
                ]);
                (Vec::new(), Vec::new())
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
    fn on_autopilot_attitude(&mut self, wxyz: [f64; 4]) {
        let q = Quaternion::new(wxyz[0], wxyz[1], wxyz[2], wxyz[3]);
        let n = q.norm();
        if !(n.is_finite() && (0.9..=1.1).contains(&n)) {
            return;
        }
        let Some(vehicle_ref) = self.vehicle_yaw_rad() else { return };
        // The NED attitude's yaw, by the same Euler convention (z-y-x).
        let vehicle_ned = attitude::to_euler(&UnitQuaternion::new_normalize(q))[2];
        self.north_yaw_rad = wrap_pi(vehicle_ned + vehicle_ref);
        self.north_known = true;
    }

    fn set_attitude(&mut self, d: &GIMBAL_DEVICE_SET_ATTITUDE_DATA) -> Result<Vec<Action>, SetAttitudeError> {
        let f = d.flags;
        let bad = |s: String| Err(SetAttitudeError(s));
        if f.contains(GimbalDeviceFlags::GIMBAL_DEVICE_FLAGS_YAW_IN_VEHICLE_FRAME)
            && f.contains(GimbalDeviceFlags::GIMBAL_DEVICE_FLAGS_YAW_IN_EARTH_FRAME)
        {
            return bad(format!(
                "flags = {}: YAW_IN_VEHICLE_FRAME and YAW_IN_EARTH_FRAME together are not allowed",
                f.bits()
            ));
        }
        let mut actions = Vec::new();
        // RETRACT takes precedence over everything: no stabilization.
        if f.contains(GimbalDeviceFlags::GIMBAL_DEVICE_FLAGS_RETRACT) {
            if !self.retracted {
                self.retracted = true;
                actions.push(Action::Enable(false));
            }
            return Ok(actions);
        }
        if self.retracted {
            self.retracted = false;
            actions.push(Action::Enable(true));
        }
        let frame = if f.contains(GimbalDeviceFlags::GIMBAL_DEVICE_FLAGS_YAW_IN_EARTH_FRAME) {
            YawFrame::Earth
        } else if f.contains(GimbalDeviceFlags::GIMBAL_DEVICE_FLAGS_YAW_IN_VEHICLE_FRAME) {
            YawFrame::Vehicle
        } else if f.contains(GimbalDeviceFlags::GIMBAL_DEVICE_FLAGS_YAW_LOCK) {
            YawFrame::Earth
        } else {
            YawFrame::Vehicle
        };
        // NEUTRAL: forward and level, relative to the vehicle.
        if f.contains(GimbalDeviceFlags::GIMBAL_DEVICE_FLAGS_NEUTRAL) {
            self.neutral = true;
            self.limited = [false; 3];
            self.set_frame(YawFrame::Vehicle, &mut actions);
            actions.push(Action::Attitude([0.0, 0.0, 0.0, 1.0]));
            return Ok(actions);
        }
        let q = d.q.map(f64::from);
        let nan = q.iter().filter(|x| x.is_nan()).count();
        if nan == 0 {
            let qq = Quaternion::new(q[0], q[1], q[2], q[3]);
            let n = qq.norm();
            if !(n.is_finite() && (0.9..=1.1).contains(&n)) {
                return bad(format!("q = {q:?}: norm {n} is not within [0.9, 1.1]"));
            }
            let frd = UnitQuaternion::new_normalize(qq);
            let target = self.limit(&frd, frame);
            // Earth frame: from North to our reference frame's yaw zero.
            let frd_ref = match frame {
                YawFrame::Earth => UnitQuaternion::from_axis_angle(&Vector3::z_axis(), -self.north_yaw_rad) * target,
                YawFrame::Vehicle => target,
            };
            let flu = flip_frd_flu(&frd_ref);
            self.neutral = false;
            self.set_frame(frame, &mut actions);
            actions.push(Action::Attitude([flu.i, flu.j, flu.k, flu.w]));
            return Ok(actions);
        }
        if nan != 4 {
            return bad(format!("q = {q:?}: either all four components or none may be NaN"));
        }
        let w = [d.angular_velocity_x, d.angular_velocity_y, d.angular_velocity_z].map(f64::from);
        if w.iter().all(|x| x.is_nan()) {
            return bad("q and angular_velocity are all NaN: nothing to do".into());
        }
        if w.iter().any(|x| x.is_infinite()) || w.iter().any(|x| x.abs() > 20.0) {
            return bad(format!("angular_velocity = {w:?}: must be finite and within ±20 rad/s"));
        }
        let Some((q_ref, _)) = self.attitude else {
            return bad("a rate command needs the controller's attitude (~/attitude), none received yet".into());
        };
        // NaN components are ignored, as zero rate about that axis.
        let w_frd = w.map(|x| if x.is_nan() { 0.0 } else { x });
        // The reference axes (earth or vehicle: they differ by a yaw, which
        // does not change a rate's expression between the payload and them
        // up to that yaw): the payload axes are q_ref⁻¹ of the reference axes,
        // with the vehicle's heading taken out in the vehicle frame.
        let mut w_ref = Vector3::from(flip_vector(w_frd));
        if frame == YawFrame::Vehicle
            && let Some(psi) = self.vehicle_yaw_rad()
        {
            w_ref = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), psi) * w_ref;
        }
        let w_payload = q_ref.inverse() * w_ref;
        self.neutral = false;
        self.set_frame(frame, &mut actions);
        actions.push(Action::Rate([w_payload[0], w_payload[1], w_payload[2]]));
        Ok(actions)
    }

    fn set_frame(&mut self, frame: YawFrame, actions: &mut Vec<Action>) {
        // The first command always sets it: the controller's mode is not known.
        if !self.yaw_mode_sent || frame != self.yaw_frame {
            actions.push(Action::YawMode(frame));
        }
        self.yaw_frame = frame;
        self.yaw_mode_sent = true;
    }

    /// The target clamped to the hardware roll and pitch range (MAVLink
    /// signs, Euler z-y-x of the FRD quaternion); the yaw range applies in
    /// the vehicle frame.
    fn limit(&mut self, frd: &UnitQuaternion<f64>, frame: YawFrame) -> UnitQuaternion<f64> {
        let [r, p, y] = attitude::to_euler(frd);
        let c = &self.config;
        let rc = r.clamp(c.roll_limits_rad[0], c.roll_limits_rad[1]);
        let pc = p.clamp(c.pitch_limits_rad[0], c.pitch_limits_rad[1]);
        let infinite_yaw = c.yaw_limits_rad[1] - c.yaw_limits_rad[0] >= 2.0 * std::f64::consts::PI - 1e-9;
        let yc = if frame == YawFrame::Vehicle && !infinite_yaw {
            y.clamp(c.yaw_limits_rad[0], c.yaw_limits_rad[1])
        } else {
            y
        };
        self.limited = [(rc - r).abs() > 1e-9, (pc - p).abs() > 1e-9, (yc - y).abs() > 1e-9];
        if self.limited.iter().any(|&l| l) { attitude::from_euler(rc, pc, yc) } else { *frd }
    }

    fn command(&mut self, c: &COMMAND_LONG_DATA, now_ns: i64) -> Vec<MavMessage> {
        let ack =
            |result| MavMessage::COMMAND_ACK(COMMAND_ACK_DATA { command: c.command, result, ..Default::default() });
        match c.command {
            MavCmd::MAV_CMD_REQUEST_MESSAGE => {
                let id = c.param1;
                if id == MSG_ID_GIMBAL_DEVICE_INFORMATION as f32 {
                    vec![ack(MavResult::MAV_RESULT_ACCEPTED), self.information(now_ns)]
                } else if id == MSG_ID_GIMBAL_DEVICE_ATTITUDE_STATUS as f32 {
                    vec![ack(MavResult::MAV_RESULT_ACCEPTED), self.attitude_status(now_ns)]
                } else if id == MSG_ID_HEARTBEAT as f32 {
                    vec![ack(MavResult::MAV_RESULT_ACCEPTED), self.heartbeat(now_ns)]
                } else {
                    vec![ack(MavResult::MAV_RESULT_DENIED)]
                }
            }
            _ => vec![ack(MavResult::MAV_RESULT_UNSUPPORTED)],
        }
    }

    /// GIMBAL_DEVICE_INFORMATION: names, limits, capabilities.
    #[must_use]
    pub fn information(&self, now_ns: i64) -> MavMessage {
        let c = &self.config;
        let infinite_yaw = c.yaw_limits_rad[1] - c.yaw_limits_rad[0] >= 2.0 * std::f64::consts::PI - 1e-9;
        let mut caps = GimbalDeviceCapFlags::GIMBAL_DEVICE_CAP_FLAGS_HAS_RETRACT
            | GimbalDeviceCapFlags::GIMBAL_DEVICE_CAP_FLAGS_HAS_NEUTRAL
            | GimbalDeviceCapFlags::GIMBAL_DEVICE_CAP_FLAGS_HAS_ROLL_AXIS
            | GimbalDeviceCapFlags::GIMBAL_DEVICE_CAP_FLAGS_HAS_ROLL_LOCK
            | GimbalDeviceCapFlags::GIMBAL_DEVICE_CAP_FLAGS_HAS_PITCH_AXIS
            | GimbalDeviceCapFlags::GIMBAL_DEVICE_CAP_FLAGS_HAS_PITCH_LOCK
            | GimbalDeviceCapFlags::GIMBAL_DEVICE_CAP_FLAGS_HAS_YAW_AXIS
            | GimbalDeviceCapFlags::GIMBAL_DEVICE_CAP_FLAGS_HAS_YAW_FOLLOW
            | GimbalDeviceCapFlags::GIMBAL_DEVICE_CAP_FLAGS_HAS_YAW_LOCK
            | GimbalDeviceCapFlags::GIMBAL_DEVICE_CAP_FLAGS_SUPPORTS_YAW_IN_EARTH_FRAME;
        if infinite_yaw {
            caps |= GimbalDeviceCapFlags::GIMBAL_DEVICE_CAP_FLAGS_SUPPORTS_INFINITE_YAW;
        }
        #[allow(clippy::cast_possible_truncation)]
        let f = |x: f64| x as f32;
        MavMessage::GIMBAL_DEVICE_INFORMATION(GIMBAL_DEVICE_INFORMATION_DATA {
            time_boot_ms: self.time_boot_ms(now_ns),
            vendor_name: CharArray::from("gimbal_fsmc"),
            model_name: CharArray::from("3-axis FSMC gimbal"),
            custom_name: CharArray::from(""),
            firmware_version: firmware_version(),
            hardware_version: 0,
            uid: 0,
            cap_flags: GimbalDeviceCapFlagsU16::from_bits_truncate((caps.bits() & 0xffff) as u16),
            custom_cap_flags: 0,
            roll_min: f(c.roll_limits_rad[0]),
            roll_max: f(c.roll_limits_rad[1]),
            pitch_min: f(c.pitch_limits_rad[0]),
            pitch_max: f(c.pitch_limits_rad[1]),
            yaw_min: if infinite_yaw { f32::NAN } else { f(c.yaw_limits_rad[0]) },
            yaw_max: if infinite_yaw { f32::NAN } else { f(c.yaw_limits_rad[1]) },
            gimbal_device_id: 0,
            cap_flags2: caps,
        })
    }

    /// The failure flags now: stale or missing controller inputs, the
    /// controller's own diagnosis, limits, no manager.
    #[must_use]
    pub fn failure_flags(&self, now_ns: i64) -> GimbalDeviceErrorFlags {
        let mut f = GimbalDeviceErrorFlags::empty();
        let timeout_ns = (self.config.input_timeout_s * 1e9) as i64;
        let fresh = |t: i64| now_ns - t <= timeout_ns;
        if !self.attitude.is_some_and(|(_, t)| fresh(t)) {
            f |= GimbalDeviceErrorFlags::GIMBAL_DEVICE_ERROR_FLAGS_COMMS_ERROR;
        }
        // Diagnostics come at about 1 Hz: allow three periods.
        match &self.diagnosis {
            Some(d) if now_ns - d.received_ns <= 3_000_000_000 + timeout_ns => {
                if d.level == 3 {
                    if d.message.contains("joint states") {
                        f |= GimbalDeviceErrorFlags::GIMBAL_DEVICE_ERROR_FLAGS_ENCODER_ERROR;
                    } else {
                        f |= GimbalDeviceErrorFlags::GIMBAL_DEVICE_ERROR_FLAGS_COMMS_ERROR;
                    }
                }
                if d.level == 2 {
                    f |= GimbalDeviceErrorFlags::GIMBAL_DEVICE_ERROR_FLAGS_SOFTWARE_ERROR;
                }
                if d.message.contains("soft joint limit") {
                    // The controller's order: azimuth (yaw), roll, pitch.
                    let flags = [
                        GimbalDeviceErrorFlags::GIMBAL_DEVICE_ERROR_FLAGS_AT_YAW_LIMIT,
                        GimbalDeviceErrorFlags::GIMBAL_DEVICE_ERROR_FLAGS_AT_ROLL_LIMIT,
                        GimbalDeviceErrorFlags::GIMBAL_DEVICE_ERROR_FLAGS_AT_PITCH_LIMIT,
                    ];
                    let list = d.message.rsplit('[').next().unwrap_or("");
                    for (k, word) in list.split(',').take(3).enumerate() {
                        if word.contains("true") {
                            f |= flags[k];
                        }
                    }
                }
            }
            _ => f |= GimbalDeviceErrorFlags::GIMBAL_DEVICE_ERROR_FLAGS_COMMS_ERROR,
        }
        let commanded = [
            GimbalDeviceErrorFlags::GIMBAL_DEVICE_ERROR_FLAGS_AT_ROLL_LIMIT,
            GimbalDeviceErrorFlags::GIMBAL_DEVICE_ERROR_FLAGS_AT_PITCH_LIMIT,
            GimbalDeviceErrorFlags::GIMBAL_DEVICE_ERROR_FLAGS_AT_YAW_LIMIT,
        ];
        for (k, flag) in commanded.into_iter().enumerate() {
            if self.limited[k] {
                f |= flag;
            }
        }
        let manager_timeout_ns = (self.config.manager_timeout_s * 1e9) as i64;
        if self.manager_ns.is_none_or(|t| now_ns - t > manager_timeout_ns) {
            f |= GimbalDeviceErrorFlags::GIMBAL_DEVICE_ERROR_FLAGS_NO_MANAGER;
        }
        f
    }

    /// GIMBAL_DEVICE_ATTITUDE_STATUS: the payload's attitude in the vehicle
    /// frame when the joint angles give the vehicle's heading (else in the
    /// earth frame), its angular velocity from successive attitudes, the
    /// flags in force and the failure flags.
    #[must_use]
    pub fn attitude_status(&self, now_ns: i64) -> MavMessage {
        let mut flags = GimbalDeviceFlags::GIMBAL_DEVICE_FLAGS_ROLL_LOCK
            | GimbalDeviceFlags::GIMBAL_DEVICE_FLAGS_PITCH_LOCK
            | GimbalDeviceFlags::GIMBAL_DEVICE_FLAGS_ACCEPTS_YAW_IN_EARTH_FRAME;
        if self.yaw_frame == YawFrame::Earth {
            flags |= GimbalDeviceFlags::GIMBAL_DEVICE_FLAGS_YAW_LOCK;
        }
        if self.retracted {
            flags |= GimbalDeviceFlags::GIMBAL_DEVICE_FLAGS_RETRACT;
        }
        if self.neutral {
            flags |= GimbalDeviceFlags::GIMBAL_DEVICE_FLAGS_NEUTRAL;
        }
        let (mut q_out, mut w_out, mut delta_yaw) = ([f32::NAN; 4], [f32::NAN; 3], f32::NAN);
        if let Some((q_ref, t)) = self.attitude {
            let w_ref = self.previous_attitude.and_then(|(q0, t0)| {
                let dt = (t - t0) as f64 * 1e-9;
                (dt > 1e-4 && dt < 1.0).then(|| attitude::log(&(q_ref * q0.inverse())) / dt)
            });
            // From the reference frame (FLU) to the frame reported (FRD).
            let (q_frd, w_frd) = match self.vehicle_yaw_rad() {
                Some(psi) => {
                    flags |= GimbalDeviceFlags::GIMBAL_DEVICE_FLAGS_YAW_IN_VEHICLE_FRAME;
                    let to_vehicle = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), -psi);
                    // The vehicle's heading from North (NED sign): North → ref, then ref → vehicle.
                    delta_yaw = wrap_pi(self.north_yaw_rad - psi) as f32;
                    (flip_frd_flu(&(to_vehicle * q_ref)), w_ref.map(|w| flip_vector((to_vehicle * w).into())))
                }
                None => {
                    flags |= GimbalDeviceFlags::GIMBAL_DEVICE_FLAGS_YAW_IN_EARTH_FRAME;
                    let north = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), self.north_yaw_rad);
                    (north * flip_frd_flu(&q_ref), w_ref.map(|w| flip_vector(w.into())))
                }
            };
            q_out = [q_frd.w as f32, q_frd.i as f32, q_frd.j as f32, q_frd.k as f32];
            if let Some(w) = w_frd {
                w_out = w.map(|x| x as f32);
            }
        }
        MavMessage::GIMBAL_DEVICE_ATTITUDE_STATUS(GIMBAL_DEVICE_ATTITUDE_STATUS_DATA {
            target_system: 0,
            target_component: 0,
            time_boot_ms: self.time_boot_ms(now_ns),
            flags,
            q: q_out,
            angular_velocity_x: w_out[0],
            angular_velocity_y: w_out[1],
            angular_velocity_z: w_out[2],
            failure_flags: self.failure_flags(now_ns),
            delta_yaw,
            delta_yaw_velocity: f32::NAN,
            gimbal_device_id: 0,
        })
    }

    /// HEARTBEAT as a gimbal: ACTIVE when stabilizing without failures,
    /// STANDBY when retracted or the controller is disabled, CRITICAL with
    /// a failure (other than having no manager yet).
    #[must_use]
    pub fn heartbeat(&self, now_ns: i64) -> MavMessage {
        let failures = self.failure_flags(now_ns) - GimbalDeviceErrorFlags::GIMBAL_DEVICE_ERROR_FLAGS_NO_MANAGER;
        let disabled = self.diagnosis.as_ref().and_then(|d| d.enabled) == Some(false);
        let status = if !failures.is_empty() {
            MavState::MAV_STATE_CRITICAL
        } else if self.retracted || disabled {
            MavState::MAV_STATE_STANDBY
        } else {
            MavState::MAV_STATE_ACTIVE
        };
        MavMessage::HEARTBEAT(HEARTBEAT_DATA {
            custom_mode: 0,
            mavtype: MavType::MAV_TYPE_GIMBAL,
            autopilot: MavAutopilot::MAV_AUTOPILOT_INVALID,
            base_mode: MavModeFlag::empty(),
            system_status: status,
            mavlink_version: 3,
        })
    }
}

/// This crate's version as MAVLink encodes firmware versions.
fn firmware_version() -> u32 {
    let part = |s: &str| s.parse::<u32>().unwrap_or(0) & 0xff;
    part(env!("CARGO_PKG_VERSION_MAJOR"))
        | part(env!("CARGO_PKG_VERSION_MINOR")) << 8
        | part(env!("CARGO_PKG_VERSION_PATCH")) << 16
}

fn wrap_pi(a: f64) -> f64 {
    let r = (a + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI;
    if r <= -std::f64::consts::PI { r + std::f64::consts::TAU } else { r }
}

#[cfg(test)]
mod tests {
    use super::*;

    const NOW: i64 = 5_000_000_000;

    fn device() -> Device {
        let mut d = Device::new(DeviceConfig::default(), 0).unwrap();
        d.on_attitude([0.0, 0.0, 0.0, 1.0], NOW);
        d.on_joints([0.0; 3]);
        d
    }

    fn set(flags: GimbalDeviceFlags, q: [f32; 4], w: [f32; 3]) -> MavMessage {
        MavMessage::GIMBAL_DEVICE_SET_ATTITUDE(GIMBAL_DEVICE_SET_ATTITUDE_DATA {
            target_system: 1,
            target_component: MAV_COMP_ID_GIMBAL,
            flags,
            q,
            angular_velocity_x: w[0],
            angular_velocity_y: w[1],
            angular_velocity_z: w[2],
        })
    }

    fn frd_euler_q(roll_deg: f64, pitch_deg: f64, yaw_deg: f64) -> [f32; 4] {
        let q = attitude::from_euler(roll_deg.to_radians(), pitch_deg.to_radians(), yaw_deg.to_radians());
        [q.w as f32, q.i as f32, q.j as f32, q.k as f32]
    }

    fn attitude_of(actions: &[Action]) -> UnitQuaternion<f64> {
        let a = actions
            .iter()
            .find_map(|a| if let Action::Attitude(x) = a { Some(*x) } else { None })
            .expect("an attitude setpoint");
        UnitQuaternion::new_normalize(Quaternion::new(a[3], a[0], a[1], a[2]))
    }

    #[test]
    fn mavlink_pitch_down_is_rep103_pitch_plus_90_and_points_the_camera_down() {
        let mut d = device();
        let (_, actions) =
            d.on_message(&set(GimbalDeviceFlags::empty(), frd_euler_q(0.0, -90.0, 0.0), [f32::NAN; 3]), NOW);
        assert!(actions.contains(&Action::YawMode(YawFrame::Vehicle)), "{actions:?}");
        let q = attitude_of(&actions);
        let e = attitude::to_euler(&q);
        assert!((e[1].to_degrees() - 90.0).abs() < 1e-3, "REP-103 pitch {e:?}");
        // The camera's optical axis (payload x) points along −z (down) in the z-up frame.
        let x = q * Vector3::x();
        assert!((x - Vector3::new(0.0, 0.0, -1.0)).norm() < 1e-5, "camera axis {x:?}");
    }

    #[test]
    fn frames_flip_back_and_forth_and_keep_the_rotation() {
        let q = attitude::from_euler(0.3, -0.7, 2.1);
        let back = flip_frd_flu(&flip_frd_flu(&q));
        assert!(back.angle_to(&q) < 1e-12);
        // R_frd = T R_flu T with T = diag(1, −1, −1).
        let t = nalgebra::Matrix3::from_diagonal(&Vector3::new(1.0, -1.0, -1.0));
        let want = t * q.to_rotation_matrix().matrix() * t;
        let got = flip_frd_flu(&q).to_rotation_matrix();
        assert!((got.matrix() - want).norm() < 1e-12);
        assert_eq!(flip_vector([1.0, 2.0, 3.0]), [1.0, -2.0, -3.0]);
    }

    #[test]
    fn yaw_lock_selects_lock_mode_and_the_frame_flags_win_over_it() {
        let mut d = device();
        let q = frd_euler_q(0.0, 0.0, 30.0);
        let (_, a) = d.on_message(&set(GimbalDeviceFlags::GIMBAL_DEVICE_FLAGS_YAW_LOCK, q, [f32::NAN; 3]), NOW);
        assert!(a.contains(&Action::YawMode(YawFrame::Earth)), "{a:?}");
        // MAVLink yaw 30° right is REP-103 yaw −30°.
        let e = attitude::to_euler(&attitude_of(&a));
        assert!((e[2].to_degrees() + 30.0).abs() < 1e-3, "{e:?}");
        let both = GimbalDeviceFlags::GIMBAL_DEVICE_FLAGS_YAW_LOCK
            | GimbalDeviceFlags::GIMBAL_DEVICE_FLAGS_YAW_IN_VEHICLE_FRAME;
        let (_, a) = d.on_message(&set(both, q, [f32::NAN; 3]), NOW);
        assert!(a.contains(&Action::YawMode(YawFrame::Vehicle)), "{a:?}");
        let bad = GimbalDeviceFlags::GIMBAL_DEVICE_FLAGS_YAW_IN_EARTH_FRAME
            | GimbalDeviceFlags::GIMBAL_DEVICE_FLAGS_YAW_IN_VEHICLE_FRAME;
        let (_, a) = d.on_message(&set(bad, q, [f32::NAN; 3]), NOW);
        assert!(a.is_empty());
        assert!(d.refusals().1.unwrap().contains("not allowed"), "{:?}", d.refusals());
    }

    #[test]
    fn retract_disables_until_a_command_without_it_and_neutral_levels_forward() {
        let mut d = device();
        let (_, a) =
            d.on_message(&set(GimbalDeviceFlags::GIMBAL_DEVICE_FLAGS_RETRACT, [f32::NAN; 4], [f32::NAN; 3]), NOW);
        assert_eq!(a, vec![Action::Enable(false)]);
        let (_, a) =
            d.on_message(&set(GimbalDeviceFlags::GIMBAL_DEVICE_FLAGS_RETRACT, [f32::NAN; 4], [f32::NAN; 3]), NOW);
        assert!(a.is_empty(), "retract once: {a:?}");
        let MavMessage::GIMBAL_DEVICE_ATTITUDE_STATUS(s) = d.attitude_status(NOW) else { panic!() };
        assert!(s.flags.contains(GimbalDeviceFlags::GIMBAL_DEVICE_FLAGS_RETRACT));
        let (_, a) = d.on_message(
            &set(GimbalDeviceFlags::GIMBAL_DEVICE_FLAGS_NEUTRAL, frd_euler_q(0.0, -45.0, 0.0), [f32::NAN; 3]),
            NOW,
        );
        assert_eq!(a[0], Action::Enable(true));
        assert!(attitude_of(&a).angle() < 1e-12, "neutral is level and forward: {a:?}");
        let MavMessage::GIMBAL_DEVICE_ATTITUDE_STATUS(s) = d.attitude_status(NOW) else { panic!() };
        assert!(s.flags.contains(GimbalDeviceFlags::GIMBAL_DEVICE_FLAGS_NEUTRAL));
        assert!(!s.flags.contains(GimbalDeviceFlags::GIMBAL_DEVICE_FLAGS_RETRACT));
    }

    #[test]
    fn bad_commands_are_refused_with_the_field() {
        let mut d = device();
        for (msg, want) in [
            (set(GimbalDeviceFlags::empty(), [0.5, 0.0, 0.0, 0.0], [f32::NAN; 3]), "norm"),
            (set(GimbalDeviceFlags::empty(), [1.0, f32::NAN, 0.0, 0.0], [f32::NAN; 3]), "all four"),
            (set(GimbalDeviceFlags::empty(), [f32::NAN; 4], [f32::NAN; 3]), "nothing to do"),
            (set(GimbalDeviceFlags::empty(), [f32::NAN; 4], [f32::INFINITY, 0.0, 0.0]), "angular_velocity"),
        ] {
            let (_, a) = d.on_message(&msg, NOW);
            assert!(a.is_empty(), "{a:?}");
            assert!(d.refusals().1.unwrap().contains(want), "{want}: {:?}", d.refusals());
        }
        assert_eq!(d.refusals().0, 4);
    }

    #[test]
    fn pitch_beyond_the_limits_is_clamped_and_reported() {
        let mut d = device();
        let (_, a) = d.on_message(&set(GimbalDeviceFlags::empty(), frd_euler_q(0.0, 60.0, 0.0), [f32::NAN; 3]), NOW);
        let e = attitude::to_euler(&flip_frd_flu(&attitude_of(&a)));
        assert!((e[1].to_degrees() - 30.0).abs() < 1e-6, "clamped to +30° up: {e:?}");
        assert!(d.failure_flags(NOW).contains(GimbalDeviceErrorFlags::GIMBAL_DEVICE_ERROR_FLAGS_AT_PITCH_LIMIT));
    }

    #[test]
    fn a_rate_command_goes_to_payload_axes() {
        let mut d = device();
        // Payload pitched down 90° (REP-103 +90°): an earth yaw rate to the
        // right (NED +z) is, in payload axes, about the payload's x.
        let q = attitude::from_euler(0.0, std::f64::consts::FRAC_PI_2, 0.0);
        d.on_attitude([q.i, q.j, q.k, q.w], NOW);
        d.on_joints([0.0, 0.0, std::f64::consts::FRAC_PI_2]);
        let (_, a) = d.on_message(&set(GimbalDeviceFlags::empty(), [f32::NAN; 4], [f32::NAN, f32::NAN, 0.1]), NOW);
        let w = a.iter().find_map(|a| if let Action::Rate(w) = a { Some(*w) } else { None }).unwrap();
        // z-up yaw rate −0.1 (to the right); payload x points down, so ω_x = +0.1.
        assert!((w[0] - 0.1).abs() < 1e-6 && w[1].abs() < 1e-6 && w[2].abs() < 1e-6, "{w:?}");
    }

    #[test]
    fn status_reports_the_attitude_in_the_vehicle_frame_within_float_precision() {
        let mut d = device();
        // The vehicle turned 40° left (FLU yaw +40°), the payload pitched
        // down 90° and turned with it: relative to the vehicle, pitch −90° (MAVLink).
        let vehicle = attitude::from_euler(0.0, 0.0, 40f64.to_radians());
        let payload = vehicle * attitude::from_euler(0.0, std::f64::consts::FRAC_PI_2, 0.0);
        d.on_attitude([payload.i, payload.j, payload.k, payload.w], NOW);
        // The joints carry the payload's attitude relative to the vehicle.
        let j = kinematics::joint_angles_for(&(vehicle.inverse() * payload));
        d.on_joints(j.into());
        let MavMessage::GIMBAL_DEVICE_ATTITUDE_STATUS(s) = d.attitude_status(NOW) else { panic!() };
        assert!(s.flags.contains(GimbalDeviceFlags::GIMBAL_DEVICE_FLAGS_YAW_IN_VEHICLE_FRAME));
        let q = UnitQuaternion::new_normalize(Quaternion::new(
            f64::from(s.q[0]),
            f64::from(s.q[1]),
            f64::from(s.q[2]),
            f64::from(s.q[3]),
        ));
        let e = attitude::to_euler(&q);
        assert!((e[1].to_degrees() + 90.0).abs() < 0.01, "MAVLink pitch {e:?}");
        assert!(
            (f64::from(s.delta_yaw).to_degrees() + 40.0).abs() < 1e-3,
            "vehicle heading from North {}",
            s.delta_yaw
        );
    }

    #[test]
    fn failure_flags_follow_the_inputs_and_the_manager() {
        let mut d = Device::new(DeviceConfig::default(), 0).unwrap();
        let f = d.failure_flags(NOW);
        assert!(f.contains(GimbalDeviceErrorFlags::GIMBAL_DEVICE_ERROR_FLAGS_COMMS_ERROR));
        assert!(f.contains(GimbalDeviceErrorFlags::GIMBAL_DEVICE_ERROR_FLAGS_NO_MANAGER));
        d.on_attitude([0.0, 0.0, 0.0, 1.0], NOW);
        d.on_diagnosis(Diagnosis { level: 0, message: "running".into(), enabled: Some(true), received_ns: NOW });
        d.on_message(&set(GimbalDeviceFlags::empty(), frd_euler_q(0.0, 0.0, 0.0), [f32::NAN; 3]), NOW);
        assert!(d.failure_flags(NOW).is_empty(), "{:?}", d.failure_flags(NOW));
        let MavMessage::HEARTBEAT(h) = d.heartbeat(NOW) else { panic!() };
        assert_eq!(h.system_status, MavState::MAV_STATE_ACTIVE);
        assert_eq!(h.mavtype, MavType::MAV_TYPE_GIMBAL);
        d.on_diagnosis(Diagnosis {
            level: 3,
            message: "no fresh joint states: zero effort, adaptation frozen".into(),
            enabled: Some(true),
            received_ns: NOW,
        });
        assert!(d.failure_flags(NOW).contains(GimbalDeviceErrorFlags::GIMBAL_DEVICE_ERROR_FLAGS_ENCODER_ERROR));
        d.on_diagnosis(Diagnosis {
            level: 1,
            message: "running; effort limited near a soft joint limit [false, false, true]".into(),
            enabled: Some(true),
            received_ns: NOW,
        });
        assert_eq!(
            d.failure_flags(NOW),
            GimbalDeviceErrorFlags::GIMBAL_DEVICE_ERROR_FLAGS_AT_PITCH_LIMIT,
            "{:?}",
            d.failure_flags(NOW)
        );
        // Ten seconds later nothing is fresh.
        let later = NOW + 10_000_000_000;
        let f = d.failure_flags(later);
        assert!(f.contains(GimbalDeviceErrorFlags::GIMBAL_DEVICE_ERROR_FLAGS_COMMS_ERROR));
        assert!(f.contains(GimbalDeviceErrorFlags::GIMBAL_DEVICE_ERROR_FLAGS_NO_MANAGER));
        let MavMessage::HEARTBEAT(h) = d.heartbeat(later) else { panic!() };
        assert_eq!(h.system_status, MavState::MAV_STATE_CRITICAL);
    }

    #[test]
    fn information_is_sent_on_request_and_unknown_commands_are_unsupported() {
        let mut d = device();
        let req = |command, p1| {
            MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
                target_system: 1,
                target_component: MAV_COMP_ID_GIMBAL,
                command,
                param1: p1,
                ..Default::default()
            })
        };
        let (out, _) = d.on_message(&req(MavCmd::MAV_CMD_REQUEST_MESSAGE, 283.0), NOW);
        assert!(matches!(&out[0], MavMessage::COMMAND_ACK(a) if a.result == MavResult::MAV_RESULT_ACCEPTED));
        let MavMessage::GIMBAL_DEVICE_INFORMATION(i) = &out[1] else { panic!("{out:?}") };
        assert!((f64::from(i.pitch_min) + std::f64::consts::FRAC_PI_2).abs() < 1e-6);
        assert!(i.cap_flags2.contains(GimbalDeviceCapFlags::GIMBAL_DEVICE_CAP_FLAGS_HAS_YAW_LOCK));
        assert!(i.cap_flags2.contains(GimbalDeviceCapFlags::GIMBAL_DEVICE_CAP_FLAGS_SUPPORTS_INFINITE_YAW));
        let (out, _) = d.on_message(&req(MavCmd::MAV_CMD_DO_SET_MODE, 0.0), NOW);
        assert!(matches!(&out[0], MavMessage::COMMAND_ACK(a) if a.result == MavResult::MAV_RESULT_UNSUPPORTED));
        // Addressed to another component: not ours.
        let other = MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
            target_system: 1,
            target_component: 1,
            command: MavCmd::MAV_CMD_REQUEST_MESSAGE,
            param1: 283.0,
            ..Default::default()
        });
        assert!(d.on_message(&other, NOW).0.is_empty());
    }

    #[test]
    fn settings_are_validated_with_the_field() {
        let bad = DeviceConfig { status_rate_hz: 0.0, ..DeviceConfig::default() };
        assert!(bad.validate().unwrap_err().to_string().starts_with("status_rate_hz = 0"));
        let bad = DeviceConfig { pitch_limits_rad: [-2.0, 0.5], ..DeviceConfig::default() };
        assert!(bad.validate().unwrap_err().to_string().contains("pitch_limits_rad"));
        let bad = DeviceConfig { system_id: 0, ..DeviceConfig::default() };
        assert!(bad.validate().is_err());
    }

    #[test]
    fn north_from_the_autopilot_turns_earth_frame_yaw() {
        let mut d = device();
        // The vehicle (level, nose along our yaw zero) heads 90° East of North.
        let ned = attitude::from_euler(0.0, 0.0, std::f64::consts::FRAC_PI_2);
        let msg = MavMessage::AUTOPILOT_STATE_FOR_GIMBAL_DEVICE(
            mavlink::dialects::common::AUTOPILOT_STATE_FOR_GIMBAL_DEVICE_DATA {
                target_system: 1,
                target_component: MAV_COMP_ID_GIMBAL,
                q: [ned.w as f32, ned.i as f32, ned.j as f32, ned.k as f32],
                ..Default::default()
            },
        );
        d.on_message(&msg, NOW);
        // Point East in the earth frame: that is straight ahead, our yaw 0.
        let (_, a) = d.on_message(
            &set(GimbalDeviceFlags::GIMBAL_DEVICE_FLAGS_YAW_IN_EARTH_FRAME, frd_euler_q(0.0, 0.0, 90.0), [f32::NAN; 3]),
            NOW,
        );
        let e = attitude::to_euler(&attitude_of(&a));
        assert!(e[2].abs() < 1e-5, "{e:?}");
        let MavMessage::GIMBAL_DEVICE_ATTITUDE_STATUS(s) = d.attitude_status(NOW) else { panic!() };
        assert!((f64::from(s.delta_yaw) - std::f64::consts::FRAC_PI_2).abs() < 1e-5, "{}", s.delta_yaw);
    }
}
