//! The feed-forward in the step: the friction added at the joint rates,
//! bounded and counted, ramped in after an outage, zero without joints; the
//! frame-motion feed-forward from the vehicle's rate, faded in and out.

use super::*;
use gimbal_core::control::feedforward::{FeedforwardParams, FrameFeedforward, FrictionFeedforward, VehicleMotion};

fn with_friction(viscous: f64, max_nm: f64) -> ControllerRuntime {
    let feedforward = FeedforwardParams {
        friction: FrictionFeedforward {
            enabled: true,
            viscous_nm_s_per_rad: [viscous; 3],
            coulomb_nm: [0.0; 3],
            ..FrictionFeedforward::default()
        },
        max_nm: [max_nm; 3],
        ..FeedforwardParams::default()
    };
    ControllerRuntime::new(ControllerParams { trigger: Trigger::Timer, feedforward, ..paper() }).unwrap()
}

fn frame_model() -> FrameFeedforward {
    FrameFeedforward {
        enabled: true,
        inertia_azimuth_kg_m2: [0.020, 0.022, 0.018],
        inertia_roll_kg_m2: [0.012, 0.010, 0.014],
        inertia_pitch_kg_m2: [0.020, 0.016, 0.022],
        // These tests hold the joints still under a turning base: no bias
        // estimate, which would take the whole rate for one.
        bias_time_s: 0.0,
        ..FrameFeedforward::default()
    }
}

fn with_frame() -> ControllerRuntime {
    let feedforward = FeedforwardParams { frame: frame_model(), ..FeedforwardParams::default() };
    ControllerRuntime::new(ControllerParams { trigger: Trigger::Timer, feedforward, ..paper() }).unwrap()
}

/// The base rocks in roll and pitch at 2 Hz; one timer step per ms with
/// the vehicle rate while `vehicle` says so. Returns each step's feed-forward.
fn rock(r: &mut ControllerRuntime, steps: std::ops::Range<i64>, vehicle: impl Fn(i64) -> bool) -> Vec<[f64; 3]> {
    let w = |k: i64| {
        let t = k as f64 * 1e-3;
        let s = (2.0 * std::f64::consts::PI * 2.0 * t).sin();
        [0.5 * s, -0.3 * s, 0.1]
    };
    steps
        .map(|k| {
            let t = k * MS;
            r.on_imu(t, [0.0; 3], t).unwrap();
            r.on_joint_arrays(t, [0.2, 0.1, -0.3], [0.0; 3], t).unwrap();
            if vehicle(k) {
                r.on_vehicle_rate(t, w(k), t).unwrap();
            }
            r.step_timer(t).feedforward_nm
        })
        .collect()
}

#[test]
fn the_frame_feedforward_is_the_model_s_torque_for_the_vehicle_s_motion() {
    let mut r = with_frame();
    let ff = rock(&mut r, 0..400, |_| true);
    // Faded in over fade_s (0.1 s), then the model's torque at the estimated motion.
    assert_eq!(ff[0], [0.0; 3], "no acceleration from one rate");
    let k = 399;
    let v = r.vehicle.rate.unwrap().value;
    let a = r.vehicle.accel_rad_s2.unwrap();
    let want = frame_model()
        .demand([0.2, 0.1, -0.3], [0.0; 3], &VehicleMotion { rate_rad_s: v, accel_rad_s2: a })
        .unwrap()
        .torque_nm;
    assert_eq!(ff[k], want);
    assert!(want.iter().any(|t| t.abs() > 1e-3), "{want:?}");
    assert!(r.counters().frame_feedforward_steps > 390 && !r.frame_feedforward_stale());
    // The estimated acceleration follows the true one (2 Hz, 50 Hz low-pass: a few % and degrees).
    let t = k as f64 * 1e-3;
    let true_a = 2.0 * std::f64::consts::PI * 2.0 * (2.0 * std::f64::consts::PI * 2.0 * t).cos() * 0.5;
    assert!((a[0] - true_a).abs() < 0.1 * 2.0 * std::f64::consts::PI * 2.0 * 0.5, "{} vs {true_a}", a[0]);
}

#[test]
fn when_the_vehicle_rate_stops_the_frame_feedforward_fades_out_without_a_step() {
    let mut r = with_frame();
    let timeout_ms = (r.params().vehicle_timeout_s * 1e3) as i64;
    let ff = rock(&mut r, 0..2000, |k| k < 1000);
    let before = ff[999];
    assert!(before.iter().any(|t| t.abs() > 1e-3), "{before:?}");
    // Per step the change is the fade's share of the torque, never a jump.
    let max_step = ff.windows(2).skip(1).map(|w| (0..3).map(|i| (w[1][i] - w[0][i]).abs()).fold(0.0, f64::max));
    let largest = max_step.fold(0.0, f64::max);
    let peak = ff.iter().flatten().fold(0.0_f64, |m, t| m.max(t.abs()));
    assert!(largest <= peak / 50.0, "largest per-step change {largest} N·m of a {peak} N·m feed-forward");
    // Within vehicle.timeout_s plus fade_s it is gone, and diagnostics say so.
    let gone = 1000 + timeout_ms + 101;
    assert_eq!(ff[gone as usize], [0.0; 3]);
    assert!(r.frame_feedforward_stale());
    // It comes back, faded in again.
    let back = rock(&mut r, 2000..2300, |_| true);
    assert!(back[299].iter().any(|t| t.abs() > 1e-3) && !r.frame_feedforward_stale());
}

