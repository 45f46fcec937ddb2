//! Full nonlinear dynamics of the three nested frames on a moving base.
//!
//! Derived from the rigid-body laws, not from the paper's printed
//! Eqs. (13), (14), (17), (18), which contain algebra slips (docs/design.md).
//! Newton–Euler on the chain base → A → R → E, all frames rotating about one
//! point, each inertia diagonal in its own frame, projected on the joint
//! axes, gives `M(q) q̈ + h(q, q̇, ω_B, ω̇_B) = τ`, solved every evaluation.

use nalgebra::{Matrix3, UnitQuaternion, Vector3};

use gimbal_core::geometry::kinematics::{FrameRates, Rotations, frame_rates};
use gimbal_core::geometry::trig;
use gimbal_core::params::{ParamError, Parameters};

mod params;
mod rk4;

pub use params::{NO_STOP_RAD, PlantParams};
pub use rk4::JointSinCos;

/// Standard gravity, m/s², along −z of the reference frame.
pub const GRAVITY_M_S2: f64 = 9.80665;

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
mod tests;
