//! The attitude estimate, attitude setpoints and the yaw modes.

use super::*;

#[test]
fn attitude_setpoints_hold_the_reference_frame_attitude() {
    // The payload is at pitch −60° (joints, vehicle level); the command
    // is pitch −50°: the error is +10° about payload y... i.e. the
    // payload must pitch up: a positive pitch-joint effort.
    let mut p = ControllerParams { yaw_mode: YawMode::Lock, ..ControllerParams::default() };
    p.attitude.source = AttitudeSource::Gyro;
    let mut r = ControllerRuntime::new(p).unwrap();
    r.on_joint_state(0, &names(), &[0.0, 0.0, -60_f64.to_radians()], &[], 0).unwrap();
    r.on_angle_setpoint(0, [0.0, -50_f64.to_radians(), 0.0], 0).unwrap();
    r.on_imu(0, [0.0; 3], 0).unwrap();
    let out = r.step_timer(0);
    let e = axes::joint_to_payload(out.report.e);
    assert!((e[1] + 10_f64.to_radians()).abs() < 1e-9 && e[0].abs() < 1e-9 && e[2].abs() < 1e-9, "{e:?}");
    assert!(out.effort_nm[2] > 0.0, "{:?}", out.effort_nm);
    let rpy = attitude::to_euler(&r.attitude().0);
    assert!((rpy[1] + 60_f64.to_radians()).abs() < 1e-9, "start attitude from the joints: {rpy:?}");
}

#[test]
fn switching_the_yaw_mode_live_does_not_jump_the_attitude_error() {
    let mut p = ControllerParams { yaw_mode: YawMode::Lock, ..ControllerParams::default() };
    p.attitude.source = AttitudeSource::Gyro;
    let mut r = ControllerRuntime::new(p.clone()).unwrap();
    r.on_angle_setpoint(0, [0.0, -0.5, 0.0], 0).unwrap();
    let mut prev: Option<[f64; 3]> = None;
    let mut largest = 0.0_f64;
    for k in 0..3000 {
        let t = k * MS;
        // The vehicle has turned 20° (the payload held): lock keeps the
        // earth yaw, follow walks the target over to the vehicle's.
        r.on_joint_state(t, &names(), &[-20_f64.to_radians(), 0.0, -0.5], &[], t).unwrap();
        r.on_imu(t, [0.0; 3], t).unwrap();
        if k == 1000 {
            p.yaw_mode = YawMode::Follow;
            r.retune(p.clone()).unwrap();
        }
        if k == 2000 {
            p.yaw_mode = YawMode::Lock;
            r.retune(p.clone()).unwrap();
        }
        let e = r.step_timer(t).report.e;
        if let Some(pe) = prev {
            largest = largest.max((0..3).map(|i| (e[i] - pe[i]).abs()).fold(0.0, f64::max));
        }
        prev = Some(e);
    }
    // 20° approached with a 0.3 s time constant: at most ~1.1 mrad per 1 ms step.
    assert!(largest < 2e-3, "largest step change of the attitude error {largest} rad");
}

/// An IMU's extras at rest with the payload rolled by `roll` (rad):
/// gravity's specific force, no driver orientation.
fn up(roll: f64) -> ImuExtras {
    let g = gimbal_core::control::estimator::GRAVITY_M_S2;
    ImuExtras { accel_m_s2: Some([0.0, g * roll.sin(), g * roll.cos()]), orientation_xyzw: None }
}

