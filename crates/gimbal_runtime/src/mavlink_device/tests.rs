//! Tests of the MAVLink gimbal device.

use mavlink::dialects::common::{
    COMMAND_LONG_DATA, GIMBAL_DEVICE_SET_ATTITUDE_DATA, GimbalDeviceCapFlags, GimbalDeviceErrorFlags,
    GimbalDeviceFlags, MavCmd, MavResult, MavState,
};

use super::*;

const NOW: i64 = 5_000_000_000;

fn device() -> Device {
    let mut d = Device::new(DeviceConfig::default(), 0).unwrap();
    d.on_attitude([0.0, 0.0, 0.0, 1.0], NOW);
    d.on_joints([0.0; 3]);
    d
}

fn set(flags: GimbalDeviceFlags, q: [f32; 4], w: [f32; 3]) -> MavMessage {
    MavMessage::GIMBAL_DEVICE_SET_ATTITUDE(GIMBAL_DEVICE_SET_ATTITUDE_DATA {
        target_system: 1,
        target_component: MAV_COMP_ID_GIMBAL,
        flags,
        q,
        angular_velocity_x: w[0],
        angular_velocity_y: w[1],
        angular_velocity_z: w[2],
    })
}

fn frd_euler_q(roll_deg: f64, pitch_deg: f64, yaw_deg: f64) -> [f32; 4] {
    let q = attitude::from_euler(roll_deg.to_radians(), pitch_deg.to_radians(), yaw_deg.to_radians());
    [q.w as f32, q.i as f32, q.j as f32, q.k as f32]
}

/// The attitude setpoint among `actions` (the manager's tests use it too).
pub(super) fn attitude_of(actions: &[Action]) -> UnitQuaternion<f64> {
    let a = actions
        .iter()
        .find_map(|a| if let Action::Attitude(x) = a { Some(*x) } else { None })
        .expect("an attitude setpoint");
    UnitQuaternion::new_normalize(Quaternion::new(a[3], a[0], a[1], a[2]))
}

#[test]
fn mavlink_pitch_down_is_rep103_pitch_plus_90_and_points_the_camera_down() {
    let mut d = device();
    let (_, actions) = d.on_message(&set(GimbalDeviceFlags::empty(), frd_euler_q(0.0, -90.0, 0.0), [f32::NAN; 3]), NOW);
    assert!(actions.contains(&Action::YawMode(YawFrame::Vehicle)), "{actions:?}");
    let q = attitude_of(&actions);
    let e = attitude::to_euler(&q);
    assert!((e[1].to_degrees() - 90.0).abs() < 1e-3, "REP-103 pitch {e:?}");
    // The camera's optical axis (payload x) points along −z (down) in the z-up frame.
    let x = q * Vector3::x();
    assert!((x - Vector3::new(0.0, 0.0, -1.0)).norm() < 1e-5, "camera axis {x:?}");
}

#[test]
fn frames_flip_back_and_forth_and_keep_the_rotation() {
    let q = attitude::from_euler(0.3, -0.7, 2.1);
    let back = flip_frd_flu(&flip_frd_flu(&q));
    assert!(back.angle_to(&q) < 1e-12);
    // R_frd = T R_flu T with T = diag(1, −1, −1).
    let t = nalgebra::Matrix3::from_diagonal(&Vector3::new(1.0, -1.0, -1.0));
    let want = t * q.to_rotation_matrix().matrix() * t;
    let got = flip_frd_flu(&q).to_rotation_matrix();
    assert!((got.matrix() - want).norm() < 1e-12);
    assert_eq!(flip_vector([1.0, 2.0, 3.0]), [1.0, -2.0, -3.0]);
}

