//! Frame rotations of the paper's Eq. (1), angular velocities of Eq. (3),
//! the payload Jacobian and the joint ↔ attitude relations.
//!
//! The one kinematics module: the simulator (plant, truth) and the
//! controller (torque mapping, attitude from joints) both use it.
//!
//! The matrices are passive (parent → child): `r_ba(θ) * v_B` gives the
//! components in frame A of a vector whose components in B are `v_B`.
//! Attitudes ([`UnitQuaternion`]) are active, child → parent, as ROS has
//! them: `q * v_child` gives the parent components, so the passive matrix
//! of a frame is the transpose of its attitude's rotation matrix.

#[allow(unused_imports)]
use crate::prelude::*;

use nalgebra::{Matrix3, UnitQuaternion, Vector3};

/// R_BA: base → azimuth frame, rotation by `theta_a_rad` about z (Eq. 1).
#[must_use]
pub fn r_ba(theta_a_rad: f64) -> Matrix3<f64> {
    let (s, c) = theta_a_rad.sin_cos();
    Matrix3::new(c, s, 0.0, -s, c, 0.0, 0.0, 0.0, 1.0)
}

/// R_AR: azimuth → roll frame, rotation by `theta_r_rad` about x (Eq. 1).
#[must_use]
pub fn r_ar(theta_r_rad: f64) -> Matrix3<f64> {
    let (s, c) = theta_r_rad.sin_cos();
    Matrix3::new(1.0, 0.0, 0.0, 0.0, c, s, 0.0, -s, c)
}

/// R_RE: roll → pitch frame, rotation by `theta_e_rad` about y (Eq. 1).
#[must_use]
pub fn r_re(theta_e_rad: f64) -> Matrix3<f64> {
    let (s, c) = theta_e_rad.sin_cos();
    Matrix3::new(c, 0.0, -s, 0.0, 1.0, 0.0, s, 0.0, c)
}

/// The three rotations at joint angles `q` = (θ_A, θ_R, θ_E), rad, held as
/// the (sin, cos) of each angle: the products below use the zeros of each
/// single-axis rotation, and the plant's RK4 stages build them by angle
/// addition without a `sin_cos` each.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rotations {
    /// (sin, cos) of θ_A, θ_R, θ_E.
    sin_cos: [(f64, f64); 3],
}

impl Rotations {
    /// Rotations at joint angles `q` (azimuth, roll, pitch), rad.
    #[must_use]
    pub fn new(q: &Vector3<f64>) -> Self {
        Self { sin_cos: [q[0].sin_cos(), q[1].sin_cos(), q[2].sin_cos()] }
    }

    /// Rotations from (sin, cos) of each joint angle (azimuth, roll,
    /// pitch), e.g. shifted by angle addition.
    #[must_use]
    pub fn from_sin_cos(sin_cos: &[(f64, f64); 3]) -> Self {
        Self { sin_cos: *sin_cos }
    }

    /// (sin, cos) of θ_A, θ_R, θ_E.
    #[must_use]
    pub fn sin_cos(&self) -> &[(f64, f64); 3] {
        &self.sin_cos
    }

    /// R_BA as a matrix (same as [`r_ba`] of θ_A).
    #[must_use]
    pub fn ba(&self) -> Matrix3<f64> {
        let (s, c) = self.sin_cos[0];
        Matrix3::new(c, s, 0.0, -s, c, 0.0, 0.0, 0.0, 1.0)
    }

    /// R_AR as a matrix (same as [`r_ar`] of θ_R).
    #[must_use]
    pub fn ar(&self) -> Matrix3<f64> {
        let (s, c) = self.sin_cos[1];
        Matrix3::new(1.0, 0.0, 0.0, 0.0, c, s, 0.0, -s, c)
    }

    /// R_RE as a matrix (same as [`r_re`] of θ_E).
    #[must_use]
    pub fn re(&self) -> Matrix3<f64> {
        let (s, c) = self.sin_cos[2];
        Matrix3::new(c, 0.0, -s, 0.0, 1.0, 0.0, s, 0.0, c)
    }

    /// R_BA v.
    #[must_use]
    #[inline]
    pub fn ba_mul(&self, v: &Vector3<f64>) -> Vector3<f64> {
        let (s, c) = self.sin_cos[0];
        Vector3::new(c * v.x + s * v.y, c * v.y - s * v.x, v.z)
    }

    /// R_AR v.
    #[must_use]
    #[inline]
    pub fn ar_mul(&self, v: &Vector3<f64>) -> Vector3<f64> {
        let (s, c) = self.sin_cos[1];
        Vector3::new(v.x, c * v.y + s * v.z, c * v.z - s * v.y)
    }

    /// R_RE v.
    #[must_use]
    #[inline]
    pub fn re_mul(&self, v: &Vector3<f64>) -> Vector3<f64> {
        let (s, c) = self.sin_cos[2];
        Vector3::new(c * v.x - s * v.z, v.y, s * v.x + c * v.z)
    }

