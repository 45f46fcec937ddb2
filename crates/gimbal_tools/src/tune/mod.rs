//! Automatic tuning, as `gimbal_tune` runs it: a safe excitation on each
//! joint in turn ([`excitation`]), identification of each axis' inertia,
//! viscous and Coulomb friction by least squares from the joint encoders
//! and the gyro ([`identify`]), and the gains from the identified model by a
//! documented rule ([`rule`]; docs/tuning.md derives it).
//!
//! Pure code like the controller: the [`Tuner`] takes one sample at a time
//! and answers with the effort to apply, so the same object runs against
//! the in-process simulator, against `gimbal_sim` over ROS 2, or against
//! hardware.

pub mod excitation;
pub mod identify;
pub mod rule;

pub use excitation::{ExcitationPlan, Phase};
pub use identify::{JointModel, Record, identify_joint};
pub use rule::{RuleInputs, TunedGains, VibrationPeak, derive_gains};

/// Why tuning stopped or could not start.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TuneError {
    /// A setting is out of range.
    #[error("{field} = {value}: {reason}")]
    Invalid {
        /// Which setting.
        field: &'static str,
        /// The value as given.
        value: String,
        /// What is wrong.
        reason: &'static str,
    },
    /// The excitation left its budget: the run was stopped (zero torque on
    /// the excited joint) before anything was identified.
    #[error("joint {joint}: {what} = {value:.4} beyond the budget {limit:.4} at t = {t_s:.3} s; excitation stopped")]
    Budget {
        /// The joint (azimuth, roll, pitch).
        joint: &'static str,
        /// What went out of budget (`angle_rad`).
        what: &'static str,
        /// The value.
        value: f64,
        /// The budget.
        limit: f64,
        /// When, s since the tuning run started.
        t_s: f64,
    },
    /// The recorded data cannot identify a model.
    #[error("joint {joint}: identification failed: {reason}")]
    Identification {
        /// The joint.
        joint: &'static str,
        /// Why.
        reason: String,
    },
    /// The simulator refused its parameters or diverged (in-process runs).
    #[error("simulator: {0}")]
    Sim(String),
    /// A sample was refused (not finite).
    #[error("sample at t = {t_s} s: {field} is not finite")]
    BadSample {
        /// Time, s.
        t_s: f64,
        /// Which field.
        field: &'static str,
    },
}

/// Joint names in joint order.
pub const JOINT_NAMES: [&str; 3] = ["azimuth", "roll", "pitch"];

/// One sample as the tuner sees it: joint encoders and the gyro.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TunerSample {
    /// Time since the tuning run started, s.
    pub t_s: f64,
    /// Joint angles (azimuth, roll, pitch), rad.
    pub joint_position_rad: [f64; 3],
    /// Joint rates (azimuth, roll, pitch), rad/s.
    pub joint_velocity_rad_s: [f64; 3],
    /// Gyro (payload x, y, z), rad/s.
    pub gyro_rad_s: [f64; 3],
}

/// What the tuner found.
#[derive(Debug, Clone, PartialEq)]
pub struct TuneOutcome {
    /// Identified model per joint (azimuth, roll, pitch).
    pub models: [JointModel; 3],
    /// Gyro white-noise RMS per gyro axis (x, y, z) measured while holding, rad/s.
    pub gyro_noise_rad_s: [f64; 3],
    /// The strongest vibration line per gyro axis (x, y, z), if one stands out.
    pub vibration: [Option<VibrationPeak>; 3],
    /// Largest |torque| commanded, N·m, and largest joint excursion, rad.
    pub peak_torque_nm: f64,
    /// Largest joint excursion from the start angles, rad.
    pub peak_excursion_rad: f64,
    /// Simulated (or wall) time the run took, s.
    pub duration_s: f64,
}

/// The tuning run: feed it samples ([`Tuner::step`]), apply the effort it
/// answers, until [`Tuner::done`]; then [`Tuner::finish`].
#[derive(Debug, Clone)]
pub struct Tuner {
    plan: ExcitationPlan,
    sample_rate_hz: f64,
    q0: Option<[f64; 3]>,
    records: Vec<Record>,
    pending: Option<(TunerSample, [f64; 3])>,
    peak_torque_nm: f64,
    peak_excursion_rad: f64,
    last_t_s: f64,
    error: Option<TuneError>,
}

