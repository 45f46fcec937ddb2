//! Full nonlinear dynamics of the three nested frames on a moving base.
//!
//! Derived from the rigid-body laws, not from the paper's printed
//! Eqs. (13), (14), (17), (18), which contain algebra slips (docs/design.md).
//! Newton–Euler on the chain base → A → R → E, all frames rotating about one
//! point, each inertia diagonal in its own frame, projected on the joint
//! axes, gives `M(q) q̈ + h(q, q̇, ω_B, ω̇_B) = τ`, solved every evaluation.

use nalgebra::{Matrix3, Quaternion, UnitQuaternion, Vector3};

use crate::signal::BaseMotion;
use gimbal_core::geometry::kinematics::{FrameRates, Rotations, frame_rates};
use gimbal_core::geometry::trig;
use gimbal_core::params::{Field, ParamError, Parameters, Rule, Table};

/// Physical parameters of the gimbal. Joint-indexed arrays are in joint
/// order (azimuth, roll, pitch); inertias are the principal moments
/// (x, y, z) of each frame in its own axes.
#[derive(Debug, Clone, PartialEq)]
pub struct PlantParams {
    /// J_A (x, y, z), kg·m², each > 0. Default (0.020, 0.022, 0.018).
    pub inertia_azimuth_kg_m2: [f64; 3],
    /// J_R (x, y, z), kg·m², each > 0. Default (0.012, 0.010, 0.014).
    pub inertia_roll_kg_m2: [f64; 3],
    /// J_E, pitch frame plus payload (x, y, z), kg·m², each > 0. Default (0.020, 0.016, 0.022).
    pub inertia_pitch_kg_m2: [f64; 3],
    /// Coulomb friction T_f0 per joint, N·m, ≥ 0. Default (0.05, 0.04, 0.03).
    pub coulomb_friction_nm: [f64; 3],
    /// Viscous friction K_f per joint, N·m·s/rad, ≥ 0. Default (0.03, 0.02, 0.02).
    pub viscous_friction_nm_s_per_rad: [f64; 3],
    /// Motor torque limit per joint, N·m, > 0; drive torque is clamped to ±limit. Default 1.
    pub torque_limit_nm: [f64; 3],
    /// Rate scale of the smoothed sign in Coulomb friction, tanh(θ̇/scale), rad/s, > 0. Default 1e-3.
    pub friction_smoothing_rad_s: f64,
    /// Joint angles at t = 0 (azimuth, roll, pitch), rad, finite, |roll| < 90°;
    /// the run starts with the payload inertially still there. Default 0.
    pub initial_joint_angles_rad: [f64; 3],
    /// Mass of each frame (azimuth, roll, pitch frame + payload), kg, ≥ 0.
    /// Only `mass · cg_offset` matters (gravity torque, parallel-axis inertia).
    /// Default 0 (balanced: no gravity torque).
    pub mass_kg: [f64; 3],
    /// Centre of mass of each frame relative to the common rotation point,
    /// m, in that frame's own axes: 9 values, rows azimuth, roll, pitch,
    /// each (x, y, z). Default 0.
    pub cg_offset_m: [f64; 9],
    /// Lower joint end stop (azimuth, roll, pitch), rad. Default −1e9 (none).
    pub joint_lower_rad: [f64; 3],
    /// Upper joint end stop (azimuth, roll, pitch), rad, > lower. Default 1e9 (none).
    pub joint_upper_rad: [f64; 3],
    /// Stiffness of the end stops (a spring beyond the stop), N·m/rad, ≥ 0. Default 1000.
    pub end_stop_stiffness_nm_per_rad: f64,
    /// Damping of the end stops while in contact, N·m·s/rad, ≥ 0. Default 5.
    pub end_stop_damping_nm_s_per_rad: f64,
}

/// Standard gravity, m/s², along −z of the reference frame.
pub const GRAVITY_M_S2: f64 = 9.80665;

/// An end-stop bound this far out (or farther), rad, counts as no stop.
pub const NO_STOP_RAD: f64 = 1e6;

impl Default for PlantParams {
    fn default() -> Self {
        Self {
            inertia_azimuth_kg_m2: [0.020, 0.022, 0.018],
            inertia_roll_kg_m2: [0.012, 0.010, 0.014],
            inertia_pitch_kg_m2: [0.020, 0.016, 0.022],
            coulomb_friction_nm: [0.05, 0.04, 0.03],
            viscous_friction_nm_s_per_rad: [0.03, 0.02, 0.02],
            torque_limit_nm: [1.0, 1.0, 1.0],
            friction_smoothing_rad_s: 1e-3,
            initial_joint_angles_rad: [0.0; 3],
            mass_kg: [0.0; 3],
            cg_offset_m: [0.0; 9],
            joint_lower_rad: [-1e9; 3],
            joint_upper_rad: [1e9; 3],
            end_stop_stiffness_nm_per_rad: 1000.0,
            end_stop_damping_nm_s_per_rad: 5.0,
        }
    }
}

impl PlantParams {
    /// The same plant with friction removed (for conservation checks).
    #[must_use]
    pub fn frictionless(mut self) -> Self {
        self.coulomb_friction_nm = [0.0; 3];
        self.viscous_friction_nm_s_per_rad = [0.0; 3];
        self
    }

    /// Whether any end stop is configured (a bound within ±[`NO_STOP_RAD`]).
    #[must_use]
    pub fn has_end_stops(&self) -> bool {
        self.joint_lower_rad.iter().chain(&self.joint_upper_rad).any(|x| x.abs() < NO_STOP_RAD)
    }

    /// The centre-of-mass offset of frame `k` (0 azimuth, 1 roll, 2 pitch), m.
    #[must_use]
    pub fn cg_offset(&self, k: usize) -> Vector3<f64> {
        Vector3::new(self.cg_offset_m[3 * k], self.cg_offset_m[3 * k + 1], self.cg_offset_m[3 * k + 2])
    }
}