#[test]
fn yaw_lock_selects_lock_mode_and_the_frame_flags_win_over_it() {
    let mut d = device();
    let q = frd_euler_q(0.0, 0.0, 30.0);
    let (_, a) = d.on_message(&set(GimbalDeviceFlags::GIMBAL_DEVICE_FLAGS_YAW_LOCK, q, [f32::NAN; 3]), NOW);
    assert!(a.contains(&Action::YawMode(YawFrame::Earth)), "{a:?}");
    // MAVLink yaw 30° right is REP-103 yaw −30°.
    let e = attitude::to_euler(&attitude_of(&a));
    assert!((e[2].to_degrees() + 30.0).abs() < 1e-3, "{e:?}");
    let both =
        GimbalDeviceFlags::GIMBAL_DEVICE_FLAGS_YAW_LOCK | GimbalDeviceFlags::GIMBAL_DEVICE_FLAGS_YAW_IN_VEHICLE_FRAME;
    let (_, a) = d.on_message(&set(both, q, [f32::NAN; 3]), NOW);
    assert!(a.contains(&Action::YawMode(YawFrame::Vehicle)), "{a:?}");
    let bad = GimbalDeviceFlags::GIMBAL_DEVICE_FLAGS_YAW_IN_EARTH_FRAME
        | GimbalDeviceFlags::GIMBAL_DEVICE_FLAGS_YAW_IN_VEHICLE_FRAME;
    let (_, a) = d.on_message(&set(bad, q, [f32::NAN; 3]), NOW);
    assert!(a.is_empty());
    assert!(d.refusals().1.unwrap().contains("not allowed"), "{:?}", d.refusals());
}

#[test]
fn retract_disables_until_a_command_without_it_and_neutral_levels_forward() {
    let mut d = device();
    let (_, a) = d.on_message(&set(GimbalDeviceFlags::GIMBAL_DEVICE_FLAGS_RETRACT, [f32::NAN; 4], [f32::NAN; 3]), NOW);
    assert_eq!(a, vec![Action::Enable(false)]);
    let (_, a) = d.on_message(&set(GimbalDeviceFlags::GIMBAL_DEVICE_FLAGS_RETRACT, [f32::NAN; 4], [f32::NAN; 3]), NOW);
    assert!(a.is_empty(), "retract once: {a:?}");
    let MavMessage::GIMBAL_DEVICE_ATTITUDE_STATUS(s) = d.attitude_status(NOW) else { panic!() };
    assert!(s.flags.contains(GimbalDeviceFlags::GIMBAL_DEVICE_FLAGS_RETRACT));
    let (_, a) = d.on_message(
        &set(GimbalDeviceFlags::GIMBAL_DEVICE_FLAGS_NEUTRAL, frd_euler_q(0.0, -45.0, 0.0), [f32::NAN; 3]),
        NOW,
    );
    assert_eq!(a[0], Action::Enable(true));
    assert!(attitude_of(&a).angle() < 1e-12, "neutral is level and forward: {a:?}");
    let MavMessage::GIMBAL_DEVICE_ATTITUDE_STATUS(s) = d.attitude_status(NOW) else { panic!() };
    assert!(s.flags.contains(GimbalDeviceFlags::GIMBAL_DEVICE_FLAGS_NEUTRAL));
    assert!(!s.flags.contains(GimbalDeviceFlags::GIMBAL_DEVICE_FLAGS_RETRACT));
}

#[test]
fn bad_commands_are_refused_with_the_field() {
    let mut d = device();
    for (msg, want) in [
        (set(GimbalDeviceFlags::empty(), [0.5, 0.0, 0.0, 0.0], [f32::NAN; 3]), "norm"),
        (set(GimbalDeviceFlags::empty(), [1.0, f32::NAN, 0.0, 0.0], [f32::NAN; 3]), "all four"),
        (set(GimbalDeviceFlags::empty(), [f32::NAN; 4], [f32::NAN; 3]), "nothing to do"),
        (set(GimbalDeviceFlags::empty(), [f32::NAN; 4], [f32::INFINITY, 0.0, 0.0]), "angular_velocity"),
    ] {
        let (_, a) = d.on_message(&msg, NOW);
        assert!(a.is_empty(), "{a:?}");
        assert!(d.refusals().1.unwrap().contains(want), "{want}: {:?}", d.refusals());
    }
    assert_eq!(d.refusals().0, 4);
}