#[test]
fn vehicle_rates_are_checked() {
    let mut r = with_frame();
    let e = r.on_vehicle_rate(0, [f64::NAN, 0.0, 0.0], 0).unwrap_err().to_string();
    assert!(e.contains("angular_velocity.x") && e.contains("NaN"), "{e}");
    let e = r.on_vehicle_rate(0, [0.0, 100.0, 0.0], 0).unwrap_err().to_string();
    assert!(e.contains("angular_velocity.y") && e.contains("100"), "{e}");
    r.on_vehicle_rate(5 * MS, [0.0; 3], 5 * MS).unwrap();
    assert!(r.on_vehicle_rate(4 * MS, [0.0; 3], 5 * MS).is_err(), "out of order");
    assert_eq!(r.counters().vehicle_rejected, 3);
}

#[test]
fn the_joint_rates_friction_is_added_to_a_still_payloads_effort() {
    let mut r = with_friction(0.03, 0.2);
    r.on_imu(0, [0.0; 3], 0).unwrap();
    // No joint state yet: no feed-forward.
    let out = r.step_timer(0);
    assert_eq!((out.feedforward_nm, out.effort_nm), ([0.0; 3], [0.0; 3]));
    r.on_joint_arrays(0, [0.0; 3], [1.0, -2.0, 0.5], 0).unwrap();
    let out = r.step_timer(MS / 2);
    assert_eq!(out.feedforward_nm, [0.03, -0.06, 0.015]);
    // The payload is still and the reference zero: the effort is the feed-forward.
    assert_eq!(out.effort_nm, out.feedforward_nm);
    assert_eq!((r.counters().feedforward_steps, r.counters().feedforward_limited_steps), (1, 0));
}

#[test]
fn the_bound_cuts_and_counts() {
    let mut r = with_friction(0.03, 0.05);
    r.on_imu(0, [0.0; 3], 0).unwrap();
    r.on_joint_arrays(0, [0.0; 3], [1.0, -2.0, 0.5], 0).unwrap();
    let out = r.step_timer(0);
    assert_eq!(out.feedforward_nm, [0.03, -0.05, 0.015]);
    assert!(out.feedforward_limited);
    assert_eq!(r.counters().feedforward_limited_steps, 1);
}

#[test]
fn after_an_outage_the_feedforward_ramps_in_with_the_effort() {
    let mut r = with_friction(0.03, 0.2);
    r.on_imu(0, [0.0; 3], 0).unwrap();
    r.on_joint_arrays(0, [0.0; 3], [1.0, 0.0, 0.0], 0).unwrap();
    assert_eq!(r.step_timer(0).effort_nm[0], 0.03);
    // Stale: zero effort.
    assert_eq!(r.step_timer(100 * MS).effort_nm, [0.0; 3]);
    r.on_imu(101 * MS, [0.0; 3], 101 * MS).unwrap();
    r.on_joint_arrays(101 * MS, [0.0; 3], [1.0, 0.0, 0.0], 101 * MS).unwrap();
    let first = r.step_timer(101 * MS).effort_nm[0];
    assert!(first.abs() < 1e-12, "the ramp starts at zero: {first}");
    let later = r.step_timer(102 * MS).effort_nm[0];
    assert!(later > 0.0 && later < 0.03, "{later}");
}

#[test]
fn the_vehicle_rate_s_bias_is_estimated_against_the_payload_gyro_and_the_encoders() {
    let frame = FrameFeedforward { bias_time_s: 10.0, ..frame_model() };
    let feedforward = FeedforwardParams { frame, ..FeedforwardParams::default() };
    let mut r = ControllerRuntime::new(ControllerParams { trigger: Trigger::Timer, feedforward, ..paper() }).unwrap();
    // The base turns at 0.3 rad/s in yaw; the azimuth joint counters it and
    // the payload is still; the frame IMU reads the turn plus its bias.
    let bias = [0.01, -0.02, 0.005];
    for k in 0..60_000 {
        let t = k * MS;
        r.on_imu(t, [0.0; 3], t).unwrap();
        r.on_joint_arrays(t, [0.0; 3], [-0.3, 0.0, 0.0], t).unwrap();
        r.on_vehicle_rate(t, [bias[0], bias[1], 0.3 + bias[2]], t).unwrap();
        r.step_timer(t);
    }
    let b = r.vehicle_rate_bias_rad_s();
    for i in 0..3 {
        assert!((b[i] - bias[i]).abs() < 1e-4, "estimated {b:?}, true {bias:?}");
    }
}