    /// R_ARᵀ v.
    #[must_use]
    #[inline]
    pub fn ar_tr_mul(&self, v: &Vector3<f64>) -> Vector3<f64> {
        let (s, c) = self.sin_cos[1];
        Vector3::new(v.x, c * v.y - s * v.z, s * v.y + c * v.z)
    }

    /// R_REᵀ v.
    #[must_use]
    #[inline]
    pub fn re_tr_mul(&self, v: &Vector3<f64>) -> Vector3<f64> {
        let (s, c) = self.sin_cos[2];
        Vector3::new(c * v.x + s * v.z, v.y, c * v.z - s * v.x)
    }
}

/// Angular velocities of the three frames, each in its own frame (Eq. 3), rad/s.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrameRates {
    /// ω_A in frame A.
    pub azimuth: Vector3<f64>,
    /// ω_R in frame R.
    pub roll: Vector3<f64>,
    /// ω_E in frame E: what the payload gyro measures.
    pub pitch: Vector3<f64>,
}

/// Frame rates from the base rate `omega_b` (in B) and joint rates `qd`.
#[must_use]
#[inline(always)]
pub fn frame_rates(rot: &Rotations, omega_b: &Vector3<f64>, qd: &Vector3<f64>) -> FrameRates {
    let mut azimuth = rot.ba_mul(omega_b);
    azimuth.z += qd[0];
    let mut roll = rot.ar_mul(&azimuth);
    roll.x += qd[1];
    let mut pitch = rot.re_mul(&roll);
    pitch.y += qd[2];
    FrameRates { azimuth, roll, pitch }
}

/// J(q): the joint axes in payload (pitch-frame) components, columns
/// azimuth, roll, pitch, so that ω_E = J(q) q̇ + R_RE R_AR R_BA ω_B.
///
/// J = [R_RE R_AR e3, R_RE e1, e2]; det J = cos θ_R (singular only at
/// θ_R = ±90°, where the azimuth axis lines up with the pitch axis). At
/// q = 0 it is exactly the paper's pairing (azimuth ↔ z, roll ↔ x, pitch ↔ y).
#[must_use]
pub fn jacobian(q: &Vector3<f64>) -> Matrix3<f64> {
    let (sr, cr) = q[1].sin_cos();
    let (se, ce) = q[2].sin_cos();
    // Written out (not as products of the rotations) so that J(0) has exact
    // zeros and ones; `jacobian_matches_the_rotations` checks it against them.
    Matrix3::new(-se * cr, ce, 0.0, sr, 0.0, 1.0, ce * cr, se, 0.0)
}

/// Passive rotation base → payload, R_RE R_AR R_BA.
#[must_use]
pub fn base_to_payload(rot: &Rotations) -> Matrix3<f64> {
    rot.re() * rot.ar() * rot.ba()
}

/// Attitude of the payload relative to the base (active, payload → base)
/// at joint angles `q` (azimuth, roll, pitch), rad: Rz(θ_A) Rx(θ_R) Ry(θ_E).
#[must_use]
pub fn payload_in_base(q: &Vector3<f64>) -> UnitQuaternion<f64> {
    UnitQuaternion::from_axis_angle(&Vector3::z_axis(), q[0])
        * UnitQuaternion::from_axis_angle(&Vector3::x_axis(), q[1])
        * UnitQuaternion::from_axis_angle(&Vector3::y_axis(), q[2])
}

