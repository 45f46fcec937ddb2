//! `gimbal_tune` as a binary: the dry run, and over ROS 2 against
//! `gimbal_sim` in real time, the way it runs against hardware (DDS kept on
//! this machine, see tests/nodes.rs).

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use std::time::Duration;

use common::{Proc, params_file, run, scratch};
use gimbal_tools::experiment::config::ExperimentConfig;

#[test]
fn dry_run_prints_the_plan_and_moves_nothing() {
    let (code, out, err) = run("gimbal_tune", &["--dry-run", "--torque-budget-nm", "0.2"], 72, Duration::from_secs(20));
    assert_eq!(code, Some(0), "{err}");
    assert!(out.contains("dry run: nothing moved") && out.contains("|torque| <= 0.200"), "{out}");
    assert!(out.contains("azimuth") && out.contains("pitch") && out.contains("total 21.5 s"), "{out}");
    let (code, _, err) = run("gimbal_tune", &["--dry-run", "--torque-budget-nm", "0"], 72, Duration::from_secs(20));
    assert_eq!(code, Some(1));
    assert!(err.contains("--torque-budget-nm 0: must be finite and > 0"), "{err}");
}

#[test]
fn tunes_over_ros_against_the_real_time_simulator() {
    common::hosts::unless_stolen(
        "tunes_over_ros_against_the_real_time_simulator",
        tunes_over_ros_against_the_real_time_simulator_body,
    );
}

fn tunes_over_ros_against_the_real_time_simulator_body() {
    let domain = 73;
    let dir = scratch("tune_ros");
    let p = params_file("default.yaml");
    let _sim = Proc::start(
        "gimbal_sim",
        &["--ros-args", "--params-file", &p, "-p", "mode:=realtime"],
        domain,
        dir.join("sim.log"),
    );
    let yaml = dir.join("tuned.yaml");
    let json = dir.join("tuned.json");
    let mistuned = params_file("mistuned.yaml");
    // Short chirps (8.5 s of wall time in all).
    let args = [
        "--transport",
        "ros",
        "--params-file",
        mistuned.as_str(),
        "--chirp-s",
        "2",
        "--quiet-s",
        "1",
        "-o",
        yaml.to_str().unwrap(),
        "--json",
        json.to_str().unwrap(),
    ];
    let (code, out, err) = run("gimbal_tune", &args, domain, Duration::from_secs(90));
    assert_eq!(code, Some(0), "gimbal_tune over ROS failed:\n{out}\n{err}");
    assert!(err.contains("exciting pitch") && err.contains("identified"), "{err}");
    let doc: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    // The reference gimbal's joint inertias at zero angles, kg·m².
    let truth = [0.054, 0.032, 0.016];
    for (i, t) in truth.iter().enumerate() {
        let j = doc["models"][i]["inertia_kg_m2"].as_f64().unwrap();
        // Real time on a shared machine: latency and jitter; within 25 %.
        assert!((j / t - 1.0).abs() < 0.25, "joint {i}: {j} vs {t} kg·m²\n{err}");
    }
    // The written file is ready for --params-file: it loads as the nodes' parameters.
    let cfg = ExperimentConfig::default().apply_file(&yaml).unwrap();
    assert_ne!(cfg.controller.fsmc.c, [2.0; 3]);
    assert!(cfg.controller.fsmc.a.iter().all(|a| *a > 0.5), "{:?}", cfg.controller.fsmc.a);
}