impl Table for PlantParams {
    fn fields(&mut self) -> Vec<Field<'_>> {
        vec![
            Field::new(
                "plant.inertia_azimuth_kg_m2",
                &mut self.inertia_azimuth_kg_m2,
                "kg·m²",
                Rule::Positive,
                "azimuth frame principal inertia (x, y, z)",
            ),
            Field::new(
                "plant.inertia_roll_kg_m2",
                &mut self.inertia_roll_kg_m2,
                "kg·m²",
                Rule::Positive,
                "roll frame principal inertia (x, y, z)",
            ),
            Field::new(
                "plant.inertia_pitch_kg_m2",
                &mut self.inertia_pitch_kg_m2,
                "kg·m²",
                Rule::Positive,
                "pitch frame + payload principal inertia (x, y, z)",
            ),
            Field::new(
                "plant.coulomb_friction_nm",
                &mut self.coulomb_friction_nm,
                "N·m",
                Rule::NonNegative,
                "Coulomb friction per joint (azimuth, roll, pitch)",
            ),
            Field::new(
                "plant.viscous_friction_nm_s_per_rad",
                &mut self.viscous_friction_nm_s_per_rad,
                "N·m·s/rad",
                Rule::NonNegative,
                "viscous friction per joint (azimuth, roll, pitch)",
            ),
            Field::new(
                "plant.torque_limit_nm",
                &mut self.torque_limit_nm,
                "N·m",
                Rule::Positive,
                "motor torque limit per joint (azimuth, roll, pitch): drive torque clamped to ±limit",
            ),
            Field::new(
                "plant.friction_smoothing_rad_s",
                &mut self.friction_smoothing_rad_s,
                "rad/s",
                Rule::Positive,
                "rate scale of the smoothed Coulomb sign, tanh(rate/scale)",
            ),
            Field::new(
                "plant.initial_joint_angles_rad",
                &mut self.initial_joint_angles_rad,
                "rad",
                Rule::Finite,
                "joint angles at t = 0 (azimuth, roll, pitch), within the end stops, |roll| < 90°; the payload starts inertially still (applies from the next run)",
            ),
            Field::new(
                "plant.mass_kg",
                &mut self.mass_kg,
                "kg",
                Rule::NonNegative,
                "mass per frame (azimuth, roll, pitch + payload); with plant.cg_offset_m: gravity torque",
            ),
            Field::new(
                "plant.cg_offset_m",
                &mut self.cg_offset_m,
                "m",
                Rule::Finite,
                "centre of mass from the common rotation point, 9 values: rows azimuth, roll, pitch, each (x, y, z) in that frame's axes",
            ),
            Field::new(
                "plant.joint_lower_rad",
                &mut self.joint_lower_rad,
                "rad",
                Rule::Finite,
                "lower joint end stop (azimuth, roll, pitch); -1e9: none",
            ),
            Field::new(
                "plant.joint_upper_rad",
                &mut self.joint_upper_rad,
                "rad",
                Rule::Finite,
                "upper joint end stop (azimuth, roll, pitch), above the lower one; 1e9: none",
            ),
            Field::new(
                "plant.end_stop_stiffness_nm_per_rad",
                &mut self.end_stop_stiffness_nm_per_rad,
                "N·m/rad",
                Rule::NonNegative,
                "end stop stiffness beyond a stop (must be resolved by the physics step)",
            ),
            Field::new(
                "plant.end_stop_damping_nm_s_per_rad",
                &mut self.end_stop_damping_nm_s_per_rad,
                "N·m·s/rad",
                Rule::NonNegative,
                "end stop damping in contact (must be resolved by the physics step)",
            ),
        ]
    }

    fn check(&self) -> Result<(), ParamError> {
        const LOWER: &str = "plant.joint_lower_rad";
        const UPPER: &str = "plant.joint_upper_rad";
        const INITIAL: &str = "plant.initial_joint_angles_rad";
        for i in 0..3 {
            let (lo, hi, q0) = (self.joint_lower_rad[i], self.joint_upper_rad[i], self.initial_joint_angles_rad[i]);
            if hi <= lo {
                return Err(ParamError::invalid(
                    &format!("{UPPER}[{i}]"),
                    hi,
                    format!("must be > {LOWER}[{i}] = {lo}"),
                ));
            }
            if !(lo..=hi).contains(&q0) {
                return Err(ParamError::invalid(
                    &format!("{INITIAL}[{i}]"),
                    q0,
                    format!("must lie within the end stops [{lo}, {hi}]"),
                ));
            }
        }
        let roll = self.initial_joint_angles_rad[1];
        if roll.cos().abs() < 1e-3 {
            return Err(ParamError::invalid(
                &format!("{INITIAL}[1]"),
                roll,
                "roll at ±90° is gimbal lock: the payload cannot start inertially still",
            ));
        }
        Ok(())
    }
}

/// Errors of the plant layer.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlantError {
    /// A parameter failed validation.
    #[error(transparent)]
    Param(#[from] ParamError),
    /// An integration step was asked with a step that is not finite and > 0.
    #[error("plant step dt_s = {dt_s}: must be finite and > 0")]
    InvalidStep {
        /// The rejected step, s.
        dt_s: f64,
    },
    /// A drive torque was not finite.
    #[error("drive torque[{index}] = {value}: must be finite")]
    NonFiniteTorque {
        /// Joint index (azimuth, roll, pitch).
        index: usize,
        /// The rejected value, N·m.
        value: f64,
    },
    /// The state left the finite numbers (the integration diverged).
    #[error("plant state is no longer finite at t = {t_s} s")]
    Diverged {
        /// Simulated time, s.
        t_s: f64,
    },
}

/// Solves M x = r for the symmetric positive definite 3×3 mass matrix by
/// cofactors (M is well conditioned for positive inertias: its determinant
/// is bounded below by the product of the smallest principal inertias).
#[inline(always)]
fn solve_spd(m: &Matrix3<f64>, r: &Vector3<f64>) -> Vector3<f64> {
    let (a, b, c) = (m[(0, 0)], m[(0, 1)], m[(0, 2)]);
    let (d, e, f) = (m[(1, 1)], m[(1, 2)], m[(2, 2)]);
    let c00 = d * f - e * e;
    let c01 = c * e - b * f;
    let c02 = b * e - c * d;
    let c11 = a * f - c * c;
    let c12 = b * c - a * e;
    let c22 = a * d - b * b;
    let det = a * c00 + b * c01 + c * c02;
    let inv = 1.0 / det;
    Vector3::new(
        (c00 * r.x + c01 * r.y + c02 * r.z) * inv,
        (c01 * r.x + c11 * r.y + c12 * r.z) * inv,
        (c02 * r.x + c12 * r.y + c22 * r.z) * inv,
    )
}

/// Joint angles and rates (azimuth, roll, pitch).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PlantState {
    /// θ_A, θ_R, θ_E, rad.
    pub q: Vector3<f64>,
    /// θ̇_A, θ̇_R, θ̇_E, rad/s.
    pub qd: Vector3<f64>,
}

impl PlantState {
    fn is_finite(&self) -> bool {
        self.q.iter().chain(self.qd.iter()).all(|x| x.is_finite())
    }
}

/// Gravity on unbalanced frames: what the plant needs of `mass_kg` and `cg_offset_m`.
#[derive(Debug, Clone, PartialEq)]
struct Unbalance {
    /// Inertia of each frame about the common rotation point, kg·m²:
    /// diag(J_k) + m_k (|r_k|² I − r_k r_kᵀ) (parallel-axis theorem).
    inertia: [Matrix3<f64>; 3],
    /// m_k r_k of each frame in its own axes, kg·m.
    moment: [Vector3<f64>; 3],
}

/// The gimbal dynamics with validated parameters.
///
/// `plant.inertia_*` are the principal inertias about each frame's centre
/// of mass. With a centre-of-mass offset r_k and mass m_k the frame turns
/// about the common rotation point, so its inertia there is
/// J_k + m_k (|r_k|² I − r_k r_kᵀ) (parallel axis, in full, off-diagonal
/// terms included), and gravity adds the torque m_k r_k × g_k about that
/// point (g_k gravity in frame k's axes, from the base attitude and the
/// joint angles). The pivot does not translate, so Euler's equation about
/// it holds exactly. With every m_k r_k = 0 (the default) the plant runs the
/// balanced equations unchanged, bit for bit.
#[derive(Debug, Clone, PartialEq)]
pub struct Plant {
    params: PlantParams,
    j_a: Vector3<f64>,
    j_r: Vector3<f64>,
    j_e: Vector3<f64>,
    unbalance: Option<Unbalance>,
    /// Whether any end stop is configured ([`PlantParams::has_end_stops`]).
    end_stops: bool,
    /// 1 / `friction_smoothing_rad_s`: a multiply in the friction, not a
    /// division on its latency chain (rate → tanh → q̈).
    inv_friction_smoothing: f64,
}

impl Plant {
    /// Builds the plant.
    ///
    /// # Errors
    /// [`PlantError::Param`] if a parameter fails [`Parameters::validate`].
    pub fn new(params: PlantParams) -> Result<Self, PlantError> {
        params.validate()?;
        let j = [params.inertia_azimuth_kg_m2, params.inertia_roll_kg_m2, params.inertia_pitch_kg_m2];
        let moment: [Vector3<f64>; 3] = std::array::from_fn(|k| params.cg_offset(k) * params.mass_kg[k]);
        let unbalance = moment.iter().any(|m| m.iter().any(|&x| x != 0.0)).then(|| Unbalance {
            inertia: std::array::from_fn(|k| {
                let r = params.cg_offset(k);
                Matrix3::from_diagonal(&Vector3::from(j[k]))
                    + (Matrix3::identity() * r.norm_squared() - r * r.transpose()) * params.mass_kg[k]
            }),
            moment,
        });
        Ok(Self {
            j_a: Vector3::from(params.inertia_azimuth_kg_m2),
            j_r: Vector3::from(params.inertia_roll_kg_m2),
            j_e: Vector3::from(params.inertia_pitch_kg_m2),
            unbalance,
            end_stops: params.has_end_stops(),
            inv_friction_smoothing: 1.0 / params.friction_smoothing_rad_s,
            params,
        })
    }

    /// The parameters in use.
    #[must_use]
    pub fn params(&self) -> &PlantParams {
        &self.params
    }