impl Tuner {
    /// A tuner for samples at `sample_rate_hz`.
    ///
    /// # Errors
    /// [`TuneError::Invalid`] for a bad plan or rate.
    pub fn new(plan: ExcitationPlan, sample_rate_hz: f64) -> Result<Self, TuneError> {
        plan.validate()?;
        if !(sample_rate_hz.is_finite() && sample_rate_hz >= 100.0) {
            return Err(TuneError::Invalid {
                field: "rate_hz",
                value: sample_rate_hz.to_string(),
                reason: "must be finite and >= 100",
            });
        }
        let n = (plan.total_s() * sample_rate_hz) as usize + 16;
        Ok(Self {
            plan,
            sample_rate_hz,
            q0: None,
            records: Vec::with_capacity(n),
            pending: None,
            peak_torque_nm: 0.0,
            peak_excursion_rad: 0.0,
            last_t_s: 0.0,
            error: None,
        })
    }

    /// The plan.
    #[must_use]
    pub fn plan(&self) -> &ExcitationPlan {
        &self.plan
    }

    /// Whether the excitation is over (or was stopped).
    #[must_use]
    pub fn done(&self) -> bool {
        self.error.is_some() || self.last_t_s >= self.plan.total_s()
    }

    /// The phase at `t_s`.
    #[must_use]
    pub fn phase(&self, t_s: f64) -> Phase {
        self.plan.phase_at(t_s)
    }

    /// One sample in, the effort (joint order, N·m) to apply until the next
    /// sample out. After a budget violation or a bad sample, zero effort.
    pub fn step(&mut self, s: &TunerSample) -> [f64; 3] {
        if self.error.is_some() {
            return [0.0; 3];
        }
        let fields = [
            ("t_s", [s.t_s; 3]),
            ("joint_position_rad", s.joint_position_rad),
            ("joint_velocity_rad_s", s.joint_velocity_rad_s),
            ("gyro_rad_s", s.gyro_rad_s),
        ];
        for (field, v) in fields {
            if v.iter().any(|x| !x.is_finite()) {
                self.error = Some(TuneError::BadSample { t_s: s.t_s, field });
                return [0.0; 3];
            }
        }
        self.last_t_s = s.t_s;
        let q0 = *self.q0.get_or_insert(s.joint_position_rad);
        for i in 0..3 {
            let d = (s.joint_position_rad[i] - q0[i]).abs();
            self.peak_excursion_rad = self.peak_excursion_rad.max(d);
            if d > self.plan.angle_budget_rad {
                self.error = Some(TuneError::Budget {
                    joint: JOINT_NAMES[i],
                    what: "angle_rad",
                    value: d,
                    limit: self.plan.angle_budget_rad,
                    t_s: s.t_s,
                });
                return [0.0; 3];
            }
        }
        // The previous sample's torque acted over [t_prev, t_now): record it
        // with both ends, as the integral identification needs.
        if let Some((prev, tau)) = self.pending.take() {
            self.records.push(Record {
                t_s: prev.t_s,
                q_rad: prev.joint_position_rad,
                qd_rad_s: prev.joint_velocity_rad_s,
                gyro_joint_rad_s: gimbal_core::control::axes::payload_to_joint(prev.gyro_rad_s),
                tau_nm: tau,
                phase: self.plan.phase_at(prev.t_s),
            });
        }
        let tau = self.plan.effort(s.t_s, &s.joint_position_rad, &q0, &s.joint_velocity_rad_s);
        self.peak_torque_nm = tau.iter().fold(self.peak_torque_nm, |m, x| m.max(x.abs()));
        self.pending = Some((*s, tau));
        tau
    }

    /// Why the run stopped early, if it did.
    #[must_use]
    pub fn error(&self) -> Option<&TuneError> {
        self.error.as_ref()
    }

    /// The samples recorded so far.
    #[must_use]
    pub fn records(&self) -> &[Record] {
        &self.records
    }