#[test]
fn pitch_beyond_the_limits_is_clamped_and_reported() {
    let mut d = device();
    let (_, a) = d.on_message(&set(GimbalDeviceFlags::empty(), frd_euler_q(0.0, 60.0, 0.0), [f32::NAN; 3]), NOW);
    let e = attitude::to_euler(&flip_frd_flu(&attitude_of(&a)));
    assert!((e[1].to_degrees() - 30.0).abs() < 1e-6, "clamped to +30° up: {e:?}");
    assert!(d.failure_flags(NOW).contains(GimbalDeviceErrorFlags::GIMBAL_DEVICE_ERROR_FLAGS_AT_PITCH_LIMIT));
}

#[test]
fn a_rate_command_goes_to_payload_axes() {
    let mut d = device();
    // Payload pitched down 90° (REP-103 +90°): an earth yaw rate to the
    // right (NED +z) is, in payload axes, about the payload's x.
    let q = attitude::from_euler(0.0, std::f64::consts::FRAC_PI_2, 0.0);
    d.on_attitude([q.i, q.j, q.k, q.w], NOW);
    d.on_joints([0.0, 0.0, std::f64::consts::FRAC_PI_2]);
    let (_, a) = d.on_message(&set(GimbalDeviceFlags::empty(), [f32::NAN; 4], [f32::NAN, f32::NAN, 0.1]), NOW);
    let w = a.iter().find_map(|a| if let Action::Rate(w) = a { Some(*w) } else { None }).unwrap();
    // z-up yaw rate −0.1 (to the right); payload x points down, so ω_x = +0.1.
    assert!((w[0] - 0.1).abs() < 1e-6 && w[1].abs() < 1e-6 && w[2].abs() < 1e-6, "{w:?}");
}

#[test]
fn status_reports_the_attitude_in_the_vehicle_frame_within_float_precision() {
    let mut d = device();
    // The vehicle turned 40° left (FLU yaw +40°), the payload pitched
    // down 90° and turned with it: relative to the vehicle, pitch −90° (MAVLink).
    let vehicle = attitude::from_euler(0.0, 0.0, 40f64.to_radians());
    let payload = vehicle * attitude::from_euler(0.0, std::f64::consts::FRAC_PI_2, 0.0);
    d.on_attitude([payload.i, payload.j, payload.k, payload.w], NOW);
    // The joints carry the payload's attitude relative to the vehicle.
    let j = kinematics::joint_angles_for(&(vehicle.inverse() * payload));
    d.on_joints(j.into());
    let MavMessage::GIMBAL_DEVICE_ATTITUDE_STATUS(s) = d.attitude_status(NOW) else { panic!() };
    assert!(s.flags.contains(GimbalDeviceFlags::GIMBAL_DEVICE_FLAGS_YAW_IN_VEHICLE_FRAME));
    let q = UnitQuaternion::new_normalize(Quaternion::new(
        f64::from(s.q[0]),
        f64::from(s.q[1]),
        f64::from(s.q[2]),
        f64::from(s.q[3]),
    ));
    let e = attitude::to_euler(&q);
    assert!((e[1].to_degrees() + 90.0).abs() < 0.01, "MAVLink pitch {e:?}");
    assert!((f64::from(s.delta_yaw).to_degrees() + 40.0).abs() < 1e-3, "vehicle heading from North {}", s.delta_yaw);
}

