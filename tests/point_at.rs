//! Pointing at a place, in process: the camera axis (payload x) against
//! the true line of sight to the target while the simulator flies an orbit
//! about it (`scenario: orbit`, radius 20 m, 5 m/s, 10 m up, the flight
//! profile's rocking on top), for the FSMC and PI.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use gimbal_core::control::estimator::AttitudeSource;
use gimbal_core::control::{ControllerConfig, ControllerKind};
use gimbal_plant::PlantParams;
use gimbal_plant::runtime::Profile;
use gimbal_tools::experiment::Protocol;
use gimbal_tools::experiment::point_at::run_point_at;

fn orbit(duration_s: f64) -> Protocol {
    let mut p = Protocol { duration_s, attitude_source: AttitudeSource::Complementary, ..Protocol::default() };
    // The friction gimbal_tune identifies on the simulator
    // (docs/results/friction_identified.yaml): turning with the vehicle the
    // joints run at a steady rate, and the FSMC, without integral action,
    // would hold the friction with a standing error of about 1°.
    let f = &mut p.feedforward.friction;
    f.enabled = true;
    (f.viscous_nm_s_per_rad, f.coulomb_nm, f.smoothing_rad_s) =
        ([0.030023, 0.019933, 0.020016], [0.050000, 0.040013, 0.029996], 0.002);
    let g = &mut p.feedforward.frame;
    g.enabled = true;
    (g.inertia_azimuth_kg_m2, g.inertia_roll_kg_m2, g.inertia_pitch_kg_m2) =
        ([0.020, 0.022, 0.018], [0.012, 0.010, 0.014], [0.020, 0.016, 0.022]);
    p.scenario.profile = Profile::Orbit;
    (p.scenario.orbit_radius_m, p.scenario.orbit_speed_m_s, p.scenario.orbit_altitude_m) = (20.0, 5.0, 10.0);
    p
}

#[test]
fn on_an_orbit_the_camera_stays_on_the_target() {
    for kind in [ControllerKind::Fsmc, ControllerKind::Pi] {
        let config = ControllerConfig { kind, ..ControllerConfig::product() };
        let r = run_point_at(&orbit(32.0), &PlantParams::default(), &config, [0.0; 3]).unwrap();
        let early: Vec<String> = r.trace.iter().take(25).step_by(2).map(|(t, e)| format!("{t:.1}s {e:.2}")).collect();
        eprintln!(
            "{kind:?} orbit: camera axis to target RMS {:.3}°, max {:.3}° after 2 s; diverged {}; start {}",
            r.rms_deg,
            r.max_deg,
            r.diverged,
            early.join(", ")
        );
        assert!(!r.diverged);
        assert!(r.rms_deg < 0.5 && r.max_deg < 1.5, "{kind:?}: RMS {} max {}", r.rms_deg, r.max_deg);
    }
}

/// A straight pass 10 m over the target at 5 m/s (the camera goes through
/// nadir at 4 s): the same bounds.
#[test]
fn on_a_pass_over_the_target_the_camera_goes_through_nadir_on_target() {
    for kind in [ControllerKind::Fsmc, ControllerKind::Pi] {
        let config = ControllerConfig { kind, ..ControllerConfig::product() };
        let mut p = orbit(12.0);
        p.scenario.profile = Profile::Pass;
        let r = run_point_at(&p, &PlantParams::default(), &config, [0.0; 3]).unwrap();
        let around: Vec<String> = r
            .trace
            .iter()
            .filter(|(t, _)| (3.0..5.0).contains(t))
            .step_by(2)
            .map(|(t, e)| format!("{t:.1}s {e:.2}"))
            .collect();
        eprintln!(
            "{kind:?} pass: camera axis to target RMS {:.3}°, max {:.3}° after 2 s; {:.2}° from the vertical at the closest; diverged {}; around nadir {}",
            r.rms_deg,
            r.max_deg,
            r.min_from_vertical_deg,
            r.diverged,
            around.join(", ")
        );
        assert!(!r.diverged && r.min_from_vertical_deg < 0.1);
        assert!(r.rms_deg < 0.5 && r.max_deg < 1.5, "{kind:?}: RMS {} max {}", r.rms_deg, r.max_deg);
    }
}

/// `gimbal_experiment --scenario orbit` runs the same in process and
/// writes the figures; over ROS 2 it is refused with the reason.
#[test]
fn the_experiment_cli_points_at_the_origin_on_the_orbit() {
    let exe = env!("CARGO_BIN_EXE_gimbal_experiment");
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let json = std::env::temp_dir().join(format!("gimbal_point_cli_{}.json", std::process::id()));
    let out = std::process::Command::new(exe)
        .args(["--scenario", "orbit", "--duration", "12", "--feedforward", "both", "--params"])
        .arg(root.join("docs/results/friction_identified.yaml"))
        .arg("--json")
        .arg(&json)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let rows = v["point_at"].as_array().unwrap();
    assert_eq!(rows.len(), 2, "{v}");
    for r in rows {
        let (rms, max) = (r["rms_deg"].as_f64().unwrap(), r["max_deg"].as_f64().unwrap());
        assert!(r["diverged"] == false && rms < 0.5 && max < 1.5, "{r}");
    }
    let out = std::process::Command::new(exe).args(["--scenario", "orbit", "--transport", "ros"]).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success() && err.contains("--scenario orbit") && err.contains("in process"), "{err}");
    let _ = std::fs::remove_file(json);
}
