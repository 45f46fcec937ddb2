use super::*;
use crate::BaseMotion;
use gimbal_core::params::ParamValue;

#[test]
fn default_scenario_is_the_paper_disturbance() {
    assert_eq!(
        Scenario::default().base_motion().rate_and_acceleration(0.3),
        BaseMotion::paper().rate_and_acceleration(0.3)
    );
}

#[test]
fn samples_are_stamped_on_exact_periods_and_repeatable() {
    let mut a = SimRuntime::new(SimNodeParams { gyro_noise_rad_s: 0.01, ..SimNodeParams::default() }).unwrap();
    let mut b = a.clone();
    for _ in 0..3 {
        a.advance([0.01, 0.0, 0.0]).unwrap();
        b.advance([0.01, 0.0, 0.0]).unwrap();
    }
    assert_eq!(a.sample().stamp_ns, 3_000_000);
    assert_eq!(a.sample(), b.sample());
}

#[test]
fn actuation_delay_applies_each_effort_later() {
    let p = SimNodeParams { actuation_delay_s: 0.002, ..SimNodeParams::default() };
    let mut delayed = SimRuntime::new(p).unwrap();
    let mut direct = SimRuntime::new(SimNodeParams::default()).unwrap();
    let e = |k: u64| [0.01 * k as f64, 0.0, -0.02];
    for k in 0..10 {
        delayed.advance(e(k)).unwrap();
        // Two periods late, zero before the first arrives.
        direct.advance(if k >= 2 { e(k - 2) } else { [0.0; 3] }).unwrap();
    }
    assert_eq!(delayed.sample().truth, direct.sample().truth);
}

#[test]
fn duration_ends_the_run() {
    let mut p = SimNodeParams::default();
    p.scenario.duration_s = 0.002;
    let mut r = SimRuntime::new(p).unwrap();
    assert!(!r.done());
    r.advance([0.0; 3]).unwrap();
    r.advance([0.0; 3]).unwrap();
    assert!(r.done());
}

#[test]
fn command_axis_parameter_selects_the_payload_axis() {
    let mut p = SimNodeParams::default();
    p.set_one("scenario.command_axis", &ParamValue::String("roll".into())).unwrap();
    let c = p.scenario.command().unwrap();
    assert!(c[0].value(0.5) > 0.0 && c[1].value(0.5) == 0.0);
    assert!(p.set_one("scenario.command_axis", &ParamValue::String("yaw".into())).is_err());
}

#[test]
fn invalid_params_are_refused_by_name() {
    let mut p = SimNodeParams::default();
    p.plant.inertia_azimuth_kg_m2[0] = 0.0;
    assert!(SimRuntime::new(p).unwrap_err().to_string().contains("plant.inertia_azimuth_kg_m2[0]"));
    let mut set = gimbal_core::params::ParamSet::new();
    set.insert("physics_substeps", ParamValue::Integer(0));
    assert!(SimNodeParams::default().with(&set).unwrap_err().to_string().contains("physics_substeps"));
}

fn with_faults(f: impl FnOnce(&mut SimNodeParams)) -> SimRuntime {
    let mut p = SimNodeParams::default();
    f(&mut p);
    SimRuntime::new(p).unwrap()
}

fn run_for(rt: &mut SimRuntime, steps: usize, effort: [f64; 3]) -> Vec<SimSample> {
    (0..steps)
        .map(|_| {
            let s = *rt.sample();
            rt.advance(effort).unwrap();
            s
        })
        .collect()
}

#[test]
fn a_dropout_marks_its_window_only() {
    let mut rt = with_faults(|p| {
        p.faults.dropout_start_s = 0.010;
        p.faults.dropout_duration_s = 0.005;
    });
    let dropped: Vec<bool> = run_for(&mut rt, 20, [0.0; 3]).iter().map(|s| s.dropped).collect();
    assert_eq!(dropped.iter().filter(|&&d| d).count(), 5);
    assert!(dropped[10] && dropped[14] && !dropped[9] && !dropped[15]);
}

