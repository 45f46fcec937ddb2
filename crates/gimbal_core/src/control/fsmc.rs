//! The MIMO fuzzy sliding-mode controller, paper Eqs. (19)–(30).
//!
//! Per step k with period dt (docs/design.md "Discretization"):
//! ė_k = ω_k − ω_d,k; e_k = e_{k−1} + dt·ė_k (or ψ_k − ψ_d with an angle
//! reference); s_k = ė_k + c e_k (Eq. 20); u_f = FIS(s) (Eq. 26);
//! u_c = F u_f (Eq. 28); u_o = (a + σ) s; T = −(u_o + u_c) (Eq. 25), from
//! the current F and σ; then F and σ advance by forward Euler on
//! ḟ_ij = γ_ij s_i u_f,j (Eq. 29) and σ̇_i = η_i s_i² (Eq. 30).
//!
//! All quantities are in rad and rad/s: σ's law is not unit invariant
//! (docs/design.md pitfall 3), so the paper's gains are read as SI.

#[allow(unused_imports)]
use crate::prelude::*;

use crate::control::fuzzy::FiveTermFis;
use crate::control::{ControlError, ControlInput, Controller, StepReport, check_step_input, map_and_saturate};
use crate::params::{ParamError, Rule};

crate::spelled_enum! {
/// How the adaptive gains f and σ evolve.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum AdaptationLaw("adaptation law") {
    /// The paper's laws (29), (30) exactly: f and σ only ever grow in
    /// magnitude (pitfall 5: in a sampled loop f eventually crosses the
    /// chatter threshold).
    Paper => "paper",
    /// The paper's laws with the safeguards a product needs: a dead zone on
    /// |s| (noise does not pump the gains), leakage (σ-modification, gains
    /// decay towards their initial values), projection (Σ_j |f_ij| ≤ f_max
    /// for each row i, so the fuzzy torque |u_c,i| ≤ f_max; 0 ≤ σ_i ≤
    /// σ_max), and a per-axis freeze while that axis's effort saturates
    /// (anti-windup).
    Bounded => "bounded",
}
}

/// FSMC gains, joint order (azimuth, roll, pitch). Defaults are the paper's
/// section 4 values read as SI.
#[derive(Debug, Clone, PartialEq)]
pub struct FsmcParams {
    /// Sliding-surface slope c_i (Eq. 21), 1/s.
    pub c: [f64; 3],
    /// Fixed output gain a_i (Eq. 25), N·m·s/rad.
    pub a: [f64; 3],
    /// σ adaptation rate η_i (σ̇ = η s², Eq. 30), N·m·s²/rad³.
    pub eta: [f64; 3],
    /// f adaptation rates γ_ij (ḟ = γ s u_f, Eq. 29), row-major, N·m/rad.
    pub gamma: [[f64; 3]; 3],
    /// Half-width φ of the fuzzy partition on s (sets at (−1, −½, 0, ½, 1)·φ), rad/s.
    pub fuzzy_phi_rad_s: f64,
    /// f(0), row-major, N·m.
    pub f_initial: [[f64; 3]; 3],
    /// σ(0) (σ adds to a: u_o = (a + σ) s), N·m·s/rad.
    pub sigma_initial: [f64; 3],
    /// Adaptation law.
    pub adaptation: AdaptationLaw,
    /// Bounded law: bound f_max on each row's Σ_j |f_ij| (so |u_c,i| ≤ f_max), N·m.
    pub f_max_nm: f64,
    /// Bounded law: bound σ_max on each σ_i, N·m·s/rad.
    pub sigma_max: f64,
    /// Bounded law: leakage rate λ towards the initial gains, 1/s.
    pub leakage_per_s: f64,
    /// Bounded law: no adaptation of row i while |s_i| is below this, rad/s.
    pub dead_zone_rad_s: f64,
    /// Bounded law: hold row i's gains while joint i saturates.
    pub freeze_on_saturation: bool,
}

