//! Automatic tuning against the simulator, in-process: identification
//! accuracy, and the tuned gains on lighter and heavier gimbals from a
//! mistuned start (params/mistuned.yaml).

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::Path;

use gimbal_core::Axis;
use gimbal_core::control::{ControllerConfig, ControllerKind};
use gimbal_tools::experiment::Protocol;
use gimbal_tools::experiment::config::ExperimentConfig;
use gimbal_tools::tune::{self, ExcitationPlan, RuleInputs, rule};

fn fixture(name: &str) -> ExperimentConfig {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("params").join(name);
    ExperimentConfig::default().apply_file(&p).unwrap()
}

/// Identifies `plant` in process and applies the tuning rule on top of
/// `start`'s gains; also returns the simulated seconds.
fn tuned_gains(start: &ExperimentConfig, plant: &gimbal_plant::PlantParams) -> (rule::TunedGains, f64) {
    let sp = start.protocol.sim_params(plant, Axis::Azimuth);
    let (out, _) = tune::tune_inprocess(&sp, ExcitationPlan::default(), &mut |_, _| {}).unwrap();
    let inputs = RuleInputs {
        models: out.models,
        rate_hz: start.protocol.control_rate_hz,
        gyro_noise_rad_s: out.gyro_noise_rad_s,
        vibration: out.vibration,
    };
    (rule::derive_gains(&inputs, &start.controller.fsmc, &start.controller.pi), out.duration_s)
}