#[test]
fn a_noise_burst_adds_noise_in_its_window_only() {
    let mut clean = with_faults(|_| {});
    let mut noisy = with_faults(|p| {
        p.faults.noise_burst_start_s = 0.005;
        p.faults.noise_burst_duration_s = 0.005;
        p.faults.noise_burst_rad_s = 0.01;
    });
    let (a, b) = (run_for(&mut clean, 15, [0.0; 3]), run_for(&mut noisy, 15, [0.0; 3]));
    for k in 0..15 {
        let same = a[k].measurement.gyro_rad_s == b[k].measurement.gyro_rad_s;
        assert_eq!(same, !(5..10).contains(&k), "sample {k}");
    }
}

#[test]
fn a_stuck_gyro_axis_repeats_its_value() {
    let mut rt = with_faults(|p| {
        p.faults.stuck_gyro_axis = Some(1);
        p.faults.stuck_gyro_start_s = 0.002;
    });
    let s = run_for(&mut rt, 50, [0.0, 0.0, 0.3]);
    let v = s[2].measurement.gyro_rad_s[1];
    assert!(s[2..].iter().all(|x| x.measurement.gyro_rad_s[1] == v));
    assert!(s[49].truth.payload_rate_rad_s[1] != v, "the truth moves on");
}

#[test]
fn a_dead_motor_produces_no_torque() {
    let mut dead = with_faults(|p| {
        p.faults.dead_motor = Some(2);
        p.faults.dead_motor_start_s = 0.0;
    });
    let mut zero = with_faults(|_| {});
    let a = run_for(&mut dead, 20, [0.0, 0.0, 0.5]);
    let b = run_for(&mut zero, 20, [0.0; 3]);
    assert_eq!(a[19].truth, b[19].truth);
}

#[test]
fn a_base_step_changes_the_base_rate_at_its_time() {
    let mut rt = with_faults(|p| {
        p.scenario.base_step_time_s = 0.005;
        p.scenario.base_step_rad_s = [0.0, 0.0, 0.2];
    });
    let mut reference = with_faults(|_| {});
    let (a, b) = (run_for(&mut rt, 10, [0.0; 3]), run_for(&mut reference, 10, [0.0; 3]));
    assert_eq!(a[4].truth.base_rate_rad_s, b[4].truth.base_rate_rad_s);
    assert!((a[6].truth.base_rate_rad_s[2] - b[6].truth.base_rate_rad_s[2] - 0.2).abs() < 1e-12);
}

#[test]
fn faults_are_validated_by_name() {
    let mut p = SimNodeParams::default();
    assert!(
        p.set_one("faults.dead_motor", &ParamValue::String("yaw".into()))
            .unwrap_err()
            .to_string()
            .contains("faults.dead_motor")
    );
    p.faults.noise_burst_rad_s = -1.0;
    assert!(p.validate().unwrap_err().to_string().contains("faults.noise_burst_rad_s"));
}

#[test]
fn a_yaw_turn_integrates_to_the_right_heading() {
    // Still base otherwise; 20 °/s for 5 s from 0.5 s: the heading ends at 100°.
    let mut rt = with_faults(|p| {
        p.scenario.base_amplitude_rad_s = [0.0; 3];
        p.scenario.yaw_turn_rate_rad_s = 20.0_f64.to_radians();
        p.scenario.yaw_turn_start_s = 0.5;
        p.scenario.yaw_turn_duration_s = 5.0;
    });
    let s = run_for(&mut rt, 6000, [0.0; 3]);
    assert_eq!(s[499].truth.base_rate_rad_s[2], 0.0);
    assert!((s[500].truth.base_rate_rad_s[2] - 20.0_f64.to_radians()).abs() < 1e-15);
    assert_eq!(s[5500].truth.base_rate_rad_s[2], 0.0);
    let yaw = |k: usize| gimbal_core::geometry::attitude::to_euler(&s[k].truth.base_attitude)[2];
    // RK4's last stage of the substep ending at the onset already sees the
    // new rate: +rate·h/6 while turning (h = 0.1 ms), given back at the end.
    let edge = 20.0_f64.to_radians() * 1e-4 / 6.0;
    assert!((yaw(3000) - 50.0_f64.to_radians() - edge).abs() < 1e-9, "{}", yaw(3000).to_degrees());
    assert!((yaw(5999) - 100.0_f64.to_radians()).abs() < 1e-9, "{}", yaw(5999).to_degrees());
    // The payload is dragged along only through the azimuth friction (no torque applied).
    assert!(gimbal_core::geometry::attitude::to_euler(&s[5999].truth.payload_attitude)[2] > 0.0);
}

