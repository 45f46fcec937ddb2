//! The vehicle's attitude: validated, used only when fresh and asked for.

use super::*;
use gimbal_core::control::estimator::HeadingSource;

fn with_vehicle_heading() -> ControllerRuntime {
    let mut p = ControllerParams { trigger: Trigger::Timer, ..paper() };
    p.attitude.source = AttitudeSource::Complementary;
    p.attitude.heading_source = HeadingSource::Vehicle;
    ControllerRuntime::new(p).unwrap()
}

#[test]
fn the_vehicle_heading_needs_the_complementary_source() {
    let mut p = paper();
    p.attitude.source = AttitudeSource::Gyro;
    p.attitude.heading_source = HeadingSource::Vehicle;
    let e = ControllerRuntime::new(p).unwrap_err().to_string();
    assert!(e.contains("attitude.heading_source") && e.contains("complementary"), "{e}");
}

#[test]
fn bad_vehicle_attitudes_are_refused_and_counted() {
    let mut r = with_vehicle_heading();
    assert!(r.on_vehicle_attitude(0, [0.0, 0.0, 0.0, f64::NAN], 0).is_err());
    assert!(r.on_vehicle_attitude(0, [0.0, 0.0, 0.0, 2.0], 0).is_err());
    let e = r.refuse_vehicle_without_orientation().to_string();
    assert!(e.contains("orientation"), "{e}");
    assert_eq!(r.counters().vehicle_rejected, 3);
    r.on_vehicle_attitude(5 * MS, [0.0, 0.0, 0.0, 1.0], 5 * MS).unwrap();
    assert!(r.on_vehicle_attitude(4 * MS, [0.0, 0.0, 0.0, 1.0], 5 * MS).is_err(), "out of order");
}

#[test]
fn the_vehicle_heading_corrects_yaw_and_a_stale_one_falls_back() {
    let mut r = with_vehicle_heading();
    let yawed = attitude::from_euler(0.0, 0.0, 0.3);
    let xyzw = [yawed.i, yawed.j, yawed.k, yawed.w];
    r.on_joint_arrays(0, [0.0; 3], [0.0; 3], 0).unwrap();
    r.on_vehicle_attitude(0, xyzw, 0).unwrap();
    let up = ImuExtras { accel_m_s2: Some([0.0, 0.0, 9.80665]), orientation_xyzw: None };
    r.on_imu_full(0, [0.0; 3], up, 0).unwrap();
    r.step_timer(0);
    // The first attitude is the vehicle's (joints at zero): yaw 0.3 rad.
    assert!((attitude::to_euler(&r.attitude().0)[2] - 0.3).abs() < 1e-9);
    assert_eq!((r.counters().vehicle_attitude_steps, r.vehicle_stale()), (1, false));
    // 0.3 s later the vehicle attitude is older than vehicle.timeout_s (0.2 s).
    r.on_joint_arrays(300 * MS, [0.0; 3], [0.0; 3], 300 * MS).unwrap();
    r.on_imu_full(300 * MS, [0.0; 3], up, 300 * MS).unwrap();
    r.step_timer(300 * MS);
    assert!(r.vehicle_stale());
    assert_eq!(r.counters().vehicle_stale_steps, 1);
}

#[test]
fn a_first_vehicle_attitude_after_the_imu_sets_the_heading_under_the_start_up_hold() {
    // The IMU comes first: the estimate starts from the joint chain (yaw 0).
    let mut r = with_vehicle_heading();
    let up = ImuExtras { accel_m_s2: Some([0.0, 0.0, 9.80665]), orientation_xyzw: None };
    r.on_joint_arrays(0, [0.0; 3], [0.0; 3], 0).unwrap();
    r.on_imu_full(0, [0.0; 3], up, 0).unwrap();
    r.step_timer(0);
    assert!(attitude::to_euler(&r.attitude().0)[2].abs() < 1e-9);
    // Then the vehicle, heading 1.2 rad: the next step takes it whole.
    let yawed = attitude::from_euler(0.0, 0.0, 1.2);
    r.on_vehicle_attitude(MS, [yawed.i, yawed.j, yawed.k, yawed.w], MS).unwrap();
    r.on_joint_arrays(MS, [0.0; 3], [0.0; 3], MS).unwrap();
    r.on_imu_full(MS, [0.0; 3], up, MS).unwrap();
    r.step_timer(MS);
    let yaw = attitude::to_euler(&r.attitude().0)[2];
    assert!((yaw - 1.2).abs() < 1e-6, "yaw {yaw}");
    // A later disagreement (the vehicle re-aligned by 0.1 rad, within
    // vehicle.max_jump_rad) is converged to at the filter's gain, not set.
    let moved = attitude::from_euler(0.0, 0.0, 1.3);
    r.on_vehicle_attitude(2 * MS, [moved.i, moved.j, moved.k, moved.w], 2 * MS).unwrap();
    r.on_joint_arrays(2 * MS, [0.0; 3], [0.0; 3], 2 * MS).unwrap();
    r.on_imu_full(2 * MS, [0.0; 3], up, 2 * MS).unwrap();
    r.step_timer(2 * MS);
    let yaw = attitude::to_euler(&r.attitude().0)[2];
    assert!(yaw > 1.2 - 1e-9 && yaw < 1.25, "yaw {yaw}");
}