crate::param_table! {
    FsmcParams {
        c = [10.0; 3] => (
            "fsmc.c", "1/s", Rule::Positive,
            "sliding surface slope c per joint axis (azimuth, roll, pitch), Eq. (20)"
        ),
        a = [1.0; 3] => (
            "fsmc.a", "N·m·s/rad", Rule::Positive,
            "fixed output gain a per joint axis, u_o = (a + sigma) s, Eq. (25)"
        ),
        eta = [16.0; 3] => (
            "fsmc.eta", "N·m·s²/rad³", Rule::NonNegative,
            "sigma adaptation rate eta per joint axis, sigma_dot = eta s², Eq. (30)"
        ),
        gamma = [[10.0, 1.0, 1.0], [1.0, 10.0, 1.0], [1.0, 1.0, 10.0]] => (
            "fsmc.gamma", "N·m/rad", Rule::NonNegative,
            "f adaptation rates gamma, f_dot = gamma s u_f, Eq. (29): 3x3 row-major (row: surface s_i, column: fuzzy output u_f,j)"
        ),
        fuzzy_phi_rad_s = 0.5_f64.to_radians() => (
            "fsmc.fuzzy_phi_rad_s", "rad/s", Rule::Positive, "fuzzy partition half-width phi on s"
        ),
        f_initial = [[0.0; 3]; 3] => (
            "fsmc.f_initial", "N·m", Rule::Finite, "initial coupling factors f(0), 3x3 row-major"
        ),
        sigma_initial = [0.0; 3] => (
            "fsmc.sigma_initial", "N·m·s/rad", Rule::NonNegative, "initial sigma(0) per joint axis"
        ),
        adaptation = AdaptationLaw::Paper => (
            "fsmc.adaptation", "", Rule::None,
            "adaptation law: bounded (dead zone, leakage, projection, anti-windup) | paper (Eqs. 29, 30 exactly)"
        ),
        // Below the chatter threshold 2·J·φ/T_s (≈ 0.28 N·m for the pitch
        // axis at 1 kHz). The bound is on each row's ℓ1 norm, not on each
        // |f_ij|: when the axes' surfaces move together (a common base
        // disturbance, a stall of the loop on a loaded machine) every f_ij
        // grows positive, F tends to f_max·11ᵀ and the common mode sees a
        // relay of 3·f_max, past the threshold. Simulated with 0.5 stalls per
        // second of up to 250 ms, per-entry bounds let the loop diverge after
        // 90 s (f → 0.15 everywhere, then σ → σ_max); the row bound holds
        // (tests/stalls.rs).
        f_max_nm = 0.15 => (
            "fsmc.f_max_nm", "N·m", Rule::Positive,
            "bounded law: bound on each row's sum of |f_ij| (the fuzzy torque per axis, |u_c,i| <= f_max)"
        ),
        // a + σ at most doubles the output gain: with loop latency a larger
        // gain destabilizes the lightest axis.
        sigma_max = 1.0 => (
            "fsmc.sigma_max", "N·m·s/rad", Rule::NonNegative, "bounded law: projection bound on sigma_i"
        ),
        // ḟ = γ s u_f − λ (f − f(0)), σ̇ = η s² − λ (σ − σ(0)).
        leakage_per_s = 0.01 => (
            "fsmc.leakage_per_s", "1/s", Rule::NonNegative, "bounded law: leakage towards the initial gains"
        ),
        dead_zone_rad_s = 0.0 => (
            "fsmc.dead_zone_rad_s", "rad/s", Rule::NonNegative,
            "bounded law: no adaptation while |s_i| is below this"
        ),
        freeze_on_saturation = true => (
            "fsmc.freeze_on_saturation", "", Rule::None,
            "bounded law: hold an axis's gains while its effort saturates"
        ),
    }
    check = FsmcParams::check_rules;
}

impl FsmcParams {
    fn check_rules(&self) -> Result<(), ParamError> {
        if self.adaptation == AdaptationLaw::Bounded {
            for (i, row) in self.f_initial.iter().enumerate() {
                let l1: f64 = row.iter().map(|x| x.abs()).sum();
                if l1 > self.f_max_nm {
                    return Err(ParamError::invalid(
                        &format!("fsmc.f_initial[{}..{}]", 3 * i, 3 * i + 3),
                        format!("{row:?} (sum of |f| {l1})"),
                        format!(
                            "row {i}'s sum of |f_ij| must be <= fsmc.f_max_nm = {} under the bounded law",
                            self.f_max_nm
                        ),
                    ));
                }
            }
            for (i, x) in self.sigma_initial.iter().enumerate() {
                if *x > self.sigma_max {
                    return Err(ParamError::invalid(
                        &format!("fsmc.sigma_initial[{i}]"),
                        x,
                        format!("must be <= fsmc.sigma_max = {} under the bounded law", self.sigma_max),
                    ));
                }
            }
        }
        Ok(())
    }
}

/// Euclidean projection of `v` onto the ℓ1 ball of radius `r` > 0 (Duchi et
/// al. 2008): unchanged inside; outside, every |v_j| shrinks by the same θ
/// (entries below θ become 0) so that Σ|v_j| = r. The largest entries (the
/// diagonal gain, normally) keep most of their size.
fn project_l1(v: &mut [f64; 3], r: f64) {
    let l1: f64 = v.iter().map(|x| x.abs()).sum();
    if l1 <= r {
        return;
    }
    let mut u = v.map(f64::abs);
    u.sort_unstable_by(|a, b| b.total_cmp(a));
    let (mut sum, mut theta) = (0.0, 0.0);
    for (k, &uk) in u.iter().enumerate() {
        sum += uk;
        let t = (sum - r) / (k + 1) as f64;
        if uk > t {
            theta = t;
        }
    }
    for x in v.iter_mut() {
        *x = x.signum() * (x.abs() - theta).max(0.0);
    }
}

/// The MIMO fuzzy sliding-mode controller.
#[derive(Debug, Clone)]
pub struct Fsmc {
    params: FsmcParams,
    fis: FiveTermFis,
    effort_limit_nm: [f64; 3],
    /// e = ψ − ψ_d, rad.
    e: [f64; 3],
    f: [[f64; 3]; 3],
    sigma: [f64; 3],
    last: StepReport,
}

