//! Torque mapping to the joints (Jacobian, the paper's pairing) and the soft joint limits.

use super::*;

#[test]
fn jacobian_mapping_without_joint_states_gives_zero_effort() {
    let mut r = ControllerRuntime::new(ControllerParams::default()).unwrap();
    r.on_imu(0, [0.05, 0.0, 0.0], 0).unwrap();
    let out = r.step_timer(0);
    assert_eq!((out.status, out.effort_nm), (Status::StaleJointStates, [0.0; 3]));
    // Stale joint states (older than imu_timeout_s when joint_state_timeout_s is 0) too.
    r.on_joint_state(0, &names(), &[0.0; 3], &[], 0).unwrap();
    r.on_imu(MS, [0.05, 0.0, 0.0], MS).unwrap();
    assert_eq!(r.step_timer(MS).status, Status::Running);
    r.on_imu(60 * MS, [0.05, 0.0, 0.0], 60 * MS).unwrap();
    assert_eq!(r.step_timer(60 * MS).status, Status::StaleJointStates);
}

#[test]
fn jacobian_and_paper_agree_bit_for_bit_at_zero_angles() {
    let mut outs = Vec::new();
    for kinematics in [Kinematics::Jacobian, Kinematics::Paper] {
        for kind in [gimbal_core::control::ControllerKind::Fsmc, gimbal_core::control::ControllerKind::Pi] {
            let mut p = ControllerParams { kinematics, ..ControllerParams::default() };
            p.control.kind = kind;
            let mut r = ControllerRuntime::new(p).unwrap();
            r.on_joint_state(0, &names(), &[0.0; 3], &[], 0).unwrap();
            r.on_imu(0, [0.03, -0.02, 0.01], 0).unwrap();
            outs.push(r.step_timer(0).effort_nm);
        }
    }
    assert_eq!(outs[0], outs[2], "fsmc");
    assert_eq!(outs[1], outs[3], "pi");
    assert!(outs[0].iter().all(|&e| e != 0.0));
}

#[test]
fn at_nadir_a_roll_rate_is_answered_by_the_azimuth_joint() {
    let mut r = ControllerRuntime::new(ControllerParams::default()).unwrap();
    r.on_joint_state(0, &names(), &[0.0, 0.0, -std::f64::consts::FRAC_PI_2], &[], 0).unwrap();
    r.on_imu(0, [0.05, 0.0, 0.0], 0).unwrap();
    let out = r.step_timer(0);
    // Payload x is the azimuth axis at pitch −90°: a restoring torque on azimuth only.
    assert!(out.effort_nm[0] < 0.0 && out.effort_nm[1].abs() < 1e-15 && out.effort_nm[2].abs() < 1e-15);
    assert!((out.jacobian_condition - 1.0).abs() < 1e-12 && !out.jacobian_damped);
    let mut p = paper();
    p.kinematics = Kinematics::Paper;
    let mut r = ControllerRuntime::new(p).unwrap();
    r.on_imu(0, [0.05, 0.0, 0.0], 0).unwrap();
    let out = r.step_timer(0);
    assert!(out.effort_nm[1] < 0.0 && out.effort_nm[0] == 0.0, "paper pairing: roll joint, {:?}", out.effort_nm);
}

#[test]
fn gyro_axes_map_to_their_joints() {
    let mut r = runtime(Trigger::Timer, false);
    // A positive roll rate (x) must produce a restoring torque on the roll joint only.
    r.on_imu(0, [0.05, 0.0, 0.0], 0).unwrap();
    let out = r.step_timer(0);
    assert!(out.effort_nm[1] < 0.0 && out.effort_nm[0] == 0.0 && out.effort_nm[2] == 0.0, "{:?}", out.effort_nm);
}

#[test]
fn effort_towards_a_soft_limit_fades_and_away_from_it_is_kept() {
    let p = ControllerParams { joint_upper_rad: [1e9, 0.5, 1e9], joint_lower_rad: [-1e9, -0.5, -1e9], ..paper() };
    let mut r = ControllerRuntime::new(p).unwrap();
    let names: Vec<String> = ["azimuth_joint", "roll_joint", "pitch_joint"].map(String::from).to_vec();
    // Roll joint 0.48 rad: 0.02 from the upper limit, inside the 0.05 margin.
    r.on_joint_state(0, &names, &[0.0, 0.48, 0.0], &[], 0).unwrap();
    // A negative roll rate makes the controller push roll positive (towards the limit).
    r.on_imu(0, [-0.05, 0.0, 0.0], 0).unwrap();
    let free = runtime(Trigger::Timer, false).step_timer_with(-0.05);
    let out = r.step_timer(0);
    assert!(out.joint_limited[1]);
    assert!((out.effort_nm[1] - free * 0.4).abs() < 1e-12, "{} vs {}", out.effort_nm[1], free);
    // Beyond the limit: nothing towards it; away from it: untouched.
    r.on_joint_state(MS, &names, &[0.0, 0.6, 0.0], &[], MS).unwrap();
    r.on_imu(MS, [-0.05, 0.0, 0.0], MS).unwrap();
    assert_eq!(r.step_timer(MS).effort_nm[1], 0.0);
    r.on_imu(2 * MS, [0.5, 0.0, 0.0], 2 * MS).unwrap();
    let out = r.step_timer(2 * MS);
    assert!(out.effort_nm[1] < 0.0 && !out.joint_limited[1]);
}

impl ControllerRuntime {
    fn step_timer_with(&mut self, roll_rate: f64) -> f64 {
        self.on_imu(0, [roll_rate, 0.0, 0.0], 0).unwrap();
        self.step_timer(0).effort_nm[1]
    }
}