#[test]
fn failure_flags_follow_the_inputs_and_the_manager() {
    let mut d = Device::new(DeviceConfig::default(), 0).unwrap();
    let f = d.failure_flags(NOW);
    assert!(f.contains(GimbalDeviceErrorFlags::GIMBAL_DEVICE_ERROR_FLAGS_COMMS_ERROR));
    assert!(f.contains(GimbalDeviceErrorFlags::GIMBAL_DEVICE_ERROR_FLAGS_NO_MANAGER));
    d.on_attitude([0.0, 0.0, 0.0, 1.0], NOW);
    d.on_diagnosis(Diagnosis { level: 0, message: "running".into(), enabled: Some(true), received_ns: NOW });
    d.on_message(&set(GimbalDeviceFlags::empty(), frd_euler_q(0.0, 0.0, 0.0), [f32::NAN; 3]), NOW);
    assert!(d.failure_flags(NOW).is_empty(), "{:?}", d.failure_flags(NOW));
    let MavMessage::HEARTBEAT(h) = d.heartbeat(NOW) else { panic!() };
    assert_eq!(h.system_status, MavState::MAV_STATE_ACTIVE);
    assert_eq!(h.mavtype, MavType::MAV_TYPE_GIMBAL);
    d.on_diagnosis(Diagnosis {
        level: 3,
        message: "no fresh joint states: zero effort, adaptation frozen".into(),
        enabled: Some(true),
        received_ns: NOW,
    });
    assert!(d.failure_flags(NOW).contains(GimbalDeviceErrorFlags::GIMBAL_DEVICE_ERROR_FLAGS_ENCODER_ERROR));
    d.on_diagnosis(Diagnosis {
        level: 1,
        message: "running; effort limited near a soft joint limit [false, false, true]".into(),
        enabled: Some(true),
        received_ns: NOW,
    });
    assert_eq!(
        d.failure_flags(NOW),
        GimbalDeviceErrorFlags::GIMBAL_DEVICE_ERROR_FLAGS_AT_PITCH_LIMIT,
        "{:?}",
        d.failure_flags(NOW)
    );
    // Ten seconds later nothing is fresh.
    let later = NOW + 10_000_000_000;
    let f = d.failure_flags(later);
    assert!(f.contains(GimbalDeviceErrorFlags::GIMBAL_DEVICE_ERROR_FLAGS_COMMS_ERROR));
    assert!(f.contains(GimbalDeviceErrorFlags::GIMBAL_DEVICE_ERROR_FLAGS_NO_MANAGER));
    let MavMessage::HEARTBEAT(h) = d.heartbeat(later) else { panic!() };
    assert_eq!(h.system_status, MavState::MAV_STATE_CRITICAL);
}

#[test]
fn information_is_sent_on_request_and_unknown_commands_are_unsupported() {
    let mut d = device();
    let req = |command, p1| {
        MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
            target_system: 1,
            target_component: MAV_COMP_ID_GIMBAL,
            command,
            param1: p1,
            ..Default::default()
        })
    };
    let (out, _) = d.on_message(&req(MavCmd::MAV_CMD_REQUEST_MESSAGE, 283.0), NOW);
    assert!(matches!(&out[0], MavMessage::COMMAND_ACK(a) if a.result == MavResult::MAV_RESULT_ACCEPTED));
    let MavMessage::GIMBAL_DEVICE_INFORMATION(i) = &out[1] else { panic!("{out:?}") };
    assert!((f64::from(i.pitch_min) + std::f64::consts::FRAC_PI_2).abs() < 1e-6);
    assert!(i.cap_flags2.contains(GimbalDeviceCapFlags::GIMBAL_DEVICE_CAP_FLAGS_HAS_YAW_LOCK));
    assert!(i.cap_flags2.contains(GimbalDeviceCapFlags::GIMBAL_DEVICE_CAP_FLAGS_SUPPORTS_INFINITE_YAW));
    let (out, _) = d.on_message(&req(MavCmd::MAV_CMD_DO_SET_MODE, 0.0), NOW);
    assert!(matches!(&out[0], MavMessage::COMMAND_ACK(a) if a.result == MavResult::MAV_RESULT_UNSUPPORTED));
    // Addressed to another component: not ours.
    let other = MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
        target_system: 1,
        target_component: 1,
        command: MavCmd::MAV_CMD_REQUEST_MESSAGE,
        param1: 283.0,
        ..Default::default()
    });
    assert!(d.on_message(&other, NOW).0.is_empty());
}

