//! Closed-loop behaviour of the controllers on the nonlinear plant, with
//! the real parameter file as fixture.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::Path;

use gimbal_core::Axis;
use gimbal_core::control::{AdaptationLaw, ControllerConfig, ControllerKind};
use gimbal_plant::Scenario;
use gimbal_tools::experiment::config::ExperimentConfig;
use gimbal_tools::experiment::report::entries;
use gimbal_tools::experiment::{Protocol, run_inprocess};

fn default_config() -> ExperimentConfig {
    ExperimentConfig::default()
        .apply_file(Path::new(env!("CARGO_MANIFEST_DIR")).join("params/default.yaml").as_path())
        .expect("params/default.yaml loads")
}

#[test]
fn the_default_file_is_the_built_in_reference_set_with_bounded_adaptation() {
    let mut cfg = default_config();
    assert_eq!(cfg.controller.fsmc.adaptation, AdaptationLaw::Bounded, "shipped params bound the adaptation");
    cfg.controller.fsmc.adaptation = AdaptationLaw::Paper;
    assert_eq!(cfg, ExperimentConfig::default());
}

#[test]
fn with_two_periods_of_actuation_delay_the_realtime_file_still_beats_pi_and_the_reference_set_does_not() {
    // The real-time loop adds 1-2 periods of latency (README "Real time");
    // the reference set's narrow boundary layer then chatters on pitch.
    let run = |cfg: &ExperimentConfig, kind| {
        let config = ControllerConfig { kind, ..cfg.controller.clone() };
        let protocol = Protocol { actuation_delay_s: 0.002, axes: vec![Axis::Pitch], ..cfg.protocol.clone() };
        run_inprocess(&protocol, &cfg.plant, &config, &mut |_, _| {}).unwrap().experiments[0].tracking
    };
    let rt = ExperimentConfig::default()
        .apply_file(Path::new(env!("CARGO_MANIFEST_DIR")).join("params/realtime.yaml").as_path())
        .unwrap();
    let (pi, fsmc) = (run(&rt, ControllerKind::Pi), run(&rt, ControllerKind::Fsmc));
    assert!(fsmc.iae < pi.iae && fsmc.ise < pi.ise, "realtime.yaml: FSMC {fsmc:?} vs PI {pi:?}");
    let mut reference = default_config();
    reference.controller.fsmc.adaptation = AdaptationLaw::Paper;
    let fsmc = run(&reference, ControllerKind::Fsmc);
    assert!(fsmc.iae > pi.iae, "reference set under delay: FSMC {fsmc:?} vs PI {pi:?}");
}

fn still_payload_peak_dps(kind: ControllerKind) -> (f64, f64) {
    // Zero command: the payload must stay inertially still against the base
    // disturbance. Peak |ω_E| after the first second, and over all of it.
    let cfg = default_config();
    let protocol = Protocol {
        scenario: Scenario { command_amplitude_rad_s: 0.0, ..cfg.protocol.scenario.clone() },
        duration_s: 5.0,
        axes: vec![Axis::Pitch],
        record: true,
        ..cfg.protocol
    };
    let config = ControllerConfig { kind, ..cfg.controller };
    let run = run_inprocess(&protocol, &cfg.plant, &config, &mut |_, _| {}).unwrap();
    let s = run.experiments[0].series.as_ref().unwrap();
    let peak = |from: f64| {
        s.t_s
            .iter()
            .zip(&s.rate_dps)
            .filter(|(t, _)| **t >= from)
            .flat_map(|(_, r)| r.iter().map(|x| x.abs()))
            .fold(0.0, f64::max)
    };
    eprintln!("{kind}: peak payload rate {:.4} °/s after 1 s, {:.4} °/s overall", peak(1.0), peak(0.0));
    (peak(1.0), peak(0.0))
}