impl Fsmc {
    /// A controller at its initial state. `params` must be validated
    /// ([`Parameters::validate`](crate::params::Parameters::validate)); [`crate::control::AnyController::new`] does that.
    #[must_use]
    pub fn new(params: FsmcParams, effort_limit_nm: [f64; 3]) -> Self {
        let mut c = Self {
            fis: FiveTermFis::uniform(params.fuzzy_phi_rad_s),
            f: params.f_initial,
            sigma: params.sigma_initial,
            params,
            effort_limit_nm,
            e: [0.0; 3],
            last: StepReport::default(),
        };
        c.reset();
        c
    }

    /// New gains, keeping e, ψ, f and σ (bumpless retune).
    pub fn retune(&mut self, params: FsmcParams, effort_limit_nm: [f64; 3]) {
        self.fis = FiveTermFis::uniform(params.fuzzy_phi_rad_s);
        self.params = params;
        self.effort_limit_nm = effort_limit_nm;
    }

    /// The gains in use.
    #[must_use]
    pub fn params(&self) -> &FsmcParams {
        &self.params
    }

    /// Current coupling factors f (row-major, joint order).
    #[must_use]
    pub fn f(&self) -> [[f64; 3]; 3] {
        self.f
    }

    /// Current σ.
    #[must_use]
    pub fn sigma(&self) -> [f64; 3] {
        self.sigma
    }

    fn adapt(&mut self, s: &[f64; 3], u_f: &[f64; 3], saturated: &[bool; 3], dt: f64) {
        let p = &self.params;
        match p.adaptation {
            AdaptationLaw::Paper => {
                for i in 0..3 {
                    for j in 0..3 {
                        self.f[i][j] += dt * p.gamma[i][j] * s[i] * u_f[j];
                    }
                    self.sigma[i] += dt * p.eta[i] * s[i] * s[i];
                }
            }
            AdaptationLaw::Bounded => {
                let lam = p.leakage_per_s;
                for i in 0..3 {
                    let active = s[i].abs() >= p.dead_zone_rad_s && !(p.freeze_on_saturation && saturated[i]);
                    let drive = if active { 1.0 } else { 0.0 };
                    for j in 0..3 {
                        let df = drive * p.gamma[i][j] * s[i] * u_f[j] - lam * (self.f[i][j] - p.f_initial[i][j]);
                        self.f[i][j] += dt * df;
                    }
                    project_l1(&mut self.f[i], p.f_max_nm);
                    let ds = drive * p.eta[i] * s[i] * s[i] - lam * (self.sigma[i] - p.sigma_initial[i]);
                    self.sigma[i] = (self.sigma[i] + dt * ds).clamp(0.0, p.sigma_max);
                }
            }
        }
    }
}

impl Controller for Fsmc {
    fn step(&mut self, input: &ControlInput, dt_s: f64) -> Result<&StepReport, ControlError> {
        check_step_input(input, dt_s)?;
        if dt_s == 0.0 {
            return Ok(&self.last);
        }
        let p = &self.params;
        let w = &input.rate_rad_s;
        let r = &input.reference;
        let mut e_dot = [0.0; 3];
        let mut s = [0.0; 3];
        let mut u_f = [0.0; 3];
        for i in 0..3 {
            e_dot[i] = w[i] - r.rate_rad_s[i];
            self.e[i] = match &r.angle_error_rad {
                Some(e) => e[i],
                None => self.e[i] + dt_s * e_dot[i],
            };
            s[i] = e_dot[i] + p.c[i] * self.e[i];
            u_f[i] = self.fis.infer(s[i]);
        }
        let mut u_c = [0.0; 3];
        let mut u_o = [0.0; 3];
        let mut t = [0.0; 3];
        for i in 0..3 {
            u_c[i] = (0..3).map(|j| self.f[i][j] * u_f[j]).sum();
            u_o[i] = (p.a[i] + self.sigma[i]) * s[i];
            t[i] = -(u_o[i] + u_c[i]);
        }
        let (effort, unsaturated, saturated, axis_saturated) =
            map_and_saturate(t, input.torque_map.as_ref(), &input.joint_feedforward_nm, &self.effort_limit_nm);
        let report = StepReport {
            effort_nm: effort,
            demand_nm: t,
            effort_unsaturated_nm: unsaturated,
            saturated,
            axis_saturated,
            e: self.e,
            e_dot,
            s,
            sigma: self.sigma,
            f: self.f,
            u_f,
            u_o,
            u_c,
            pi_integral: [0.0; 3],
            adaptation_frozen: input.freeze_adaptation,
        };
        if !input.freeze_adaptation {
            self.adapt(&s, &u_f, &axis_saturated, dt_s);
        }
        self.last = report;
        Ok(&self.last)
    }

    fn reset_integrators(&mut self) {
        self.e = [0.0; 3];
    }

    fn reset(&mut self) {
        self.e = [0.0; 3];
        self.f = self.params.f_initial;
        self.sigma = self.params.sigma_initial;
        self.last = StepReport { f: self.f, sigma: self.sigma, ..StepReport::default() };
    }
}

#[cfg(test)]
mod tests;
