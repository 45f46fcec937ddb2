//! Automatic tuning against the simulator, in-process: identification
//! accuracy, and the tuned gains on lighter and heavier gimbals from a
//! mistuned start (params/mistuned.yaml).

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::Path;

use gimbal_core::Axis;
use gimbal_tools::experiment::Protocol;
use gimbal_tools::experiment::config::ExperimentConfig;
use gimbal_tools::tune::{self, ExcitationPlan, RuleInputs, rule};

fn fixture(name: &str) -> ExperimentConfig {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("params").join(name);
    ExperimentConfig::default().apply_file(&p).unwrap()
}

/// Tunes on the start file's plant with inertias × `scale`; returns the
/// start config, the tuned config, the plant and the simulated seconds.
fn tune_on(scale: f64, start: &ExperimentConfig) -> (ExperimentConfig, gimbal_plant::PlantParams, f64) {
    let plant = tune::scaled_inertia(&start.plant, scale);
    let sp = start.protocol.sim_params(&plant, Axis::Azimuth);
    let (out, _) = tune::tune_inprocess(&sp, ExcitationPlan::default(), &mut |_, _| {}).unwrap();
    let inputs = RuleInputs {
        models: out.models,
        rate_hz: start.protocol.control_rate_hz,
        gyro_noise_rad_s: out.gyro_noise_rad_s,
        vibration: out.vibration,
    };
    let g = rule::derive_gains(&inputs, &start.controller.fsmc, &start.controller.pi);
    // Through the YAML, as a user would load it.
    let dir = std::env::temp_dir().join(format!("gimbal_tune_test_{}_{scale}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let y = dir.join("tuned.yaml");
    std::fs::write(&y, rule::to_params_yaml(&g, "gimbal_controller", &[])).unwrap();
    let tuned = start.apply_file(&y).unwrap();
    let _ = std::fs::remove_dir_all(&dir);
    (tuned, plant, out.duration_s)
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
