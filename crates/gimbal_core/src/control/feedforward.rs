//! Feed-forward of what the vehicle does to the payload, added to the
//! controller's joint torques: the joints' friction at the rates the
//! encoders measure (`feedforward.friction.*`).
//!
//! Friction is the largest disturbance the base motion puts through the
//! joints: to hold the payload still while the base turns, every joint
//! turns at the opposite rate, and its bearing and motor drag the payload
//! along with τ_f = F_v q̇ + F_c sgn(q̇). The feedback controller only
//! answers that once the payload has moved; the feed-forward cancels it as
//! the joint turns:
//!
//! τ_ff = F̂_v q̇ + F̂_c tanh(q̇ / ε)
//!
//! per joint, with F̂_v, F̂_c as `gimbal_tune` identifies them and ε the
//! smoothing of the sign (a smooth sign keeps encoder noise near q̇ = 0
//! from toggling the full Coulomb torque). Each joint's feed-forward is
//! bounded by `feedforward.max_nm`.

#[allow(unused_imports)]
use crate::prelude::*;

use crate::geometry::trig;
use crate::params::Rule;

/// Friction feed-forward (`feedforward.friction.*`).
#[derive(Debug, Clone, PartialEq)]
pub struct FrictionFeedforward {
    /// Add the friction feed-forward.
    pub enabled: bool,
    /// Viscous friction F̂_v per joint (azimuth, roll, pitch), N·m·s/rad.
    pub viscous_nm_s_per_rad: [f64; 3],
    /// Coulomb friction F̂_c per joint (azimuth, roll, pitch), N·m.
    pub coulomb_nm: [f64; 3],
    /// Rate scale ε of the smooth sign tanh(q̇/ε), rad/s.
    pub smoothing_rad_s: f64,
}

crate::param_table! {
    FrictionFeedforward {
        enabled = false => (
            "feedforward.friction.enabled", "", Rule::None,
            "add the joints' friction at the measured joint rates to the effort"
        ),
        viscous_nm_s_per_rad = [0.0; 3] => (
            "feedforward.friction.viscous_nm_s_per_rad", "N·m·s/rad", Rule::NonNegative,
            "viscous friction per joint (azimuth, roll, pitch), as gimbal_tune identifies it"
        ),
        coulomb_nm = [0.0; 3] => (
            "feedforward.friction.coulomb_nm", "N·m", Rule::NonNegative,
            "Coulomb friction per joint (azimuth, roll, pitch), as gimbal_tune identifies it"
        ),
        // 0.11 °/s: below the rates the identification uses (1 °/s), above
        // a 19-bit encoder's rate noise at 1 kHz.
        smoothing_rad_s = 0.002 => (
            "feedforward.friction.smoothing_rad_s", "rad/s", Rule::Positive,
            "rate scale of the smooth Coulomb sign tanh(rate/scale)"
        ),
    }
}

/// Feed-forward settings (`feedforward.*`).
#[derive(Debug, Clone, PartialEq)]
pub struct FeedforwardParams {
    /// Friction from the joint rates.
    pub friction: FrictionFeedforward,
    /// Bound of each joint's feed-forward torque, N·m.
    pub max_nm: [f64; 3],
}

crate::param_table! {
    FeedforwardParams {
        friction => table,
        // A fifth of the default motors' 1 N·m: friction of a small gimbal
        // is a few hundredths; more means wrong coefficients.
        max_nm = [0.2; 3] => (
            "feedforward.max_nm", "N·m", Rule::Positive,
            "bound of each joint's feed-forward torque (azimuth, roll, pitch)"
        ),
    }
}

/// One step's feed-forward.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FeedforwardTorque {
    /// Joint torques to add, N·m (joint order).
    pub torque_nm: [f64; 3],
    /// Joints whose feed-forward `feedforward.max_nm` cut.
    pub limited: [bool; 3],
}

impl FeedforwardParams {
    /// Whether any feed-forward is on.
    #[must_use]
    pub fn any_enabled(&self) -> bool {
        self.friction.enabled
    }

    /// The friction feed-forward at joint rates `qd_rad_s` (joint order),
    /// bounded; zero when off.
    #[must_use]
    pub fn friction_torque(&self, qd_rad_s: [f64; 3]) -> FeedforwardTorque {
        let f = &self.friction;
        if !f.enabled {
            return FeedforwardTorque::default();
        }
        let mut out = FeedforwardTorque::default();
        for i in 0..3 {
            let qd = qd_rad_s[i];
            let t = f.viscous_nm_s_per_rad[i] * qd + f.coulomb_nm[i] * trig::tanh(qd / f.smoothing_rad_s);
            let m = self.max_nm[i];
            out.limited[i] = t.abs() > m;
            out.torque_nm[i] = t.clamp(-m, m);
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::{ParamSet, ParamValue, Parameters};

    fn on(viscous: f64, coulomb: f64) -> FeedforwardParams {
        FeedforwardParams {
            friction: FrictionFeedforward {
                enabled: true,
                viscous_nm_s_per_rad: [viscous; 3],
                coulomb_nm: [coulomb; 3],
                ..FrictionFeedforward::default()
            },
            ..FeedforwardParams::default()
        }
    }

    #[test]
    fn off_by_default_and_zero_when_off() {
        let p = FeedforwardParams::default();
        assert!(!p.any_enabled());
        assert_eq!(p.friction_torque([1.0, -2.0, 3.0]), FeedforwardTorque::default());
    }

    #[test]
    fn viscous_plus_smooth_coulomb_with_the_rate_sign() {
        let p = on(0.03, 0.05);
        let t = p.friction_torque([0.5, -0.5, 0.0]).torque_nm;
        assert!((t[0] - (0.015 + 0.05 * libm::tanh(250.0))).abs() < 1e-12, "{t:?}");
        assert!((t[1] + t[0]).abs() < 1e-15, "odd in the rate: {t:?}");
        assert_eq!(t[2], 0.0);
        // Within the smoothing the Coulomb part is partial.
        let small = p.friction_torque([0.001, 0.0, 0.0]).torque_nm[0];
        assert!(small > 0.0 && small < 0.03, "{small}");
    }

    #[test]
    fn bounded_per_joint_and_reported() {
        let p = FeedforwardParams { max_nm: [0.1, 1.0, 1.0], ..on(1.0, 0.0) };
        let t = p.friction_torque([-0.5, 0.5, 0.0]);
        assert_eq!(t.torque_nm, [-0.1, 0.5, 0.0]);
        assert_eq!(t.limited, [true, false, false]);
    }

    #[test]
    fn parameters_are_named_and_checked() {
        let mut set = ParamSet::new();
        set.insert("feedforward.friction.coulomb_nm", ParamValue::DoubleArray(vec![0.05, -0.04, 0.03]));
        let e = FeedforwardParams::default().with(&set).unwrap_err().to_string();
        assert!(e.contains("feedforward.friction.coulomb_nm") && e.contains("-0.04"), "{e}");
        let mut set = ParamSet::new();
        set.insert("feedforward.friction.enabled", ParamValue::Bool(true));
        set.insert("feedforward.friction.viscous_nm_s_per_rad", ParamValue::DoubleArray(vec![0.03, 0.02, 0.02]));
        let p = FeedforwardParams::default().with(&set).unwrap();
        assert!(p.any_enabled() && p.friction.viscous_nm_s_per_rad == [0.03, 0.02, 0.02]);
    }
}
