//! Pointing across the envelope (in-process, the two node runtimes back to
//! back): the Jacobian mapping holds the payload at every pose of the grid,
//! the paper's pairing loses it at nadir; attitude holds with a gyro bias
//! and through a vehicle turn in both yaw modes.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use gimbal_core::control::estimator::AttitudeSource;
use gimbal_core::control::{AdaptationLaw, ControllerConfig, ControllerKind};
use gimbal_plant::PlantParams;
use gimbal_runtime::controller::{Kinematics, YawMode};
use gimbal_tools::experiment::envelope::{self, HoldCommand, HoldResult};
use gimbal_tools::experiment::report::entries;
use gimbal_tools::experiment::{Protocol, run_inprocess};

fn configs() -> Vec<ControllerConfig> {
    ControllerKind::ALL.iter().map(|&kind| ControllerConfig { kind, ..ControllerConfig::default() }).collect()
}

fn check_envelope(results: &[HoldResult], what: &str) {
    let level = |c, k| envelope::level(results, c, k).unwrap().worst_rms_dps();
    let (fsmc0, pi0) =
        (level(ControllerKind::Fsmc, Kinematics::Jacobian), level(ControllerKind::Pi, Kinematics::Jacobian));
    for pose in envelope::grid() {
        let get = |c| {
            results
                .iter()
                .find(|r| r.controller == c && r.kinematics == Kinematics::Jacobian && r.pose_deg == pose)
                .unwrap()
        };
        let (f, p) = (get(ControllerKind::Fsmc), get(ControllerKind::Pi));
        assert!(!f.diverged && !p.diverged, "{what} {pose:?}: diverged with the Jacobian mapping");
        let (f, p) = (f.worst_rms_dps(), p.worst_rms_dps());
        assert!(f <= 1.5 * fsmc0, "{what} {pose:?}: FSMC {f:.3} deg/s > 1.5 x level {fsmc0:.3}");
        assert!(p <= 3.0 * pi0, "{what} {pose:?}: PI {p:.3} deg/s > 3 x level {pi0:.3}");
        assert!(f < p, "{what} {pose:?}: FSMC {f:.3} not below PI {p:.3}");
    }
}

#[test]
fn the_jacobian_mapping_holds_the_whole_envelope_and_the_paper_pairing_loses_nadir() {
    let results = envelope::run_envelope(&Protocol::default(), &PlantParams::default(), &configs(), &mut |_| {})
        .expect("envelope runs");
    print!("{}", envelope::format_table(&results));
    check_envelope(&results, "balanced");
    for c in ControllerKind::ALL {
        let nadir = results
            .iter()
            .find(|r| r.controller == c && r.kinematics == Kinematics::Paper && r.pose_deg == [0.0, -90.0, 0.0])
            .unwrap();
        assert!(
            nadir.diverged,
            "{c}: the paper pairing at nadir should lose the payload, got {:?}",
            nadir.rate_rms_dps
        );
    }
}

#[test]
fn an_unbalanced_payload_still_meets_the_envelope_bounds() {
    // 5 mm centre-of-mass offset on the pitch frame (payload 0.5 kg), along x and along z.
    for offset in [[0.005, 0.0, 0.0], [0.0, 0.0, 0.005]] {
        let mut plant = PlantParams::default();
        plant.mass_kg[2] = 0.5;
        plant.cg_offset_m[6..9].copy_from_slice(&offset);
        let mut results = Vec::new();
        for config in configs() {
            for pose in envelope::grid() {
                results.push(
                    envelope::run_hold(
                        &Protocol::default(),
                        &plant,
                        &config,
                        Kinematics::Jacobian,
                        pose,
                        HoldCommand::Rate,
                    )
                    .unwrap(),
                );
            }
        }
        check_envelope(&results, &format!("cg offset {offset:?} m"));
    }
}

