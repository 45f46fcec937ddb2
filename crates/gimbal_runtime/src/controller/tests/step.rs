//! Staleness, the triggers, sample spacing, recovery.

use super::*;

#[test]
fn no_imu_means_stale_and_zero_effort() {
    let mut r = runtime(Trigger::Timer, false);
    let out = r.step_timer(0);
    assert_eq!((out.status, out.effort_nm), (Status::Stale, [0.0; 3]));
}

#[test]
fn imu_older_than_the_timeout_gives_zero_effort() {
    let mut r = runtime(Trigger::Timer, false);
    r.on_imu(0, [0.1, 0.0, 0.0], 0).unwrap();
    assert_eq!(r.step_timer(10 * MS).status, Status::Running);
    let out = r.step_timer(61 * MS);
    assert_eq!((out.status, out.effort_nm), (Status::Stale, [0.0; 3]));
    assert_eq!(r.counters().stale_steps, 1);
}

#[test]
fn disabled_gives_zero_effort() {
    let mut r = runtime(Trigger::Timer, false);
    r.on_imu(0, [0.05, 0.0, 0.0], 0).unwrap();
    r.set_enabled(false, 0).unwrap();
    let out = r.step_timer(0);
    assert_eq!((out.status, out.effort_nm), (Status::Disabled, [0.0; 3]));
}

#[test]
fn sample_trigger_steps_once_per_sample() {
    let mut r = runtime(Trigger::Sample, false);
    assert!(r.step_sample().is_none());
    r.on_imu(MS, [0.0; 3], 0).unwrap();
    assert_eq!(r.step_sample().map(|o| o.stamp_ns), Some(MS));
    assert!(r.step_sample().is_none(), "a duplicate sample is not stepped twice");
    r.on_imu(MS, [0.0; 3], 0).unwrap();
    assert!(r.step_sample().is_none());
}

#[test]
fn recovery_after_an_outage_ramps_in_without_a_torque_jump() {
    let mut r = runtime(Trigger::Timer, false);
    let mut t = 0;
    let mut last = 0.0_f64;
    for _ in 0..200 {
        t += MS;
        r.on_imu(t, [0.02, 0.0, 0.0], t).unwrap();
        last = r.step_timer(t).effort_nm[1];
    }
    assert!(last.abs() > 1e-3, "controller is pushing before the outage: {last}");
    // Outage: 100 ms without IMU → stale (zero effort) once imu_timeout_s = 50 ms has passed.
    for k in 1..=100 {
        t += MS;
        let out = r.step_timer(t);
        assert_eq!(out.effort_nm == [0.0; 3], k > 50, "step {k} of the outage: {:?}", out.effort_nm);
    }
    assert_eq!(r.status(), Status::Stale);
    // Data returns: the first effort is zero, then it ramps up in small steps.
    let mut prev = 0.0_f64;
    let mut max_jump = 0.0_f64;
    for k in 0..100 {
        t += MS;
        r.on_imu(t, [0.02, 0.0, 0.0], t).unwrap();
        let e = r.step_timer(t).effort_nm[1];
        if k == 0 {
            assert_eq!(e, 0.0);
        }
        max_jump = max_jump.max((e - prev).abs());
        prev = e;
    }
    assert_eq!(r.counters().recoveries, 1);
    assert!(max_jump < 0.25 * last.abs().max(prev.abs()), "largest step change {max_jump} vs effort {prev}");
}

#[test]
fn required_joint_states_going_stale_stop_the_effort() {
    let p = ControllerParams { joint_state_timeout_s: 0.02, ..paper() };
    let mut r = ControllerRuntime::new(p).unwrap();
    let names: Vec<String> = ["azimuth_joint", "roll_joint", "pitch_joint"].map(String::from).to_vec();
    r.on_joint_state(0, &names, &[0.0; 3], &[], 0).unwrap();
    r.on_imu(0, [0.1, 0.0, 0.0], 0).unwrap();
    assert_eq!(r.step_timer(MS).status, Status::Running);
    r.on_imu(30 * MS, [0.1, 0.0, 0.0], 30 * MS).unwrap();
    let out = r.step_timer(30 * MS);
    assert_eq!((out.status, out.effort_nm), (Status::StaleJointStates, [0.0; 3]));
}

fn sample_runtime(rate_hz: f64) -> ControllerRuntime {
    ControllerRuntime::new(ControllerParams { trigger: Trigger::Sample, rate_hz, ..paper() }).unwrap()
}

