//! Feed-forward of what the vehicle does to the payload, added to the
//! controller's joint torques: the joints' friction at the rates the
//! encoders measure (`feedforward.friction.*`), and the frames' inertial
//! coupling from the vehicle's own rate and its derivative
//! (`feedforward.frame.*`, see [`FrameFeedforward`]).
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

use nalgebra::Vector3;

use crate::geometry::kinematics::{Rotations, frame_rates, jacobian};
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

/// Frame-motion feed-forward (`feedforward.frame.*`).
///
/// The vehicle's rate ω_B and angular acceleration ω̇_B (a frame IMU on the
/// base, or the autopilot's odometry) say how the joints must turn for the
/// payload to stay still: the joint-rate demand q̇_d = J(q)⁻¹ (ω_d − R_EB ω_B)
/// (ω_d the commanded payload rate, R_EB ω_B the base rate in payload axes)
/// and the joint acceleration q̈_d that keeps the payload's inertial
/// acceleration zero. The torque the frames then need is the inverse
/// dynamics of the chain, τ = M(q) q̈_d + h(q, q̇_d, ω_B, ω̇_B) (recursive
/// Newton–Euler, balanced frames), with the frames' principal inertias as
/// the integrator knows them (CAD, or measured): the inertial coupling the
/// feedback would otherwise only answer once the payload has moved. With
/// the friction feed-forward on, the friction is taken at q̇_d too, which
/// leads the encoders' rate.
///
/// Within [`MIN_COS_ROLL`] of the roll singularity J(q) cannot be inverted
/// and this feed-forward is zero.
#[derive(Debug, Clone, PartialEq)]
pub struct FrameFeedforward {
    /// Add the frame-motion feed-forward.
    pub enabled: bool,
    /// Principal inertias of the azimuth frame (x, y, z), kg·m².
    pub inertia_azimuth_kg_m2: [f64; 3],
    /// Principal inertias of the roll frame (x, y, z), kg·m².
    pub inertia_roll_kg_m2: [f64; 3],
    /// Principal inertias of the pitch frame with the payload (x, y, z), kg·m².
    pub inertia_pitch_kg_m2: [f64; 3],
    /// Cut-off of the low-pass on the vehicle's angular acceleration (the
    /// derivative of its rate), Hz.
    pub accel_lowpass_hz: f64,
    /// Time over which the feed-forward fades in when vehicle data comes and
    /// out when it stops or goes stale, s.
    pub fade_s: f64,
    /// Time constant of the estimate of the vehicle rate's bias, s (0:
    /// not estimated): the vehicle's rate as the payload gyro and the
    /// encoders give it, R_EBᵀ (ω_E − J(q) q̇), against the one the vehicle
    /// reports, averaged.
    pub bias_time_s: f64,
}

crate::param_table! {
    FrameFeedforward {
        enabled = false => (
            "feedforward.frame.enabled", "", Rule::None,
            "add the frames' inertial coupling from the vehicle's rate and its derivative (vehicle.source's topic)"
        ),
        inertia_azimuth_kg_m2 = [0.0; 3] => (
            "feedforward.frame.inertia_azimuth_kg_m2", "kg·m²", Rule::NonNegative,
            "principal inertias (x, y, z) of the azimuth frame, the feed-forward's model"
        ),
        inertia_roll_kg_m2 = [0.0; 3] => (
            "feedforward.frame.inertia_roll_kg_m2", "kg·m²", Rule::NonNegative,
            "principal inertias (x, y, z) of the roll frame, the feed-forward's model"
        ),
        inertia_pitch_kg_m2 = [0.0; 3] => (
            "feedforward.frame.inertia_pitch_kg_m2", "kg·m²", Rule::NonNegative,
            "principal inertias (x, y, z) of the pitch frame with the payload, the feed-forward's model"
        ),
        // Well above a multirotor's rocking (0.5-3 Hz), so that its lag
        // (3 ms) costs little; a MEMS frame gyro's noise (0.005 °/s/√Hz)
        // differentiated at 1 kHz and low-passed here is about 0.1 rad/s²,
        // a few mN·m on a small gimbal's frames.
        accel_lowpass_hz = 50.0 => (
            "feedforward.frame.accel_lowpass_hz", "Hz", Rule::Positive,
            "cut-off of the low-pass on the vehicle's angular acceleration"
        ),
        fade_s = 0.1 => (
            "feedforward.frame.fade_s", "s", Rule::Positive,
            "fade in and out of the frame feed-forward when vehicle data comes, stops or goes stale"
        ),
        bias_time_s = 10.0 => (
            "feedforward.frame.bias_time_s", "s", Rule::NonNegative,
            "time constant of the vehicle rate's bias estimate against the payload gyro and the encoders (0: none)"
        ),
    }
}

