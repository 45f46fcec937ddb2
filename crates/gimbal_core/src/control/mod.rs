//! Controllers: the paper's MIMO fuzzy sliding-mode controller and the PI
//! baseline, behind one [`Controller`] interface.
//!
//! Pure code: no clock, no I/O, no allocation in a step. Time is the `dt_s`
//! argument of [`Controller::step`].
//!
//! # Axis order
//! Everything here is in **joint order** (azimuth, roll, pitch), each entry
//! pairing a joint with the payload axis it drives: azimuth ↔ z, roll ↔ x,
//! pitch ↔ y (the gyro's x, y, z map to indices 1, 2, 0; see [`axes`]).
//! The paper indexes the same pairs as ψ = [ψ_y, ψ_x, ψ_z] ↔
//! T = [T_pitch, T_roll, T_azimuth], the reverse order; its equations are
//! unchanged under this relabelling, with γ permuted accordingly
//! (`γ_joint[i][j] = γ_paper[2−i][2−j]`; the paper's γ is symmetric under it).

#[allow(unused_imports)]
use crate::prelude::*;

pub mod estimator;
pub mod feedforward;
pub mod filter;
pub mod fsmc;
pub mod fuzzy;
pub mod mapping;
pub mod pi;

pub use fsmc::{AdaptationLaw, Fsmc, FsmcParams};
pub use pi::{Pi, PiParams};

use crate::params::{ParamError, Parameters, Rule, Table};

/// Conversions between payload (x, y, z) and joint (azimuth, roll, pitch) order.
pub mod axes {
    /// Payload (x, y, z) → joint order (azimuth↔z, roll↔x, pitch↔y).
    #[must_use]
    pub fn payload_to_joint(xyz: [f64; 3]) -> [f64; 3] {
        [xyz[2], xyz[0], xyz[1]]
    }

    /// Joint order (azimuth, roll, pitch) → payload (x, y, z).
    #[must_use]
    pub fn joint_to_payload(j: [f64; 3]) -> [f64; 3] {
        [j[1], j[2], j[0]]
    }
}

crate::spelled_enum! {
/// Which controller runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ControllerKind("controller") {
    /// The paper's MIMO fuzzy sliding-mode controller.
    Fsmc => "fsmc",
    /// Per-axis PI on the rate error (the paper's baseline).
    Pi => "pi",
}
}

impl ControllerKind {
    /// Both kinds, in the order the experiment reports them.
    pub const ALL: [ControllerKind; 2] = [ControllerKind::Fsmc, ControllerKind::Pi];
}

/// What the controller should track. Joint order.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Reference {
    /// Commanded inertial rate ω_d on each joint's payload axis, rad/s.
    pub rate_rad_s: [f64; 3],
    /// Attitude error e = ψ − ψ_d, rad, when an attitude is commanded: the
    /// rotation vector log(q_d⁻¹ ⊗ q) in payload axes, computed by the caller
    /// from its attitude estimate. `None` tracks the rate alone: the
    /// controller integrates e = ∫(ω − ω_d) itself (the paper's experiment).
    pub angle_error_rad: Option<[f64; 3]>,
}

/// Payload torque demand → joint torques, joint order on both sides:
/// `τ_j = Σ_k m[j][k]·T_k`, where T_k is the demand on the payload axis paired
/// with joint k at q = 0 (z, x, y). For the Jacobian mapping this is Jᵀ(q)
/// with rows and columns in that order; the identity is the paper's pairing.
pub type TorqueMap = [[f64; 3]; 3];

/// Above this coupling a joint's saturation counts for a payload axis's
/// anti-windup (|m[j][i]| > 0.2: the joint carries a fifth of that axis's
/// demand or more; at q = 0 only the paired joint does).
const SATURATION_COUPLING: f64 = 0.2;

