//! Live retuning and parameter validation.

use super::*;

#[test]
fn gyro_filter_retunes_live_without_a_torque_jump_and_reports_its_lag() {
    let p = ControllerParams { trigger: Trigger::Sample, kinematics: Kinematics::Paper, ..ControllerParams::default() };
    let mut r = ControllerRuntime::new(p.clone()).unwrap();
    assert_eq!(r.gyro_filter().phase_lag_at_crossover_rad(), [0.0; 3]);
    let ms = 1_000_000;
    let mut last = [0.0; 3];
    let step = |r: &mut ControllerRuntime, k: i64| {
        let w = 0.01 * (k as f64 * 0.01).sin();
        r.on_imu(k * ms, [w, -w, 0.5 * w], k * ms).unwrap();
        r.step_sample().unwrap().effort_nm
    };
    for k in 0..300 {
        last = step(&mut r, k);
    }
    let mut q = p;
    q.gyro_filter.lowpass_hz = [60.0; 3];
    q.gyro_filter.notch_hz = [120.0; 3];
    r.retune(q.clone()).unwrap();
    let next = step(&mut r, 300);
    for i in 0..3 {
        assert!((next[i] - last[i]).abs() < 2e-3, "joint {i}: {} -> {} N·m", last[i], next[i]);
    }
    let lag = r.gyro_filter().phase_lag_at_crossover_rad();
    assert!(lag.iter().all(|x| *x > 0.05 && *x < 0.5), "{lag:?} rad at 10 Hz");
    q.gyro_filter.notch_hz = [480.0; 3];
    let e = r.retune(q).unwrap_err().to_string();
    assert!(e.contains("gyro_filter.notch_hz") && e.contains("480"), "{e}");
}

#[test]
fn retune_with_invalid_params_changes_nothing() {
    let mut r = runtime(Trigger::Timer, false);
    let mut p = r.params().clone();
    p.control.fsmc.c[0] = -1.0;
    assert!(r.retune(p).is_err());
    assert_eq!(r.params().control.fsmc.c[0], 10.0);
}

#[test]
fn params_reject_duplicate_joints_and_bad_rates() {
    let mut p = ControllerParams::default();
    p.joints[2] = "roll_joint".into();
    assert!(p.validate().unwrap_err().to_string().contains("joints[2]"));
    let p = ControllerParams { rate_hz: 0.0, ..ControllerParams::default() };
    assert!(p.validate().unwrap_err().to_string().contains("rate_hz"));
}