#[test]
fn sample_trigger_integrates_over_the_sample_spacing_not_the_configured_period() {
    // An IMU at 500 Hz: with rate_hz 1000 the integrators and both
    // adaptation laws must advance as with rate_hz 500.
    let run = |rate_hz: f64| {
        let mut r = sample_runtime(rate_hz);
        let mut last = None;
        for k in 0..300 {
            let t = 2 * k * MS;
            // The first sample has no spacing (it runs with the nominal
            // period): zero rates, so that step integrates nothing.
            let w = 0.02 * (0.01 * k as f64).sin();
            let z = if k == 0 { 0.0 } else { 0.01 };
            r.on_imu(t, [w, -0.5 * w, z], t).unwrap();
            last = r.step_sample();
        }
        (last.unwrap(), r)
    };
    let ((a, ra), (b, rb)) = (run(1000.0), run(500.0));
    for i in 0..3 {
        for (x, y, what) in [(a.report.e[i], b.report.e[i], "e"), (a.report.sigma[i], b.report.sigma[i], "sigma")] {
            assert!((x - y).abs() <= 1e-12 * y.abs().max(1e-9), "{what}[{i}]: {x} (rate_hz 1000) vs {y} (500)");
        }
    }
    assert!(a.report.sigma.iter().any(|&s| s.abs() > 1e-6), "sigma adapted: {:?}", a.report.sigma);
    assert!(!a.report.adaptation_frozen);
    assert_eq!((ra.counters().dt_outliers, ra.counters().late_samples), (0, 0));
    let hz = ra.measured_sample_rate_hz().unwrap();
    assert!((hz - 500.0).abs() < 1e-6, "measured {hz} Hz");
    assert!(ra.sample_rate_mismatch() && !rb.sample_rate_mismatch());
}

#[test]
fn sample_spacing_outliers_use_the_nominal_period_and_are_counted() {
    let mut r = sample_runtime(1000.0);
    for t in [0, MS, 2 * MS, 50 * MS, 51 * MS] {
        r.on_imu(t, [0.01, 0.0, 0.0], t).unwrap();
        assert!(r.step_sample().is_some());
    }
    // 2 → 50 ms is 48 periods: an outlier, integrated as one period.
    assert_eq!(r.counters().dt_outliers, 1);
    let e = r.step_sample_with_e();
    assert!((e - 0.01 * 0.006).abs() < 1e-15, "e after 6 samples of 1 ms each: {e}");
}

impl ControllerRuntime {
    fn step_sample_with_e(&mut self) -> f64 {
        let t = self.last_sample_ns.unwrap() + MS;
        self.on_imu(t, [0.01, 0.0, 0.0], t).unwrap();
        self.step_sample().unwrap().report.e[1]
    }
}

#[test]
fn a_slow_imu_is_not_late_on_every_other_timer_step() {
    // IMU at 500 Hz arriving 0.2 ms after its stamp, timer at 1 kHz: the
    // sample used is up to 1.8 ms old, which is on time for a 2 ms IMU.
    // Until two samples have arrived the IMU's spacing is unknown, so
    // only steps after the first 4 ms count.
    let mut r = runtime(Trigger::Timer, false);
    let (mut frozen, mut late_at_start) = (0, 0);
    for m in 0..400 {
        if m % 2 == 0 {
            r.on_imu(m * MS, [0.01, 0.0, 0.0], m * MS + MS / 5).unwrap();
        }
        let out = r.step_timer(m * MS + MS / 10 + MS);
        if m == 3 {
            late_at_start = r.counters().late_samples;
        }
        frozen += u32::from(m > 3 && out.report.adaptation_frozen);
    }
    assert_eq!((r.counters().late_samples - late_at_start, frozen), (0, 0));
    // A sample that really is late (4 ms, two IMU periods) still counts.
    r.on_imu(400 * MS, [0.01, 0.0, 0.0], 400 * MS).unwrap();
    r.step_timer(404 * MS);
    assert_eq!(r.counters().late_samples - late_at_start, 1);
}

#[test]
fn sample_trigger_enforces_the_joint_state_timeout() {
    let p = ControllerParams { trigger: Trigger::Sample, joint_state_timeout_s: 0.02, ..paper() };
    let mut r = ControllerRuntime::new(p).unwrap();
    let names: Vec<String> = ["azimuth_joint", "roll_joint", "pitch_joint"].map(String::from).to_vec();
    r.on_joint_state(0, &names, &[0.0; 3], &[], 0).unwrap();
    for k in 0..=30 {
        r.on_imu(k * MS, [0.1, 0.0, 0.0], k * MS).unwrap();
        let out = r.step_sample().unwrap();
        let want = if k <= 20 { Status::Running } else { Status::StaleJointStates };
        assert_eq!(out.status, want, "sample at {k} ms");
        if k > 20 {
            assert_eq!(out.effort_nm, [0.0; 3]);
        }
    }
    assert_eq!(r.counters().stale_joint_state_steps, 10);
}

#[test]
fn sample_trigger_gives_zero_effort_when_the_imu_stops() {
    let mut r = sample_runtime(1000.0);
    r.on_imu(0, [0.1, 0.0, 0.0], 0).unwrap();
    assert_ne!(r.step_sample().unwrap().effort_nm, [0.0; 3]);
    assert!(r.step_sample_stale(40 * MS).is_none(), "fresh within imu_timeout_s");
    let out = r.step_sample_stale(60 * MS).unwrap();
    assert_eq!((out.status, out.effort_nm), (Status::Stale, [0.0; 3]));
    assert_eq!(r.counters().stale_steps, 1);
}