/// One step's input. Joint order.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ControlInput {
    /// Measured payload inertial rate on each joint's axis (gyro), rad/s.
    pub rate_rad_s: [f64; 3],
    /// The reference.
    pub reference: Reference,
    /// Hold the adaptive gains (disabled, stale data, external request).
    pub freeze_adaptation: bool,
    /// Payload torque demand → joint torques; `None` is the paper's pairing
    /// (joint i drives payload axis i), exact only at q = 0.
    pub torque_map: Option<TorqueMap>,
    /// Joint torques added to the mapped demand before the effort limit
    /// (the feed-forward, [`feedforward`]), N·m, joint order; the limit and
    /// its anti-windup see the sum.
    pub joint_feedforward_nm: [f64; 3],
}

/// Everything one step did, for the effort topic and the tuner. Joint order.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct StepReport {
    /// Effort to apply, N·m, clamped to the effort limit.
    pub effort_nm: [f64; 3],
    /// The controller's torque demand on the payload axes before the
    /// mapping to joints, N·m, joint-paired order (z, x, y).
    pub demand_nm: [f64; 3],
    /// Effort before the clamp, N·m.
    pub effort_unsaturated_nm: [f64; 3],
    /// Which joints hit the limit.
    pub saturated: [bool; 3],
    /// Which payload axes are held back by a saturated joint (anti-windup).
    pub axis_saturated: [bool; 3],
    /// Integrated error e = ψ − ψ_d, rad (FSMC; PI: the angle error if an angle is commanded).
    pub e: [f64; 3],
    /// Rate error ė = ω − ω_d, rad/s (both controllers).
    pub e_dot: [f64; 3],
    /// Sliding surface s = ė + c e, rad/s (FSMC).
    pub s: [f64; 3],
    /// Adaptive gains σ_i used in this step (FSMC).
    pub sigma: [f64; 3],
    /// Coupling factors f_ij used in this step, row i on s_i, column j on u_f,j (FSMC).
    pub f: [[f64; 3]; 3],
    /// Fuzzy outputs u_f (FSMC), dimensionless.
    pub u_f: [f64; 3],
    /// u_o = (a + σ)s, N·m (FSMC).
    pub u_o: [f64; 3],
    /// u_c = F u_f, N·m (FSMC).
    pub u_c: [f64; 3],
    /// PI integrator state ∫(ω_d − ω), rad (PI).
    pub pi_integral: [f64; 3],
    /// Whether adaptation was held in this step.
    pub adaptation_frozen: bool,
}

/// Why a step was refused. The controller state is unchanged and the caller
/// must apply [`Controller::safe_effort`].
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum ControlError {
    /// `dt_s` is negative or not finite.
    #[error("dt_s = {0}: must be finite and >= 0")]
    InvalidDt(f64),
    /// An input is not finite.
    #[error("{field}[{index}] = {value}: must be finite")]
    NonFinite {
        /// Which input.
        field: &'static str,
        /// Joint index (azimuth, roll, pitch).
        index: usize,
        /// The value.
        value: f64,
    },
}

/// A stabilization controller.
pub trait Controller {
    /// Advances one control period of `dt_s` seconds and returns the effort
    /// and the internal signals. `dt_s == 0` returns the previous report
    /// unchanged. The report is the controller's own (borrowed, not copied:
    /// at about 350 bytes, a copy per step was a third of the PI's step).
    ///
    /// # Errors
    /// [`ControlError`] for a negative or non-finite `dt_s` or a non-finite
    /// input; the state is then unchanged.
    fn step(&mut self, input: &ControlInput, dt_s: f64) -> Result<&StepReport, ControlError>;

    /// Integrators and adaptive gains back to their initial values.
    fn reset(&mut self);

    /// Integrators (e; the PI integral) to zero, adaptive gains kept:
    /// for a bumpless restart after an outage, when the integrated error no
    /// longer means anything.
    fn reset_integrators(&mut self);

    /// The effort to apply when a step is refused or inputs are missing.
    fn safe_effort(&self) -> [f64; 3] {
        [0.0; 3]
    }
}