    /// Identifies the three joints and measures the gyro noise and vibration.
    ///
    /// # Errors
    /// The run's [`TuneError`] if it was stopped; [`TuneError::Identification`]
    /// when a joint's data do not determine its model.
    pub fn finish(&self) -> Result<TuneOutcome, TuneError> {
        if let Some(e) = &self.error {
            return Err(e.clone());
        }
        let dt = 1.0 / self.sample_rate_hz;
        let mut models = Vec::with_capacity(3);
        for j in 0..3 {
            models.push(identify_joint(&self.records, j, dt, self.plan.window_samples)?);
        }
        let quiet: Vec<&Record> = self.records.iter().filter(|r| r.phase == Phase::Quiet).collect();
        let mut noise = [0.0; 3];
        let mut vibration = [None; 3];
        for axis in 0..3 {
            // Gyro x, y, z = joint-order indices 1, 2, 0.
            let ji = [1, 2, 0][axis];
            let g: Vec<f64> = quiet.iter().map(|r| r.gyro_joint_rad_s[ji]).collect();
            let (sigma, peak) = identify::noise_and_vibration(&g, self.sample_rate_hz);
            noise[axis] = sigma;
            vibration[axis] = peak;
        }
        let models: [JointModel; 3] = [models[0], models[1], models[2]];
        Ok(TuneOutcome {
            models,
            gyro_noise_rad_s: noise,
            vibration,
            peak_torque_nm: self.peak_torque_nm,
            peak_excursion_rad: self.peak_excursion_rad,
            duration_s: self.last_t_s,
        })
    }
}

/// Runs the tuning in-process against the simulator with `sim` (its
/// scenario's base motion and sensors as given; the duration and command
/// are set for the run), one sample per control period as over ROS 2.
/// `progress` sees (phase, time) at every phase change.
///
/// # Errors
/// [`TuneError`] from the plan, the simulator or the identification.
pub fn tune_inprocess(
    sim: &gimbal_plant::SimNodeParams,
    plan: ExcitationPlan,
    progress: &mut dyn FnMut(Phase, f64),
) -> Result<(TuneOutcome, Vec<Record>), TuneError> {
    let mut sp = sim.clone();
    sp.scenario.command_axis = None;
    sp.scenario.duration_s = plan.total_s() + 2.0 / sp.rate_hz;
    sp.mode = gimbal_plant::runtime::SimMode::Lockstep;
    let mut rt = gimbal_plant::SimRuntime::new(sp.clone()).map_err(|e| TuneError::Sim(e.to_string()))?;
    let mut tuner = Tuner::new(plan, sp.rate_hz)?;
    let mut last_phase = None;
    while !rt.done() && !tuner.done() {
        let s = *rt.sample();
        let m = &s.measurement;
        let ts = TunerSample {
            t_s: s.truth.t_s,
            joint_position_rad: m.joint_position_rad,
            joint_velocity_rad_s: m.joint_velocity_rad_s,
            gyro_rad_s: m.gyro_rad_s,
        };
        let phase = tuner.phase(ts.t_s);
        if last_phase != Some(phase) {
            progress(phase, ts.t_s);
            last_phase = Some(phase);
        }
        let tau = tuner.step(&ts);
        rt.advance(tau).map_err(|e| TuneError::Sim(e.to_string()))?;
    }
    let out = tuner.finish()?;
    Ok((out, tuner.records().to_vec()))
}

