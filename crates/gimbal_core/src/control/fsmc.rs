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
use crate::params::{Field, ParamError, Rule, Table};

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
    /// Sliding-surface slope c_i, 1/s, > 0 (Eq. 21). `fsmc.c`, default 10.
    pub c: [f64; 3],
    /// Fixed output gain a_i, N·m·s/rad, > 0 (Eq. 25). `fsmc.a`, default 1.
    pub a: [f64; 3],
    /// σ adaptation rate η_i, N·m·s²/rad³ (σ̇ = η s², σ in N·m·s/rad), ≥ 0
    /// (Eq. 30). `fsmc.eta`, default 16.
    pub eta: [f64; 3],
    /// f adaptation rates γ_ij, N·m/rad (ḟ = γ s u_f, f in N·m, u_f
    /// dimensionless), row-major, ≥ 0 (Eq. 29). `fsmc.gamma`,
    /// default `[[10,1,1],[1,10,1],[1,1,10]]`.
    pub gamma: [[f64; 3]; 3],
    /// Half-width φ of the fuzzy partition on s (sets centred at
    /// (−1, −½, 0, ½, 1)·φ), rad/s, > 0. `fsmc.fuzzy_phi_rad_s`, default 0.5 °/s.
    pub fuzzy_phi_rad_s: f64,
    /// f(0), row-major, N·m. `fsmc.f_initial`, default 0.
    pub f_initial: [[f64; 3]; 3],
    /// σ(0), N·m·s/rad (σ adds to a: u_o = (a + σ) s), ≥ 0. `fsmc.sigma_initial`, default 0.
    pub sigma_initial: [f64; 3],
    /// Adaptation law. `fsmc.adaptation`, default `paper`.
    pub adaptation: AdaptationLaw,
    /// Bounded law: each row of f within the ℓ1 ball Σ_j |f_ij| ≤ f_max
    /// (N·m, positive), so the fuzzy torque on each axis, |u_c,i| =
    /// |Σ_j f_ij u_f,j|, is at most f_max (|u_f| ≤ 1). `fsmc.f_max_nm`,
    /// default 0.15 (the chatter threshold 2·J·φ/T_s is ≈ 0.28 N·m for the
    /// pitch axis at 1 kHz).
    ///
    /// A bound on each |f_ij| alone is not enough: when the axes' surfaces
    /// move together (a common base disturbance, a stall of the loop on a
    /// loaded machine), every f_ij grows positive, F tends to f_max·11ᵀ and
    /// the common mode sees a relay of 3·f_max, past the chatter threshold.
    /// Simulated with 0.5 stalls per second of up to 250 ms, the loop
    /// diverged after 90 s that way (f → 0.15 everywhere, then σ → σ_max);
    /// with the row bound it holds (tests/stalls.rs).
    pub f_max_nm: f64,
    /// Bounded law: σ_i ≤ σ_max, N·m·s/rad, ≥ 0. `fsmc.sigma_max`, default 1 (a + σ
    /// at most doubles the output gain: with loop latency a larger gain
    /// destabilizes the lightest axis).
    pub sigma_max: f64,
    /// Bounded law: leakage rate λ, 1/s, ≥ 0: ḟ = γ s u_f − λ (f − f(0)),
    /// σ̇ = η s² − λ (σ − σ(0)). `fsmc.leakage_per_s`, default 0.01.
    pub leakage_per_s: f64,
    /// Bounded law: no adaptation of row i while |s_i| < dead zone, rad/s,
    /// ≥ 0. `fsmc.dead_zone_rad_s`, default 0.
    pub dead_zone_rad_s: f64,
    /// Bounded law: hold row i's gains while joint i saturates.
    /// `fsmc.freeze_on_saturation`, default true.
    pub freeze_on_saturation: bool,
}

impl Default for FsmcParams {
    fn default() -> Self {
        Self {
            c: [10.0; 3],
            a: [1.0; 3],
            eta: [16.0; 3],
            gamma: [[10.0, 1.0, 1.0], [1.0, 10.0, 1.0], [1.0, 1.0, 10.0]],
            fuzzy_phi_rad_s: 0.5_f64.to_radians(),
            f_initial: [[0.0; 3]; 3],
            sigma_initial: [0.0; 3],
            adaptation: AdaptationLaw::Paper,
            f_max_nm: 0.15,
            sigma_max: 1.0,
            leakage_per_s: 0.01,
            dead_zone_rad_s: 0.0,
            freeze_on_saturation: true,
        }
    }
}

