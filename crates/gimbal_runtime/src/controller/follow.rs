//! Follow shaping (`follow.*`): how an axis's target angle approaches its
//! goal in follow mode and when it re-centres: a time constant, a deadband,
//! an expo curve, a maximum follow rate and an acceleration limit, per axis
//! (roll, pitch, yaw), as SimpleBGC's and Gremsy's follow settings.
//!
//! The law, per axis, with e the goal less the target:
//! - the linear follow rate e / τ (as a first-order lag; τ: `yaw_follow_time_s` for yaw,
//!   `follow.time_s` for roll and pitch);
//! - with a maximum follow rate v_max: the expo curve scales it by
//!   (1 − x) + x·u², u = |e| / (v_max·τ) at most 1 (x = `follow.expo`; at
//!   x = 1 small errors are followed slowly, large ones as before), then
//!   |v| ≤ v_max;
//! - with an acceleration limit a: |v| ≤ √(2 a |e|) (the target can still
//!   stop at the goal) and v changes by at most a·dt per step.
//!
//! The deadband is a backlash on the goal (`yaw_follow_deadband_rad`,
//! `follow.deadband_rad`): the goal moves only by the part of the vehicle's
//! motion beyond it.

use gimbal_core::params::Rule;

/// Follow shaping of roll and pitch in `follow` mode, and of every axis's
/// rate and acceleration (`follow.*`). Arrays of three are (roll, pitch,
/// yaw), the axes of `setpoint/angle`; yaw's time constant and deadband are
/// `yaw_follow_time_s` and `yaw_follow_deadband_rad`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FollowParams {
    /// Time constant of roll's and pitch's approach to their goal in follow mode, s.
    pub time_s: [f64; 2],
    /// Backlash of roll's and pitch's goal around the vehicle's angle in follow mode, rad.
    pub deadband_rad: [f64; 2],
    /// Expo of the follow rate against the error (0: linear), 1.
    pub expo: [f64; 3],
    /// Largest follow rate (0: none), rad/s.
    pub max_rate_rad_s: [f64; 3],
    /// Largest change of the follow rate (0: none), rad/s².
    pub max_accel_rad_s2: [f64; 3],
}

gimbal_core::param_table! {
    FollowParams {
        time_s = [0.3; 2] => (
            "follow.time_s", "s", Rule::Positive,
            "follow mode: time constant of the roll and pitch targets' approach (yaw: yaw_follow_time_s)"
        ),
        // As yaw's: the payload does not copy the vehicle's rocking by a degree or less.
        deadband_rad = [0.75_f64.to_radians(); 2] => (
            "follow.deadband_rad", "rad", Rule::NonNegative,
            "follow mode: roll's and pitch's goal moves only beyond this from the vehicle's angle (yaw: yaw_follow_deadband_rad)"
        ),
        expo = [0.0; 3] => (
            "follow.expo", "1", Rule::Within(0.0, 1.0),
            "expo of the follow rate (roll, pitch, yaw): 0 linear, 1 small errors followed slowly; needs follow.max_rate_rad_s"
        ),
        max_rate_rad_s = [0.0; 3] => (
            "follow.max_rate_rad_s", "rad/s", Rule::NonNegative,
            "largest follow and re-centring rate (roll, pitch, yaw); 0: none"
        ),
        max_accel_rad_s2 = [0.0; 3] => (
            "follow.max_accel_rad_s2", "rad/s²", Rule::NonNegative,
            "largest follow and re-centring acceleration (roll, pitch, yaw); 0: none"
        ),
    }
}

/// One axis's shaping constants.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Shape {
    /// τ, s.
    pub time_s: f64,
    /// x in [0, 1].
    pub expo: f64,
    /// v_max (0: none), rad/s.
    pub max_rate: f64,
    /// a (0: none), rad/s².
    pub max_accel: f64,
}

impl FollowParams {
    /// Axis `i`'s (roll 0, pitch 1, yaw 2) shaping, with yaw's time
    /// constant `yaw_time_s`.
    pub(super) fn shape(&self, i: usize, yaw_time_s: f64) -> Shape {
        Shape {
            time_s: if i == 2 { yaw_time_s } else { self.time_s[i] },
            expo: self.expo[i],
            max_rate: self.max_rate_rad_s[i],
            max_accel: self.max_accel_rad_s2[i],
        }
    }
}

/// One axis's target: its angle and its rate of the last step.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub(super) struct Target {
    /// rad.
    pub angle: f64,
    /// rad/s.
    pub rate: f64,
}

impl Target {
    /// One step of `dt` towards `goal` (an angle, wrapped to the nearest
    /// turn) under `shape`.
    pub(super) fn approach(&mut self, goal: f64, shape: &Shape, dt: f64) {
        let e = wrap_pi(goal - self.angle);
        // The linear law e / τ, discretised as the first-order lag is:
        // a step moves the fraction 1 − exp(−dt/τ) of the error.
        let mut v = if dt > 0.0 { e * (1.0 - (-dt / shape.time_s).exp()) / dt } else { 0.0 };
        if shape.max_rate > 0.0 {
            let u = (e.abs() / (shape.max_rate * shape.time_s)).min(1.0);
            v *= (1.0 - shape.expo) + shape.expo * u * u;
            v = v.clamp(-shape.max_rate, shape.max_rate);
        }
        if shape.max_accel > 0.0 {
            let stop = (2.0 * shape.max_accel * e.abs()).sqrt();
            v = v.clamp(-stop, stop);
            let dv = shape.max_accel * dt;
            v = v.clamp(self.rate - dv, self.rate + dv);
        }
        self.rate = v;
        self.angle = wrap_pi(self.angle + v * dt);
    }
}