/// Below this |cos θ_R| (within 5.7° of roll ±90°, where J(q) is singular)
/// the frame-motion feed-forward is zero.
pub const MIN_COS_ROLL: f64 = 0.1;

/// The vehicle's motion in its own (base) axes.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct VehicleMotion {
    /// ω_B, rad/s.
    pub rate_rad_s: [f64; 3],
    /// ω̇_B, rad/s².
    pub accel_rad_s2: [f64; 3],
}

/// What the frame-motion feed-forward asks of the joints.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FrameDemand {
    /// q̇_d: the joint rates that hold the payload at its commanded rate, rad/s.
    pub joint_rate_rad_s: [f64; 3],
    /// q̈_d: the joint accelerations that keep the payload's inertial
    /// acceleration zero, rad/s².
    pub joint_accel_rad_s2: [f64; 3],
    /// The frames' inertial torque at q̇_d and q̈_d, N·m (joint order, unbounded).
    pub torque_nm: [f64; 3],
}

/// Angular accelerations of the frames A, R, E (each in its own axes) for
/// base rate `omega_b`, base acceleration `omega_b_dot` (in B), joint rates
/// `qd` and joint accelerations `qdd`:
/// ω̇_child = R ω̇_parent + ω_child × (axis θ̇) + axis θ̈.
fn frame_accelerations(
    rot: &Rotations,
    w: &crate::geometry::kinematics::FrameRates,
    qd: &Vector3<f64>,
    qdd: &Vector3<f64>,
    omega_b_dot: &Vector3<f64>,
) -> [Vector3<f64>; 3] {
    let mut wd_a = rot.ba_mul(omega_b_dot);
    wd_a.x += w.azimuth.y * qd[0];
    wd_a.y -= w.azimuth.x * qd[0];
    wd_a.z += qdd[0];
    let mut wd_r = rot.ar_mul(&wd_a);
    wd_r.y += w.roll.z * qd[1];
    wd_r.z -= w.roll.y * qd[1];
    wd_r.x += qdd[1];
    let mut wd_e = rot.re_mul(&wd_r);
    wd_e.x -= w.pitch.z * qd[2];
    wd_e.z += w.pitch.x * qd[2];
    wd_e.y += qdd[2];
    [wd_a, wd_r, wd_e]
}

/// The base's rate (in its own axes) that payload rate `payload_rate_rad_s`
/// (payload x, y, z) and joint rates `qd_rad_s` at joint angles `q` imply:
/// R_EBᵀ (ω_E − J(q) q̇), rad/s.
#[must_use]
pub fn base_rate_from_payload(q: [f64; 3], qd_rad_s: [f64; 3], payload_rate_rad_s: [f64; 3]) -> [f64; 3] {
    let q = Vector3::from(q);
    let rot = Rotations::new(&q);
    let relative = Vector3::from(payload_rate_rad_s) - jacobian(&q) * Vector3::from(qd_rad_s);
    (crate::geometry::kinematics::base_to_payload(&rot).transpose() * relative).into()
}

