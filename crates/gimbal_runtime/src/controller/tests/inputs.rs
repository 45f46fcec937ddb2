//! Input validation: rejected samples, joint-state matching, stamps.

use super::*;

#[test]
fn missing_imu_stamps_are_counted_as_gaps() {
    let mut r = ControllerRuntime::new(ControllerParams::default()).unwrap();
    let ms = 1_000_000;
    for (k, stamp) in [0, 1, 2, 5, 6, 7, 9].iter().enumerate() {
        r.on_imu(stamp * ms, [0.0; 3], i64::try_from(k).unwrap() * ms).unwrap();
    }
    // 2 -> 5 misses two samples, 7 -> 9 one; 1 ms steps miss none.
    assert_eq!(r.counters().imu_gaps, 3);
}

#[test]
fn bad_imu_is_rejected_counted_and_the_last_good_one_kept() {
    let mut r = runtime(Trigger::Timer, false);
    r.on_imu(0, [0.01, 0.0, 0.0], 0).unwrap();
    assert!(r.on_imu(MS, [f64::NAN, 0.0, 0.0], MS).is_err());
    let e = r.on_imu(MS, [0.0, 100.0, 0.0], MS).unwrap_err().to_string();
    assert!(e.contains("angular_velocity.y") && e.contains("limits.max_gyro_rate_rad_s"), "{e}");
    assert_eq!(r.counters().imu_rejected, 2);
    assert_eq!(r.last_imu_stamp_ns(), Some(0));
}

#[test]
fn imu_stamp_going_backwards_is_rejected() {
    let mut r = runtime(Trigger::Timer, false);
    r.on_imu(5 * MS, [0.0; 3], 0).unwrap();
    assert!(matches!(r.on_imu(4 * MS, [0.0; 3], 0), Err(InputError::OutOfOrder { .. })));
}

#[test]
fn joint_states_are_matched_by_name() {
    let mut r = runtime(Trigger::Timer, false);
    let names: Vec<String> = ["extra", "pitch_joint", "azimuth_joint", "roll_joint"].map(String::from).to_vec();
    r.on_joint_state(0, &names, &[9.0, 3.0, 1.0, 2.0], &[], 0).unwrap();
    assert_eq!(r.joint_state(), Some(([1.0, 2.0, 3.0], [0.0; 3])));
    let short: Vec<String> = ["azimuth_joint", "roll_joint"].map(String::from).to_vec();
    assert!(matches!(r.on_joint_state(0, &short, &[0.0, 0.0], &[], 0), Err(InputError::MissingJoint { .. })));
    assert!(matches!(r.on_joint_state(0, &names, &[0.0; 3], &[], 0), Err(InputError::Length { .. })));
    assert_eq!(r.counters().joint_states_rejected, 2);
}

#[test]
fn stamps_from_the_future_are_rejected() {
    let mut r = runtime(Trigger::Timer, false);
    let e = r.on_imu(5_000 * MS, [0.0; 3], 0).unwrap_err();
    assert!(matches!(e, InputError::FromTheFuture { .. }), "{e}");
    assert!(r.on_rate_setpoint(5_000 * MS, [0.0; 3], 0).is_err());
    assert_eq!(r.counters().imu_rejected + r.counters().setpoints_rejected, 2);
}

#[test]
fn a_source_restarting_its_clock_is_accepted_after_a_large_jump_back() {
    let mut r = runtime(Trigger::Sample, false);
    r.on_imu(10_000 * MS, [0.0; 3], 10_000 * MS).unwrap();
    assert!(r.step_sample().is_some());
    // A small step back is reordering: refused.
    assert!(r.on_imu(9_990 * MS, [0.0; 3], 10_000 * MS).is_err());
    // A jump back to zero is a restart: accepted, and stepped.
    r.on_imu(0, [0.0; 3], 10_000 * MS).unwrap();
    assert_eq!(r.step_sample().map(|o| o.stamp_ns), Some(0));
    assert_eq!(r.counters().time_jumps, 1);
}

#[test]
fn one_topic_restarting_its_clock_forgets_only_its_own_history() {
    let mut r = runtime(Trigger::Timer, false);
    let t = 10_000 * MS;
    r.on_rate_setpoint(t, [0.0, 0.1, 0.0], t).unwrap();
    r.on_imu(t, [0.0; 3], t).unwrap();
    // A setpoint source restarting at 1 ms: accepted, IMU kept.
    r.on_rate_setpoint(MS, [0.0, 0.2, 0.0], t).unwrap();
    assert_eq!(r.counters().time_jumps, 1);
    assert_eq!(r.step_timer(t).status, Status::Running);
    // ... and its next message, slightly later, is in order.
    r.on_rate_setpoint(2 * MS, [0.0, 0.3, 0.0], t).unwrap();
    // The IMU restarting keeps the setpoint history.
    r.on_imu(MS, [0.0; 3], t + MS).unwrap();
    assert!(r.on_rate_setpoint(2 * MS - 1, [0.0; 3], t + MS).is_err(), "setpoint order still checked");
    assert_eq!(r.counters().time_jumps, 2);
}
