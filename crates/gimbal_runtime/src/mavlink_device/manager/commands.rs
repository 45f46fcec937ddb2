//! The manager's commands (COMMAND_LONG and COMMAND_INT): PITCHYAW,
//! CONFIGURE, the region of interest, requests; and the region of
//! interest's world position.

use mavlink::dialects::common::{
    COMMAND_LONG_DATA, GimbalDeviceFlags, GimbalManagerFlags, MavCmd, MavFrame, MavMessage, MavResult,
};

use super::{
    AltitudeFrame, Command, Component, Geo, MSG_ID_GIMBAL_MANAGER_INFORMATION, MSG_ID_GIMBAL_MANAGER_STATUS, Manager,
    POINT_PERIOD_NS, ROI_SMOOTHING, Roi, ack, geo,
};
use crate::mavlink_device::Action;

impl Manager {
    pub(super) fn command(&mut self, from: Component, c: &Command, now_ns: i64) -> (Vec<MavMessage>, Vec<Action>) {
        let p = c.params;
        let reply = |result| vec![ack(c.command, result, from)];
        let name = format!("{:?}", c.command);
        match c.command {
            MavCmd::MAV_CMD_DO_GIMBAL_MANAGER_PITCHYAW => {
                #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
                let device_id = p[6] as u8;
                if !(p[6].is_finite() && self.ours(device_id)) {
                    self.refuse(format!("{name} refused: param7 (gimbal device id) = {} is not this gimbal", p[6]));
                    return (reply(MavResult::MAV_RESULT_DENIED), Vec::new());
                }
                #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
                let flags = GimbalManagerFlags::from_bits_truncate(if p[4].is_finite() { p[4] as u32 } else { 0 });
                let r = self.admitted(from, &name).and_then(|()| {
                    self.pitch_yaw(flags, [p[0], p[1]].map(f64::to_radians), [p[2], p[3]].map(f64::to_radians), &name)
                });
                self.acked(c.command, from, r)
            }
            MavCmd::MAV_CMD_DO_GIMBAL_MANAGER_CONFIGURE => match self.control.configure(from, [p[0], p[1], p[2], p[3]])
            {
                Ok(()) => (reply(MavResult::MAV_RESULT_ACCEPTED), Vec::new()),
                Err(e) => {
                    self.refuse(format!("{name} refused: {e}"));
                    (reply(MavResult::MAV_RESULT_DENIED), Vec::new())
                }
            },
            MavCmd::MAV_CMD_DO_SET_ROI_LOCATION => {
                let r = self
                    .admitted(from, &name)
                    .map_err(|e| (MavResult::MAV_RESULT_DENIED, e))
                    .and_then(|()| self.set_roi(c, now_ns));
                match r {
                    Ok(actions) => (reply(MavResult::MAV_RESULT_ACCEPTED), actions),
                    Err((result, reason)) => {
                        self.refuse(reason);
                        (reply(result), Vec::new())
                    }
                }
            }
            MavCmd::MAV_CMD_DO_SET_ROI_NONE => {
                let r = self.admitted(from, &name).and_then(|()| {
                    // Neutral ends the region of interest (as any attitude command).
                    let d =
                        self.device_set(GimbalDeviceFlags::GIMBAL_DEVICE_FLAGS_NEUTRAL, [f32::NAN; 4], [f32::NAN; 3]);
                    self.pitch_yaw_rad = [0.0; 2];
                    self.device_command(&d, &name)
                });
                self.acked(c.command, from, r)
            }
            MavCmd::MAV_CMD_REQUEST_MESSAGE if p[0] == f64::from(MSG_ID_GIMBAL_MANAGER_INFORMATION) => {
                let mut out = reply(MavResult::MAV_RESULT_ACCEPTED);
                out.push(self.information(now_ns));
                (out, Vec::new())
            }
            MavCmd::MAV_CMD_REQUEST_MESSAGE if p[0] == f64::from(MSG_ID_GIMBAL_MANAGER_STATUS) => {
                let mut out = reply(MavResult::MAV_RESULT_ACCEPTED);
                out.push(self.status(now_ns));
                (out, Vec::new())
            }
            _ => {
                #[allow(clippy::cast_possible_truncation)]
                let long = COMMAND_LONG_DATA {
                    target_system: self.device.config.system_id,
                    target_component: self.device.config.component_id,
                    command: c.command,
                    confirmation: 0,
                    param1: p[0] as f32,
                    param2: p[1] as f32,
                    param3: p[2] as f32,
                    param4: p[3] as f32,
                    param5: p[4] as f32,
                    param6: p[5] as f32,
                    param7: p[6] as f32,
                };
                let mut out = self.device.command(&long, now_ns);
                for m in &mut out {
                    if let MavMessage::COMMAND_ACK(a) = m {
                        (a.target_system, a.target_component) = from;
                    }
                }
                (out, Vec::new())
            }
        }
    }

