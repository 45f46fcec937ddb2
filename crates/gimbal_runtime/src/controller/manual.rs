//! Manual control from a joystick (`joy`, `sensor_msgs/Joy`; `manual.*`):
//! sticks mapped to rates per axis (roll, pitch, yaw) with a deadband, an
//! expo curve and a maximum rate.
//!
//! A stick acts only while it is outside its deadband, so a joystick at rest
//! (joy_node repeats its last message) never overrides another setpoint.
//! Under an angle or attitude command the stick's rate moves that command's
//! angle on its axis, in the axis's mode (`roll_mode`, `pitch_mode`,
//! `yaw_mode`: earth-fixed in lock, relative to the vehicle in follow and
//! fpv), and the payload holds the new angle when the stick is let go.
//! Under a rate command (the start-up hold at zero rate too) or pointing,
//! the sticks' rates are the rate command, zero once every stick is back in
//! its deadband. A joystick silent for `manual.timeout_s` counts as let go.

use gimbal_core::params::Rule;

use super::{Command, ControllerRuntime, InputError};

/// The joystick mapping (`manual.*`). Arrays of three are (roll, pitch,
/// yaw), the axes of `setpoint/angle` and `setpoint/rate` (payload x, y, z).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ManualParams {
    /// `joy.axes` index of the roll, pitch and yaw sticks (−1: none), 1.
    pub axis: [i64; 3],
    /// Stick travel (of 1) around the centre that commands nothing, 1.
    pub deadband: [f64; 3],
    /// Expo of the rate against the stick (0: linear), 1.
    pub expo: [f64; 3],
    /// Rate at full stick (negative: the stick inverted), rad/s.
    pub max_rate_rad_s: [f64; 3],
    /// A joystick silent for this long counts as let go, s.
    pub timeout_s: f64,
}

gimbal_core::param_table! {
    ManualParams {
        // Off until mapped: the vehicle's pilot often has a joystick on the
        // graph (`joy`) for other things.
        axis = [-1; 3] => (
            "manual.axis", "", Rule::Int(-1, 63),
            "joy.axes index of the roll, pitch and yaw sticks; -1: not mapped"
        ),
        deadband = [0.05; 3] => (
            "manual.deadband", "1", Rule::Within(0.0, 0.95),
            "stick travel around the centre that commands nothing (roll, pitch, yaw), of full travel 1"
        ),
        expo = [0.0; 3] => (
            "manual.expo", "1", Rule::Within(0.0, 1.0),
            "expo of the rate against the stick (roll, pitch, yaw): rate = max * ((1 - expo) u + expo u^3), u the travel beyond the deadband"
        ),
        // 30 °/s: a camera operator's usual full-stick pan.
        max_rate_rad_s = [30.0_f64.to_radians(); 3] => (
            "manual.max_rate_rad_s", "rad/s", Rule::Finite,
            "rate at full stick (roll, pitch, yaw); negative inverts the stick"
        ),
        timeout_s = 0.5 => (
            "manual.timeout_s", "s", Rule::Positive, "a joystick silent for this long counts as let go"
        ),
    }
}

impl ManualParams {
    /// The rate a stick at `x` (−1..1) commands on axis `i`, rad/s.
    #[must_use]
    pub fn rate(&self, i: usize, x: f64) -> f64 {
        let d = self.deadband[i];
        if x.abs() <= d {
            return 0.0;
        }
        let u = ((x.abs() - d) / (1.0 - d)).min(1.0);
        let e = self.expo[i];
        x.signum() * self.max_rate_rad_s[i] * ((1.0 - e) * u + e * u * u * u)
    }
}

/// The joystick's state.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub(super) struct ManualTrack {
    /// The mapped sticks of the last `joy` (roll, pitch, yaw), −1..1.
    pub sticks: [f64; 3],
    /// When it arrived, ns.
    pub received_ns: Option<i64>,
    /// The sticks commanded a rate in the last step (their release then ends it).
    pub active: bool,
}