impl FrameFeedforward {
    /// The joint-rate demand and the frames' torque at joint angles `q`
    /// for the commanded payload rate `payload_rate_rad_s` (payload x, y, z)
    /// and the vehicle's motion `v`; `None` next to the roll singularity
    /// ([`MIN_COS_ROLL`]) or for non-finite inputs.
    #[must_use]
    pub fn demand(&self, q: [f64; 3], payload_rate_rad_s: [f64; 3], v: &VehicleMotion) -> Option<FrameDemand> {
        let q = Vector3::from(q);
        let rot = Rotations::new(&q);
        if rot.sin_cos()[1].1.abs() < MIN_COS_ROLL {
            return None;
        }
        let j_inv = jacobian(&q).try_inverse()?;
        let (w_b, wd_b) = (Vector3::from(v.rate_rad_s), Vector3::from(v.accel_rad_s2));
        let base_in_payload = rot.re_mul(&rot.ar_mul(&rot.ba_mul(&w_b)));
        let qd = j_inv * (Vector3::from(payload_rate_rad_s) - base_in_payload);
        let w = frame_rates(&rot, &w_b, &qd);
        // ω̇_E is affine in q̈ with slope J(q): the q̈ that cancels its rest.
        let [_, _, wd_e0] = frame_accelerations(&rot, &w, &qd, &Vector3::zeros(), &wd_b);
        let qdd = -(j_inv * wd_e0);
        let [wd_a, wd_r, wd_e] = frame_accelerations(&rot, &w, &qd, &qdd, &wd_b);
        let euler = |j: &[f64; 3], w: &Vector3<f64>, wd: &Vector3<f64>| {
            let j = Vector3::from(*j);
            j.component_mul(wd) + w.cross(&j.component_mul(w))
        };
        let n_e = euler(&self.inertia_pitch_kg_m2, &w.pitch, &wd_e);
        let n_r = euler(&self.inertia_roll_kg_m2, &w.roll, &wd_r) + rot.re_tr_mul(&n_e);
        let n_a = euler(&self.inertia_azimuth_kg_m2, &w.azimuth, &wd_a) + rot.ar_tr_mul(&n_r);
        let out = FrameDemand {
            joint_rate_rad_s: qd.into(),
            joint_accel_rad_s2: qdd.into(),
            torque_nm: [n_a.z, n_r.x, n_e.y],
        };
        let finite =
            out.joint_rate_rad_s.iter().chain(&out.joint_accel_rad_s2).chain(&out.torque_nm).all(|x| x.is_finite());
        finite.then_some(out)
    }
}

/// Feed-forward settings (`feedforward.*`).
#[derive(Debug, Clone, PartialEq)]
pub struct FeedforwardParams {
    /// Friction from the joint rates.
    pub friction: FrictionFeedforward,
    /// The frames' inertial coupling from the vehicle's motion.
    pub frame: FrameFeedforward,
    /// Bound of each joint's feed-forward torque, N·m.
    pub max_nm: [f64; 3],
}