#[test]
fn settings_are_validated_with_the_field() {
    let bad = DeviceConfig { status_rate_hz: 0.0, ..DeviceConfig::default() };
    assert!(bad.validate().unwrap_err().to_string().starts_with("status_rate_hz = 0"));
    let bad = DeviceConfig { pitch_limits_rad: [-2.0, 0.5], ..DeviceConfig::default() };
    assert!(bad.validate().unwrap_err().to_string().contains("pitch_limits_rad"));
    let bad = DeviceConfig { system_id: 0, ..DeviceConfig::default() };
    assert!(bad.validate().is_err());
}

#[test]
fn north_from_the_autopilot_turns_earth_frame_yaw() {
    let mut d = device();
    // The vehicle (level, nose along our yaw zero) heads 90° East of North.
    let ned = attitude::from_euler(0.0, 0.0, std::f64::consts::FRAC_PI_2);
    let msg = MavMessage::AUTOPILOT_STATE_FOR_GIMBAL_DEVICE(
        mavlink::dialects::common::AUTOPILOT_STATE_FOR_GIMBAL_DEVICE_DATA {
            target_system: 1,
            target_component: MAV_COMP_ID_GIMBAL,
            q: [ned.w as f32, ned.i as f32, ned.j as f32, ned.k as f32],
            ..Default::default()
        },
    );
    d.on_message(&msg, NOW);
    // Point East in the earth frame: that is straight ahead, our yaw 0.
    let (_, a) = d.on_message(
        &set(GimbalDeviceFlags::GIMBAL_DEVICE_FLAGS_YAW_IN_EARTH_FRAME, frd_euler_q(0.0, 0.0, 90.0), [f32::NAN; 3]),
        NOW,
    );
    let e = attitude::to_euler(&attitude_of(&a));
    assert!(e[2].abs() < 1e-5, "{e:?}");
    let MavMessage::GIMBAL_DEVICE_ATTITUDE_STATUS(s) = d.attitude_status(NOW) else { panic!() };
    assert!((f64::from(s.delta_yaw) - std::f64::consts::FRAC_PI_2).abs() < 1e-5, "{}", s.delta_yaw);
}

#[test]
fn the_autopilot_attitude_goes_to_the_controller_in_rep103_frames() {
    let mut d = device();
    // Heading 30° East of North, nose 10° up (NED/FRD): ENU yaw 60°, pitch 10° up.
    let ned = attitude::from_euler(0.0, 10f64.to_radians(), 30f64.to_radians());
    let msg = |q: [f32; 4]| {
        MavMessage::AUTOPILOT_STATE_FOR_GIMBAL_DEVICE(
            mavlink::dialects::common::AUTOPILOT_STATE_FOR_GIMBAL_DEVICE_DATA {
                target_system: 1,
                target_component: MAV_COMP_ID_GIMBAL,
                q,
                ..Default::default()
            },
        )
    };
    let (_, a) = d.on_message(&msg([ned.w as f32, ned.i as f32, ned.j as f32, ned.k as f32]), NOW);
    let [Action::VehicleAttitude(xyzw)] = a.as_slice() else { panic!("{a:?}") };
    let q = UnitQuaternion::new_normalize(Quaternion::new(xyzw[3], xyzw[0], xyzw[1], xyzw[2]));
    let e = attitude::to_euler(&q).map(f64::to_degrees);
    // REP-103: pitch positive nose down, so nose up is negative.
    assert!(e[0].abs() < 1e-4 && (e[1] + 10.0).abs() < 1e-4 && (e[2] - 60.0).abs() < 1e-4, "{e:?}");
    // The nose (body x) points North-East-ish and up in ENU.
    let nose = q * Vector3::x();
    assert!(nose.y > nose.x && nose.x > 0.0 && nose.z > 0.0, "{nose:?}");
    // An unusable quaternion gives nothing to the controller.
    for bad in [[f32::NAN, 0.0, 0.0, 0.0], [0.0; 4], [2.0, 0.0, 0.0, 0.0]] {
        assert!(d.on_message(&msg(bad), NOW).1.is_empty(), "{bad:?}");
    }
}