    fn acked(
        &mut self,
        command: MavCmd,
        from: Component,
        r: Result<Vec<Action>, String>,
    ) -> (Vec<MavMessage>, Vec<Action>) {
        match r {
            Ok(actions) => (vec![ack(command, MavResult::MAV_RESULT_ACCEPTED, from)], actions),
            Err(e) => {
                self.refuse(e);
                (vec![ack(command, MavResult::MAV_RESULT_DENIED, from)], Vec::new())
            }
        }
    }

    fn set_roi(&mut self, c: &Command, now_ns: i64) -> Result<Vec<Action>, (MavResult, String)> {
        let p = c.params;
        let what = "MAV_CMD_DO_SET_ROI_LOCATION";
        let denied = |s: String| Err((MavResult::MAV_RESULT_DENIED, format!("{what} refused: {s}")));
        #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
        if !(p[0].is_finite() && (0.0..=255.0).contains(&p[0]) && self.ours(p[0] as u8)) {
            return denied(format!("param1 (gimbal device id) = {} is not this gimbal", p[0]));
        }
        let (place, frame) = match c.frame {
            None => (Geo { lat_deg: p[4], lon_deg: p[5], alt_m: p[6] }, AltitudeFrame::Msl),
            Some(f) => {
                // The _INT frames are deprecated synonyms that older senders still use.
                #[allow(deprecated)]
                let frame = match f {
                    MavFrame::MAV_FRAME_GLOBAL | MavFrame::MAV_FRAME_GLOBAL_INT => AltitudeFrame::Msl,
                    MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT | MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT => {
                        AltitudeFrame::Home
                    }
                    other => {
                        return Err((
                            MavResult::MAV_RESULT_UNSUPPORTED,
                            format!("{what} refused: frame {other:?} is not supported (MSL or relative to home only)"),
                        ));
                    }
                };
                (Geo { lat_deg: p[4] * 1e-7, lon_deg: p[5] * 1e-7, alt_m: p[6] }, frame)
            }
        };
        if !place.is_valid() {
            return denied(format!(
                "latitude {}, longitude {}, altitude {} is not a place (|lat| <= 90, |lon| <= 180, |alt| <= 100 km)",
                place.lat_deg, place.lon_deg, place.alt_m
            ));
        }
        let timeout_ns = (self.config.position_timeout_s * 1e9) as i64;
        let fresh = |t: i64| now_ns - t <= timeout_ns;
        if !self.fix.is_some_and(|f| fresh(f.received_ns)) {
            return Err((
                MavResult::MAV_RESULT_TEMPORARILY_REJECTED,
                format!("{what} refused: no recent GLOBAL_POSITION_INT from system {}", self.device.config.system_id),
            ));
        }
        if !self.odometry.is_some_and(|o| fresh(o.received_ns)) {
            return Err((
                MavResult::MAV_RESULT_TEMPORARILY_REJECTED,
                format!("{what} refused: no recent vehicle/odometry (the world frame the controller points in)"),
            ));
        }
        log::info!(
            "gimbal manager: region of interest {:.7}, {:.7}, {:.1} m ({frame:?})",
            place.lat_deg,
            place.lon_deg,
            place.alt_m
        );
        self.roi = Some(Roi { place, frame });
        self.roi_world_m = None;
        self.last_point_ns = None;
        Ok(self.roi_update(now_ns).into_iter().collect())
    }

    /// The region of interest's world position from the newest fix and the
    /// odometry brought forward to the fix's arrival; a point setpoint if due.
    pub(super) fn roi_update(&mut self, now_ns: i64) -> Option<Action> {
        let roi = self.roi?;
        let fix = self.fix?;
        let odo = self.odometry?;
        let timeout_ns = (self.config.position_timeout_s * 1e9) as i64;
        if now_ns - fix.received_ns > timeout_ns || now_ns - odo.received_ns > timeout_ns {
            return None;
        }
        let dt = (fix.received_ns - odo.received_ns) as f64 * 1e-9;
        let v = odo.velocity_m_s.unwrap_or([0.0; 3]);
        let vehicle = [0, 1, 2].map(|k| odo.position_m[k] + v[k] * dt);
        let from = match roi.frame {
            AltitudeFrame::Msl => fix.msl,
            AltitudeFrame::Home => Geo { alt_m: fix.above_home_m, ..fix.msl },
        };
        let offset = geo::enu_offset(&from, &roi.place);
        let estimate = [0, 1, 2].map(|k| vehicle[k] + offset[k]);
        let target = match self.roi_world_m {
            None => estimate,
            Some(t) => [0, 1, 2].map(|k| t[k] + ROI_SMOOTHING * (estimate[k] - t[k])),
        };
        self.roi_world_m = Some(target);
        if self.last_point_ns.is_some_and(|t| now_ns - t < POINT_PERIOD_NS) {
            return None;
        }
        self.last_point_ns = Some(now_ns);
        Some(Action::Point(target))
    }
}