/// The simulator's own joint inertias at zero joint angles (the diagonal of
/// M(0)) and its friction, joint order: what identification should find.
#[must_use]
pub fn true_models(plant: &gimbal_plant::PlantParams) -> [JointModel; 3] {
    let (a, r, e) = (&plant.inertia_azimuth_kg_m2, &plant.inertia_roll_kg_m2, &plant.inertia_pitch_kg_m2);
    let j = [a[2] + r[2] + e[2], r[0] + e[0], e[1]];
    std::array::from_fn(|i| JointModel {
        inertia_kg_m2: j[i],
        viscous_nm_s_per_rad: plant.viscous_friction_nm_s_per_rad[i],
        coulomb_nm: plant.coulomb_friction_nm[i],
        residual_rms_nm: 0.0,
        windows: 0,
        delay_samples: 0,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use gimbal_plant::PlantParams;
    use gimbal_plant::SimNodeParams;

    fn rel(a: f64, b: f64) -> f64 {
        (a / b - 1.0).abs()
    }

    #[test]
    fn true_models_are_the_mass_matrix_diagonal_at_zero() {
        let p = PlantParams::default();
        let plant = gimbal_plant::Plant::new(p.clone()).unwrap();
        let m = plant.mass_matrix(&nalgebra::Vector3::zeros());
        let t = true_models(&p);
        for i in 0..3 {
            assert!((m[(i, i)] - t[i].inertia_kg_m2).abs() < 1e-12);
        }
    }

    #[test]
    fn identifies_the_simulator_on_a_moving_base_noise_free() {
        let sim = SimNodeParams::default();
        let (out, _) = tune_inprocess(&sim, ExcitationPlan::default(), &mut |_, _| {}).unwrap();
        let truth = true_models(&sim.plant);
        for i in 0..3 {
            let (m, t) = (&out.models[i], &truth[i]);
            assert!(rel(m.inertia_kg_m2, t.inertia_kg_m2) < 0.05, "{i}: {m:?} vs {t:?}");
            assert!(rel(m.viscous_nm_s_per_rad, t.viscous_nm_s_per_rad) < 0.10, "{i}: {m:?} vs {t:?}");
            assert!(rel(m.coulomb_nm, t.coulomb_nm) < 0.10, "{i}: {m:?} vs {t:?}");
        }
        assert!(out.peak_torque_nm <= ExcitationPlan::default().torque_budget_nm + 1e-12);
        assert!(out.vibration.iter().all(Option::is_none), "{:?}", out.vibration);
    }

    #[test]
    fn a_tight_angle_budget_stops_the_run_with_zero_torque() {
        let plan = ExcitationPlan { angle_budget_rad: 0.2_f64.to_radians(), ..ExcitationPlan::default() };
        let e = tune_inprocess(&SimNodeParams::default(), plan, &mut |_, _| {}).unwrap_err();
        assert!(matches!(e, TuneError::Budget { what: "angle_rad", .. }), "{e}");
    }
}

/// The paper's experiment on one plant with two controller settings: how
/// the tuned gains compare with the starting ones.
#[derive(Debug, Clone, PartialEq)]
pub struct Verification {
    /// PI and FSMC with the tuned gains.
    pub tuned: (crate::experiment::RunResult, crate::experiment::RunResult),
    /// PI and FSMC with the starting gains.
    pub starting: (crate::experiment::RunResult, crate::experiment::RunResult),
}

/// (entries where FSMC is below PI, entries) over IAE and ISE of Tables 1 and 2.
#[must_use]
pub fn fsmc_below_pi(pi: &crate::experiment::RunResult, fsmc: &crate::experiment::RunResult) -> (usize, usize) {
    let e = crate::experiment::report::entries(pi, fsmc);
    let n = e.iter().map(|x| usize::from(x.fsmc.iae < x.pi.iae) + usize::from(x.fsmc.ise < x.pi.ise)).sum();
    (n, 2 * e.len())
}

/// Tracking IAE per experiment (the protocol's order), °/s·s.
#[must_use]
pub fn tracking_iae(r: &crate::experiment::RunResult) -> Vec<f64> {
    r.experiments.iter().map(|e| e.tracking.iae).collect()
}

/// Runs the paper's experiment on `plant` with `tuned` and `starting` (both controllers each).
///
/// # Errors
/// [`TuneError::Sim`] if a run fails.
pub fn verify(
    protocol: &crate::experiment::Protocol,
    plant: &gimbal_plant::PlantParams,
    tuned: &gimbal_core::control::ControllerConfig,
    starting: &gimbal_core::control::ControllerConfig,
) -> Result<Verification, TuneError> {
    use gimbal_core::control::{ControllerConfig, ControllerKind};
    let both = |c: &ControllerConfig| -> Result<_, TuneError> {
        let go = |kind| {
            crate::experiment::run_inprocess(protocol, plant, &ControllerConfig { kind, ..c.clone() }, &mut |_, _| {})
                .map_err(|e| TuneError::Sim(e.to_string()))
        };
        Ok((go(ControllerKind::Pi)?, go(ControllerKind::Fsmc)?))
    };
    Ok(Verification { tuned: both(tuned)?, starting: both(starting)? })
}

/// The inertias of `p` scaled by `k` (a heavier or lighter gimbal).
#[must_use]
pub fn scaled_inertia(p: &gimbal_plant::PlantParams, k: f64) -> gimbal_plant::PlantParams {
    let mut p = p.clone();
    for a in [&mut p.inertia_azimuth_kg_m2, &mut p.inertia_roll_kg_m2, &mut p.inertia_pitch_kg_m2] {
        for x in a.iter_mut() {
            *x *= k;
        }
    }
    p
}
