//! Attitude arithmetic shared by the simulator and the controller: the
//! exact exponential and logarithm of rotations, and REP-103 Euler angles.
//!
//! Attitudes are active unit quaternions (child → parent, as ROS has them).
//! A body rate ω (body axes) held for dt advances an attitude exactly by
//! q ← q ⊗ exp(ω dt) (the rotation by the vector ω dt; `exp(½ ω dt)` in the
//! quaternion-exponential notation).

#[allow(unused_imports)]
use crate::prelude::*;

use nalgebra::{Quaternion, UnitQuaternion, Vector3};

/// The rotation by the rotation vector `v` (axis · angle, rad): exact for
/// any angle, with the series form near zero so tiny steps lose nothing.
#[must_use]
pub fn exp(v: &Vector3<f64>) -> UnitQuaternion<f64> {
    let theta = v.norm();
    let half = 0.5 * theta;
    // sin(θ/2)/θ, by its Taylor series below 1e-4 rad (error < 1e-18).
    let k = if theta < 1e-4 { 0.5 - theta * theta / 48.0 } else { half.sin() / theta };
    UnitQuaternion::new_unchecked(Quaternion::new(half.cos(), k * v[0], k * v[1], k * v[2]))
}

/// The rotation vector (axis · angle, rad, angle in [0, π]) of `q`: the
/// inverse of [`exp`]. `q` and `−q` are the same rotation; the shorter
/// rotation is returned.
#[must_use]
pub fn log(q: &UnitQuaternion<f64>) -> Vector3<f64> {
    let (mut w, mut v) = (q.w, q.imag());
    if w < 0.0 {
        w = -w;
        v = -v;
    }
    let s = v.norm();
    // angle = 2 atan2(|v|, w); angle / |v|, by its series for small |v|.
    let k = if s < 1e-8 { 2.0 / w } else { 2.0 * s.atan2(w) / s };
    v * k
}

/// `q` advanced by the body rate `omega_rad_s` held for `dt_s`: q ⊗ exp(ω dt).
#[must_use]
pub fn integrate(q: &UnitQuaternion<f64>, omega_rad_s: &Vector3<f64>, dt_s: f64) -> UnitQuaternion<f64> {
    let r = q * exp(&(omega_rad_s * dt_s));
    // Renormalize: keeps |q| = 1 to rounding over millions of steps.
    UnitQuaternion::new_normalize(r.into_inner())
}

/// The attitude of REP-103 Euler angles (roll about x, pitch about y, yaw
/// about z; R = Rz(yaw) Ry(pitch) Rx(roll)), rad.
#[must_use]
pub fn from_euler(roll_rad: f64, pitch_rad: f64, yaw_rad: f64) -> UnitQuaternion<f64> {
    UnitQuaternion::from_euler_angles(roll_rad, pitch_rad, yaw_rad)
}

/// REP-103 Euler angles (roll, pitch, yaw), rad, of `q`: pitch in
/// [−90°, 90°], roll and yaw in (−180°, 180°]. Defined at pitch ±90° (where
/// only yaw ∓ roll is determined): roll is then 0 and yaw carries the rest.
#[must_use]
pub fn to_euler(q: &UnitQuaternion<f64>) -> [f64; 3] {
    let r = q.to_rotation_matrix();
    let m = r.matrix();
    let cp = m[(2, 1)].hypot(m[(2, 2)]);
    let pitch = (-m[(2, 0)]).atan2(cp);
    if cp < 1e-12 {
        // R = Rz(yaw) Ry(±90°): R01 = −sin(yaw), R11 = cos(yaw) with roll = 0.
        let yaw = (-m[(0, 1)]).atan2(m[(1, 1)]);
        return [0.0, pitch, yaw];
    }
    let roll = m[(2, 1)].atan2(m[(2, 2)]);
    let yaw = m[(1, 0)].atan2(m[(0, 0)]);
    [roll, pitch, yaw]
}

/// The yaw y (rad, in (−π, π]) for which `from_euler(roll_rad,
/// pitch_rad, y)` is closest to `q`: the twist about the reference z axis of
/// q ⊗ from_euler(roll, pitch, 0)⁻¹. It is the heading of `q` in the sense
/// of a command with that roll and pitch, and unlike the yaw of
/// [`to_euler`] it stays well defined at and near pitch ±90° (nadir), where
/// the Euler split of yaw and roll is ill-conditioned. For `q` =
/// from_euler(roll, pitch, Y) it is Y.
#[must_use]
pub fn heading_for(q: &UnitQuaternion<f64>, roll_rad: f64, pitch_rad: f64) -> f64 {
    twist_z(&(q * from_euler(roll_rad, pitch_rad, 0.0).inverse()))
}