    /// Inverse dynamics (recursive Newton–Euler): the joint torques that
    /// produce joint accelerations `qdd` at state (`q`, `qd`) with base rate
    /// `omega_b` and base acceleration `omega_b_dot` (both in B, rad/s, rad/s²).
    /// Friction, gravity ([`Plant::gravity_torque`]) and end stops are not
    /// included. Joint order (azimuth, roll, pitch), N·m.
    #[must_use]
    pub fn inverse_dynamics(
        &self,
        q: &Vector3<f64>,
        qd: &Vector3<f64>,
        qdd: &Vector3<f64>,
        omega_b: &Vector3<f64>,
        omega_b_dot: &Vector3<f64>,
    ) -> Vector3<f64> {
        self.inverse_dynamics_at(&Rotations::new(q), qd, qdd, omega_b, omega_b_dot)
    }

    #[inline(always)]
    fn inverse_dynamics_at(
        &self,
        rot: &Rotations,
        qd: &Vector3<f64>,
        qdd: &Vector3<f64>,
        omega_b: &Vector3<f64>,
        omega_b_dot: &Vector3<f64>,
    ) -> Vector3<f64> {
        let w = frame_rates(rot, omega_b, qd);
        // ω̇_child = R ω̇_parent + ω_child × (axis θ̇) + axis θ̈, the cross
        // products with the unit axes written out (z, x, y in turn).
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
        let [n_a, n_r, n_e] = match &self.unbalance {
            None => {
                let euler = |j: &Vector3<f64>, w: &Vector3<f64>, wd: &Vector3<f64>| {
                    j.component_mul(wd) + w.cross(&j.component_mul(w))
                };
                [
                    euler(&self.j_a, &w.azimuth, &wd_a),
                    euler(&self.j_r, &w.roll, &wd_r),
                    euler(&self.j_e, &w.pitch, &wd_e),
                ]
            }
            Some(u) => {
                let euler = |i: &Matrix3<f64>, w: &Vector3<f64>, wd: &Vector3<f64>| i * wd + w.cross(&(i * w));
                [
                    euler(&u.inertia[0], &w.azimuth, &wd_a),
                    euler(&u.inertia[1], &w.roll, &wd_r),
                    euler(&u.inertia[2], &w.pitch, &wd_e),
                ]
            }
        };
        project_on_joints(rot, &n_a, &n_r, &n_e)
    }

    /// Joint-space mass matrix M(q), from the angular Jacobians of the frames:
    /// M = Σ_k Jac_kᵀ I_k Jac_k (I_k about the rotation point). Symmetric
    /// positive definite for positive inertias.
    #[must_use]
    pub fn mass_matrix(&self, q: &Vector3<f64>) -> Matrix3<f64> {
        self.mass_matrix_at(&Rotations::new(q))
    }

    /// M from the sparse Jacobians: Jac_A = [e3, 0, 0], Jac_R = [a, e1, 0],
    /// Jac_E = [R_RE a, R_RE e1, e2] with a = R_AR e3.
    #[inline(always)]
    fn mass_matrix_at(&self, rot: &Rotations) -> Matrix3<f64> {
        let [_, (sr, cr), (se, ce)] = *rot.sin_cos();
        // Column 2 of R_AR and column 0 of R_RE.
        let a = Vector3::new(0.0, sr, cr);
        let b = rot.re_mul(&a);
        let c = Vector3::new(ce, 0.0, se);
        if let Some(u) = &self.unbalance {
            let zero = Vector3::<f64>::zeros();
            let jac_a = Matrix3::from_columns(&[Vector3::z(), zero, zero]);
            let jac_r = Matrix3::from_columns(&[a, Vector3::x(), zero]);
            let jac_e = Matrix3::from_columns(&[b, c, Vector3::y()]);
            let m: Matrix3<f64> = jac_a.transpose() * u.inertia[0] * jac_a
                + jac_r.transpose() * u.inertia[1] * jac_r
                + jac_e.transpose() * u.inertia[2] * jac_e;
            // Exactly symmetric, as the cofactor solve assumes.
            return (m + m.transpose()) * 0.5;
        }
        let (ja, jr, je) = (&self.j_a, &self.j_r, &self.j_e);
        let quad =
            |j: &Vector3<f64>, u: &Vector3<f64>, v: &Vector3<f64>| j.x * u.x * v.x + j.y * u.y * v.y + j.z * u.z * v.z;
        let m00 = ja.z + quad(jr, &a, &a) + quad(je, &b, &b);
        let m01 = jr.x * a.x + quad(je, &b, &c);
        let m02 = je.y * b.y;
        let m11 = jr.x + quad(je, &c, &c);
        let m12 = je.y * c.y;
        let m22 = je.y;
        Matrix3::new(m00, m01, m02, m01, m11, m12, m02, m12, m22)
    }

    /// Joint friction torque (smoothed Coulomb + viscous) at joint rates `qd`, N·m.
    #[must_use]
    #[inline(always)]
    pub fn friction(&self, qd: &Vector3<f64>) -> Vector3<f64> {
        let p = &self.params;
        Vector3::from_fn(|i, _| {
            p.coulomb_friction_nm[i] * trig::tanh(qd[i] * self.inv_friction_smoothing)
                + p.viscous_friction_nm_s_per_rad[i] * qd[i]
        })
    }

    /// Joint torques of gravity on the unbalanced frames (the generalized
    /// forces −∂V/∂q), N·m, at joint angles `q` with the base attitude
    /// `base_attitude` (active, base → reference frame, z up). Zero for a
    /// balanced gimbal.
    #[must_use]
    pub fn gravity_torque(&self, q: &Vector3<f64>, base_attitude: &UnitQuaternion<f64>) -> Vector3<f64> {
        self.gravity_torque_at(&Rotations::new(q), &gravity_in_base(base_attitude)).unwrap_or_else(Vector3::zeros)
    }

    /// m_k r_k × g_k on each frame about the rotation point, projected on the
    /// joints like the Newton–Euler torques; `None` when balanced.
    fn gravity_torque_at(&self, rot: &Rotations, g_base: &Vector3<f64>) -> Option<Vector3<f64>> {
        let u = self.unbalance.as_ref()?;
        let g_a = rot.ba_mul(g_base);
        let g_r = rot.ar_mul(&g_a);
        let g_e = rot.re_mul(&g_r);
        let t = [u.moment[0].cross(&g_a), u.moment[1].cross(&g_r), u.moment[2].cross(&g_e)];
        Some(project_on_joints(rot, &t[0], &t[1], &t[2]))
    }

    /// Gravitational potential energy of the unbalanced frames, J, relative
    /// to the centres of mass at the rotation point's height:
    /// V = −Σ m_k r_k · g_k.
    #[must_use]
    pub fn potential_energy(&self, q: &Vector3<f64>, base_attitude: &UnitQuaternion<f64>) -> f64 {
        let Some(u) = &self.unbalance else { return 0.0 };
        let rot = Rotations::new(q);
        let g_a = rot.ba_mul(&gravity_in_base(base_attitude));
        let g_r = rot.ar_mul(&g_a);
        let g_e = rot.re_mul(&g_r);
        -(u.moment[0].dot(&g_a) + u.moment[1].dot(&g_r) + u.moment[2].dot(&g_e))
    }

    /// Torque of the joint end stops at state (`q`, `qd`), N·m: beyond a stop
    /// a spring (`end_stop_stiffness_nm_per_rad` × penetration) and a damper
    /// (`end_stop_damping_nm_s_per_rad` × rate), never pulling the joint
    /// into the stop (the damper only brakes: the contact torque is one-sided).
    /// `None` while no joint is beyond a stop.
    #[must_use]
    #[inline(always)]
    pub fn end_stop_torque(&self, q: &Vector3<f64>, qd: &Vector3<f64>) -> Option<Vector3<f64>> {
        let p = &self.params;
        let (k, c) = (p.end_stop_stiffness_nm_per_rad, p.end_stop_damping_nm_s_per_rad);
        let mut out: Option<Vector3<f64>> = None;
        for i in 0..3 {
            let t = if q[i] > p.joint_upper_rad[i] {
                (-k * (q[i] - p.joint_upper_rad[i]) - c * qd[i]).min(0.0)
            } else if q[i] < p.joint_lower_rad[i] {
                (k * (p.joint_lower_rad[i] - q[i]) - c * qd[i]).max(0.0)
            } else {
                continue;
            };
            out.get_or_insert_with(Vector3::zeros)[i] = t;
        }
        out
    }

