//! The last step of both controllers: a torque demand on the payload axes
//! becomes joint torques.
//!
//! By virtual work, a torque T_E on the payload (payload axes) is produced by
//! the joint torques τ = J(q)ᵀ T_E, with J(q) the payload Jacobian of
//! [`crate::geometry::kinematics::jacobian`]. The sliding surfaces, fuzzy
//! outputs, coupling factors and σ stay per payload axis, as the paper
//! defines them; only this mapping changes with the pose.
//!
//! Near θ_R = ±90° the azimuth and pitch axes line up and one payload axis
//! cannot be driven at all: a demand on it only loads the two motors against
//! each other and spins the joints. There the demand is first passed through
//! the damped least-squares projection P = (J Jᵀ + λ² I)⁻¹ J Jᵀ, which keeps
//! the well-conditioned directions and fades the weak one (by
//! σ²/(σ² + λ²)), with λ² = (1 − (σ_min/ε)²)·λ_max² below σ_min = ε and
//! zero above it (so away from the singularity the map is exactly Jᵀ).

#[allow(unused_imports)]
use crate::prelude::*;

use nalgebra::{Matrix3, Vector3};

use crate::control::TorqueMap;
use crate::geometry::kinematics;

/// Payload axis paired with each joint-order index at q = 0: azimuth ↔ z,
/// roll ↔ x, pitch ↔ y.
const PAIRED_AXIS: [usize; 3] = [2, 0, 1];

/// A torque map and how well conditioned it is.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Mapping {
    /// Demand (joint-paired order) → joint torques.
    pub map: TorqueMap,
    /// Condition number σ_max/σ_min of J(q) (∞ at the singularity).
    pub condition: f64,
    /// Smallest singular value of J(q).
    pub min_singular_value: f64,
    /// The damped form was used.
    pub damped: bool,
}

/// The Jacobian torque map at joint angles `q` (azimuth, roll, pitch), rad,
/// damped below the smallest singular value `min_sv` with largest damping
/// `lambda_max` (both validated: `min_sv` in (0, 1], `lambda_max` > 0).
#[must_use]
pub fn jacobian_map(q: &[f64; 3], min_sv: f64, lambda_max: f64) -> Mapping {
    let j = kinematics::jacobian(&Vector3::new(q[0], q[1], q[2]));
    let jjt = j * j.transpose();
    let eig = jjt.symmetric_eigenvalues();
    let s_min = eig.min().max(0.0).sqrt();
    let s_max = eig.max().max(0.0).sqrt();
    let condition = if s_min > 0.0 { s_max / s_min } else { f64::INFINITY };
    let mut jt = j.transpose();
    let mut damped = false;
    if s_min < min_sv {
        let r = s_min / min_sv;
        let lambda2 = (1.0 - r * r) * lambda_max * lambda_max;
        if let Some(ch) = (jjt + Matrix3::identity() * lambda2).cholesky() {
            jt *= ch.solve(&jjt);
            damped = true;
        }
    }
    let mut map = [[0.0; 3]; 3];
    for (joint, row) in map.iter_mut().enumerate() {
        for (i, m) in row.iter_mut().enumerate() {
            *m = jt[(joint, PAIRED_AXIS[i])];
        }
    }
    Mapping { map, condition, min_singular_value: s_min, damped }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn at_zero_angles_the_map_is_exactly_the_identity() {
        let m = jacobian_map(&[0.0; 3], 0.2, 0.2);
        assert_eq!(m.map, [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]);
        assert!(!m.damped && (m.condition - 1.0).abs() < 1e-12);
    }

    #[test]
    fn at_nadir_the_azimuth_joint_carries_the_x_demand() {
        // θ_E = −90°: the azimuth axis is the payload's x axis, the roll axis its −z.
        let m = jacobian_map(&[0.0, 0.0, -core::f64::consts::FRAC_PI_2], 0.2, 0.2);
        // Demand order (z, x, y): x demand (index 1) → azimuth joint (row 0).
        assert!((m.map[0][1] - 1.0).abs() < 1e-15 && m.map[0][0].abs() < 1e-15);
        assert!((m.map[1][0] + 1.0).abs() < 1e-15, "z demand → −roll torque");
        assert!((m.map[2][2] - 1.0).abs() < 1e-15);
    }

    #[test]
    fn the_map_does_the_virtual_work_of_the_demand() {
        // τ · q̇ = T_E · (J q̇) for every q̇: the map is Jᵀ away from the singularity.
        let q = [0.4, -0.6, 1.1];
        let m = jacobian_map(&q, 0.2, 0.2);
        let j = kinematics::jacobian(&Vector3::new(q[0], q[1], q[2]));
        let demand = [0.3, -0.2, 0.5]; // (z, x, y)
        let t_e = Vector3::new(demand[1], demand[2], demand[0]);
        let tau: Vec<f64> = (0..3).map(|r| (0..3).map(|k| m.map[r][k] * demand[k]).sum()).collect();
        let qd = Vector3::new(0.7, -0.1, 0.2);
        let lhs: f64 = (0..3).map(|i| tau[i] * qd[i]).sum();
        assert!((lhs - t_e.dot(&(j * qd))).abs() < 1e-14);
    }

    #[test]
    fn near_the_roll_singularity_the_map_is_damped_and_bounded() {
        for roll in [1.45, 1.55, core::f64::consts::FRAC_PI_2] {
            let m = jacobian_map(&[0.2, roll, 0.3], 0.2, 0.2);
            assert!(m.damped, "roll {roll}");
            assert!(m.condition > 5.0);
            let norm: f64 = m.map.iter().flatten().map(|x| x * x).sum::<f64>().sqrt();
            assert!(norm.is_finite() && norm <= 3.0_f64.sqrt() + 1e-12, "{norm}");
        }
    }
}
