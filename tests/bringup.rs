//! The bring-up check over ROS 2, as it runs against hardware: gimbal_sim
//! in real time emulating an IMU turned 90° about z and a reversed pitch
//! motor, gimbal_bringup subscribing imu and joint_states and publishing
//! effort (no controller running). Same DDS rules as tests/nodes.rs.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use std::time::Duration;

use common::{Proc, params_file, run, scratch};

fn miswired_sim(domain: u16, dir: &std::path::Path, extra: &[&str]) -> Proc {
    let p = params_file("default.yaml");
    let mut args = vec![
        "--ros-args",
        "--params-file",
        p.as_str(),
        "-p",
        "mode:=realtime",
        "-p",
        "publish_setpoints:=false",
        "-p",
        "sensors.gyro_noise_rad_s:=0.002",
        "-p",
        "sensors.imu_mounting_rpy_deg:=[0.0, 0.0, 90.0]",
        "-p",
        "plant.motor_direction:=[1.0, 1.0, -1.0]",
    ];
    args.extend(extra);
    Proc::start("gimbal_sim", &args, domain, dir.join("sim.log"))
}

#[test]
fn over_ros_the_check_finds_the_rotated_imu_and_the_reversed_pitch_motor() {
    let (domain, dir) = (84, scratch("bringup_ros"));
    let _sim = miswired_sim(domain, &dir, &["-p", "scenario.base_amplitude_rad_s:=[0.0, 0.0, 0.0]"]);
    let yaml = dir.join("edges.yaml");
    let (code, out, err) = run(
        "gimbal_bringup",
        &["--forward", "-y", "--output", yaml.to_str().unwrap()],
        domain,
        Duration::from_secs(60),
    );
    assert_eq!(code, Some(0), "stdout:\n{out}\nstderr:\n{err}");
    assert!(out.contains("imu.mounting_rpy_deg: [0.0, 0.0, 90.0]"), "{out}\n{err}");
    assert!(out.contains("joints.direction: [1.0, 1.0, -1.0]"), "{out}\n{err}");
    assert_eq!(std::fs::read_to_string(&yaml).unwrap(), out);
}

#[test]
fn over_ros_the_check_refuses_a_moving_payload() {
    let (domain, dir) = (85, scratch("bringup_moving"));
    // The paper's base motion drags the unpowered payload along.
    let _sim = miswired_sim(domain, &dir, &[]);
    let (code, out, err) = run("gimbal_bringup", &["--forward", "-y"], domain, Duration::from_secs(60));
    assert_eq!(code, Some(1), "stdout:\n{out}\nstderr:\n{err}");
    assert!(err.contains("refused") && err.contains("still"), "{err}");
    assert!(out.is_empty(), "no parameters printed when refused: {out}");
}

#[test]
fn bad_options_are_named() {
    let (code, _, err) = run("gimbal_bringup", &["--forward", "+w"], 86, Duration::from_secs(10));
    assert_eq!(code, Some(2));
    assert!(err.contains("+w") && err.contains("valid"), "{err}");
    let (code, _, err) = run("gimbal_bringup", &["--torque-nm", "-1"], 86, Duration::from_secs(10));
    assert_eq!(code, Some(1));
    assert!(err.contains("torque_nm = -1"), "{err}");
}

#[test]
fn a_namespaced_controller_gets_the_safe_start_from_params_hardware_yaml() {
    let p = params_file("hardware.yaml");
    let args = ["--list-parameters", "--ros-args", "-r", "__ns:=/gimbal", "--params-file", p.as_str()];
    let (code, out, err) = run("gimbal_controller", &args, 87, Duration::from_secs(10));
    assert_eq!(code, Some(0), "{err}");
    assert!(!err.contains("no section"), "{err}");
    let row = |name: &str| out.lines().find(|l| l.starts_with(&format!("| `{name}` |"))).unwrap_or("").to_owned();
    assert!(row("start_enabled").contains("`false`"), "{}", row("start_enabled"));
    assert!(row("calibration.gyro_bias_s").contains("`2.0`"), "{}", row("calibration.gyro_bias_s"));
    assert!(row("joints.direction").contains("`[1.0, 1.0, 1.0]`"), "{}", row("joints.direction"));
}