#[test]
fn after_an_imu_gap_beyond_the_timeout_roll_and_pitch_are_levelled_afresh_and_the_bias_learns_nothing() {
    // The payload still and level, then the IMU silent while the payload
    // tips 10° in roll (a restarted platform, an outage); the samples
    // come back with the accelerometer showing the new attitude.
    let tipped = 10_f64.to_radians();
    // imu_timeout_s is 50 ms; late samples within it keep the estimate.
    for (gap_ms, relevel) in [(1000, true), (60, true), (40, false)] {
        let mut r = ControllerRuntime::new(paper()).unwrap();
        let mut t = 0;
        for _ in 0..1000 {
            r.on_imu_full(t, [0.0; 3], up(0.0), t).unwrap();
            r.step_timer(t);
            t += MS;
        }
        let yaw_before = attitude::to_euler(&r.attitude().0)[2];
        let mut status = Status::Running;
        for _ in 0..gap_ms {
            status = r.step_timer(t).status;
            t += MS;
        }
        assert_eq!(status == Status::Stale, relevel, "gap {gap_ms} ms: {status:?}");
        r.on_imu_full(t, [0.0; 3], up(tipped), t).unwrap();
        r.step_timer(t);
        let rpy = attitude::to_euler(&r.attitude().0);
        assert_eq!(r.counters().attitude_relevels, u64::from(relevel), "gap {gap_ms} ms");
        if relevel {
            assert!((rpy[0] - tipped).abs() < 1e-3, "roll {rpy:?} after a {gap_ms} ms gap");
            assert!((rpy[2] - yaw_before).abs() < 1e-9, "yaw kept: {rpy:?}");
        } else {
            // One complementary step over the gap: k_P × 40 ms of the
            // 10° error, 0.4°.
            assert!(rpy[0].abs() < 0.05 * tipped, "a {gap_ms} ms gap keeps the estimate: {rpy:?}");
        }
        for _ in 0..3000 {
            t += MS;
            r.on_imu_full(t, [0.0; 3], up(tipped), t).unwrap();
            r.step_timer(t);
        }
        let bias_dps = r.attitude().1.norm().to_degrees();
        if relevel {
            assert!(bias_dps < 0.005, "bias {bias_dps} °/s learnt from a levelled restart");
        } else {
            // What the re-levelling avoids: k_I / k_P × 10° ≈ 0.5 °/s.
            assert!(bias_dps > 0.2, "bias {bias_dps} °/s");
        }
    }
}

#[test]
fn while_disabled_the_attitude_estimate_follows_the_payload() {
    // Level and still, disabled, then turned 30° in yaw (by hand) over
    // 1 s and tipped 5° in roll; enabled again, the estimate has both.
    let mut r = ControllerRuntime::new(paper()).unwrap();
    let mut t = 0;
    let step = |r: &mut ControllerRuntime, t: &mut i64, rate: [f64; 3], roll: f64| {
        r.on_imu_full(*t, rate, up(roll), *t).unwrap();
        let out = r.step_timer(*t);
        *t += MS;
        out.status
    };
    for _ in 0..500 {
        assert_eq!(step(&mut r, &mut t, [0.0; 3], 0.0), Status::Running);
    }
    r.set_enabled(false, t).unwrap();
    let yaw_rate = 30_f64.to_radians();
    for _ in 0..1000 {
        assert_eq!(step(&mut r, &mut t, [0.0, 0.0, yaw_rate], 0.0), Status::Disabled);
    }
    let roll_rate = 5_f64.to_radians() / 0.1;
    for k in 0..100 {
        let roll = 5_f64.to_radians() * f64::from(k + 1) / 100.0;
        assert_eq!(step(&mut r, &mut t, [roll_rate, 0.0, 0.0], roll), Status::Disabled);
    }
    r.set_enabled(true, t - MS).unwrap();
    assert_eq!(step(&mut r, &mut t, [0.0; 3], 5_f64.to_radians()), Status::Running);
    let rpy = attitude::to_euler(&r.attitude().0);
    assert!((rpy[2].to_degrees() - 30.0).abs() < 0.1, "yaw {rpy:?}");
    assert!((rpy[0].to_degrees() - 5.0).abs() < 0.2, "roll {rpy:?}");
    assert_eq!(r.counters().attitude_relevels, 0, "followed, not levelled afresh");
}

#[test]
fn imu_before_the_joint_states_the_estimate_still_starts_from_the_joint_angles() {
    // The Jacobian mapping waits for joint states; the IMU comes first.
    // The estimate must not start then (vehicle level, joints unknown)
    // but at the first running step, from the joint angles.
    let mut p = ControllerParams::default();
    p.attitude.source = AttitudeSource::Gyro;
    let mut r = ControllerRuntime::new(p).unwrap();
    let mut t = 0;
    for _ in 0..100 {
        r.on_imu(t, [0.0; 3], t).unwrap();
        assert_eq!(r.step_timer(t).status, Status::StaleJointStates);
        t += MS;
    }
    let pitch = -60_f64.to_radians();
    r.on_joint_state(t, &names(), &[0.0, 0.0, pitch], &[], t).unwrap();
    r.on_imu(t, [0.0; 3], t).unwrap();
    assert_eq!(r.step_timer(t).status, Status::Running);
    let rpy = attitude::to_euler(&r.attitude().0);
    assert!((rpy[1] - pitch).abs() < 1e-9, "{rpy:?}");
}

