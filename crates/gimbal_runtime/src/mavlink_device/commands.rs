//! What the manager asks: GIMBAL_DEVICE_SET_ATTITUDE (attitude, rate,
//! retract, neutral, yaw frame; clamped to the hardware limits) and
//! COMMAND_LONG.

use mavlink::dialects::common::{
    COMMAND_ACK_DATA, COMMAND_LONG_DATA, GIMBAL_DEVICE_SET_ATTITUDE_DATA, GimbalDeviceFlags, MavCmd, MavMessage,
    MavResult,
};
use nalgebra::{Quaternion, UnitQuaternion, Vector3};

use gimbal_core::geometry::attitude;

use super::{
    Action, Device, MSG_ID_GIMBAL_DEVICE_ATTITUDE_STATUS, MSG_ID_GIMBAL_DEVICE_INFORMATION, MSG_ID_HEARTBEAT, YawFrame,
    flip_frd_flu, flip_vector,
};

/// A GIMBAL_DEVICE_SET_ATTITUDE that was not applied, and why.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("GIMBAL_DEVICE_SET_ATTITUDE refused: {0}")]
pub struct SetAttitudeError(pub String);

impl Device {
    pub(super) fn set_attitude(
        &mut self,
        d: &GIMBAL_DEVICE_SET_ATTITUDE_DATA,
    ) -> Result<Vec<Action>, SetAttitudeError> {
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
        let frame = YawFrame::of(f);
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

    pub(super) fn set_frame(&mut self, frame: YawFrame, actions: &mut Vec<Action>) {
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

    pub(super) fn command(&mut self, c: &COMMAND_LONG_DATA, now_ns: i64) -> Vec<MavMessage> {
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
}