#[test]
fn a_yaw_turn_adds_to_the_base_step() {
    let mut p = SimNodeParams::default();
    p.scenario.base_step_time_s = 1.0;
    p.scenario.base_step_rad_s = [0.0, 0.0, 0.1];
    p.scenario.yaw_turn_rate_rad_s = 0.2;
    p.scenario.yaw_turn_start_s = 2.0;
    p.scenario.yaw_turn_duration_s = 1.0;
    let base = p.scenario.base_motion();
    let wave = Scenario::default().base_motion();
    let dz = |t: f64| base.rate_and_acceleration(t).0[2] - wave.rate_and_acceleration(t).0[2];
    assert!(dz(0.5).abs() < 1e-15 && (dz(1.5) - 0.1).abs() < 1e-15);
    assert!((dz(2.5) - 0.3).abs() < 1e-15 && (dz(3.5) - 0.1).abs() < 1e-15);
    assert_eq!(base.rate_and_acceleration(2.5).0[0], wave.rate_and_acceleration(2.5).0[0]);
}

#[test]
fn a_start_pose_starts_still_and_the_accelerometer_sees_it() {
    let mut rt = with_faults(|p| p.plant.initial_joint_angles_rad = [0.0, 0.0, std::f64::consts::FRAC_PI_2]);
    let s = *rt.sample();
    assert!(nalgebra::Vector3::from(s.truth.payload_rate_rad_s).norm() < 1e-15);
    // Camera down: up is the payload's −x.
    let a = s.measurement.accel_m_s2;
    assert!((a[0] + 9.80665).abs() < 1e-12 && a[1].abs() < 1e-12 && a[2].abs() < 1e-12, "{a:?}");
    rt.advance([0.0; 3]).unwrap();
    assert!(rt.sample().measurement.accel_m_s2.iter().all(|x| x.is_finite()));
}

#[test]
fn gyro_bias_and_accelerometer_parameters_reach_the_sensors() {
    let mut plain = with_faults(|_| {});
    let mut biased = with_faults(|p| {
        p.set_one("sensors.gyro_bias_rad_s", &ParamValue::DoubleArray(vec![0.01, 0.0, -0.01])).unwrap();
        p.set_one("sensors.accel_bias_m_s2", &ParamValue::DoubleArray(vec![0.0, 0.5, 0.0])).unwrap();
        p.set_one("sensors.accel_noise_m_s2", &ParamValue::Double(0.02)).unwrap();
    });
    let (a, b) = (run_for(&mut plain, 5, [0.0; 3]), run_for(&mut biased, 5, [0.0; 3]));
    for k in 0..5 {
        assert_eq!(a[k].truth, b[k].truth);
        let (ga, gb) = (a[k].measurement.gyro_rad_s, b[k].measurement.gyro_rad_s);
        assert!((gb[0] - ga[0] - 0.01).abs() < 1e-15 && gb[1] == ga[1] && (gb[2] - ga[2] + 0.01).abs() < 1e-15);
        let (aa, ab) = (a[k].measurement.accel_m_s2, b[k].measurement.accel_m_s2);
        assert!(ab[0] != aa[0] && (ab[1] - aa[1] - 0.5).abs() < 0.2, "{aa:?} {ab:?}");
    }
}

