//! Setpoint validation and when setpoints come in force.

use super::*;

#[test]
fn quaternion_setpoints_are_validated_and_normalised() {
    let mut r = runtime(Trigger::Timer, false);
    assert!(r.on_attitude_setpoint(0, [0.0, 0.0, 0.0, 0.0], 0).is_err());
    assert!(r.on_attitude_setpoint(0, [f64::NAN, 0.0, 0.0, 1.0], 0).is_err());
    let e = r.on_attitude_setpoint(0, [0.0, 0.0, 0.0, 2.0], 0).unwrap_err().to_string();
    assert!(e.contains("norm") && e.contains("setpoint/attitude"), "{e}");
    assert_eq!(r.counters().setpoints_rejected, 3);
    let h = (0.5_f64).sqrt() * 1.05;
    r.on_attitude_setpoint(MS, [0.0, h, 0.0, h], MS).unwrap();
    match r.command() {
        Command::Attitude(rpy) => assert!((rpy[1] - std::f64::consts::FRAC_PI_2).abs() < 1e-6, "{rpy:?}"),
        c => panic!("{c:?}"),
    }
    let e = r.on_angle_setpoint(2 * MS, [0.0, 2.0, 0.0], 2 * MS).unwrap_err().to_string();
    assert!(e.contains("vector.y") && e.contains("pitch"), "{e}");
}

#[test]
fn setpoint_sync_waits_for_the_setpoint_of_the_sample() {
    let mut r = runtime(Trigger::Sample, true);
    r.on_imu(MS, [0.0; 3], 0).unwrap();
    assert!(r.step_sample().is_none(), "no setpoint for this sample yet");
    r.on_rate_setpoint(0, [0.0, 0.1, 0.0], 0).unwrap();
    assert!(r.step_sample().is_none(), "setpoint is older than the sample");
    r.on_rate_setpoint(2 * MS, [0.0, 0.3, 0.0], 2 * MS).unwrap();
    let out = r.step_sample().unwrap();
    // The setpoint in force is the one stamped at 0 (≤ sample), not the 2 ms one.
    assert!((out.report.e_dot[2] + 0.1).abs() < 1e-15, "{:?}", out.report.e_dot);
}

#[test]
fn out_of_range_setpoint_is_refused_naming_the_parameter() {
    let mut r = runtime(Trigger::Timer, false);
    let e = r.on_angle_setpoint(0, [0.0, 0.0, 4.0], 0).unwrap_err().to_string();
    assert!(e.contains("limits.max_setpoint_angle_rad"), "{e}");
    assert_eq!(r.counters().setpoints_rejected, 1);
}

#[test]
fn an_unstamped_setpoint_after_stamped_ones_keeps_the_other_inputs() {
    let mut r = runtime(Trigger::Timer, false);
    let t = 10_000 * MS;
    let names: Vec<String> = ["azimuth_joint", "roll_joint", "pitch_joint"].map(String::from).to_vec();
    r.on_joint_state(t, &names, &[0.0; 3], &[], t).unwrap();
    r.on_rate_setpoint(t, [0.0, 0.1, 0.0], t).unwrap();
    r.on_imu(t, [0.0; 3], t).unwrap();
    assert_eq!(r.step_timer(t).status, Status::Running);
    // `ros2 topic pub` with a zero stamp: takes its arrival time.
    r.on_rate_setpoint(0, [0.0, 0.2, 0.0], t + MS).unwrap();
    let out = r.step_timer(t + MS);
    assert_eq!(out.status, Status::Running, "IMU and joint states kept");
    assert!((out.report.e_dot[2] + 0.2).abs() < 1e-15, "the new setpoint is in force: {:?}", out.report.e_dot);
    assert_eq!(r.counters().time_jumps, 0);
    assert_eq!(r.counters().recoveries, 0);
}

#[test]
fn a_point_setpoint_needs_the_vehicle_heading_and_finite_coordinates() {
    let mut r = runtime(Trigger::Timer, false);
    let e = r.on_point_setpoint(0, [10.0, 0.0, 0.0], 0).unwrap_err().to_string();
    assert!(e.contains("setpoint/point") && e.contains("attitude.heading_source: vehicle"), "{e}");
    assert!(matches!(r.command(), Command::Rate(_)), "nothing changed: {:?}", r.command());
    let mut p = r.params().clone();
    p.attitude.heading_source = gimbal_core::control::estimator::HeadingSource::Vehicle;
    let mut r = ControllerRuntime::new(p).unwrap();
    let e = r.on_point_setpoint(0, [f64::NAN, 0.0, 0.0], 0).unwrap_err().to_string();
    assert!(e.contains("setpoint/point") && e.contains("vector.x"), "{e}");
    let e = r.on_vehicle_position(0, [0.0, f64::INFINITY, 0.0], 0).unwrap_err().to_string();
    assert!(e.contains("vehicle/odometry") && e.contains("pose.pose.position.y"), "{e}");
    r.on_point_setpoint(MS, [10.0, 0.0, -5.0], MS).unwrap();
    assert!(matches!(r.command(), Command::Point(t) if t == [10.0, 0.0, -5.0]), "{:?}", r.command());
    // Back to a rate: the pointing state goes.
    r.on_rate_setpoint(2 * MS, [0.0; 3], 2 * MS).unwrap();
    assert!(r.line_of_sight().is_none());
}

#[test]
fn a_place_out_of_the_joints_reach_is_refused_naming_the_joint() {
    let mut p = runtime(Trigger::Timer, false).params().clone();
    p.attitude.heading_source = gimbal_core::control::estimator::HeadingSource::Vehicle;
    p.joint_lower_rad = [-1e9, -1e9, -0.3];
    p.joint_upper_rad = [1e9, 1e9, 0.3];
    let mut r = ControllerRuntime::new(p).unwrap();
    let e = r.point_reachable([0.0; 3], MS).unwrap_err().to_string();
    assert!(e.contains("vehicle position"), "{e}");
    // 20 m out, 10 m up, level, heading +x: the target is 26.6° down, behind.
    r.on_vehicle_attitude(MS, [0.0, 0.0, 0.0, 1.0], MS).unwrap();
    r.on_vehicle_position(MS, [20.0, 0.0, 10.0], MS).unwrap();
    let e = r.point_reachable([0.0; 3], MS).unwrap_err().to_string();
    assert!(e.contains("pitch_joint") && e.contains("26.6") && e.contains("17.2"), "{e}");
    // 3 m down only at 20 m: 8.5°, within reach.
    r.point_reachable([0.0, 0.0, 7.0], MS).unwrap();
    // Stale pose: refused.
    let e = r.point_reachable([0.0, 0.0, 7.0], 2_000 * MS).unwrap_err().to_string();
    assert!(e.contains("no fresh vehicle"), "{e}");
}