/// Joint angles (azimuth, roll, pitch), rad, that give the payload the
/// attitude `rel` relative to the base (the inverse of [`payload_in_base`]):
/// θ_R in [−90°, 90°], θ_A and θ_E in (−180°, 180°]. At the roll
/// singularity (θ_R = ±90°) θ_E is taken as 0 and θ_A carries the rest.
#[must_use]
pub fn joint_angles_for(rel: &UnitQuaternion<f64>) -> Vector3<f64> {
    let m = rel.to_rotation_matrix();
    let m = m.matrix();
    // atan2 rather than asin: well conditioned next to ±90° as well.
    let cr = m[(2, 0)].hypot(m[(2, 2)]);
    let roll = m[(2, 1)].atan2(cr);
    if cr < 1e-12 {
        // Rz(a) Rx(±90°): the pitch axis is the azimuth axis; put it all on azimuth.
        let azimuth = m[(1, 0)].atan2(m[(0, 0)]);
        return Vector3::new(azimuth, roll, 0.0);
    }
    let azimuth = (-m[(0, 1)]).atan2(m[(1, 1)]);
    let pitch = (-m[(2, 0)]).atan2(m[(2, 2)]);
    Vector3::new(azimuth, roll, pitch)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn structured_products_are_the_matrix_products() {
        let rot = Rotations::new(&Vector3::new(0.3, -0.7, 1.1));
        let v = Vector3::new(0.2, -1.3, 0.7);
        let close = |a: Vector3<f64>, b: Vector3<f64>| assert!((a - b).norm() < 1e-16, "{a} vs {b}");
        close(rot.ba_mul(&v), rot.ba() * v);
        close(rot.ar_mul(&v), rot.ar() * v);
        close(rot.re_mul(&v), rot.re() * v);
        close(rot.ar_tr_mul(&v), rot.ar().transpose() * v);
        close(rot.re_tr_mul(&v), rot.re().transpose() * v);
        let q = Vector3::new(0.3, -0.7, 1.1);
        assert_eq!((rot.ba(), rot.ar(), rot.re()), (r_ba(q[0]), r_ar(q[1]), r_re(q[2])));
    }

    #[test]
    fn rotations_from_sin_cos_are_those_of_the_angles() {
        let q = Vector3::new(0.3_f64, -0.7, 1.1);
        assert_eq!(Rotations::from_sin_cos(&[q[0].sin_cos(), q[1].sin_cos(), q[2].sin_cos()]), Rotations::new(&q));
    }

    #[test]
    fn jacobian_matches_the_rotations() {
        for q in [Vector3::new(0.3, -0.7, 1.1), Vector3::new(-2.0, 1.2, -1.5), Vector3::new(0.0, 0.0, -1.57)] {
            let rot = Rotations::new(&q);
            let from_rot =
                Matrix3::from_columns(&[rot.re() * rot.ar() * Vector3::z(), rot.re() * Vector3::x(), Vector3::y()]);
            assert!((jacobian(&q) - from_rot).norm() < 1e-15, "{q:?}");
            assert!((jacobian(&q).determinant() - q[1].cos()).abs() < 1e-14);
        }
    }

    #[test]
    fn jacobian_matches_finite_differences_of_the_rotations_at_random_angles() {
        // Body rate of the payload from a small joint step: R(q)ᵀ R(q + h e_j) ≈ I + h [J e_j]×,
        // with R the active payload-in-base rotation built from the plant's rotations.
        let mut seed = 0x2545_f491_4f6c_dd1d_u64;
        let mut rnd = || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed as f64 / u64::MAX as f64) * 6.0 - 3.0
        };
        let h = 1e-6;
        for _ in 0..50 {
            let q = Vector3::new(rnd(), rnd() * 0.5, rnd());
            let r = |q: &Vector3<f64>| base_to_payload(&Rotations::new(q)).transpose();
            let j = jacobian(&q);
            for col in 0..3 {
                let mut dq = Vector3::zeros();
                dq[col] = h;
                let d = (r(&q).transpose() * (r(&(q + dq)) - r(&(q - dq)))) / (2.0 * h);
                // d is the skew matrix [ω]× of the body rate per unit joint rate.
                let w = Vector3::new(d[(2, 1)], d[(0, 2)], d[(1, 0)]);
                assert!((w - j.column(col)).norm() < 1e-8, "q {q:?} column {col}: {w:?} vs {:?}", j.column(col));
            }
        }
    }

    #[test]
    fn jacobian_at_zero_is_exactly_the_paper_pairing() {
        // Columns azimuth, roll, pitch → payload z, x, y.
        assert_eq!(jacobian(&Vector3::zeros()), Matrix3::new(0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 1.0, 0.0, 0.0));
    }

    #[test]
    fn payload_in_base_is_the_transpose_of_the_passive_chain() {
        let q = Vector3::new(0.4, -0.3, 1.2);
        let passive = base_to_payload(&Rotations::new(&q));
        let active = payload_in_base(&q).to_rotation_matrix().into_inner();
        assert!((passive.transpose() - active).norm() < 1e-15);
    }

    #[test]
    fn joint_angles_invert_payload_in_base() {
        for q in [Vector3::new(0.4, -0.3, 1.2), Vector3::new(-3.0, 1.4, -2.9), Vector3::new(0.0, 0.0, -1.5)] {
            let back = joint_angles_for(&payload_in_base(&q));
            assert!((back - q).norm() < 1e-12, "{q:?} -> {back:?}");
        }
        let lock = payload_in_base(&Vector3::new(0.5, core::f64::consts::FRAC_PI_2, 0.3));
        let back = joint_angles_for(&lock);
        assert!(payload_in_base(&back).angle_to(&lock) < 1e-9, "{back:?}");
    }

    #[test]
    fn rotations_are_orthonormal_with_unit_determinant() {
        for m in [r_ba(0.7), r_ar(-1.2), r_re(2.5)] {
            assert!((m * m.transpose() - Matrix3::identity()).norm() < 1e-15);
            assert!((m.determinant() - 1.0).abs() < 1e-15);
        }
    }

    #[test]
    fn passive_rotation_maps_parent_axis_into_child_components() {
        // Rotating the child by +90° about z: the parent's x axis is the child's −y.
        let v = r_ba(core::f64::consts::FRAC_PI_2) * Vector3::x();
        assert!((v - Vector3::new(0.0, -1.0, 0.0)).norm() < 1e-15);
    }

    #[test]
    fn frame_rates_at_zero_angles_add_joint_rates_on_their_axes() {
        let rot = Rotations::new(&Vector3::zeros());
        let r = frame_rates(&rot, &Vector3::new(1.0, 2.0, 3.0), &Vector3::new(0.1, 0.2, 0.3));
        // azimuth joint adds to z, roll to x, pitch to y.
        assert!((r.pitch - Vector3::new(1.2, 2.3, 3.1)).norm() < 1e-15);
    }
}