    /// The drive torque after the motor limits, N·m.
    #[must_use]
    #[inline(always)]
    pub fn clamp_drive(&self, drive_nm: &Vector3<f64>) -> Vector3<f64> {
        let lim = &self.params.torque_limit_nm;
        Vector3::from_fn(|i, _| drive_nm[i].clamp(-lim[i], lim[i]))
    }

    /// Forward dynamics: q̈ for drive torque `drive_nm` (clamped to the limits),
    /// with friction and end stops, at the given state and base motion, the
    /// base level (no gravity torque; see [`Plant::acceleration_with_attitude`]).
    #[must_use]
    pub fn acceleration(
        &self,
        state: &PlantState,
        drive_nm: &Vector3<f64>,
        omega_b: &Vector3<f64>,
        omega_b_dot: &Vector3<f64>,
    ) -> Vector3<f64> {
        self.acceleration_in(state, drive_nm, omega_b, omega_b_dot, None)
    }

    /// Forward dynamics as [`Plant::acceleration`], with gravity on the
    /// unbalanced frames for the base attitude `base_attitude` (active,
    /// base → reference frame, z up).
    #[must_use]
    pub fn acceleration_with_attitude(
        &self,
        state: &PlantState,
        drive_nm: &Vector3<f64>,
        omega_b: &Vector3<f64>,
        omega_b_dot: &Vector3<f64>,
        base_attitude: &UnitQuaternion<f64>,
    ) -> Vector3<f64> {
        self.acceleration_in(state, drive_nm, omega_b, omega_b_dot, Some(&gravity_in_base(base_attitude)))
    }

    fn acceleration_in(
        &self,
        state: &PlantState,
        drive_nm: &Vector3<f64>,
        omega_b: &Vector3<f64>,
        omega_b_dot: &Vector3<f64>,
        g_base: Option<&Vector3<f64>>,
    ) -> Vector3<f64> {
        let drive = self.clamp_drive(drive_nm);
        self.acceleration_at(&Rotations::new(&state.q), state, &drive, omega_b, omega_b_dot, g_base)
    }

    /// [`Plant::acceleration_in`] with the rotations of `state.q` given and
    /// the drive torque already clamped ([`Plant::clamp_drive`]).
    #[inline(always)]
    fn acceleration_at(
        &self,
        rot: &Rotations,
        state: &PlantState,
        clamped_drive_nm: &Vector3<f64>,
        omega_b: &Vector3<f64>,
        omega_b_dot: &Vector3<f64>,
        g_base: Option<&Vector3<f64>>,
    ) -> Vector3<f64> {
        let h = self.inverse_dynamics_at(rot, &state.qd, &Vector3::zeros(), omega_b, omega_b_dot);
        let mut rhs = clamped_drive_nm - self.friction(&state.qd) - h;
        // Added only when present, so a balanced gimbal without stops computes
        // exactly what it always did.
        if let Some(g) = g_base.and_then(|g| self.gravity_torque_at(rot, g)) {
            rhs += g;
        }
        if self.end_stops
            && let Some(t) = self.end_stop_torque(&state.q, &state.qd)
        {
            rhs += t;
        }
        solve_spd(&self.mass_matrix_at(rot), &rhs)
    }

    /// The payload's inertial rate ω_E in the pitch frame (x, y, z), rad/s:
    /// what the gyro on the pitch frame measures.
    #[must_use]
    pub fn payload_rate(&self, state: &PlantState, omega_b: &Vector3<f64>) -> Vector3<f64> {
        frame_rates(&Rotations::new(&state.q), omega_b, &state.qd).pitch
    }

    /// Total rotational kinetic energy of the three frames about the
    /// rotation point, J.
    #[must_use]
    pub fn kinetic_energy(&self, state: &PlantState, omega_b: &Vector3<f64>) -> f64 {
        let w = frame_rates(&Rotations::new(&state.q), omega_b, &state.qd);
        if let Some(u) = &self.unbalance {
            let e = |i: &Matrix3<f64>, w: &Vector3<f64>| w.dot(&(i * w));
            return 0.5 * (e(&u.inertia[0], &w.azimuth) + e(&u.inertia[1], &w.roll) + e(&u.inertia[2], &w.pitch));
        }
        kinetic_diagonal(&w, &self.j_a, &self.j_r, &self.j_e)
    }

    /// Joint rates that make the payload inertially still (ω_E = 0) at
    /// angles `q` with base rate `omega_b`: solves Jac_E q̇ = −R ω_B.
    /// Returns zero rates at gimbal lock, where no such rates exist.
    #[must_use]
    pub fn still_payload_rates(&self, q: &Vector3<f64>, omega_b: &Vector3<f64>) -> Vector3<f64> {
        let rot = Rotations::new(q);
        let jac_e =
            Matrix3::from_columns(&[rot.re_mul(&rot.ar_mul(&Vector3::z())), rot.re_mul(&Vector3::x()), Vector3::y()]);
        let base = rot.re_mul(&rot.ar_mul(&rot.ba_mul(omega_b)));
        jac_e.lu().solve(&(-base)).unwrap_or_else(Vector3::zeros)
    }

    /// One classical RK4 step of length `dt_s` from time `t_s`, with the drive
    /// torque held constant (zero-order hold) and the base motion evaluated
    /// at t, t + dt/2 and t + dt. The base counts as level at `t_s` (for the
    /// gravity torque of an unbalanced gimbal); [`Plant::step_rk4_with_attitude`]
    /// carries the base attitude along.
    ///
    /// # Errors
    /// As [`Plant::step_rk4_with_attitude`].
    pub fn step_rk4(
        &self,
        state: &mut PlantState,
        t_s: f64,
        dt_s: f64,
        drive_nm: &Vector3<f64>,
        base: &BaseMotion,
    ) -> Result<(), PlantError> {
        let mut level = UnitQuaternion::identity();
        self.step_rk4_with_attitude(state, &mut level, t_s, dt_s, drive_nm, base)
    }

    /// One classical RK4 step of the joints and of the base attitude
    /// together: `base_attitude` (active, base → reference frame) follows
    /// q̇_B = ½ q_B ⊗ ω_B through the same stages (4th order; renormalized
    /// at the end), and the gravity torque at each stage uses the stage's
    /// base attitude. The drive torque is held (zero-order hold).
    ///
    /// # Errors
    /// [`PlantError::InvalidStep`] for a non-finite or non-positive `dt_s`,
    /// [`PlantError::NonFiniteTorque`] for a non-finite drive torque,
    /// [`PlantError::Diverged`] if the new state is not finite. On error the
    /// state and the attitude are unchanged.
    pub fn step_rk4_with_attitude(
        &self,
        state: &mut PlantState,
        base_attitude: &mut UnitQuaternion<f64>,
        t_s: f64,
        dt_s: f64,
        drive_nm: &Vector3<f64>,
        base: &BaseMotion,
    ) -> Result<(), PlantError> {
        let mut sc = JointSinCos::of(state);
        self.step_rk4_carrying(state, base_attitude, &mut sc, t_s, dt_s, drive_nm, base)
    }