#[test]
fn with_the_jacobian_mapping_fsmc_still_beats_pi_on_every_table_entry() {
    let protocol = Protocol { kinematics: Kinematics::Jacobian, ..Protocol::default() };
    let run = |kind| {
        let config = ControllerConfig { kind, ..ControllerConfig::default() };
        run_inprocess(&protocol, &PlantParams::default(), &config, &mut |_, _| {}).unwrap()
    };
    let (pi, fsmc) = (run(ControllerKind::Pi), run(ControllerKind::Fsmc));
    let e = entries(&pi, &fsmc);
    assert_eq!(e.len(), 9, "3 tracking + 6 coupling entries, IAE and ISE each");
    for x in &e {
        assert!(
            x.fsmc.iae < x.pi.iae && x.fsmc.ise < x.pi.ise,
            "{} / {:?}: FSMC {:?} vs PI {:?}",
            x.experiment,
            x.coupling_into,
            x.fsmc,
            x.pi
        );
    }
}

fn bounded() -> ControllerConfig {
    let mut c = ControllerConfig::default();
    c.fsmc.adaptation = AdaptationLaw::Bounded;
    c
}

#[test]
fn a_biased_gyro_drifts_with_gyro_integration_and_not_with_the_complementary_filter() {
    let mut protocol = Protocol { duration_s: 600.0, kinematics: Kinematics::Jacobian, ..Protocol::default() };
    protocol.sensors.gyro_bias_rad_s = [0.5_f64.to_radians(); 3];
    let hold = |source| {
        let p = Protocol { attitude_source: source, ..protocol.clone() };
        envelope::run_hold(
            &p,
            &PlantParams::default(),
            &bounded(),
            Kinematics::Jacobian,
            [0.0, -60.0, 0.0],
            HoldCommand::Angle,
        )
        .unwrap()
    };
    let c = hold(AttitudeSource::Complementary);
    println!("complementary: {:?} after {} s", c.final_error_rpy_deg, c.t_end_s);
    assert!(!c.diverged && c.t_end_s > 599.0);
    assert!(
        c.final_error_rpy_deg[0].abs() < 0.5 && c.final_error_rpy_deg[1].abs() < 0.5,
        "{:?}",
        c.final_error_rpy_deg
    );
    let g = hold(AttitudeSource::Gyro);
    println!("gyro: {:?} after {} s, diverged {}", g.final_error_rpy_deg, g.t_end_s, g.diverged);
    assert!(
        g.diverged || g.final_error_rpy_deg[0].abs() > 5.0 || g.final_error_rpy_deg[1].abs() > 5.0,
        "gyro integration alone should drift: {:?}",
        g.final_error_rpy_deg
    );
}

#[test]
fn a_vehicle_turn_is_ignored_in_lock_and_followed_in_follow() {
    let wrap = |a: f64| (a + 180.0).rem_euclid(360.0) - 180.0;
    for yaw_mode in [YawMode::Lock, YawMode::Follow] {
        let mut protocol = Protocol {
            duration_s: 9.0,
            kinematics: Kinematics::Jacobian,
            attitude_source: AttitudeSource::Complementary,
            yaw_mode,
            ..Protocol::default()
        };
        protocol.scenario.yaw_turn_rate_rad_s = 20_f64.to_radians();
        protocol.scenario.yaw_turn_start_s = 2.0;
        protocol.scenario.yaw_turn_duration_s = 5.0;
        for config in [bounded(), ControllerConfig { kind: ControllerKind::Pi, ..bounded() }] {
            let r = envelope::run_hold(
                &protocol,
                &PlantParams::default(),
                &config,
                Kinematics::Jacobian,
                [0.0, -60.0, 0.0],
                HoldCommand::Angle,
            )
            .unwrap();
            let at = |t: f64| *r.yaw_trace_deg.iter().find(|s| (s.0 - t).abs() < 0.05).unwrap();
            let (start, after) = (at(2.0), at(8.5));
            match yaw_mode {
                YawMode::Lock => {
                    assert!(
                        wrap(after.1 - start.1).abs() < 1.0,
                        "{}: lock moved the payload yaw {start:?} -> {after:?}",
                        config.kind
                    );
                    assert!(wrap(after.2 - start.2) > 99.0, "the vehicle turned");
                }
                YawMode::Follow | YawMode::Fpv => {
                    assert!(
                        wrap(after.1 - after.2).abs() < 2.0,
                        "{}: follow 1.5 s after the turn {after:?}",
                        config.kind
                    );
                }
            }
        }
    }
}

