//! Node-to-node tests: the real binaries over DDS.
//!
//! DDS never leaves the machine: `.ci/run` runs these inside netns-run; run
//! elsewhere, every child gets `ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`,
//! which our nodes honour (loopback only). Each test has its own
//! `ROS_DOMAIN_ID`. Every wait polls for a condition under a timeout.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use std::fs;
use std::process::Command;
use std::time::Duration;

use common::{Proc, bin, env, metrics, params_file, run, scratch};

/// Runs the protocol over ROS 2 in lockstep against a fresh pair and
/// in-process with the same arguments; every metric and final gain must
/// agree to 1e-9.
fn lockstep_equals_in_process(domain: u16, tag: &str, extra: &[&str]) {
    let dir = scratch(tag);
    let p = params_file("default.yaml");
    let _sim = Proc::start(
        "gimbal_sim",
        &["--ros-args", "--params-file", &p, "-p", "autostart:=false"],
        domain,
        dir.join("sim.log"),
    );
    let _ctl = Proc::start(
        "gimbal_controller",
        &["--ros-args", "--params-file", &p, "-p", "trigger:=sample", "-p", "setpoint_sync:=true"],
        domain,
        dir.join("ctl.log"),
    );
    let (ros_json, inp_json) = (dir.join("ros.json"), dir.join("inp.json"));
    let mut common = vec!["--params", p.as_str(), "--duration", "1", "--gyro-noise-dps", "0.1"];
    common.extend(extra);
    let mut args = vec!["--transport", "ros", "--json", ros_json.to_str().unwrap()];
    args.extend(&common);
    let (code, out, err) = run("gimbal_experiment", &args, domain, Duration::from_secs(120));
    assert_eq!(code, Some(0), "ros run failed:\n{out}\n{err}");
    let mut args = vec!["--transport", "inprocess", "--json", inp_json.to_str().unwrap()];
    args.extend(&common);
    let (code, _, err) = run("gimbal_experiment", &args, domain, Duration::from_secs(60));
    assert_eq!(code, Some(0), "{err}");
    let (a, b) = (metrics(&ros_json), metrics(&inp_json));
    assert_eq!(a.len(), b.len());
    assert_eq!(a.len(), 2 * 3 * (6 + 3), "both controllers, three experiments, 6 metrics + 3 sigma each");
    for ((name, x), (_, y)) in a.iter().zip(&b) {
        let rel = (x - y).abs() / x.abs().max(y.abs()).max(1e-300);
        assert!(rel <= 1e-9, "{name}: ros {x} vs in-process {y} (relative {rel:e})");
    }
}

#[test]
fn lockstep_over_ros_gives_the_in_process_numbers() {
    lockstep_equals_in_process(61, "lockstep", &["--seed", "5"]);
}

#[test]
fn a_nadir_hold_with_the_jacobian_mapping_over_ros_gives_the_in_process_numbers() {
    // The paper's protocol about the nadir pose (pitch −90°): the start pose
    // and the Jacobian mapping are set on the nodes by the experiment.
    lockstep_equals_in_process(65, "nadir", &["--seed", "3", "--pose", "0,-90,0", "--kinematics", "jacobian"]);
}

#[test]
fn a_sample_without_an_answer_is_an_error_naming_it() {
    let domain = 62;
    let dir = scratch("noanswer");
    // No controller: the simulator must give up on sample 0, not hang.
    let sim = Proc::start(
        "gimbal_sim",
        &["--ros-args", "-p", "effort_timeout_s:=0.5", "-p", "scenario.duration_s:=1.0"],
        domain,
        dir.join("sim.log"),
    );
    let log = sim.wait_for_log("no effort for sample 0", Duration::from_secs(20));
    assert!(log.contains("effort_timeout_s = 0.5"), "{log}");
}

#[test]
fn bad_command_lines_fail_fast_with_the_argument_named() {
    let domain = 63;
    let dir = scratch("badargs");
    let bad_yaml = dir.join("bad.yaml");
    fs::write(&bad_yaml, "gimbal_controller:\n  ros__parameters:\n    fsmc: {c: [1.0, 2.0\n").unwrap();
    let bad_yaml = bad_yaml.display().to_string();
    for (node, args, needle) in [
        ("gimbal_controller", vec!["--ros-args", "--bogus"], "--bogus"),
        ("gimbal_controller", vec!["--ros-args", "-p", "rate_hz"], "rate_hz"),
        ("gimbal_controller", vec!["--ros-args", "-p", "fsmc.c:=[10.0, -1.0, 10.0]"], "fsmc.c[1]"),
        ("gimbal_controller", vec!["--ros-args", "-p", "fsmc.gamma:=[1.0, 2.0]"], "fsmc.gamma"),
        ("gimbal_controller", vec!["--ros-args", "-p", "no_such_param:=1"], "no_such_param"),
        ("gimbal_controller", vec!["--ros-args", "--params-file", "/nonexistent.yaml"], "/nonexistent.yaml"),
        ("gimbal_controller", vec!["--ros-args", "--params-file", bad_yaml.as_str()], "bad.yaml"),
        ("gimbal_controller", vec!["stray"], "stray"),
        (
            "gimbal_sim",
            vec!["--ros-args", "-p", "plant.inertia_pitch_kg_m2:=[0.02, -0.016, 0.022]"],
            "plant.inertia_pitch_kg_m2[1]",
        ),
        ("gimbal_sim", vec!["--ros-args", "-p", "mode:=fast"], "mode"),
    ] {
        let (code, _, err) = run(node, &args, domain, Duration::from_secs(10));
        assert_eq!(code, Some(2), "{node} {args:?} should fail with exit code 2; stderr:\n{err}");
        assert!(err.contains(needle), "{node} {args:?}: error should name {needle:?}; stderr:\n{err}");
    }
    let mut cmd = Command::new(bin("gimbal_controller"));
    env(&mut cmd, domain);
    let out = cmd.env("ROS_DOMAIN_ID", "999").output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("ROS_DOMAIN_ID"));
}

#[test]
fn the_timer_loop_reports_its_period() {
    let domain = 64;
    let dir = scratch("timer");
    let mut ctl =
        Proc::start("gimbal_controller", &["--ros-args", "-p", "rate_hz:=1000.0"], domain, dir.join("ctl.log"));
    ctl.wait_for_log("loop period over", Duration::from_secs(20));
    // Measure for two seconds, then read the controller's own summary.
    std::thread::sleep(Duration::from_secs(2));
    let log = ctl.interrupt_and_wait(Duration::from_secs(10));
    let line =
        log.lines().find(|l| l.contains("loop period over the run")).unwrap_or_else(|| panic!("no summary:\n{log}"));
    let num = |key: &str| -> f64 {
        let rest = &line[line.find(key).unwrap() + key.len()..];
        rest.trim_start().split(|c: char| !(c.is_ascii_digit() || c == '.')).next().unwrap().parse().unwrap()
    };
    let steps = num("the run (");
    let p50 = num("p50");
    assert!(steps > 1000.0, "{line}");
    assert!((900.0..1100.0).contains(&p50), "median period should be 1 ms: {line}");
}