#[test]
fn new_sim_parameters_are_validated_by_name() {
    let refused = |name: &str, v: ParamValue| {
        let mut p = SimNodeParams::default();
        let r = p.set_one(name, &v).and_then(|()| p.validate());
        let msg = r.unwrap_err().to_string();
        assert!(msg.contains(name), "{name}: {msg}");
    };
    refused("sensors.gyro_bias_rad_s", ParamValue::DoubleArray(vec![0.0, 0.0]));
    refused("sensors.gyro_bias_rad_s", ParamValue::DoubleArray(vec![0.0, f64::NAN, 0.0]));
    refused("sensors.accel_bias_m_s2", ParamValue::DoubleArray(vec![f64::INFINITY, 0.0, 0.0]));
    refused("sensors.accel_noise_m_s2", ParamValue::Double(-0.1));
    refused("sensors.publish_orientation", ParamValue::Double(1.0));
    refused("scenario.yaw_turn_rate_rad_s", ParamValue::Double(f64::NAN));
    refused("scenario.yaw_turn_start_s", ParamValue::Double(-1.0));
    refused("scenario.yaw_turn_duration_s", ParamValue::Double(-5.0));
    refused("plant.mass_kg", ParamValue::DoubleArray(vec![0.0, -0.5, 0.0]));
    refused("plant.cg_offset_m", ParamValue::DoubleArray(vec![0.0; 8]));
    refused("plant.end_stop_stiffness_nm_per_rad", ParamValue::Double(-1.0));
    // A stop that the physics step cannot resolve.
    let mut p = SimNodeParams::default();
    p.plant.joint_upper_rad[2] = 1.0;
    p.plant.end_stop_stiffness_nm_per_rad = 1e8;
    let msg = p.validate().unwrap_err().to_string();
    assert!(msg.contains("plant.end_stop_stiffness_nm_per_rad") && msg.contains("physics_substeps"), "{msg}");
    p.plant.joint_upper_rad[2] = 1e9;
    assert!(p.validate().is_ok(), "no stop set: the stiffness is never used");
    let names: Vec<String> = SimNodeParams::default().describe().into_iter().map(|d| d.name).collect();
    for n in [
        "sensors.gyro_bias_rad_s",
        "sensors.accel_noise_m_s2",
        "sensors.accel_bias_m_s2",
        "sensors.publish_orientation",
        "scenario.yaw_turn_rate_rad_s",
        "scenario.yaw_turn_start_s",
        "scenario.yaw_turn_duration_s",
        "plant.initial_joint_angles_rad",
        "plant.mass_kg",
        "plant.cg_offset_m",
        "plant.joint_lower_rad",
        "plant.joint_upper_rad",
    ] {
        assert!(names.iter().any(|x| x == n), "{n} described");
    }
}

#[test]
fn a_gravity_loaded_run_differs_from_the_balanced_one_only_when_unbalanced() {
    let mut balanced = with_faults(|_| {});
    let mut massive_but_centred = with_faults(|p| p.plant.mass_kg = [1.0, 1.0, 1.0]);
    let mut offset = with_faults(|p| {
        p.plant.mass_kg = [0.0, 0.0, 0.5];
        p.plant.cg_offset_m[6] = 0.005;
    });
    let a = run_for(&mut balanced, 200, [0.0; 3]);
    let b = run_for(&mut massive_but_centred, 200, [0.0; 3]);
    let c = run_for(&mut offset, 200, [0.0; 3]);
    assert_eq!(a[199].truth, b[199].truth, "mass at the rotation point changes nothing");
    assert!(c[199].truth.joint_position_rad[2] > a[199].truth.joint_position_rad[2] + 1e-5, "the nose drops");
}

/// Live parameters the node, not [`SimRuntime`], reads (each where it is
/// used, from `params()`, so a live set applies): the lockstep
/// hand-shake and message options.
/// plant.initial_joint_angles_rad is the pose at t = 0: it applies
/// from the next run (`~/run`, `~/reset`), not mid-run.
const READ_BY_THE_NODE: [&str; 9] = [
    "plant.initial_joint_angles_rad",
    "publish_setpoints",
    "autostart",
    "effort_timeout_s",
    "resend_period_s",
    "effort_stale_s",
    "sensors.publish_orientation",
    "vehicle.rate_hz",
    "truth.topics_rate_hz",
];

/// Live parameters that act only with the flight profile, which refuses
/// unbalanced frames: checked from a balanced flight instead.
const FLIGHT_ONLY: &[&str] = &["scenario", "flight.scale", "orbit.radius_m", "orbit.speed_m_s", "orbit.altitude_m"];

