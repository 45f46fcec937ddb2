//! Frame rotations of the paper's Eq. (1) and angular velocities of Eq. (3).
//!
//! The matrices are passive (parent → child): `r_ba(θ) * v_B` gives the
//! components in frame A of a vector whose components in B are `v_B`.

use nalgebra::{Matrix3, Vector3};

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

/// The three rotations at joint angles `q` = (θ_A, θ_R, θ_E), rad.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rotations {
    /// Base → azimuth.
    pub ba: Matrix3<f64>,
    /// Azimuth → roll.
    pub ar: Matrix3<f64>,
    /// Roll → pitch.
    pub re: Matrix3<f64>,
}

impl Rotations {
    /// Rotations at joint angles `q` (azimuth, roll, pitch), rad.
    #[must_use]
    pub fn new(q: &Vector3<f64>) -> Self {
        Self { ba: r_ba(q[0]), ar: r_ar(q[1]), re: r_re(q[2]) }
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
pub fn frame_rates(rot: &Rotations, omega_b: &Vector3<f64>, qd: &Vector3<f64>) -> FrameRates {
    let azimuth = rot.ba * omega_b + Vector3::new(0.0, 0.0, qd[0]);
    let roll = rot.ar * azimuth + Vector3::new(qd[1], 0.0, 0.0);
    let pitch = rot.re * roll + Vector3::new(0.0, qd[2], 0.0);
    FrameRates { azimuth, roll, pitch }
}

#[cfg(test)]
mod tests {
    use super::*;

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
        let v = r_ba(std::f64::consts::FRAC_PI_2) * Vector3::x();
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