#[test]
fn pi_keeps_a_disturbed_payload_still() {
    let (settled, all) = still_payload_peak_dps(ControllerKind::Pi);
    // The base swings at 2π °/s peak; PI must reject most of it.
    assert!(settled < 0.8 && all < 2.0, "PI peak payload rate {settled} °/s settled, {all} °/s overall");
}

#[test]
fn fsmc_keeps_a_disturbed_payload_still() {
    let (settled, all) = still_payload_peak_dps(ControllerKind::Fsmc);
    assert!(settled < 0.5 && all < 2.0, "FSMC peak payload rate {settled} °/s settled, {all} °/s overall");
}

#[test]
fn fsmc_beats_pi_on_every_entry_of_both_tables() {
    let mut cfg = default_config();
    cfg.controller.fsmc.adaptation = AdaptationLaw::Paper;
    let run = |kind| {
        let config = ControllerConfig { kind, ..cfg.controller.clone() };
        run_inprocess(&cfg.protocol, &cfg.plant, &config, &mut |_, _| {}).unwrap()
    };
    let (pi, fsmc) = (run(ControllerKind::Pi), run(ControllerKind::Fsmc));
    let all = entries(&pi, &fsmc);
    assert_eq!(all.len(), 9, "3 tracking + 6 coupling entries");
    for e in &all {
        assert!(
            e.fsmc.iae < e.pi.iae && e.fsmc.ise < e.pi.ise,
            "{} / {:?}: FSMC {:?} vs PI {:?}",
            e.experiment,
            e.coupling_into,
            e.fsmc,
            e.pi
        );
    }
    // The paper's largest gain is on pitch tracking; ours too.
    let ratio = |a: Axis| {
        let e = all.iter().find(|e| e.experiment == a && e.coupling_into.is_none()).unwrap();
        e.fsmc.iae / e.pi.iae
    };
    assert!(ratio(Axis::Pitch) < ratio(Axis::Azimuth) && ratio(Axis::Pitch) < ratio(Axis::Roll));
}

#[test]
fn noise_is_reproducible_from_the_seed() {
    let cfg = default_config();
    let mut protocol = Protocol { duration_s: 1.0, axes: vec![Axis::Roll], ..cfg.protocol };
    protocol.sensors.gyro_noise_rad_s = 0.1_f64.to_radians();
    protocol.sensors.seed = 42;
    let go =
        |p: &Protocol| run_inprocess(p, &cfg.plant, &cfg.controller, &mut |_, _| {}).unwrap().experiments[0].tracking;
    let a = go(&protocol);
    assert_eq!(a, go(&protocol));
    protocol.sensors.seed = 43;
    assert_ne!(a, go(&protocol));
}

#[test]
fn a_bad_file_value_is_refused_with_file_field_and_value() {
    let dir = std::env::temp_dir().join(format!("gimbal_cl_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join("bad.yaml");
    std::fs::write(
        &p,
        "gimbal_sim:\n  ros__parameters:\n    plant:\n      inertia_pitch_kg_m2: [0.02, -0.016, 0.022]\n",
    )
    .unwrap();
    let msg = ExperimentConfig::default().apply_file(&p).unwrap_err().to_string();
    assert!(
        msg.contains("bad.yaml") && msg.contains("plant.inertia_pitch_kg_m2[1]") && msg.contains("-0.016"),
        "{msg}"
    );
    std::fs::write(&p, "gimbal_controller:\n  ros__parameters:\n    fsmc:\n      gamma: [1.0, 2.0]\n").unwrap();
    let msg = ExperimentConfig::default().apply_file(&p).unwrap_err().to_string();
    assert!(msg.contains("fsmc.gamma") && msg.contains('9'), "{msg}");
    std::fs::write(&p, "gimbal_controller:\n  ros__parameters:\n    rate_hz: .nan\n").unwrap();
    assert!(ExperimentConfig::default().apply_file(&p).unwrap_err().to_string().contains("rate_hz"));
}