/// The flight profile, held level in yaw lock with the Jacobian mapping, with
/// and without the friction feed-forward `gimbal_tune` identified
/// (docs/results/friction_identified.yaml): no divergence, the feed-forward
/// at least halves the roll-and-pitch payload rate for both controllers.
#[test]
fn the_flight_profile_is_held_and_friction_feedforward_halves_roll_and_pitch() {
    use gimbal_plant::runtime::Profile;
    use gimbal_tools::experiment::config::ExperimentConfig;
    let file = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/results/friction_identified.yaml");
    let cfg = ExperimentConfig::default().apply_file(&file).unwrap();
    let mut protocol =
        Protocol { duration_s: 60.0, kinematics: Kinematics::Jacobian, yaw_mode: YawMode::Lock, ..cfg.protocol };
    protocol.scenario.profile = Profile::Flight;
    let xy = |r: &HoldResult| r.rate_rms_dps[0].hypot(r.rate_rms_dps[1]);
    for config in configs() {
        let hold = |p: &Protocol| {
            envelope::run_hold(p, &cfg.plant, &config, Kinematics::Jacobian, [0.0; 3], HoldCommand::Angle).unwrap()
        };
        let mut off = protocol.clone();
        off.feedforward.friction.enabled = false;
        let (without, with) = (hold(&off), hold(&protocol));
        eprintln!("{:?}: without {:?} °/s, with {:?} °/s", config.kind, without.rate_rms_dps, with.rate_rms_dps);
        assert!(!without.diverged && !with.diverged);
        assert!(with.rate_rms_dps.iter().all(|x| *x < 0.2), "{:?}", with.rate_rms_dps);
        assert!(xy(&with) <= 0.5 * xy(&without), "{:?}: {} vs {}", config.kind, xy(&with), xy(&without));
    }
}