    /// [`Plant::step_rk4_with_attitude`] with the joint angles' sin/cos
    /// `sc` given (those of `state.q`) and carried to the new state by angle
    /// addition: consecutive substeps then need no `sin_cos` of the joints.
    /// The carried values drift from `sin_cos(q)` by about an ulp per step;
    /// [`crate::Simulator::advance`] starts each control period afresh.
    ///
    /// # Errors
    /// As [`Plant::step_rk4_with_attitude`]; on error `sc` is unchanged too.
    #[allow(clippy::too_many_arguments)]
    pub fn step_rk4_carrying(
        &self,
        state: &mut PlantState,
        base_attitude: &mut UnitQuaternion<f64>,
        sc: &mut JointSinCos,
        t_s: f64,
        dt_s: f64,
        drive_nm: &Vector3<f64>,
        base: &BaseMotion,
    ) -> Result<(), PlantError> {
        if !(dt_s.is_finite() && dt_s > 0.0) {
            return Err(PlantError::InvalidStep { dt_s });
        }
        if let Some(index) = drive_nm.iter().position(|x| !x.is_finite()) {
            return Err(PlantError::NonFiniteTorque { index, value: drive_nm[index] });
        }
        // The drive is held over the step: clamped once.
        let drive = self.clamp_drive(drive_nm);
        // sin/cos of the joint angles once, at the start; each later stage
        // is the start shifted by δ = k·h, by angle addition.
        let sc0 = sc.0;
        let rotations = |dq: &Vector3<f64>| {
            Rotations::from_sin_cos(&std::array::from_fn(|i| trig::rotate(sc0[i], trig::sin_cos_small(dq[i]))))
        };
        let f = |b: &(Vector3<f64>, Vector3<f64>), rot: &Rotations, s: &PlantState, att: &Quaternion<f64>| {
            self.stage_derivative(b, rot, s, att, &drive)
        };
        let stage = |k: &(Vector3<f64>, Vector3<f64>, Quaternion<f64>), h: f64| {
            let dq = k.0 * h;
            (rotations(&dq), PlantState { q: state.q + dq, qd: state.qd + k.1 * h })
        };
        let q0 = base_attitude.into_inner();
        let half = 0.5 * dt_s;
        let mut base_carry = sc.1;
        let [b0, b1, b2] = base.rk4_samples_carrying(t_s, dt_s, &mut base_carry);
        let k1 = f(&b0, &Rotations::from_sin_cos(&sc0), state, &q0);
        let (r2, s2) = stage(&k1, half);
        let k2 = f(&b1, &r2, &s2, &(q0 + k1.2 * half));
        let (r3, s3) = stage(&k2, half);
        let k3 = f(&b1, &r3, &s3, &(q0 + k2.2 * half));
        let (r4, s4) = stage(&k3, dt_s);
        let k4 = f(&b2, &r4, &s4, &(q0 + k3.2 * dt_s));
        let next = PlantState {
            q: state.q + (k1.0 + 2.0 * k2.0 + 2.0 * k3.0 + k4.0) * (dt_s / 6.0),
            qd: state.qd + (k1.1 + 2.0 * k2.1 + 2.0 * k3.1 + k4.1) * (dt_s / 6.0),
        };
        let att = q0 + (k1.2 + k2.2 * 2.0 + k3.2 * 2.0 + k4.2) * (dt_s / 6.0);
        if !next.is_finite() || !att.coords.iter().all(|x| x.is_finite()) {
            return Err(PlantError::Diverged { t_s: t_s + dt_s });
        }
        let dq = next.q - state.q;
        *sc = JointSinCos(std::array::from_fn(|i| trig::rotate(sc0[i], trig::sin_cos_small(dq[i]))), base_carry);
        *state = next;
        // One Newton step towards |q| = 1, q (3 − |q|²)/2: the RK4 step
        // leaves |q|² within ~1e-15 of 1, so this is exact to rounding
        // without a square root and a division per substep.
        *base_attitude = UnitQuaternion::new_unchecked(att * (0.5 * (3.0 - att.norm_squared())));
        Ok(())
    }

    /// One RK4 stage's derivative: (q̇, q̈, q̇_B) at joint state `s` with
    /// rotations `rot`, base attitude `att` and base rate and acceleration
    /// `b`, under the clamped drive `drive`. Called, not inlined: four
    /// inlined copies measured 30 % slower (405 against 312 ns per substep),
    /// one shared body 5 % faster than the closure it replaced.
    #[inline(never)]
    fn stage_derivative(
        &self,
        b: &(Vector3<f64>, Vector3<f64>),
        rot: &Rotations,
        s: &PlantState,
        att: &Quaternion<f64>,
        drive: &Vector3<f64>,
    ) -> (Vector3<f64>, Vector3<f64>, Quaternion<f64>) {
        let g = self.unbalance.is_some().then(|| gravity_in_base(&UnitQuaternion::new_normalize(*att)));
        // Quaternion rate ½ q ⊗ (0, ω).
        let qdot = att * Quaternion::from_imag(b.0) * 0.5;
        (s.qd, self.acceleration_at(rot, s, drive, &b.0, &b.1, g.as_ref()), qdot)
    }
}

/// (sin, cos) of the three joint angles, carried from substep to substep by
/// [`Plant::step_rk4_carrying`], with the base motion's phasor at the end
/// of the last substep ([`BaseMotion::rk4_samples_carrying`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointSinCos(pub [(f64, f64); 3], Option<(f64, (f64, f64))>);

impl JointSinCos {
    /// The sin/cos of `state.q`, computed (the base phasor afresh at the next substep).
    #[must_use]
    pub fn of(state: &PlantState) -> Self {
        Self(std::array::from_fn(|i| state.q[i].sin_cos()), None)
    }
}

/// Gravity (0, 0, −g) of the reference frame in base components, m/s².
#[must_use]
pub fn gravity_in_base(base_attitude: &UnitQuaternion<f64>) -> Vector3<f64> {
    base_attitude.inverse_transform_vector(&Vector3::new(0.0, 0.0, -GRAVITY_M_S2))
}

/// Per-frame torques (each in its own frame) projected on the joint axes
/// down the chain: τ_E = e2·N_E; τ_R = e1·(N_R + R_REᵀ N_E);
/// τ_A = e3·(N_A + R_ARᵀ(N_R + R_REᵀ N_E)).
#[inline(always)]
fn project_on_joints(rot: &Rotations, n_a: &Vector3<f64>, n_r: &Vector3<f64>, n_e: &Vector3<f64>) -> Vector3<f64> {
    let n_r = n_r + rot.re_tr_mul(n_e);
    let n_a = n_a + rot.ar_tr_mul(&n_r);
    Vector3::new(n_a[2], n_r[0], n_e[1])
}