/// What a run shows from sample 100 on (a live set there), 400 samples.
fn fingerprint(p: &SimNodeParams, change: Option<&SimNodeParams>) -> Vec<String> {
    let mut rt = SimRuntime::new(p.clone()).unwrap();
    let mut out = Vec::new();
    for k in 0..500 {
        if k == 100
            && let Some(c) = change
        {
            rt.reconfigure(c.clone(), false).unwrap();
        }
        if k >= 100 {
            out.push(format!("{:?} {}", rt.sample(), rt.done()));
        }
        let w = 0.05 * (k as f64 * 0.05).sin();
        if rt.advance([w, -w, 0.5 * w]).is_err() {
            out.push("diverged".into());
            break;
        }
    }
    out
}

#[test]
fn every_live_parameter_changes_the_run_when_set_during_it() {
    // Faults armed later in the run, so their times and sizes matter.
    let mut base = SimNodeParams {
        faults: Faults {
            dropout_start_s: 0.3,
            dropout_duration_s: 0.05,
            noise_burst_start_s: 0.3,
            noise_burst_duration_s: 0.1,
            noise_burst_rad_s: 0.01,
            stuck_gyro_axis: Some(0),
            stuck_gyro_start_s: 0.35,
            dead_motor: Some(1),
            dead_motor_start_s: 0.4,
        },
        ..SimNodeParams::default()
    };
    base.scenario.base_step_time_s = 0.35;
    base.scenario.base_step_rad_s = [0.05, 0.0, 0.02];
    (base.scenario.yaw_turn_rate_rad_s, base.scenario.yaw_turn_start_s) = (0.5, 0.3);
    base.scenario.yaw_turn_duration_s = 0.1;
    (base.scenario.vibration_hz, base.scenario.vibration_rad_s) = ([120.0; 3], [0.01; 3]);
    // Gravity acts (a mass off the axes), end stops are reached.
    base.plant.mass_kg = [0.3; 3];
    base.plant.cg_offset_m = [0.0, 0.0, 0.01, 0.0, 0.0, 0.01, 0.01, 0.0, 0.0];
    base.plant.joint_lower_rad = [-0.005; 3];
    base.plant.joint_upper_rad = [0.005; 3];
    base.scenario.command_axis = Some(gimbal_core::Axis::Pitch);
    base.validate().unwrap();
    let reference = fingerprint(&base, None);
    let words = ["none", "x", "y", "z", "pitch", "roll", "azimuth", "lockstep", "realtime"];
    let mut no_effect = Vec::new();
    for d in base.describe().into_iter().filter(|d| !d.read_only()) {
        if READ_BY_THE_NODE.contains(&d.name.as_str()) || FLIGHT_ONLY.contains(&d.name.as_str()) {
            continue;
        }
        let changed = gimbal_core::params::candidate_values(&d.value, &words).into_iter().find_map(|v| {
            let mut q = base.clone();
            q.set_one(&d.name, &v).ok()?;
            q.validate().ok()?;
            (fingerprint(&base, Some(&q)) != reference).then_some(v)
        });
        if changed.is_none() {
            no_effect.push(d.name);
        }
    }
    let mut flight = SimNodeParams::default();
    flight.scenario.profile = super::Profile::Flight;
    let reference = fingerprint(&flight, None);
    for (name, value) in [("scenario", "paper"), ("flight.scale", "0.5")] {
        let mut q = flight.clone();
        q.set_one(name, &gimbal_core::params::parse_param_literal(value).unwrap()).unwrap();
        if fingerprint(&flight, Some(&q)) == reference {
            no_effect.push(name.to_owned());
        }
    }
    let mut orbit = SimNodeParams::default();
    orbit.scenario.profile = super::Profile::Orbit;
    let reference = fingerprint(&orbit, None);
    for (name, value) in [("orbit.radius_m", "30.0"), ("orbit.speed_m_s", "2.0"), ("orbit.altitude_m", "20.0")] {
        let mut q = orbit.clone();
        q.set_one(name, &gimbal_core::params::parse_param_literal(value).unwrap()).unwrap();
        if fingerprint(&orbit, Some(&q)) == reference {
            no_effect.push(name.to_owned());
        }
    }
    assert!(no_effect.is_empty(), "accepted live but no effect on the run: {no_effect:?}");
}