#[test]
fn imu_orientation_source_refuses_an_imu_without_orientation() {
    let mut p = paper();
    p.attitude.source = AttitudeSource::ImuOrientation;
    let mut r = ControllerRuntime::new(p).unwrap();
    let e = r.on_imu_full(0, [0.0; 3], ImuExtras::default(), 0).unwrap_err();
    assert!(matches!(e, InputError::NoOrientation) && e.to_string().contains("attitude.source"), "{e}");
    let q = attitude::from_euler(0.1, -0.4, 0.3);
    let extras = ImuExtras { accel_m_s2: None, orientation_xyzw: Some([q.i, q.j, q.k, q.w]) };
    r.on_imu_full(MS, [0.0; 3], extras, MS).unwrap();
    r.step_timer(MS);
    assert!(r.attitude().0.angle_to(&q) < 1e-12);
}

#[test]
fn yaw_follow_turns_the_target_with_the_vehicle_and_lock_holds_it() {
    // Follow: the goal stops the deadband (0.75°) short of the vehicle's heading.
    for (mode, want_deg) in [(YawMode::Follow, 29.25), (YawMode::Lock, 0.0)] {
        let mut p = ControllerParams { yaw_mode: mode, ..ControllerParams::default() };
        p.attitude.source = AttitudeSource::Gyro;
        let mut r = ControllerRuntime::new(p).unwrap();
        r.on_angle_setpoint(0, [0.0, -0.5, 0.0], 0).unwrap();
        // The vehicle has turned +30° while the payload stayed put: the
        // azimuth joint reads −30°.
        let mut t = 0;
        for k in 0..5000 {
            t = k * MS;
            let az = if k == 0 { 0.0 } else { -30_f64.to_radians() };
            r.on_joint_state(t, &names(), &[az, 0.0, -0.5], &[], t).unwrap();
            r.on_imu(t, [0.0; 3], t).unwrap();
            r.step_timer(t);
        }
        let _ = t;
        let y = r.targets.target[2].unwrap().angle.to_degrees();
        assert!((y - want_deg).abs() < 0.01, "{mode:?}: yaw target {y}");
    }
}

#[test]
fn a_mode_change_keeps_the_camera_where_it_looks_unless_a_setpoint_came_with_it() {
    // The vehicle has turned 20° and the payload follows it; then yaw goes
    // to lock: held where it looks (20°), or at a setpoint sent with the
    // change (earth yaw 5°).
    for (with_setpoint, want_deg) in [(false, 20.0 - 0.75), (true, 5.0)] {
        let mut p = ControllerParams { yaw_mode: YawMode::Follow, ..ControllerParams::default() };
        p.attitude.source = AttitudeSource::Gyro;
        let mut r = ControllerRuntime::new(p.clone()).unwrap();
        r.on_angle_setpoint(0, [0.0, -0.5, 0.0], 0).unwrap();
        for k in 0..6000 {
            let t = k * MS;
            let az = if k == 0 { 0.0 } else { -20_f64.to_radians() };
            r.on_joint_state(t, &names(), &[az, 0.0, -0.5], &[], t).unwrap();
            r.on_imu(t, [0.0; 3], t).unwrap();
            if k == 3000 {
                p.yaw_mode = YawMode::Lock;
                r.retune(p.clone()).unwrap();
                if with_setpoint {
                    r.on_angle_setpoint(t, [0.0, -0.5, 5_f64.to_radians()], t).unwrap();
                }
            }
            r.step_timer(t);
        }
        let y = r.targets.target[2].unwrap().angle.to_degrees();
        assert!(
            (y - want_deg).abs() < 0.05,
            "setpoint with the change {with_setpoint}: yaw target {y}°, want {want_deg}°"
        );
    }
}