fn kinetic_diagonal(w: &FrameRates, j_a: &Vector3<f64>, j_r: &Vector3<f64>, j_e: &Vector3<f64>) -> f64 {
    0.5 * (w.azimuth.dot(&j_a.component_mul(&w.azimuth))
        + w.roll.dot(&j_r.component_mul(&w.roll))
        + w.pitch.dot(&j_e.component_mul(&w.pitch)))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::signal::Signal;
    use gimbal_core::params::{ParamValue, Parameters};

    /// Deterministic uniform numbers in [-1, 1) for test states.
    struct Lcg(u64);
    impl Lcg {
        fn next(&mut self) -> f64 {
            self.0 = self.0.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1_442_695_040_888_963_407);
            ((self.0 >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
        }
        fn vec(&mut self, scale: f64) -> Vector3<f64> {
            Vector3::new(self.next() * scale, self.next() * scale, self.next() * scale)
        }
    }

    fn plant() -> Plant {
        Plant::new(PlantParams::default()).unwrap()
    }

    fn lively_base() -> BaseMotion {
        BaseMotion {
            axes: [
                Signal::Sinusoid { amplitude: 0.8, frequency_hz: 1.3, phase_rad: 0.2, offset: 0.1 },
                Signal::Sinusoid { amplitude: -0.5, frequency_hz: 0.7, phase_rad: 1.0, offset: 0.0 },
                Signal::Sinusoid { amplitude: 0.6, frequency_hz: 2.1, phase_rad: -0.4, offset: -0.2 },
            ],
        }
    }

    #[test]
    fn mass_matrix_at_zero_angles_is_the_design_diagonal() {
        let m = plant().mass_matrix(&Vector3::zeros());
        let expected = Matrix3::from_diagonal(&Vector3::new(0.018 + 0.014 + 0.022, 0.012 + 0.020, 0.016));
        assert!((m - expected).norm() < 1e-15, "{m}");
    }

    #[test]
    fn newton_euler_and_jacobian_mass_matrices_agree() {
        let p = plant();
        let mut rng = Lcg(1);
        for _ in 0..50 {
            let (q, qd, wb, wbd) = (rng.vec(3.0), rng.vec(2.0), rng.vec(1.0), rng.vec(1.0));
            let h = p.inverse_dynamics(&q, &qd, &Vector3::zeros(), &wb, &wbd);
            let m = p.mass_matrix(&q);
            for i in 0..3 {
                let col = p.inverse_dynamics(&q, &qd, &Vector3::ith(i, 1.0), &wb, &wbd) - h;
                assert!((col - m.column(i)).norm() < 1e-14, "column {i} at q = {q}");
            }
            assert!(m.cholesky().is_some(), "M positive definite at q = {q}");
        }
    }

    /// Generalized momentum ∂T/∂q̇ by central differences of the kinetic energy.
    fn momentum(p: &Plant, q: &Vector3<f64>, qd: &Vector3<f64>, base: &BaseMotion, t: f64) -> Vector3<f64> {
        let eps = 1e-6;
        let wb = base.rate_and_acceleration(t).0;
        Vector3::from_fn(|i, _| {
            let d = Vector3::ith(i, eps);
            let e = |v: Vector3<f64>| p.kinetic_energy(&PlantState { q: *q, qd: v }, &wb);
            (e(qd + d) - e(qd - d)) / (2.0 * eps)
        })
    }

    #[test]
    fn newton_euler_satisfies_lagrange_equations_on_a_moving_base() {
        // d/dt ∂T/∂q̇ − ∂T/∂q = τ, with T(q, q̇, t) the kinetic energy of the
        // three frames on the prescribed base motion.
        let p = plant();
        let base = lively_base();
        let mut rng = Lcg(7);
        let mut worst: f64 = 0.0;
        for _ in 0..30 {
            let (q, qd, qdd) = (rng.vec(3.0), rng.vec(1.5), rng.vec(5.0));
            let t = 0.5 * (rng.next() + 1.0);
            let (wb, wbd) = base.rate_and_acceleration(t);
            let tau = p.inverse_dynamics(&q, &qd, &qdd, &wb, &wbd);
            let h = 1e-4;
            let fwd = momentum(&p, &(q + qd * h + qdd * (0.5 * h * h)), &(qd + qdd * h), &base, t + h);
            let bwd = momentum(&p, &(q - qd * h + qdd * (0.5 * h * h)), &(qd - qdd * h), &base, t - h);
            let dp_dt = (fwd - bwd) / (2.0 * h);
            let eps = 1e-6;
            let dt_dq = Vector3::from_fn(|i, _| {
                let d = Vector3::ith(i, eps);
                let e = |v: Vector3<f64>| p.kinetic_energy(&PlantState { q: v, qd }, &wb);
                (e(q + d) - e(q - d)) / (2.0 * eps)
            });
            let residual = dp_dt - dt_dq - tau;
            worst = worst.max(residual.norm() / tau.norm().max(1e-3));
        }
        assert!(worst < 1e-5, "worst relative Lagrange residual {worst:e}");
    }

    fn free_run(p: &Plant, dt: f64, duration: f64) -> (PlantState, f64, f64) {
        let mut s = PlantState { q: Vector3::new(0.3, -0.7, 1.1), qd: Vector3::new(2.0, -3.0, 4.0) };
        let still = BaseMotion::still();
        let e0 = p.kinetic_energy(&s, &Vector3::zeros());
        let n = (duration / dt).round() as usize;
        for k in 0..n {
            p.step_rk4(&mut s, k as f64 * dt, dt, &Vector3::zeros(), &still).unwrap();
        }
        let e1 = p.kinetic_energy(&s, &Vector3::zeros());
        (s, e0, e1)
    }

    #[test]
    fn kinetic_energy_is_conserved_without_friction_torque_or_base_motion() {
        let p = Plant::new(PlantParams::default().frictionless()).unwrap();
        let (s, e0, e1) = free_run(&p, 1e-4, 10.0);
        let drift = (e1 - e0).abs() / e0;
        eprintln!("energy relative drift over 10 s at 0.1 ms: {drift:e} (joint travel {:.1} rad)", s.q.norm());
        assert!(drift < 1e-11, "relative drift {drift:e}");
        assert!(s.q.norm() > 10.0, "large-motion run");
    }

    #[test]
    fn rk4_converges_with_fourth_order() {
        let p = Plant::new(PlantParams::default().frictionless()).unwrap();
        let (reference, ..) = free_run(&p, 1e-4 / 8.0, 1.0);
        let err = |dt| {
            let (s, ..) = free_run(&p, dt, 1.0);
            (s.q - reference.q).norm() + (s.qd - reference.qd).norm()
        };
        let (e1, e2) = (err(4e-3), err(2e-3));
        let order = (e1 / e2).log2();
        eprintln!("RK4 error at 4 ms {e1:e}, at 2 ms {e2:e}: order {order:.3}");
        assert!((3.7..4.4).contains(&order), "order {order}");
    }

    #[test]
    fn small_motion_matches_the_linearization() {
        // At q = 0 with no base motion and no Coulomb friction, each joint is
        // J θ̈ = T − K θ̇: θ̇(t) = T/K (1 − exp(−K t / J)).
        let params = PlantParams { coulomb_friction_nm: [0.0; 3], ..PlantParams::default() };
        let p = Plant::new(params.clone()).unwrap();
        let m = p.mass_matrix(&Vector3::zeros());
        let torque = Vector3::new(1e-4, -2e-4, 1.5e-4);
        let mut s = PlantState::default();
        let dt = 1e-4;
        for k in 0..5000 {
            p.step_rk4(&mut s, f64::from(k) * dt, dt, &torque, &BaseMotion::still()).unwrap();
        }
        for i in 0..3 {
            let (j, kf) = (m[(i, i)], params.viscous_friction_nm_s_per_rad[i]);
            let expected = torque[i] / kf * (1.0 - (-kf * 0.5 / j).exp());
            assert!((s.qd[i] - expected).abs() < 1e-3 * expected.abs(), "joint {i}: {} vs {expected}", s.qd[i]);
        }
    }

    #[test]
    fn still_payload_rates_cancel_the_base_rate() {
        let p = plant();
        let q = Vector3::new(0.4, -0.3, 0.2);
        let wb = Vector3::new(0.1, -0.2, 0.3);
        let qd = p.still_payload_rates(&q, &wb);
        assert!(p.payload_rate(&PlantState { q, qd }, &wb).norm() < 1e-15);
    }

    #[test]
    fn carried_sin_cos_gives_the_fresh_steps_to_rounding() {
        let p = plant();
        let base = lively_base();
        let drive = Vector3::new(0.3, -0.2, 0.1);
        let start = PlantState { q: Vector3::new(0.3, -0.5, 1.2), qd: Vector3::new(20.0, -15.0, 30.0) };
        let (mut a, mut b) = (start, start);
        let (mut att_a, mut att_b) = (UnitQuaternion::identity(), UnitQuaternion::identity());
        let mut sc = JointSinCos::of(&b);
        let h = 1e-4;
        for k in 0..10 {
            let t = f64::from(k) * h;
            p.step_rk4_with_attitude(&mut a, &mut att_a, t, h, &drive, &base).unwrap();
            p.step_rk4_carrying(&mut b, &mut att_b, &mut sc, t, h, &drive, &base).unwrap();
        }
        assert!((a.q - b.q).norm() < 1e-14 && (a.qd - b.qd).norm() < 1e-11, "{:?} vs {:?}", a, b);
        assert!(att_a.angle_to(&att_b) < 1e-15);
        for i in 0..3 {
            let (s, c) = b.q[i].sin_cos();
            assert!((sc.0[i].0 - s).abs() < 1e-15 && (sc.0[i].1 - c).abs() < 1e-15, "joint {i}");
        }
    }

    #[test]
    fn drive_torque_is_clamped_to_the_limit() {
        let p = plant();
        let s = PlantState::default();
        let a = p.acceleration(&s, &Vector3::new(5.0, 0.0, 0.0), &Vector3::zeros(), &Vector3::zeros());
        let b = p.acceleration(&s, &Vector3::new(1.0, 0.0, 0.0), &Vector3::zeros(), &Vector3::zeros());
        assert_eq!(a, b);
    }

    #[test]
    fn coulomb_friction_opposes_motion() {
        let p = plant();
        let f = p.friction(&Vector3::new(1.0, -1.0, 0.0));
        assert!(f[0] > 0.05 && f[1] < -0.04 && f[2] == 0.0);
    }

    #[test]
    fn invalid_parameters_are_rejected_with_field_and_value() {
        let mut params = PlantParams::default();
        params.inertia_roll_kg_m2[2] = -0.01;
        let msg = Plant::new(params).unwrap_err().to_string();
        assert!(msg.contains("plant.inertia_roll_kg_m2[2]") && msg.contains("-0.01"), "{msg}");
        let mut params = PlantParams::default();
        params.viscous_friction_nm_s_per_rad[0] = f64::NAN;
        assert!(Plant::new(params).unwrap_err().to_string().contains("plant.viscous_friction_nm_s_per_rad[0]"));
        let mut params = PlantParams::default();
        let err = params.set_one("plant.torque_limit_nm", &ParamValue::DoubleArray(vec![1.0, 1.0])).unwrap_err();
        assert!(err.to_string().contains("plant.torque_limit_nm"), "{err}");
    }

    #[test]
    fn bad_step_and_torque_are_refused_without_touching_the_state() {
        let p = plant();
        let mut s = PlantState { q: Vector3::new(0.1, 0.2, 0.3), qd: Vector3::zeros() };
        let before = s;
        let still = BaseMotion::still();
        assert!(matches!(p.step_rk4(&mut s, 0.0, 0.0, &Vector3::zeros(), &still), Err(PlantError::InvalidStep { .. })));
        assert!(matches!(
            p.step_rk4(&mut s, 0.0, f64::NAN, &Vector3::zeros(), &still),
            Err(PlantError::InvalidStep { .. })
        ));
        let bad = Vector3::new(0.0, f64::INFINITY, 0.0);
        assert!(matches!(
            p.step_rk4(&mut s, 0.0, 1e-4, &bad, &still),
            Err(PlantError::NonFiniteTorque { index: 1, .. })
        ));
        assert_eq!(s, before);
    }

    fn unbalanced() -> PlantParams {
        PlantParams {
            mass_kg: [0.3, 0.4, 0.5],
            cg_offset_m: [0.01, -0.02, 0.005, 0.0, 0.015, -0.01, 0.02, 0.004, -0.012],
            ..PlantParams::default()
        }
    }

    #[test]
    fn a_resting_offset_pitch_frame_needs_m_g_cross_r_on_the_pitch_joint() {
        // Payload 0.5 kg, centre of mass 5 mm forward on the pitch frame.
        let (m, d) = (0.5, 0.005);
        let params = PlantParams {
            mass_kg: [0.0, 0.0, m],
            cg_offset_m: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, d, 0.0, 0.0],
            ..PlantParams::default()
        };
        let p = Plant::new(params).unwrap();
        let level = UnitQuaternion::identity();
        let zero = Vector3::zeros();
        for theta in [0.0, 0.4, -1.2, 1.55] {
            let s = PlantState { q: Vector3::new(0.0, 0.0, theta), qd: zero };
            // By hand: g in the pitch frame is g (sin θ, 0, −cos θ), so the
            // torque m r × g about y is m g d cos θ (nose-down, +y), and the
            // motor must hold −m g d cos θ.
            let hold = -m * GRAVITY_M_S2 * d * theta.cos();
            let tau = p.gravity_torque(&s.q, &level);
            assert!((tau - Vector3::new(0.0, 0.0, -hold)).norm() < 1e-15, "θ = {theta}: {tau}");
            let at_rest = p.acceleration_with_attitude(&s, &Vector3::new(0.0, 0.0, hold), &zero, &zero, &level);
            assert!(at_rest.norm() < 1e-12, "θ = {theta}: q̈ = {at_rest}");
            if theta.cos() > 0.1 {
                let falls = p.acceleration_with_attitude(&s, &zero, &zero, &zero, &level);
                assert!(falls[2] > 0.0, "unheld, the nose drops: {falls}");
            }
        }
        // A general pose on a tilted base: the hold torque is Jᵀ (m g_E × r),
        // from the kinematics module's Jacobian (virtual work).
        let q = Vector3::new(0.7, -0.4, 0.9);
        let base = gimbal_core::geometry::attitude::from_euler(0.2, -0.3, 1.1);
        let g_e = (base * gimbal_core::geometry::kinematics::payload_in_base(&q))
            .inverse_transform_vector(&Vector3::new(0.0, 0.0, -GRAVITY_M_S2));
        let hold =
            gimbal_core::geometry::kinematics::jacobian(&q).transpose() * (g_e * m).cross(&Vector3::new(d, 0.0, 0.0));
        let s = PlantState { q, qd: zero };
        let at_rest = p.acceleration_with_attitude(&s, &hold, &zero, &zero, &base);
        assert!(at_rest.norm() < 1e-12, "q̈ = {at_rest}");
    }

    #[test]
    fn gravity_torque_is_minus_the_gradient_of_the_potential() {
        let p = Plant::new(unbalanced()).unwrap();
        let mut rng = Lcg(11);
        for _ in 0..20 {
            let q = rng.vec(3.0);
            let base = gimbal_core::geometry::attitude::exp(&rng.vec(1.0));
            let eps = 1e-6;
            let grad = Vector3::from_fn(|i, _| {
                let d = Vector3::ith(i, eps);
                (p.potential_energy(&(q + d), &base) - p.potential_energy(&(q - d), &base)) / (2.0 * eps)
            });
            let tau = p.gravity_torque(&q, &base);
            assert!((tau + grad).norm() < 1e-8, "q = {q}: {tau} vs {}", -grad);
        }
    }

    #[test]
    fn parallel_axis_plant_satisfies_newton_euler_mass_matrix_and_lagrange() {
        let p = Plant::new(unbalanced()).unwrap();
        let base = lively_base();
        let mut rng = Lcg(5);
        let mut worst: f64 = 0.0;
        for _ in 0..30 {
            let (q, qd, qdd) = (rng.vec(3.0), rng.vec(1.5), rng.vec(5.0));
            let t = 0.5 * (rng.next() + 1.0);
            let (wb, wbd) = base.rate_and_acceleration(t);
            let h = p.inverse_dynamics(&q, &qd, &Vector3::zeros(), &wb, &wbd);
            let m = p.mass_matrix(&q);
            for i in 0..3 {
                let col = p.inverse_dynamics(&q, &qd, &Vector3::ith(i, 1.0), &wb, &wbd) - h;
                assert!((col - m.column(i)).norm() < 1e-14, "column {i} at q = {q}");
            }
            let tau = p.inverse_dynamics(&q, &qd, &qdd, &wb, &wbd);
            let dt = 1e-4;
            let fwd = momentum(&p, &(q + qd * dt + qdd * (0.5 * dt * dt)), &(qd + qdd * dt), &base, t + dt);
            let bwd = momentum(&p, &(q - qd * dt + qdd * (0.5 * dt * dt)), &(qd - qdd * dt), &base, t - dt);
            let eps = 1e-6;
            let dt_dq = Vector3::from_fn(|i, _| {
                let d = Vector3::ith(i, eps);
                let e = |v: Vector3<f64>| p.kinetic_energy(&PlantState { q: v, qd }, &wb);
                (e(q + d) - e(q - d)) / (2.0 * eps)
            });
            let residual = (fwd - bwd) / (2.0 * dt) - dt_dq - tau;
            worst = worst.max(residual.norm() / tau.norm().max(1e-3));
        }
        assert!(worst < 1e-5, "worst relative Lagrange residual {worst:e}");
        // The parallel-axis term is in: the pitch inertia about y grew by m (x² + z²).
        let m0 = p.mass_matrix(&Vector3::zeros());
        let expected = 0.016 + 0.5 * (0.02_f64.powi(2) + 0.012_f64.powi(2));
        assert!((m0[(2, 2)] - expected).abs() < 1e-15, "{}", m0[(2, 2)]);
    }

    #[test]
    fn energy_is_conserved_with_gravity() {
        // Frictionless, no torque, no base motion: kinetic + potential constant.
        let p = Plant::new(unbalanced().frictionless()).unwrap();
        let mut s = PlantState { q: Vector3::new(0.3, -0.7, 1.1), qd: Vector3::new(2.0, -3.0, 4.0) };
        let mut att = gimbal_core::geometry::attitude::from_euler(0.3, -0.2, 0.5);
        let att0 = att;
        let still = BaseMotion::still();
        let energy = |s: &PlantState, att: &UnitQuaternion<f64>| {
            p.kinetic_energy(s, &Vector3::zeros()) + p.potential_energy(&s.q, att)
        };
        let (e0, v0) = (energy(&s, &att), p.potential_energy(&s.q, &att));
        let dt = 1e-4;
        let mut v_range: (f64, f64) = (v0, v0);
        for k in 0..100_000 {
            p.step_rk4_with_attitude(&mut s, &mut att, f64::from(k) * dt, dt, &Vector3::zeros(), &still).unwrap();
            let v = p.potential_energy(&s.q, &att);
            v_range = (v_range.0.min(v), v_range.1.max(v));
        }
        let drift = (energy(&s, &att) - e0).abs() / e0;
        eprintln!(
            "energy with gravity: relative drift over 10 s at 0.1 ms {drift:e}, potential swing {:.4} J of {e0:.4} J",
            v_range.1 - v_range.0
        );
        assert!(drift < 1e-10, "relative drift {drift:e}");
        assert!(v_range.1 - v_range.0 > 0.05 * e0, "gravity does work in this run");
        assert_eq!(att, att0, "a still base keeps its attitude");
    }

    #[test]
    fn base_attitude_follows_a_constant_rate_exactly_and_a_sinusoid_to_fourth_order() {
        let p = plant();
        let w = Vector3::new(0.3, -0.2, 0.5);
        let constant = BaseMotion {
            axes: [Signal::Constant { value: w.x }, Signal::Constant { value: w.y }, Signal::Constant { value: w.z }],
        };
        let mut s = PlantState::default();
        let mut att = UnitQuaternion::identity();
        for k in 0..10_000 {
            p.step_rk4_with_attitude(&mut s, &mut att, f64::from(k) * 1e-3, 1e-3, &Vector3::zeros(), &constant)
                .unwrap();
        }
        let exact = UnitQuaternion::from_scaled_axis(w * 10.0);
        assert!(att.angle_to(&exact) < 1e-11, "{:e}", att.angle_to(&exact));
        // A varying rate: errors at h and h/2 against a fine run fall by ~16.
        let base = lively_base();
        let run = |h: f64| {
            let mut s = PlantState::default();
            let mut att = UnitQuaternion::identity();
            let n = (1.0 / h).round() as u32;
            for k in 0..n {
                p.step_rk4_with_attitude(&mut s, &mut att, f64::from(k) * h, h, &Vector3::zeros(), &base).unwrap();
            }
            att
        };
        let reference = run(1e-4);
        let (e1, e2) = (run(0.02).angle_to(&reference), run(0.01).angle_to(&reference));
        let order = (e1 / e2).log2();
        assert!((3.6..4.5).contains(&order), "order {order} ({e1:e}, {e2:e})");
    }

    #[test]
    fn balanced_plant_ignores_the_base_attitude() {
        let p = plant();
        let s = PlantState { q: Vector3::new(0.2, 0.3, -0.4), qd: Vector3::new(0.1, 0.0, -0.2) };
        let (wb, wbd) = lively_base().rate_and_acceleration(0.3);
        let tilted = gimbal_core::geometry::attitude::from_euler(0.5, 0.4, -1.0);
        let drive = Vector3::new(0.1, -0.2, 0.05);
        assert_eq!(p.acceleration(&s, &drive, &wb, &wbd), p.acceleration_with_attitude(&s, &drive, &wb, &wbd, &tilted));
        assert_eq!(p.gravity_torque(&s.q, &tilted), Vector3::zeros());
    }

    #[test]
    fn an_end_stop_bounds_the_angle() {
        let params = PlantParams {
            joint_upper_rad: [1e9, 1e9, 0.5],
            joint_lower_rad: [-1e9, -0.3, -1e9],
            ..PlantParams::default()
        };
        let p = Plant::new(params).unwrap();
        let still = BaseMotion::still();
        let mut s = PlantState::default();
        let dt = 1e-4;
        let mut max_pitch: f64 = 0.0;
        let mut min_roll: f64 = 0.0;
        // Full torque into the pitch stop and the roll lower stop for 3 s.
        let drive = Vector3::new(0.0, -1.0, 1.0);
        for k in 0..30_000 {
            p.step_rk4(&mut s, f64::from(k) * dt, dt, &drive, &still).unwrap();
            max_pitch = max_pitch.max(s.q[2]);
            min_roll = min_roll.min(s.q[1]);
        }
        eprintln!("pitch stop 0.5 rad: peak {max_pitch:.5}, rest {:.6}; roll stop -0.3: peak {min_roll:.5}", s.q[2]);
        assert!(max_pitch < 0.5 + 0.05, "pitch overshoot {max_pitch}");
        assert!(min_roll > -0.3 - 0.05, "roll overshoot {min_roll}");
        // At rest the spring carries the drive: penetration = 1 N·m / 1000 N·m/rad.
        assert!((s.q[2] - (0.5 + 1.0 / 1000.0)).abs() < 2e-5, "pitch rests at {}", s.q[2]);
        assert!((s.q[1] - (-0.3 - 1.0 / 1000.0)).abs() < 2e-5, "roll rests at {}", s.q[1]);
        assert!(s.qd.norm() < 1e-3, "{}", s.qd);
        // Inside the range: no stop torque; beyond: it pushes back, never pulls in.
        assert_eq!(p.end_stop_torque(&Vector3::new(0.0, 0.0, 0.49), &Vector3::new(0.0, 0.0, 5.0)), None);
        let out = p.end_stop_torque(&Vector3::new(0.0, 0.0, 0.501), &Vector3::new(0.0, 0.0, -10.0)).unwrap();
        assert_eq!(out[2], 0.0, "leaving the stop fast: the damper does not hold it back");
        let push = p.end_stop_torque(&Vector3::new(0.0, -0.31, 0.0), &Vector3::zeros()).unwrap();
        assert!((push[1] - 10.0).abs() < 1e-9 && push[2] == 0.0, "{push}");
    }

    #[test]
    fn new_plant_parameters_are_validated_by_name() {
        let check = |f: &dyn Fn(&mut PlantParams), field: &str| {
            let mut p = PlantParams::default();
            f(&mut p);
            let msg = p.validate().unwrap_err().to_string();
            assert!(msg.contains(field), "{field}: {msg}");
        };
        check(&|p| p.mass_kg[1] = -0.1, "plant.mass_kg[1]");
        check(&|p| p.mass_kg[2] = f64::NAN, "plant.mass_kg[2]");
        check(&|p| p.cg_offset_m[7] = f64::INFINITY, "plant.cg_offset_m[7]");
        check(&|p| p.end_stop_stiffness_nm_per_rad = -1.0, "plant.end_stop_stiffness_nm_per_rad");
        check(&|p| p.end_stop_damping_nm_s_per_rad = f64::NAN, "plant.end_stop_damping_nm_s_per_rad");
        check(&|p| p.joint_upper_rad[0] = -2e9, "plant.joint_upper_rad[0]");
        check(&|p| p.joint_lower_rad[1] = f64::NAN, "plant.joint_lower_rad[1]");
        check(&|p| p.initial_joint_angles_rad[2] = f64::NAN, "plant.initial_joint_angles_rad[2]");
        check(&|p| p.initial_joint_angles_rad[1] = std::f64::consts::FRAC_PI_2, "plant.initial_joint_angles_rad[1]");
        check(
            &|p| {
                p.joint_upper_rad[2] = 0.5;
                p.initial_joint_angles_rad[2] = 0.6;
            },
            "plant.initial_joint_angles_rad[2]",
        );
        let mut p = PlantParams::default();
        let e = p.set_one("plant.cg_offset_m", &ParamValue::DoubleArray(vec![0.0; 3])).unwrap_err();
        assert!(matches!(e, ParamError::WrongLength { expected: 9, got: 3, .. }), "{e}");
        let e = p.set_one("plant.mass_kg", &ParamValue::DoubleArray(vec![0.0; 2])).unwrap_err();
        assert!(e.to_string().contains("plant.mass_kg"), "{e}");
        p.set_one("plant.cg_offset_m", &ParamValue::DoubleArray((0..9).map(f64::from).collect())).unwrap();
        assert_eq!(p.cg_offset(1), Vector3::new(3.0, 4.0, 5.0));
        for name in [
            "plant.initial_joint_angles_rad",
            "plant.mass_kg",
            "plant.cg_offset_m",
            "plant.joint_lower_rad",
            "plant.joint_upper_rad",
            "plant.end_stop_stiffness_nm_per_rad",
            "plant.end_stop_damping_nm_s_per_rad",
        ] {
            assert!(PlantParams::default().describe().iter().any(|d| d.name == name), "{name} described");
        }
    }
}