pub(crate) fn check_step_input(input: &ControlInput, dt_s: f64) -> Result<(), ControlError> {
    if !(dt_s.is_finite() && dt_s >= 0.0) {
        return Err(ControlError::InvalidDt(dt_s));
    }
    let check = |field: &'static str, v: &[f64; 3]| match v.iter().position(|x| !x.is_finite()) {
        Some(index) => Err(ControlError::NonFinite { field, index, value: v[index] }),
        None => Ok(()),
    };
    check("rate_rad_s", &input.rate_rad_s)?;
    check("reference.rate_rad_s", &input.reference.rate_rad_s)?;
    check("joint_feedforward_nm", &input.joint_feedforward_nm)?;
    if let Some(a) = &input.reference.angle_error_rad {
        check("reference.angle_error_rad", a)?;
    }
    if let Some(m) = &input.torque_map {
        for row in m {
            check("torque_map", row)?;
        }
    }
    Ok(())
}

/// The joint efforts of a payload torque demand `t`: mapped by `map`, then
/// clamped. Returns (effort, effort before the clamp, joint saturation,
/// payload-axis saturation for anti-windup).
pub(crate) fn map_and_saturate(
    t: [f64; 3],
    map: Option<&TorqueMap>,
    feedforward: &[f64; 3],
    limit: &[f64; 3],
) -> ([f64; 3], [f64; 3], [bool; 3], [bool; 3]) {
    // Only a non-zero feed-forward is added: `x + 0.0` would turn a -0.0
    // effort into +0.0, and the paper's runs are compared bit for bit.
    let add = |mut tau: [f64; 3]| {
        for j in 0..3 {
            if feedforward[j] != 0.0 {
                tau[j] += feedforward[j];
            }
        }
        tau
    };
    let Some(m) = map else {
        let t = add(t);
        let (effort, sat) = saturate(t, limit);
        return (effort, t, sat, sat);
    };
    let mut tau = [0.0; 3];
    for j in 0..3 {
        tau[j] = m[j][0] * t[0] + m[j][1] * t[1] + m[j][2] * t[2];
    }
    let tau = add(tau);
    let (effort, sat) = saturate(tau, limit);
    let mut axis = [false; 3];
    for i in 0..3 {
        axis[i] = (0..3).any(|j| sat[j] && m[j][i].abs() > SATURATION_COUPLING);
    }
    (effort, tau, sat, axis)
}

/// Clamps `u` to ±`limit` per joint, returning the clamped value and the flags.
pub(crate) fn saturate(u: [f64; 3], limit: &[f64; 3]) -> ([f64; 3], [bool; 3]) {
    let mut out = u;
    let mut flags = [false; 3];
    for i in 0..3 {
        if u[i] > limit[i] {
            out[i] = limit[i];
            flags[i] = true;
        } else if u[i] < -limit[i] {
            out[i] = -limit[i];
            flags[i] = true;
        }
    }
    (out, flags)
}

/// Controller choice, effort limit and the gains of both controllers.
/// The default is the paper's law ([`AdaptationLaw::Paper`]);
/// [`ControllerConfig::product`] is the product's.
#[derive(Debug, Clone, PartialEq)]
pub struct ControllerConfig {
    /// Which controller runs.
    pub kind: ControllerKind,
    /// Effort limit per joint (azimuth, roll, pitch), N·m.
    pub effort_limit_nm: [f64; 3],
    /// FSMC gains (`fsmc.*`).
    pub fsmc: FsmcParams,
    /// PI gains (`pi.*`).
    pub pi: PiParams,
}

crate::param_table! {
    ControllerConfig {
        kind = ControllerKind::Fsmc => (
            "controller", "", Rule::None,
            "controller: fsmc | pi (a change starts the new controller from its initial state)"
        ),
        effort_limit_nm = [1.0; 3] => (
            "effort_limit_nm", "N·m", Rule::Positive,
            "effort clamp per joint (azimuth, roll, pitch), saturation reported"
        ),
        fsmc => table,
        pi => table,
    }
    check = ControllerConfig::check_rules;
}

