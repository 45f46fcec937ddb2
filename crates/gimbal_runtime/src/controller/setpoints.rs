//! The setpoints (rate, angle, attitude) and when they come in force.

use gimbal_core::geometry::attitude;

use super::inputs::{check_quaternion, check_vector};
use super::{Command, ControllerRuntime, InputError, SETPOINT_QUEUE, Trigger};

impl ControllerRuntime {
    /// A rate setpoint (x, y, z), rad/s: rate tracking from its stamp on.
    ///
    /// # Errors
    /// [`InputError`] if non-finite or beyond `limits.max_setpoint_rate_rad_s`.
    pub fn on_rate_setpoint(&mut self, stamp_ns: i64, rate_xyz: [f64; 3], now_ns: i64) -> Result<(), InputError> {
        let lim = self.params.max_setpoint_rate_rad_s;
        let r = check_vector("setpoint/rate", rate_xyz, lim, "limits.max_setpoint_rate_rad_s");
        self.accept_setpoint(r, stamp_ns, Command::Rate(rate_xyz), now_ns)
    }

    /// An angle setpoint: the payload's REP-103 roll, pitch, yaw (x, y, z),
    /// rad, in the reference frame (yaw per `yaw_mode`): attitude hold from
    /// its stamp on, zero feed-forward rate.
    ///
    /// # Errors
    /// [`InputError`] if non-finite, beyond `limits.max_setpoint_angle_rad`,
    /// or with |pitch| > 90°.
    pub fn on_angle_setpoint(&mut self, stamp_ns: i64, angle_xyz: [f64; 3], now_ns: i64) -> Result<(), InputError> {
        let lim = self.params.max_setpoint_angle_rad;
        let r = check_vector("setpoint/angle", angle_xyz, lim, "limits.max_setpoint_angle_rad").and_then(|()| {
            if angle_xyz[1].abs() > std::f64::consts::FRAC_PI_2 {
                Err(InputError::Invalid {
                    topic: "setpoint/angle",
                    field: "vector.y",
                    value: angle_xyz[1],
                    reason: "is not a pitch in [-pi/2, pi/2] (REP-103 roll, pitch, yaw)",
                })
            } else {
                Ok(())
            }
        });
        self.accept_setpoint(r, stamp_ns, Command::Attitude(angle_xyz), now_ns)
    }

    /// An attitude setpoint (x, y, z, w): payload → reference frame. A
    /// quaternion whose norm is within 10 % of 1 is normalised; the yaw it
    /// contains is read per `yaw_mode`.
    ///
    /// # Errors
    /// [`InputError`] if non-finite or its norm is not within [0.9, 1.1].
    pub fn on_attitude_setpoint(&mut self, stamp_ns: i64, xyzw: [f64; 4], now_ns: i64) -> Result<(), InputError> {
        let check = check_quaternion("setpoint/attitude", xyzw);
        let euler = match check {
            Ok(q) => attitude::to_euler(&q),
            Err(_) => [0.0; 3],
        };
        self.accept_setpoint(check.map(|_| ()), stamp_ns, Command::Attitude(euler), now_ns)
    }

    /// The command in force.
    #[must_use]
    pub fn command(&self) -> Command {
        self.reference
    }

    pub(super) fn accept_setpoint(
        &mut self,
        check: Result<(), InputError>,
        stamp_ns: i64,
        r: Command,
        now_ns: i64,
    ) -> Result<(), InputError> {
        // An unstamped setpoint (`ros2 topic pub` fills in zero) is in force
        // from its arrival. With setpoint_sync the stamp is the lockstep
        // sample's, and t = 0 is the first sample: used as is.
        let synced = self.params.trigger == Trigger::Sample && self.params.setpoint_sync;
        let stamp_ns = if stamp_ns == 0 && !synced { now_ns } else { stamp_ns };
        let prev = self.newest_setpoint_ns;
        if let Err(e) = check.and_then(|()| self.check_stamp("setpoint", stamp_ns, prev, now_ns)) {
            self.counters.setpoints_rejected += 1;
            return Err(e);
        }
        self.newest_setpoint_ns = Some(stamp_ns);
        if self.params.trigger == Trigger::Sample && self.params.setpoint_sync {
            if self.pending_len == SETPOINT_QUEUE {
                // Far ahead of the samples: keep the newest, fold the oldest in.
                self.reference = self.pending[0].1;
                self.pending.copy_within(1.., 0);
                self.pending_len -= 1;
            }
            self.pending[self.pending_len] = (stamp_ns, r);
            self.pending_len += 1;
        } else {
            self.reference = r;
        }
        Ok(())
    }

    /// Brings in force every pending setpoint stamped at or before `t_ns`.
    pub(super) fn apply_setpoints_up_to(&mut self, t_ns: i64) {
        let n = self.pending[..self.pending_len].iter().take_while(|(s, _)| *s <= t_ns).count();
        if n > 0 {
            self.reference = self.pending[n - 1].1;
            self.pending.copy_within(n..self.pending_len, 0);
            self.pending_len -= n;
        }
    }
}
