//! The edges to the hardware: start disabled, calibration, mounting, motor sense.

use super::*;

fn hardware_params(calibration_s: f64) -> ControllerParams {
    let mut p = ControllerParams { kinematics: Kinematics::Paper, ..ControllerParams::default() };
    p.edges.start_enabled = false;
    p.edges.calibration.gyro_bias_s = calibration_s;
    p
}

#[test]
fn start_disabled_means_zero_effort_until_enabled_and_enabling_needs_fresh_inputs() {
    let mut r = ControllerRuntime::new(hardware_params(0.0)).unwrap();
    assert!(!r.enabled());
    let e = r.set_enabled(true, 0).unwrap_err();
    assert!(matches!(e, EnableRefused::ImuStale { .. }) && e.to_string().contains("never"), "{e}");
    r.on_imu(0, [0.05, 0.0, 0.0], 0).unwrap();
    let out = r.step_timer(0);
    assert_eq!((out.status, out.effort_nm), (Status::Disabled, [0.0; 3]));
    // Stale by the time of the request: refused, still disabled.
    let e = r.set_enabled(true, 200_000_000).unwrap_err();
    assert!(e.to_string().contains("imu_timeout_s"), "{e}");
    assert!(!r.enabled());
    r.set_enabled(true, 1_000_000).unwrap();
    let out = r.step_timer(1_000_000);
    assert_eq!(out.status, Status::Running);
    assert!(out.effort_nm[1] != 0.0);
}

/// Feeds `seconds` of a simulator run with zero effort; returns the runtime.
fn feed(r: &mut ControllerRuntime, sim: &mut gimbal_plant::SimRuntime, seconds: f64) {
    let n = (seconds * 1000.0).round() as usize;
    for _ in 0..n {
        let s = *sim.sample();
        let m = &s.measurement;
        r.on_joint_state(s.stamp_ns, &names(), &m.joint_position_rad, &m.joint_velocity_rad_s, s.stamp_ns).unwrap();
        r.on_imu(s.stamp_ns, m.gyro_rad_s, s.stamp_ns).unwrap();
        let out = r.step_timer(s.stamp_ns);
        sim.advance(out.effort_nm).unwrap();
    }
}

#[test]
fn the_start_up_calibration_removes_a_half_degree_per_second_bias() {
    use gimbal_plant::runtime::{Scenario, SimNodeParams, SimRuntime};
    let bias = [0.5_f64.to_radians(), -0.5_f64.to_radians(), 0.5_f64.to_radians()];
    let mut sim = SimRuntime::new(SimNodeParams {
        scenario: Scenario { base_amplitude_rad_s: [0.0; 3], ..Scenario::default() },
        gyro_noise_rad_s: 0.002,
        gyro_bias_rad_s: bias,
        ..SimNodeParams::default()
    })
    .unwrap();
    let mut r = ControllerRuntime::new(hardware_params(2.0)).unwrap();
    feed(&mut r, &mut sim, 1.0);
    let e = r.set_enabled(true, sim.sample().stamp_ns).unwrap_err();
    assert!(matches!(e, EnableRefused::Calibrating { .. }), "{e}");
    assert_eq!(r.step_timer(sim.sample().stamp_ns).status, Status::Calibrating);
    feed(&mut r, &mut sim, 1.2);
    let CalibrationState::Done { bias_rad_s } = r.calibration() else { panic!("{:?}", r.calibration()) };
    for i in 0..3 {
        let err_deg_s = (bias_rad_s[i] - bias[i]).to_degrees().abs();
        assert!(err_deg_s < 0.02, "axis {i}: {err_deg_s} deg/s");
    }
    r.set_enabled(true, sim.sample().stamp_ns).unwrap();
    feed(&mut r, &mut sim, 0.1);
    assert_eq!(r.status(), Status::Running);
}

#[test]
fn enabling_while_the_payload_moves_is_refused_with_the_reason() {
    use gimbal_plant::runtime::{SimNodeParams, SimRuntime};
    // The paper's base motion drags the unpowered payload along.
    let mut sim = SimRuntime::new(SimNodeParams { gyro_noise_rad_s: 0.002, ..SimNodeParams::default() }).unwrap();
    let mut r = ControllerRuntime::new(hardware_params(2.0)).unwrap();
    feed(&mut r, &mut sim, 3.0);
    let e = r.set_enabled(true, sim.sample().stamp_ns).unwrap_err();
    assert!(matches!(e, EnableRefused::Moving { .. }), "{e}");
    assert!(e.to_string().contains("moving") || e.to_string().contains("turning"), "{e}");
    assert!(!r.enabled());
    // Disabling is always accepted.
    r.set_enabled(false, sim.sample().stamp_ns).unwrap();
}

#[test]
fn the_edges_undo_a_rotated_imu_and_a_reversed_motor() {
    // IMU turned 90° about z, pitch motor reversed: the controller sees
    // the payload frame, and its pitch effort comes out negated.
    let mut p = ControllerParams { kinematics: Kinematics::Paper, ..ControllerParams::default() };
    p.edges.imu_mounting_rpy_deg = [0.0, 0.0, 90.0];
    p.edges.joint_direction = [1.0, 1.0, -1.0];
    p.edges.joint_zero_offset_rad = [0.0, 0.0, 0.1];
    let mut r = ControllerRuntime::new(p).unwrap();
    let mut plain = ControllerRuntime::new(paper()).unwrap();
    // A payload pitch rate (about y) of 0.05 reads on the IMU's x.
    r.on_imu(0, [0.05, 0.0, 0.0], 0).unwrap();
    plain.on_imu(0, [0.0, 0.05, 0.0], 0).unwrap();
    r.on_joint_state(0, &names(), &[0.0, 0.0, 0.3], &[0.0, 0.0, 1.0], 0).unwrap();
    let (q, qd) = r.joint_state().unwrap();
    assert!((q[2] + 0.2).abs() < 1e-12 && qd[2] == -1.0, "{q:?} {qd:?}");
    let (a, b) = (r.step_timer(0).effort_nm, plain.step_timer(0).effort_nm);
    assert!(b[2] != 0.0);
    let expected = [b[0], b[1], -b[2]];
    for i in 0..3 {
        assert!((a[i] - expected[i]).abs() < 1e-15, "{a:?} vs {expected:?}");
    }
}