/// `start` with the parameter file `yaml` applied, through a file, as a user
/// would load it (`tag` names the scratch directory).
fn apply_yaml(start: &ExperimentConfig, tag: &str, yaml: &str) -> ExperimentConfig {
    let dir = std::env::temp_dir().join(format!("gimbal_tune_test_{}_{tag}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let y = dir.join("tuned.yaml");
    std::fs::write(&y, yaml).unwrap();
    let cfg = start.apply_file(&y).unwrap();
    let _ = std::fs::remove_dir_all(&dir);
    cfg
}

/// Tunes on the start file's plant with inertias × `scale`; returns the
/// tuned config, the plant and the simulated seconds.
fn tune_on(scale: f64, start: &ExperimentConfig) -> (ExperimentConfig, gimbal_plant::PlantParams, f64) {
    let plant = tune::scaled_inertia(&start.plant, scale);
    let (g, duration_s) = tuned_gains(start, &plant);
    let tuned = apply_yaml(start, &scale.to_string(), &rule::to_params_yaml(&g, "gimbal_controller", &[]));
    (tuned, plant, duration_s)
}

#[test]
fn tuned_gains_beat_pi_everywhere_on_half_and_double_inertia_from_a_mistuned_start() {
    let start = fixture("mistuned.yaml");
    assert_eq!(start.controller.fsmc.c, [2.0; 3], "the fixture is the mistuned start");
    for scale in [0.5, 2.0] {
        let (tuned, plant, sim_s) = tune_on(scale, &start);
        assert!(sim_s < 60.0, "tuning took {sim_s} s simulated");
        let v = tune::verify(&start.protocol, &plant, &tuned.controller, &start.controller).unwrap();
        let (n, of) = tune::fsmc_below_pi(&v.tuned.0, &v.tuned.1);
        assert_eq!((n, of), (18, 18), "inertia x{scale}: FSMC below PI on {n} of {of}");
    }
}

#[test]
fn tuned_tracking_on_the_reference_plant_is_within_15_percent_of_the_reference_gains() {
    let reference = fixture("default.yaml");
    let (tuned, plant, _) = tune_on(1.0, &fixture("mistuned.yaml"));
    let v = tune::verify(&reference.protocol, &plant, &tuned.controller, &reference.controller).unwrap();
    let (t, r) = (tune::tracking_iae(&v.tuned.1), tune::tracking_iae(&v.starting.1));
    for i in 0..3 {
        assert!(t[i] <= 1.15 * r[i], "experiment {i}: tuned FSMC IAE {} vs reference {}", t[i], r[i]);
    }
}

#[test]
fn identification_with_gyro_noise_stays_close() {
    let mut sp = Protocol::default().sim_params(&gimbal_plant::PlantParams::default(), Axis::Azimuth);
    sp.gyro_noise_rad_s = 0.1_f64.to_radians();
    let (out, _) = tune::tune_inprocess(&sp, ExcitationPlan::default(), &mut |_, _| {}).unwrap();
    let truth = tune::true_models(&sp.plant);
    for i in 0..3 {
        let e = (out.models[i].inertia_kg_m2 / truth[i].inertia_kg_m2 - 1.0).abs();
        assert!(e < 0.05, "joint {i}: inertia error {e}");
    }
    for n in out.gyro_noise_rad_s {
        assert!((n / 0.1_f64.to_radians() - 1.0).abs() < 0.1, "noise estimate {n}");
    }
}

/// Isolation in dB per (controller, frequency): x, y, z.
fn isolation_db(cfg: &ExperimentConfig, friction: Option<f64>) -> Vec<(ControllerKind, f64, [f64; 3])> {
    use gimbal_tools::experiment::isolation::{IsolationPlan, log_spaced, run_isolation};
    let mut protocol = cfg.protocol.clone();
    protocol.feedforward.friction.enabled = friction.is_some();
    let k = friction.unwrap_or(1.0);
    let f = &mut protocol.feedforward.friction;
    f.viscous_nm_s_per_rad = f.viscous_nm_s_per_rad.map(|x| x * k);
    f.coulomb_nm = f.coulomb_nm.map(|x| x * k);
    let configs: Vec<ControllerConfig> =
        ControllerKind::ALL.iter().map(|&kind| ControllerConfig { kind, ..cfg.controller.clone() }).collect();
    let plan = IsolationPlan { freqs_hz: log_spaced(0.2, 5.0, 3), ..IsolationPlan::default() };
    run_isolation(&protocol, &cfg.plant, &configs, &plan, &mut |_| {})
        .unwrap()
        .into_iter()
        .map(|p| (p.controller, p.freq_hz, p.isolation_db))
        .collect()
}

#[test]
fn friction_feedforward_identified_by_the_tuner_deepens_isolation_and_tolerates_30_percent_error() {
    // Identify on the simulator, write the file as gimbal_tune does, and
    // load only its feed-forward section on top of the experiment's gains.
    let start = ExperimentConfig::default();
    let (g, _) = tuned_gains(&start, &start.plant);
    let yaml = rule::to_params_yaml(&g, "/**/gimbal_controller", &[]);
    assert!(yaml.contains("/**/gimbal_controller:\n  ros__parameters:\n"), "{yaml}");
    let ff = &yaml[yaml.find("    feedforward:").unwrap()..];
    let cfg = apply_yaml(&start, "friction", &format!("/**/gimbal_controller:\n  ros__parameters:\n{ff}"));
    let fr = &cfg.protocol.feedforward.friction;
    for i in 0..3 {
        assert!((fr.viscous_nm_s_per_rad[i] / cfg.plant.viscous_friction_nm_s_per_rad[i] - 1.0).abs() < 0.05, "{fr:?}");
        assert!((fr.coulomb_nm[i] / cfg.plant.coulomb_friction_nm[i] - 1.0).abs() < 0.05, "{fr:?}");
    }
    let without = isolation_db(&cfg, None);
    let with = isolation_db(&cfg, Some(1.0));
    for ((kind, f, off), (_, _, on)) in without.iter().zip(&with) {
        let gain: Vec<f64> = (0..3).map(|a| off[a] - on[a]).collect();
        eprintln!("{kind:?} {f:.1} Hz: without {off:.2?} dB, with {on:.2?} dB: {gain:.1?} dB deeper");
        // PI: at least 15 dB deeper everywhere. The FSMC with the paper's
        // a = 1: at least 6 dB at 1 and 5 Hz; at 0.2 Hz its own floor (not
        // friction) limits it, which a stiffer a removes (below).
        let need = match (kind, *f < 0.5) {
            (ControllerKind::Pi, _) => 15.0,
            (ControllerKind::Fsmc, false) => 6.0,
            (ControllerKind::Fsmc, true) => -0.5,
        };
        assert!(gain.iter().all(|&d| d >= need), "{kind:?} at {f} Hz: {gain:?} dB deeper, need {need}");
    }
    for k in [0.7, 1.3] {
        for ((kind, f, off), (_, _, on)) in without.iter().zip(&isolation_db(&cfg, Some(k))) {
            eprintln!("friction x{k}: {kind:?} {f:.1} Hz: {on:.2?} dB (without {off:.2?})");
            assert!((0..3).all(|a| on[a] <= off[a]), "friction x{k}: {kind:?} at {f} Hz shallower: {on:?} vs {off:?}");
        }
    }
    // What the FSMC needs under feed-forward: a stiffer fixed gain. With
    // a = 10 N·m·s/rad (the shipped a = 1 is the paper's) its own floor drops
    // and the feed-forward deepens it at least 6 dB at 0.2 Hz too, without
    // ever making it shallower with the friction 30 % off.
    let mut stiff = cfg.clone();
    stiff.controller.fsmc.a = [10.0; 3];
    let fsmc = |v: Vec<(ControllerKind, f64, [f64; 3])>| -> Vec<(f64, [f64; 3])> {
        v.into_iter().filter(|p| p.0 == ControllerKind::Fsmc).map(|p| (p.1, p.2)).collect()
    };
    let without = fsmc(isolation_db(&stiff, None));
    for k in [1.0, 0.7, 1.3] {
        for ((f, off), (_, on)) in without.iter().zip(fsmc(isolation_db(&stiff, Some(k)))) {
            let gain: Vec<f64> = (0..3).map(|a| off[a] - on[a]).collect();
            eprintln!(
                "FSMC a = 10, friction x{k}, {f:.1} Hz: without {off:.2?} dB, with {on:.2?} dB: {gain:.1?} dB deeper"
            );
            let need = if k == 1.0 { 6.0 } else { 0.0 };
            assert!(
                gain.iter().all(|&d| d >= need),
                "FSMC a = 10, friction x{k}, {f} Hz: {gain:?} dB deeper, need {need}"
            );
        }
    }
}