crate::param_table! {
    FeedforwardParams {
        friction => table,
        frame => table,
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
        self.friction.enabled || self.frame.enabled
    }

    /// The friction feed-forward at joint rates `qd_rad_s` (joint order),
    /// bounded; zero when off.
    #[must_use]
    pub fn friction_torque(&self, qd_rad_s: [f64; 3]) -> FeedforwardTorque {
        self.bounded(qd_rad_s, [0.0; 3])
    }

    /// The friction feed-forward at joint rates `qd_rad_s` (zero when off)
    /// plus `extra_nm`, bounded per joint by `feedforward.max_nm`.
    #[must_use]
    pub fn bounded(&self, qd_rad_s: [f64; 3], extra_nm: [f64; 3]) -> FeedforwardTorque {
        let f = &self.friction;
        let mut out = FeedforwardTorque::default();
        for i in 0..3 {
            let qd = qd_rad_s[i];
            let friction = if f.enabled {
                f.viscous_nm_s_per_rad[i] * qd + f.coulomb_nm[i] * trig::tanh(qd / f.smoothing_rad_s)
            } else {
                0.0
            };
            let t = friction + extra_nm[i];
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

    fn frame(j: f64) -> FrameFeedforward {
        FrameFeedforward {
            enabled: true,
            inertia_azimuth_kg_m2: [j; 3],
            inertia_roll_kg_m2: [j; 3],
            inertia_pitch_kg_m2: [j; 3],
            ..FrameFeedforward::default()
        }
    }

    #[test]
    fn a_still_base_asks_nothing_and_a_base_yaw_is_countered_by_the_azimuth() {
        let f = frame(0.02);
        let still = f.demand([0.3, -0.2, 0.5], [0.0; 3], &VehicleMotion::default()).unwrap();
        assert_eq!(still.joint_rate_rad_s.map(f64::abs), [0.0; 3]);
        assert!(still.torque_nm.iter().all(|t| t.abs() < 1e-15), "{still:?}");
        // At q = 0 the joint axes are the payload's z, x, y.
        let yaw = VehicleMotion { rate_rad_s: [0.0, 0.0, 1.0], accel_rad_s2: [0.0, 0.0, 2.0] };
        let d = f.demand([0.0; 3], [0.0; 3], &yaw).unwrap();
        assert!((d.joint_rate_rad_s[0] + 1.0).abs() < 1e-15 && d.joint_rate_rad_s[1..].iter().all(|x| x.abs() < 1e-15));
        assert!((d.joint_accel_rad_s2[0] + 2.0).abs() < 1e-15, "{d:?}");
        // The whole chain above the azimuth joint stays still: only the
        // azimuth frame's own inertia is driven (with the base, inertially
        // still too), so the torque is 0 here; a commanded payload rate adds its share.
        assert!(d.torque_nm.iter().all(|t| t.abs() < 1e-15), "{d:?}");
        let track = f.demand([0.0; 3], [0.0, 0.0, 0.5], &yaw).unwrap();
        assert!((track.joint_rate_rad_s[0] + 0.5).abs() < 1e-15, "{track:?}");
    }

    #[test]
    fn the_demand_keeps_the_payload_still_and_the_torque_scales_with_the_inertias() {
        use crate::geometry::kinematics::{Rotations, frame_rates};
        let v = VehicleMotion { rate_rad_s: [0.4, -0.7, 1.1], accel_rad_s2: [3.0, 1.5, -2.0] };
        let q = [0.4, 0.3, -0.6];
        let d = frame(0.02).demand(q, [0.0; 3], &v).unwrap();
        // One step of h along the demand: the payload's rate stays zero to O(h²).
        let h = 1e-6;
        let rate_at = |t: f64| {
            let qt = Vector3::from(q) + Vector3::from(d.joint_rate_rad_s) * t;
            let qdt = Vector3::from(d.joint_rate_rad_s) + Vector3::from(d.joint_accel_rad_s2) * t;
            let wb = Vector3::from(v.rate_rad_s) + Vector3::from(v.accel_rad_s2) * t;
            frame_rates(&Rotations::new(&qt), &wb, &qdt).pitch
        };
        assert!(rate_at(0.0).norm() < 1e-15, "{:?}", rate_at(0.0));
        assert!(rate_at(h).norm() < 1e-10, "payload accelerates: {:?}", rate_at(h) / h);
        let d2 = frame(0.04).demand(q, [0.0; 3], &v).unwrap();
        for i in 0..3 {
            assert!((d2.torque_nm[i] - 2.0 * d.torque_nm[i]).abs() < 1e-14, "{d:?} {d2:?}");
        }
        assert!(d.torque_nm.iter().any(|t| t.abs() > 1e-3), "{d:?}");
    }

    #[test]
    fn the_base_rate_from_the_payload_and_the_joints_inverts_the_chain() {
        use crate::geometry::kinematics::{Rotations, frame_rates};
        let (q, qd, wb) = ([0.3, -0.4, 0.7], [0.2, -0.1, 0.5], Vector3::new(0.6, -0.2, 0.9));
        let we = frame_rates(&Rotations::new(&Vector3::from(q)), &wb, &Vector3::from(qd)).pitch;
        let back = Vector3::from(base_rate_from_payload(q, qd, we.into()));
        assert!((back - wb).norm() < 1e-14, "{back:?} vs {wb:?}");
    }

    #[test]
    fn next_to_the_roll_singularity_or_with_bad_inputs_there_is_none() {
        let f = frame(0.02);
        let v = VehicleMotion { rate_rad_s: [0.1, 0.2, 0.3], accel_rad_s2: [0.0; 3] };
        assert!(f.demand([0.0, 1.5, 0.0], [0.0; 3], &v).is_none(), "cos 1.5 = 0.07");
        assert!(f.demand([0.0, 1.4, 0.0], [0.0; 3], &v).is_some(), "cos 1.4 = 0.17");
        let nan = VehicleMotion { rate_rad_s: [f64::NAN, 0.0, 0.0], accel_rad_s2: [0.0; 3] };
        assert!(f.demand([0.0; 3], [0.0; 3], &nan).is_none());
    }

    #[test]
    fn bounded_adds_the_extra_torque_to_the_friction_and_limits_the_sum() {
        let p = FeedforwardParams { max_nm: [0.1, 0.1, 0.1], ..on(0.0, 0.05) };
        let t = p.bounded([1.0, -1.0, 1.0], [0.02, 0.02, 0.08]);
        assert!((t.torque_nm[0] - 0.07).abs() < 1e-9 && (t.torque_nm[1] + 0.03).abs() < 1e-9, "{t:?}");
        assert_eq!((t.torque_nm[2], t.limited), (0.1, [false, false, true]));
        let off = FeedforwardParams::default().bounded([1.0; 3], [0.01, 0.0, -0.01]);
        assert_eq!(off.torque_nm, [0.01, 0.0, -0.01], "the friction off adds nothing");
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