impl ControllerRuntime {
    /// A `joy` message's axes, arrived at `now_ns`.
    ///
    /// # Errors
    /// [`InputError`] when a mapped axis is missing, not finite or beyond
    /// ±1 (the message is not used).
    pub fn on_joy(&mut self, axes: &[f32], now_ns: i64) -> Result<(), InputError> {
        let m = self.params.manual;
        let mut sticks = [0.0; 3];
        let mut refused = None;
        for (i, &a) in m.axis.iter().enumerate() {
            let Ok(k) = usize::try_from(a) else { continue };
            let field = || format!("axes[{k}]");
            let Some(&x) = axes.get(k) else {
                refused = Some(InputError::Joy {
                    field: field(),
                    value: f64::NAN,
                    reason: "is missing: the message has fewer axes (manual.axis maps it)",
                });
                break;
            };
            let x = f64::from(x);
            // A little beyond ±1 is a driver's calibration: taken as full travel.
            if !x.is_finite() || x.abs() > 1.05 {
                let reason = if x.is_finite() { "is beyond full travel (-1..1)" } else { "is not finite" };
                refused = Some(InputError::Joy { field: field(), value: x, reason });
                break;
            }
            sticks[i] = x.clamp(-1.0, 1.0);
        }
        if let Some(e) = refused {
            self.counters.setpoints_rejected += 1;
            return Err(e);
        }
        self.manual.sticks = sticks;
        self.manual.received_ns = Some(now_ns);
        Ok(())
    }

    /// The sticks' rates (roll, pitch, yaw) at `now_ns`, rad/s; `None` while
    /// every stick is in its deadband (or the joystick is silent).
    pub(super) fn manual_rates(&self, now_ns: i64) -> Option<[f64; 3]> {
        let m = &self.params.manual;
        let t = self.manual.received_ns?;
        if !(0..=gimbal_core::time::s_to_ns(m.timeout_s)).contains(&(now_ns - t)) {
            return None;
        }
        let r: [f64; 3] = std::array::from_fn(|i| m.rate(i, self.manual.sticks[i]));
        r.iter().any(|&x| x != 0.0).then_some(r)
    }

    /// Applies the sticks to the command in force for a step of `dt` at
    /// `now_ns` (see the module's description).
    pub(super) fn apply_manual(&mut self, now_ns: i64, dt: f64) {
        let rates = self.manual_rates(now_ns);
        let was_active = self.manual.active;
        self.manual.active = rates.is_some();
        let Some(r) = rates else {
            // Let go: a rate command from the sticks stops.
            if was_active && matches!(self.reference, Command::Rate(_)) {
                self.reference = Command::Rate([0.0; 3]);
            }
            return;
        };
        self.counters.manual_steps += 1;
        self.reference = match self.reference {
            Command::Attitude(mut euler) => {
                let lim = self.params.max_setpoint_angle_rad;
                euler[0] = (euler[0] + r[0] * dt).clamp(-lim, lim);
                euler[1] = (euler[1] + r[1] * dt).clamp(-std::f64::consts::FRAC_PI_2, std::f64::consts::FRAC_PI_2);
                euler[2] = super::follow::wrap_pi(euler[2] + r[2] * dt);
                Command::Attitude(euler)
            }
            Command::Rate(_) | Command::Point(_) => Command::Rate(r),
        };
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_stick_curve_has_its_deadband_expo_and_maximum() {
        let m = ManualParams {
            deadband: [0.1; 3],
            expo: [0.0, 0.5, 1.0],
            max_rate_rad_s: [1.0, 1.0, -2.0],
            ..Default::default()
        };
        assert_eq!(m.rate(0, 0.1), 0.0);
        assert_eq!(m.rate(0, -0.05), 0.0);
        assert!((m.rate(0, 1.0) - 1.0).abs() < 1e-12);
        assert!((m.rate(0, 0.55) - 0.5).abs() < 1e-12);
        // u = 0.5: 0.5 * 0.5 + 0.5 * 0.125.
        assert!((m.rate(1, -0.55) + 0.3125).abs() < 1e-12);
        assert!((m.rate(2, 0.55) + 2.0 * 0.125).abs() < 1e-12);
        assert!((m.rate(2, -1.0) - 2.0).abs() < 1e-12);
    }
}