/// After a mode change the target blends from the old mode's target (its
/// law carried on) into the new mode's over this long, along a raised
/// cosine: no step in the target, in its rate or in its acceleration
/// beyond the two laws' own, s.
pub const JOIN_S: f64 = 1.0;

/// A blend after a mode change (or from the first target, `from_mode`
/// None: held where it started).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Join {
    /// The old mode, carried on.
    pub from_mode: Option<super::AxisMode>,
    /// Its target.
    pub from: Target,
    /// The setpoint's angle it goes on with, rad.
    pub setpoint: f64,
    /// Time since the change, s.
    pub since: f64,
}

impl Join {
    /// The new law's weight now: 0 at the change, 1 after [`JOIN_S`].
    pub(super) fn weight(&self) -> f64 {
        0.5 * (1.0 - (std::f64::consts::PI * (self.since / JOIN_S).min(1.0)).cos())
    }
}

/// The attitude command's targets, per axis (roll, pitch, yaw), in the
/// earth frame.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub(super) struct AxisTargets {
    /// The targets of the modes in force (None: none yet, or not under an
    /// attitude command).
    pub target: [Option<Target>; 3],
    /// Follow mode's goals behind the deadband, rad.
    pub held_goal: [Option<f64>; 3],
    /// Blends after a mode change.
    pub join: [Option<Join>; 3],
    /// The modes of the last step (None: none yet).
    pub modes: Option<[super::AxisMode; 3]>,
}

impl AxisTargets {
    /// The goal of a following axis `i`: `raw` dragged along by the part of
    /// its change beyond the deadband `db` (a backlash), rad.
    pub(super) fn backlash(&mut self, i: usize, raw: f64, db: f64) -> f64 {
        let g = *self.held_goal[i].get_or_insert(raw);
        let d = wrap_pi(raw - g);
        let g = wrap_pi(g + (d - d.clamp(-db, db)));
        self.held_goal[i] = Some(g);
        g
    }
}

/// One step of a target towards `goal`: under `shape` when `shaped`, else
/// onto it. Returns the rate to feed forward (only an acceleration-limited
/// target's: its rate is continuous).
pub(super) fn step_law(t: &mut Target, goal: f64, shaped: bool, shape: &Shape, dt: f64) -> f64 {
    if shaped {
        t.approach(goal, shape, dt);
        if shape.max_accel > 0.0 { t.rate } else { 0.0 }
    } else {
        *t = Target { angle: goal, rate: 0.0 };
        0.0
    }
}

/// `a` wrapped into (−π, π].
pub(super) fn wrap_pi(a: f64) -> f64 {
    let w = a.rem_euclid(std::f64::consts::TAU);
    if w > std::f64::consts::PI { w - std::f64::consts::TAU } else { w }
}

#[cfg(test)]
mod tests {
    use super::*;

    const DT: f64 = 0.001;

    fn run(t: &mut Target, goal: f64, shape: &Shape, s: f64) -> (f64, f64) {
        let (mut max_rate, mut max_accel) = (0.0_f64, 0.0_f64);
        for _ in 0..(s / DT) as usize {
            let before = t.rate;
            t.approach(goal, shape, DT);
            max_rate = max_rate.max(t.rate.abs());
            max_accel = max_accel.max((t.rate - before).abs() / DT);
        }
        (max_rate, max_accel)
    }

    #[test]
    fn without_limits_the_approach_is_the_first_order_lag() {
        let shape = Shape { time_s: 0.3, expo: 0.0, max_rate: 0.0, max_accel: 0.0 };
        let mut t = Target::default();
        run(&mut t, 1.0, &shape, 0.3);
        assert!((t.angle - (1.0 - (-1.0_f64).exp())).abs() < 2e-3, "{}", t.angle);
    }

    #[test]
    fn the_rate_and_acceleration_limits_hold_and_the_goal_is_reached_without_overshoot() {
        let shape = Shape { time_s: 0.3, expo: 0.0, max_rate: 0.5, max_accel: 1.0 };
        let mut t = Target::default();
        let (max_rate, max_accel) = run(&mut t, 1.0, &shape, 6.0);
        assert!(max_rate <= 0.5 + 1e-12, "{max_rate}");
        assert!(max_accel <= 1.0 + 1e-9, "{max_accel}");
        assert!((t.angle - 1.0).abs() < 1e-4 && t.angle <= 1.0 + 1e-9, "{}", t.angle);
    }

    #[test]
    fn expo_slows_small_errors_and_leaves_the_full_rate() {
        let lin = Shape { time_s: 0.3, expo: 0.0, max_rate: 1.0, max_accel: 0.0 };
        let expo = Shape { expo: 1.0, ..lin };
        // Half the error at which the linear law reaches the maximum.
        let e = 0.5 * lin.max_rate * lin.time_s;
        let (mut a, mut b) = (Target::default(), Target::default());
        a.approach(e, &lin, DT);
        b.approach(e, &expo, DT);
        assert!((b.rate / a.rate - 0.25).abs() < 1e-9, "{} {}", a.rate, b.rate);
        let (mut a, mut b) = (Target::default(), Target::default());
        a.approach(2.0, &lin, DT);
        b.approach(2.0, &expo, DT);
        assert_eq!((a.rate, b.rate), (1.0, 1.0));
    }

    #[test]
    fn the_target_takes_the_short_way_round() {
        let shape = Shape { time_s: 0.3, expo: 0.0, max_rate: 0.0, max_accel: 0.0 };
        let mut t = Target { angle: 3.0, rate: 0.0 };
        t.approach(-3.0, &shape, DT);
        assert!(t.rate > 0.0 && t.angle > 3.0, "{t:?}");
    }
}