/// Yaw lock with the vehicle's attitude (`attitude.heading_source:
/// vehicle`, 50 Hz as gimbal_sim publishes it) under a 0.5 °/s gyro bias on
/// every axis, 600 s, at pitch −60°, next to nadir (+89°) and at REP-103
/// nadir (+90°, where the Euler yaw is undefined): the payload's
/// earth yaw stays within 1° (without it, tens of degrees); follow mode is
/// within 2° of the vehicle's heading 1 s after a 60 °/s turn; through the
/// flight profile's 0.3 g coordinated turn roll and pitch stay within 0.5°
/// (without it the accelerometer tilts the horizon by degrees).
#[test]
fn the_vehicle_heading_holds_yaw_without_drift_and_the_horizon_through_a_turn() {
    use gimbal_core::control::estimator::HeadingSource;
    use gimbal_plant::runtime::Profile;
    let fsmc = ControllerConfig::product();
    let base = Protocol {
        kinematics: Kinematics::Jacobian,
        attitude_source: AttitudeSource::Complementary,
        ..Protocol::default()
    };
    let hold = |p: &Protocol, pose: [f64; 3]| {
        envelope::run_hold(p, &PlantParams::default(), &fsmc, Kinematics::Jacobian, pose, HoldCommand::Angle).unwrap()
    };
    // The earth-frame yaw error is the rotation about the vertical from the
    // pose to the payload (defined at nadir, where the Euler yaw is not).
    for pose in [[0.0, -60.0, 0.0], [0.0, 89.0, 0.0], [0.0, 90.0, 0.0]] {
        let mut p = Protocol { duration_s: 600.0, yaw_mode: YawMode::Lock, ..base.clone() };
        p.sensors.gyro_bias_rad_s = [0.5_f64.to_radians(); 3];
        let without = hold(&p, pose);
        p.heading_source = HeadingSource::Vehicle;
        let with = hold(&p, pose);
        eprintln!(
            "lock at {pose:?}, 600 s: yaw error {:.3}° (tilt {:.3}°) with the vehicle heading, {:.3}° without",
            with.final_heading_error_deg, with.final_tilt_error_deg, without.final_heading_error_deg
        );
        let brief = |r: &HoldResult| {
            format!(
                "diverged {}, {:.1} s, heading {:.3}°, tilt {:.3}°",
                r.diverged, r.t_end_s, r.final_heading_error_deg, r.final_tilt_error_deg
            )
        };
        assert!(!with.diverged && with.t_end_s >= 599.0, "{pose:?}: {}", brief(&with));
        assert!(
            with.final_heading_error_deg.abs() < 1.0 && with.final_tilt_error_deg < 1.0,
            "{pose:?}: {}",
            brief(&with)
        );
        assert!(!without.diverged && without.final_heading_error_deg.abs() > 10.0, "{pose:?}: {}", brief(&without));
    }
    // Follow: a 60 °/s turn over 2-5 s.
    let mut p =
        Protocol { duration_s: 8.0, yaw_mode: YawMode::Follow, heading_source: HeadingSource::Vehicle, ..base.clone() };
    p.sensors.gyro_bias_rad_s = [0.5_f64.to_radians(); 3];
    p.scenario.yaw_turn_rate_rad_s = 60.0_f64.to_radians();
    (p.scenario.yaw_turn_start_s, p.scenario.yaw_turn_duration_s) = (2.0, 3.0);
    let r = hold(&p, [0.0, -30.0, 0.0]);
    let (_, payload, vehicle) =
        *r.yaw_trace_deg.iter().min_by(|a, b| (a.0 - 6.0).abs().total_cmp(&(b.0 - 6.0).abs())).unwrap();
    let lag = (payload - vehicle + 180.0).rem_euclid(360.0) - 180.0;
    eprintln!("follow, 1 s after a 60 °/s turn: payload − vehicle heading {lag:.2}°");
    assert!(lag.abs() < 2.0, "{lag}");
    // The coordinated turn of the flight profile (steady over 21-49 s).
    for heading_source in [HeadingSource::None, HeadingSource::Vehicle] {
        let mut p = Protocol { duration_s: 50.0, yaw_mode: YawMode::Follow, heading_source, ..base.clone() };
        p.scenario.profile = Profile::Flight;
        let r = hold(&p, [0.0; 3]);
        let worst = r
            .error_trace_deg
            .iter()
            .filter(|(t, _)| (21.0..=49.0).contains(t))
            .map(|(_, e)| e[0].abs().max(e[1].abs()))
            .fold(0.0, f64::max);
        eprintln!("coordinated 0.3 g turn, heading source {heading_source:?}: largest roll/pitch error {worst:.3}°");
        if heading_source == HeadingSource::Vehicle {
            assert!(worst < 0.5, "{worst}");
        } else {
            assert!(worst > 5.0, "the accelerometer alone should tilt the horizon in the turn: {worst}");
        }
    }
}

/// Through the flight profile with the vehicle's attitude, the vehicle
/// topic stops for 5 s mid-turn, and later jumps by 10° in yaw and roll
/// for 1.5 s: the effort never steps by more than the law's largest step in
/// the same flight without these events, the runtime says the vehicle is
/// stale while it is gone and counts the jumps it did not use, and roll and
/// pitch stay stabilized (the estimate coasts on the gyro).
#[test]
fn losing_or_jumping_vehicle_data_in_flight_gives_no_effort_step() {
    let (normal_du, _, _, normal_rate) = fly_with_vehicle(false);
    let (du, stale_seen, jumps, rate) = fly_with_vehicle(true);
    eprintln!(
        "largest effort step {du:.5} N·m with the loss and the jump, {normal_du:.5} N·m without; roll/pitch rate max {rate:.2} °/s ({normal_rate:.2} without); {jumps} jumps not used"
    );
    assert!(stale_seen, "the runtime did not report the vehicle attitude stale");
    assert!(jumps > 1000, "jumps not seen: {jumps}");
    assert!(du <= normal_du, "{du} > {normal_du}");
    assert!(rate < 2.0 * normal_rate.max(1.0), "{rate} vs {normal_rate}");
}