impl Table for FsmcParams {
    fn fields(&mut self) -> Vec<Field<'_>> {
        vec![
            Field::new(
                "fsmc.c",
                &mut self.c,
                "1/s",
                Rule::Positive,
                "sliding surface slope c per joint axis (azimuth, roll, pitch), Eq. (20)",
            ),
            Field::new(
                "fsmc.a",
                &mut self.a,
                "N·m·s/rad",
                Rule::Positive,
                "fixed output gain a per joint axis, u_o = (a + sigma) s, Eq. (25)",
            ),
            Field::new(
                "fsmc.eta",
                &mut self.eta,
                "N·m·s²/rad³",
                Rule::NonNegative,
                "sigma adaptation rate eta per joint axis, sigma_dot = eta s², Eq. (30)",
            ),
            Field::new(
                "fsmc.gamma",
                &mut self.gamma,
                "N·m/rad",
                Rule::NonNegative,
                "f adaptation rates gamma, f_dot = gamma s u_f, Eq. (29): 3x3 row-major (row: surface s_i, column: fuzzy output u_f,j)",
            ),
            Field::new(
                "fsmc.fuzzy_phi_rad_s",
                &mut self.fuzzy_phi_rad_s,
                "rad/s",
                Rule::Positive,
                "fuzzy partition half-width phi on s",
            ),
            Field::new(
                "fsmc.f_initial",
                &mut self.f_initial,
                "N·m",
                Rule::Finite,
                "initial coupling factors f(0), 3x3 row-major",
            ),
            Field::new(
                "fsmc.sigma_initial",
                &mut self.sigma_initial,
                "N·m·s/rad",
                Rule::NonNegative,
                "initial sigma(0) per joint axis",
            ),
            Field::new(
                "fsmc.adaptation",
                &mut self.adaptation,
                "",
                Rule::None,
                "adaptation law: bounded (dead zone, leakage, projection, anti-windup) | paper (Eqs. 29, 30 exactly)",
            ),
            Field::new(
                "fsmc.f_max_nm",
                &mut self.f_max_nm,
                "N·m",
                Rule::Positive,
                "bounded law: bound on each row's sum of |f_ij| (the fuzzy torque per axis, |u_c,i| <= f_max)",
            ),
            Field::new(
                "fsmc.sigma_max",
                &mut self.sigma_max,
                "N·m·s/rad",
                Rule::NonNegative,
                "bounded law: projection bound on sigma_i",
            ),
            Field::new(
                "fsmc.leakage_per_s",
                &mut self.leakage_per_s,
                "1/s",
                Rule::NonNegative,
                "bounded law: leakage towards the initial gains",
            ),
            Field::new(
                "fsmc.dead_zone_rad_s",
                &mut self.dead_zone_rad_s,
                "rad/s",
                Rule::NonNegative,
                "bounded law: no adaptation while |s_i| is below this",
            ),
            Field::new(
                "fsmc.freeze_on_saturation",
                &mut self.freeze_on_saturation,
                "",
                Rule::None,
                "bounded law: hold an axis's gains while its effort saturates",
            ),
        ]
    }

    fn check(&self) -> Result<(), ParamError> {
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
            map_and_saturate(t, input.torque_map.as_ref(), &self.effort_limit_nm);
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
mod tests {
    use super::*;
    use crate::control::Reference;
    use crate::params::{ParamValue, Parameters};

    const DT: f64 = 1e-3;

    fn input(rate: [f64; 3]) -> ControlInput {
        ControlInput { rate_rad_s: rate, ..ControlInput::default() }
    }

    #[test]
    fn first_step_matches_the_paper_equations_by_hand() {
        let mut c = Fsmc::new(FsmcParams::default(), [1.0; 3]);
        let w = [0.02, -0.01, 0.005];
        let r = *c.step(&input(w), DT).unwrap();
        for i in 0..3 {
            let e = DT * w[i];
            let s = w[i] + 10.0 * e;
            assert!((r.s[i] - s).abs() < 1e-15);
            // f = σ = 0 at start: T = −a s.
            assert!((r.effort_nm[i] + s).abs() < 1e-15);
        }
    }

    #[test]
    fn positive_rate_error_gives_negative_torque() {
        let mut c = Fsmc::new(FsmcParams::default(), [1.0; 3]);
        let r = *c.step(&input([0.1, 0.1, 0.1]), DT).unwrap();
        assert!(r.effort_nm.iter().all(|&t| t < 0.0));
    }

    #[test]
    fn sigma_grows_by_eta_s_squared() {
        let mut c = Fsmc::new(FsmcParams::default(), [1.0; 3]);
        let r = *c.step(&input([0.1, 0.0, 0.0]), DT).unwrap();
        assert!((c.sigma()[0] - DT * 16.0 * r.s[0] * r.s[0]).abs() < 1e-15);
        assert_eq!(c.sigma()[1], 0.0);
    }

    #[test]
    fn f_adapts_with_gamma_s_i_uf_j() {
        let mut c = Fsmc::new(FsmcParams::default(), [1.0; 3]);
        let r = *c.step(&input([0.1, -0.1, 0.0]), DT).unwrap();
        let f = c.f();
        // s_0 > 0, u_f0 > 0: f_00 grows; s_0 > 0, u_f1 < 0: f_01 shrinks.
        assert!((f[0][0] - DT * 10.0 * r.s[0] * r.u_f[0]).abs() < 1e-15 && f[0][0] > 0.0);
        assert!((f[0][1] - DT * 1.0 * r.s[0] * r.u_f[1]).abs() < 1e-15 && f[0][1] < 0.0);
        assert!(f[1][1] > 0.0);
    }

    #[test]
    fn coupling_term_is_f_times_fuzzy_output() {
        let mut c = Fsmc::new(FsmcParams::default(), [1.0; 3]);
        c.step(&input([0.1, -0.2, 0.3]), DT).unwrap();
        let r = *c.step(&input([0.1, -0.2, 0.3]), DT).unwrap();
        for i in 0..3 {
            let uc: f64 = (0..3).map(|j| r.f[i][j] * r.u_f[j]).sum();
            assert!((r.u_c[i] - uc).abs() < 1e-15);
            assert!((r.effort_unsaturated_nm[i] + (1.0 + r.sigma[i]) * r.s[i] + uc).abs() < 1e-15);
        }
    }

    #[test]
    fn effort_is_clamped_and_flagged() {
        let mut c = Fsmc::new(FsmcParams::default(), [0.5, 1.0, 1.0]);
        let r = *c.step(&input([2.0, 0.0, 0.0]), DT).unwrap();
        assert_eq!(r.effort_nm[0], -0.5);
        assert_eq!(r.saturated, [true, false, false]);
    }

    #[test]
    fn zero_dt_repeats_the_last_output_without_advancing() {
        let mut c = Fsmc::new(FsmcParams::default(), [1.0; 3]);
        let a = *c.step(&input([0.1, 0.0, 0.0]), DT).unwrap();
        let f = c.f();
        let b = *c.step(&input([0.5, 0.5, 0.5]), 0.0).unwrap();
        assert_eq!(a, b);
        assert_eq!(f, c.f());
    }

    #[test]
    fn non_finite_input_is_refused_and_state_kept() {
        let mut c = Fsmc::new(FsmcParams::default(), [1.0; 3]);
        c.step(&input([0.1, 0.0, 0.0]), DT).unwrap();
        let before = (c.f(), c.sigma());
        let err = c.step(&input([0.1, f64::NAN, 0.0]), DT).unwrap_err();
        assert!(matches!(err, ControlError::NonFinite { index: 1, .. }));
        assert!(c.step(&input([0.0; 3]), -1e-3).is_err());
        assert_eq!(before, (c.f(), c.sigma()));
    }

    #[test]
    fn frozen_adaptation_holds_the_gains() {
        let mut c = Fsmc::new(FsmcParams::default(), [1.0; 3]);
        let inp = ControlInput { freeze_adaptation: true, ..input([0.1, 0.1, 0.1]) };
        c.step(&inp, DT).unwrap();
        assert_eq!(c.f(), [[0.0; 3]; 3]);
        assert_eq!(c.sigma(), [0.0; 3]);
    }

    #[test]
    fn bounded_law_projects_onto_its_bounds() {
        let p = FsmcParams {
            adaptation: AdaptationLaw::Bounded,
            f_max_nm: 0.01,
            sigma_max: 0.02,
            freeze_on_saturation: false,
            ..FsmcParams::default()
        };
        let mut c = Fsmc::new(p, [1.0; 3]);
        for _ in 0..2000 {
            c.step(&input([0.5, -0.5, 0.5]), DT).unwrap();
        }
        assert!(c.f().iter().all(|row| row.iter().map(|x| x.abs()).sum::<f64>() <= 0.01 + 1e-15), "{:?}", c.f());
        assert!(c.sigma().iter().all(|&x| (0.0..=0.02).contains(&x)));
        assert!((c.f()[0][0] - 0.01).abs() < 1e-12, "the bound is reached by the diagonal: {:?}", c.f());
    }

    #[test]
    fn l1_projection_shrinks_every_entry_alike_onto_the_ball() {
        let mut v = [0.3, 0.2, -0.1];
        project_l1(&mut v, 0.3);
        assert!(v.iter().zip([0.2, 0.1, 0.0]).all(|(a, b)| (a - b).abs() < 1e-15), "{v:?}");
        let mut v = [-0.4, 0.1, 0.1];
        project_l1(&mut v, 0.3);
        assert!(v.iter().zip([-0.3, 0.0, 0.0]).all(|(a, b)| (a - b).abs() < 1e-15), "{v:?}");
        let mut inside = [0.1, -0.1, 0.05];
        project_l1(&mut inside, 0.3);
        assert_eq!(inside, [0.1, -0.1, 0.05]);
    }

    #[test]
    fn surfaces_moving_together_do_not_add_up_the_fuzzy_torque() {
        // All three surfaces of one sign (a common disturbance): every f_ij
        // grows; per entry they would all reach f_max and each axis would
        // see 3 f_max of fuzzy torque. The row bound keeps |u_c,i| <= f_max.
        let p = FsmcParams { adaptation: AdaptationLaw::Bounded, freeze_on_saturation: false, ..FsmcParams::default() };
        let mut c = Fsmc::new(p, [10.0; 3]);
        let mut last = StepReport::default();
        for _ in 0..20_000 {
            last = *c.step(&input([0.05, 0.05, 0.05]), DT).unwrap();
        }
        for (i, row) in c.f().iter().enumerate() {
            let l1: f64 = row.iter().map(|x| x.abs()).sum();
            assert!(l1 <= 0.15 + 1e-12 && l1 > 0.149, "row {i}: {row:?}");
            assert!(row[i] > 0.1, "the diagonal keeps most of the bound: {row:?}");
            assert!(last.u_c[i].abs() <= 0.15 + 1e-12, "u_c {:?}", last.u_c);
        }
    }

    #[test]
    fn an_initial_f_row_over_the_bound_is_refused_by_row() {
        let p = FsmcParams {
            adaptation: AdaptationLaw::Bounded,
            f_initial: [[0.0; 3], [0.1, 0.1, 0.0], [0.0; 3]],
            ..FsmcParams::default()
        };
        let msg = p.validate().unwrap_err().to_string();
        assert!(msg.contains("fsmc.f_initial[3..6]") && msg.contains("0.2") && msg.contains("0.15"), "{msg}");
        let p = FsmcParams { f_initial: [[0.0; 3], [0.1, 0.1, 0.0], [0.0; 3]], ..FsmcParams::default() };
        assert!(p.validate().is_ok(), "the paper's law has no bound");
    }

    #[test]
    fn bounded_law_leaks_back_towards_initial_gains() {
        let p = FsmcParams { adaptation: AdaptationLaw::Bounded, leakage_per_s: 1.0, ..FsmcParams::default() };
        let mut c = Fsmc::new(p, [1.0; 3]);
        for _ in 0..200 {
            c.step(&input([0.05, 0.0, 0.0]), DT).unwrap();
        }
        let grown = c.f()[0][0];
        // Hold e at zero and ė at zero: s = 0, only leakage acts.
        c.reset();
        c.f[0][0] = grown;
        for _ in 0..1000 {
            c.step(&input([0.0; 3]), DT).unwrap();
        }
        assert!(c.f()[0][0] < 0.4 * grown, "{} vs {grown}", c.f()[0][0]);
    }

    #[test]
    fn bounded_law_freezes_a_saturated_axis_only() {
        let p = FsmcParams { adaptation: AdaptationLaw::Bounded, ..FsmcParams::default() };
        let mut c = Fsmc::new(p, [0.1, 1.0, 1.0]);
        let r = *c.step(&input([0.5, 0.05, 0.0]), DT).unwrap();
        assert_eq!(r.saturated, [true, false, false]);
        assert_eq!(c.f()[0], [0.0; 3]);
        assert_eq!(c.sigma()[0], 0.0);
        assert!(c.f()[1][1] > 0.0);
    }

    #[test]
    fn bounded_law_dead_zone_ignores_small_surfaces() {
        let p = FsmcParams {
            adaptation: AdaptationLaw::Bounded,
            dead_zone_rad_s: 0.01,
            leakage_per_s: 0.0,
            ..FsmcParams::default()
        };
        let mut c = Fsmc::new(p, [1.0; 3]);
        c.step(&input([0.001, 0.0, 0.0]), DT).unwrap();
        assert_eq!(c.f()[0][0], 0.0);
    }

    #[test]
    fn angle_reference_uses_the_given_attitude_error() {
        let mut c = Fsmc::new(FsmcParams::default(), [1.0; 3]);
        let inp = ControlInput {
            rate_rad_s: [0.0; 3],
            reference: Reference { rate_rad_s: [0.0; 3], angle_error_rad: Some([-0.1, 0.0, 0.0]) },
            ..ControlInput::default()
        };
        let r = *c.step(&inp, DT).unwrap();
        assert!((r.e[0] + 0.1).abs() < 1e-15);
        assert!(r.effort_nm[0] > 0.0, "drives towards the commanded angle");
    }

    #[test]
    fn reset_restores_initial_gains() {
        let mut c = Fsmc::new(FsmcParams::default(), [1.0; 3]);
        for _ in 0..10 {
            c.step(&input([0.3, 0.2, 0.1]), DT).unwrap();
        }
        c.reset();
        assert_eq!(c.f(), [[0.0; 3]; 3]);
        assert_eq!(c.sigma(), [0.0; 3]);
        let r = *c.step(&input([0.02, 0.0, 0.0]), DT).unwrap();
        assert!((r.e[0] - DT * 0.02).abs() < 1e-15);
    }

    #[test]
    fn validation_names_the_field_and_value() {
        let p = FsmcParams { c: [10.0, -1.0, 10.0], ..FsmcParams::default() };
        let msg = p.validate().unwrap_err().to_string();
        assert!(msg.contains("fsmc.c[1]") && msg.contains("-1"), "{msg}");
        let p = FsmcParams { fuzzy_phi_rad_s: f64::NAN, ..FsmcParams::default() };
        assert!(p.validate().unwrap_err().to_string().contains("fsmc.fuzzy_phi_rad_s"));
    }

    #[test]
    fn gamma_of_wrong_length_is_rejected() {
        let mut p = FsmcParams::default();
        let err = p.set_one("fsmc.gamma", &ParamValue::DoubleArray(vec![1.0; 8])).unwrap_err();
        assert!(matches!(err, ParamError::WrongLength { expected: 9, got: 8, .. }));
    }

    #[test]
    fn every_gain_and_the_state_message_state_their_units() {
        // σ adds to a in u_o = (a + σ) s: N·m·s/rad; σ̇ = η s²: η in
        // N·m·s²/rad³; ḟ = γ s u_f with f in N·m: γ in N·m/rad.
        let want = [
            ("fsmc.a", "N·m·s/rad"),
            ("fsmc.eta", "N·m·s²/rad³"),
            ("fsmc.gamma", "N·m/rad"),
            ("fsmc.sigma_initial", "N·m·s/rad"),
            ("fsmc.sigma_max", "N·m·s/rad"),
            ("fsmc.f_initial", "N·m"),
        ];
        let d = FsmcParams::default().describe();
        for (name, unit) in want {
            let p = d.iter().find(|p| p.name == name).unwrap();
            assert_eq!(p.meta.unit, unit, "{name}");
        }
        let msg = include_str!("../../../../msg/ControllerState.msg");
        for (field, unit) in [("float64[3] sigma ", "N·m·s/rad"), ("float64[9] f ", "N·m")] {
            let line = msg.lines().find(|l| l.starts_with(field)).unwrap();
            assert!(line.contains(unit), "msg/ControllerState.msg: {line:?} should name {unit}");
        }
    }
}