impl ControllerConfig {
    /// The product's configuration: the paper's gains with the bounded
    /// adaptation law (what `gimbal_controller` starts with when no
    /// parameter says otherwise). [`ControllerConfig::default`] keeps the
    /// paper's law, for the experiment.
    #[must_use]
    pub fn product() -> Self {
        let mut c = Self::default();
        c.fsmc.adaptation = AdaptationLaw::Bounded;
        c
    }

    fn check_rules(&self) -> Result<(), ParamError> {
        Table::check(&self.fsmc)?;
        Table::check(&self.pi)
    }
}

/// A controller's adaptive gains at one instant: the fuzzy gain matrix F
/// (N·m; row i is surface s_i, column j fuzzy output u_f,j, Eq. 28) and
/// σ (N·m·s/rad, Eq. 30), joint order. Zero for PI.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Gains {
    /// F, N·m.
    pub f: [[f64; 3]; 3],
    /// σ, N·m·s/rad.
    pub sigma: [f64; 3],
}

/// A 3×3 matrix row-major, as `~/state` and the result files carry F.
#[must_use]
pub fn row_major(m: &[[f64; 3]; 3]) -> [f64; 9] {
    [m[0][0], m[0][1], m[0][2], m[1][0], m[1][1], m[1][2], m[2][0], m[2][1], m[2][2]]
}

/// Either controller, statically dispatched.
// Built once per node; inline variants keep the step free of indirection.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone)]
pub enum AnyController {
    /// The FSMC.
    Fsmc(Fsmc),
    /// The PI baseline.
    Pi(Pi),
}

impl AnyController {
    /// Builds the controller `config.kind` selects.
    ///
    /// # Errors
    /// [`ParamError`] if the configuration does not validate.
    pub fn new(config: &ControllerConfig) -> Result<Self, ParamError> {
        config.validate()?;
        Ok(match config.kind {
            ControllerKind::Fsmc => AnyController::Fsmc(Fsmc::new(config.fsmc.clone(), config.effort_limit_nm)),
            ControllerKind::Pi => AnyController::Pi(Pi::new(config.pi.clone(), config.effort_limit_nm)),
        })
    }

    /// Which controller this is.
    #[must_use]
    pub fn kind(&self) -> ControllerKind {
        match self {
            AnyController::Fsmc(_) => ControllerKind::Fsmc,
            AnyController::Pi(_) => ControllerKind::Pi,
        }
    }

    /// The current adaptive gains (zero for PI).
    #[must_use]
    pub fn gains(&self) -> Gains {
        match self {
            AnyController::Fsmc(c) => Gains { f: c.f(), sigma: c.sigma() },
            AnyController::Pi(_) => Gains::default(),
        }
    }

    /// Applies new gains and limits (already validated) without touching the
    /// state, so a live retune is bumpless. A change of `kind` needs a new
    /// controller and is the caller's business.
    pub fn retune(&mut self, config: &ControllerConfig) {
        match self {
            AnyController::Fsmc(c) => c.retune(config.fsmc.clone(), config.effort_limit_nm),
            AnyController::Pi(c) => c.retune(config.pi.clone(), config.effort_limit_nm),
        }
    }
}

impl Controller for AnyController {
    fn step(&mut self, input: &ControlInput, dt_s: f64) -> Result<&StepReport, ControlError> {
        match self {
            AnyController::Fsmc(c) => c.step(input, dt_s),
            AnyController::Pi(c) => c.step(input, dt_s),
        }
    }

    fn reset(&mut self) {
        match self {
            AnyController::Fsmc(c) => c.reset(),
            AnyController::Pi(c) => c.reset(),
        }
    }

    fn reset_integrators(&mut self) {
        match self {
            AnyController::Fsmc(c) => c.reset_integrators(),
            AnyController::Pi(c) => c.reset_integrators(),
        }
    }
}