/// The rotation about the reference z axis (rad, in (−π, π]) that takes
/// `target` closest to `q`: the heading error of `q` against `target`,
/// well defined at every pose (see [`heading_for`]).
#[must_use]
pub fn heading_error(q: &UnitQuaternion<f64>, target: &UnitQuaternion<f64>) -> f64 {
    twist_z(&(q * target.inverse()))
}

/// The angle (rad, in (−π, π]) of the twist of `p` about z (swing-twist
/// decomposition): the rotation about z with the largest |⟨p, ·⟩|.
fn twist_z(p: &UnitQuaternion<f64>) -> f64 {
    let y = 2.0 * p.k.atan2(p.w);
    if y > core::f64::consts::PI {
        y - core::f64::consts::TAU
    } else if y <= -core::f64::consts::PI {
        y + core::f64::consts::TAU
    } else {
        y
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn heading_for_is_the_yaw_of_the_command_at_every_pitch_including_nadir() {
        for pitch in [-90.0_f64, -89.999, -60.0, 0.0, 45.0, 89.999, 90.0] {
            for yaw in [-179.0_f64, -90.0, -10.0, 0.0, 33.0, 179.0] {
                let (p, y) = (pitch.to_radians(), yaw.to_radians());
                let q = from_euler(0.2, p, y);
                assert!((heading_for(&q, 0.2, p) - y).abs() < 1e-9, "pitch {pitch} yaw {yaw}");
                // A small rotation off the command: the heading moves by
                // its component about the vertical only.
                let off = exp(&Vector3::new(1e-6, -2e-6, 0.0)) * q;
                assert!((heading_for(&off, 0.2, p) - y).abs() < 1e-5, "pitch {pitch} yaw {yaw}");
                let turned = exp(&Vector3::new(0.0, 0.0, 0.01)) * q;
                assert!((heading_error(&turned, &q) - 0.01).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn integration_of_a_constant_rate_is_the_closed_form() {
        let w = Vector3::new(0.3, -0.2, 0.5);
        let mut q = UnitQuaternion::identity();
        for _ in 0..10_000 {
            q = integrate(&q, &w, 1e-3);
        }
        // Constant body rate: q(t) = exp(ω t).
        let exact = UnitQuaternion::from_scaled_axis(w * 10.0);
        assert!(q.angle_to(&exact) < 1e-12, "{}", q.angle_to(&exact));
    }

    #[test]
    fn log_inverts_exp_and_picks_the_short_way() {
        for v in [Vector3::new(1e-9, 0.0, -2e-9), Vector3::new(0.3, -1.0, 2.0), Vector3::new(0.0, 3.1, 0.0)] {
            assert!((log(&exp(&v)) - v).norm() < 1e-12, "{v:?}");
        }
        let q = exp(&Vector3::new(0.0, 0.0, 1.0));
        let minus = UnitQuaternion::new_unchecked(-q.into_inner());
        assert!((log(&minus) - Vector3::new(0.0, 0.0, 1.0)).norm() < 1e-12);
    }

    #[test]
    fn euler_round_trip_away_from_and_at_the_pitch_singularity() {
        for [r, p, y] in [[0.3, -0.5, 1.2], [-2.5, 1.2, -3.0], [0.0, -1.0, 0.5]] {
            let back = to_euler(&from_euler(r, p, y));
            assert!((back[0] - r).abs() < 1e-12 && (back[1] - p).abs() < 1e-12 && (back[2] - y).abs() < 1e-12);
        }
        for p in [-core::f64::consts::FRAC_PI_2, core::f64::consts::FRAC_PI_2] {
            let q = from_euler(0.4, p, 0.9);
            let e = to_euler(&q);
            assert!(e.iter().all(|x| x.is_finite()));
            assert!(from_euler(e[0], e[1], e[2]).angle_to(&q) < 1e-7, "{e:?}");
        }
    }

    #[test]
    fn nalgebra_euler_is_zyx() {
        let q = from_euler(0.1, 0.2, 0.3);
        let zyx = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 0.3)
            * UnitQuaternion::from_axis_angle(&Vector3::y_axis(), 0.2)
            * UnitQuaternion::from_axis_angle(&Vector3::x_axis(), 0.1);
        assert!(q.angle_to(&zyx) < 1e-15);
    }
}