/// The flight profile held level in follow mode with the vehicle's attitude at
/// 50 Hz; with `events` it stops over 30-35 s and jumps over 38-39.5 s.
/// Returns the largest per-step effort change, whether the runtime said the
/// vehicle was stale while it was gone, the jumps counted, and the largest
/// roll/pitch payload rate (after 1 s).
fn fly_with_vehicle(events: bool) -> (f64, bool, u64, f64) {
    use gimbal_core::control::estimator::HeadingSource;
    use gimbal_core::geometry::attitude;
    use gimbal_plant::SimRuntime;
    use gimbal_plant::runtime::Profile;
    use gimbal_runtime::ControllerRuntime;
    let mut protocol = Protocol {
        duration_s: 45.0,
        kinematics: Kinematics::Jacobian,
        attitude_source: AttitudeSource::Complementary,
        heading_source: HeadingSource::Vehicle,
        yaw_mode: YawMode::Follow,
        ..Protocol::default()
    };
    protocol.scenario.profile = Profile::Flight;
    let mut sp = protocol.sim_params(&PlantParams::default(), gimbal_core::Axis::Pitch);
    sp.scenario.command_axis = None;
    let cp = protocol.controller_params(&ControllerConfig::product());
    let joints = cp.joints.clone();
    let mut sim = SimRuntime::new(sp).unwrap();
    let mut ctl = ControllerRuntime::new(cp).unwrap();
    let jump = attitude::from_euler(10.0_f64.to_radians(), 0.0, 10.0_f64.to_radians());
    let (mut prev, mut worst, mut stale_seen, mut max_rate) = (None::<[f64; 3]>, 0.0_f64, false, 0.0_f64);
    while !sim.done() {
        let s = *sim.sample();
        let t = s.truth.t_s;
        let gone = events && (30.0..35.0).contains(&t);
        let jumped = events && (38.0..39.5).contains(&t);
        ctl.on_angle_setpoint(s.stamp_ns, [0.0; 3], s.stamp_ns).unwrap();
        let m = &s.measurement;
        ctl.on_joint_state(s.stamp_ns, &joints, &m.joint_position_rad, &m.joint_velocity_rad_s, s.stamp_ns).unwrap();
        if s.index.is_multiple_of(20) && !gone {
            let q = if jumped { jump * s.truth.base_attitude } else { s.truth.base_attitude };
            ctl.on_vehicle_attitude(s.stamp_ns, [q.i, q.j, q.k, q.w], s.stamp_ns).unwrap();
        }
        let extras = gimbal_runtime::controller::ImuExtras { accel_m_s2: Some(m.accel_m_s2), orientation_xyzw: None };
        ctl.on_imu_full(s.stamp_ns, m.gyro_rad_s, extras, s.stamp_ns).unwrap();
        let out = ctl.step_sample().unwrap();
        stale_seen |= gone && t > 30.5 && ctl.vehicle_stale();
        if let Some(p) = prev
            && t > 1.0
        {
            let d = (0..3).map(|i| (out.effort_nm[i] - p[i]).abs()).fold(0.0, f64::max);
            if d > worst && std::env::var_os("FLY_DEBUG").is_some() {
                eprintln!("t {t:.3}: step {d:.5} {:?}", out.effort_nm);
            }
            worst = worst.max(d);
            // Roll and pitch: yaw follows the vehicle's turns.
            max_rate = s.truth.payload_rate_rad_s[..2].iter().fold(max_rate, |r, x| r.max(x.to_degrees().abs()));
        }
        prev = Some(out.effort_nm);
        sim.advance(out.effort_nm).unwrap();
    }
    (worst, stale_seen, ctl.counters().vehicle_jumps, max_rate)
}
