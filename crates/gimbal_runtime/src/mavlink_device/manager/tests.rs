//! Tests of the MAVLink gimbal manager.

use mavlink::dialects::common::{
    COMMAND_INT_DATA, COMMAND_LONG_DATA, GIMBAL_MANAGER_SET_MANUAL_CONTROL_DATA, GIMBAL_MANAGER_SET_PITCHYAW_DATA,
    GIMBAL_MANAGER_STATUS_DATA, GLOBAL_POSITION_INT_DATA, GimbalManagerCapFlags, MavCmd, MavFrame, MavMessage,
    MavResult,
};
use nalgebra::{Quaternion, UnitQuaternion, Vector3};

use super::super::tests::attitude_of;
use super::super::{Device, DeviceConfig, MAV_COMP_ID_GIMBAL};
use super::*;

const NOW: i64 = 5_000_000_000;
const AUTOPILOT: Component = (1, 1);
const GCS: Component = (255, 190);

fn manager() -> Manager {
    let mut d = Device::new(DeviceConfig::default(), 0).unwrap();
    d.on_attitude([0.0, 0.0, 0.0, 1.0], NOW);
    d.on_joints([0.0; 3]);
    Manager::new(d, ManagerConfig::default()).unwrap()
}

fn long(command: MavCmd, p: [f32; 7]) -> MavMessage {
    MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
        target_system: 1,
        target_component: MAV_COMP_ID_GIMBAL,
        command,
        confirmation: 0,
        param1: p[0],
        param2: p[1],
        param3: p[2],
        param4: p[3],
        param5: p[4],
        param6: p[5],
        param7: p[6],
    })
}

fn pitchyaw(pitch_deg: f32, yaw_deg: f32, pitch_rate: f32, yaw_rate: f32, flags: u32) -> MavMessage {
    long(MavCmd::MAV_CMD_DO_GIMBAL_MANAGER_PITCHYAW, [pitch_deg, yaw_deg, pitch_rate, yaw_rate, flags as f32, 0.0, 0.0])
}

fn result(replies: &[MavMessage]) -> MavResult {
    replies
        .iter()
        .find_map(|m| if let MavMessage::COMMAND_ACK(a) = m { Some(a.result) } else { None })
        .expect("a COMMAND_ACK")
}

fn rate_of(actions: &[Action]) -> [f64; 3] {
    actions.iter().find_map(|a| if let Action::Rate(x) = a { Some(*x) } else { None }).expect("a rate setpoint")
}

fn point_of(actions: &[Action]) -> Option<[f64; 3]> {
    actions.iter().find_map(|a| if let Action::Point(x) = a { Some(*x) } else { None })
}

fn status(m: &Manager) -> GIMBAL_MANAGER_STATUS_DATA {
    let MavMessage::GIMBAL_MANAGER_STATUS(s) = m.status(NOW) else { panic!() };
    s
}

#[test]
fn pitchyaw_angles_become_the_attitude_setpoint_in_rep103() {
    let mut m = manager();
    // 30° down, 20° right, relative to the vehicle.
    let (replies, actions) = m.on_message(AUTOPILOT, &pitchyaw(-30.0, 20.0, f32::NAN, f32::NAN, 0), NOW);
    assert_eq!(result(&replies), MavResult::MAV_RESULT_ACCEPTED);
    assert!(actions.contains(&Action::YawMode(YawFrame::Vehicle)), "{actions:?}");
    let e = attitude::to_euler(&attitude_of(&actions));
    // REP-103: pitch positive down, yaw positive left.
    assert!((e[1].to_degrees() - 30.0).abs() < 1e-3 && (e[2].to_degrees() + 20.0).abs() < 1e-3, "{e:?}");
    // A NaN pitch keeps 30° down; the yaw moves, in the earth frame now.
    let earth = GimbalManagerFlags::GIMBAL_MANAGER_FLAGS_YAW_IN_EARTH_FRAME.bits();
    let (_, actions) = m.on_message(AUTOPILOT, &pitchyaw(f32::NAN, -45.0, f32::NAN, f32::NAN, earth), NOW);
    assert!(actions.contains(&Action::YawMode(YawFrame::Earth)), "{actions:?}");
    let e = attitude::to_euler(&attitude_of(&actions));
    assert!((e[1].to_degrees() - 30.0).abs() < 1e-3 && (e[2].to_degrees() - 45.0).abs() < 1e-3, "{e:?}");
    let s = status(&m);
    assert_eq!((s.primary_control_sysid, s.primary_control_compid), AUTOPILOT);
    assert!(s.flags.contains(GimbalManagerFlags::GIMBAL_MANAGER_FLAGS_YAW_IN_EARTH_FRAME), "{:?}", s.flags);
    assert!(s.flags.contains(GimbalManagerFlags::GIMBAL_MANAGER_FLAGS_YAW_LOCK), "{:?}", s.flags);
}

#[test]
fn pitchyaw_rates_pitch_about_the_horizontal_and_yaw_about_the_vertical() {
    let mut m = manager();
    // The payload 90° down: a yaw rate is a spin about the camera axis.
    let down = attitude::from_euler(0.0, std::f64::consts::FRAC_PI_2, 0.0);
    m.device_mut().on_attitude([down.i, down.j, down.k, down.w], NOW);
    let (replies, actions) = m.on_message(AUTOPILOT, &pitchyaw(f32::NAN, f32::NAN, 10.0, 20.0, 0), NOW);
    assert_eq!(result(&replies), MavResult::MAV_RESULT_ACCEPTED);
    let w = Vector3::from(rate_of(&actions));
    let up = 10f64.to_radians();
    let right = 20f64.to_radians();
    // In the reference frame: pitch up about the payload's y, yaw right about −z.
    let w_ref = down * w;
    let want = down * Vector3::new(0.0, -up, 0.0) + Vector3::new(0.0, 0.0, -right);
    assert!((w_ref - want).norm() < 1e-9, "{w_ref:?} vs {want:?}");
    // Infinite rates are refused, with the reason.
    let (replies, actions) = m.on_message(AUTOPILOT, &pitchyaw(f32::NAN, f32::NAN, f32::INFINITY, 0.0, 0), NOW);
    assert_eq!(result(&replies), MavResult::MAV_RESULT_DENIED);
    assert!(actions.is_empty());
    assert!(m.refusals().1.unwrap().contains("not finite"), "{:?}", m.refusals());
}

#[test]
fn a_secondary_is_refused_while_the_primary_holds_control_and_taken_after_configure() {
    let mut m = manager();
    let configure =
        |p: [f32; 4]| long(MavCmd::MAV_CMD_DO_GIMBAL_MANAGER_CONFIGURE, [p[0], p[1], p[2], p[3], 0.0, 0.0, 0.0]);
    let (r, _) = m.on_message(AUTOPILOT, &configure([1.0, 1.0, 255.0, 190.0]), NOW);
    assert_eq!(result(&r), MavResult::MAV_RESULT_ACCEPTED);
    let s = status(&m);
    assert_eq!(
        [s.primary_control_sysid, s.primary_control_compid, s.secondary_control_sysid, s.secondary_control_compid],
        [1, 1, 255, 190]
    );
    let (r, actions) = m.on_message(GCS, &pitchyaw(-10.0, 0.0, f32::NAN, f32::NAN, 0), NOW);
    assert_eq!(result(&r), MavResult::MAV_RESULT_DENIED);
    assert!(actions.is_empty(), "{actions:?}");
    assert!(m.refusals().1.unwrap().contains("primary control is held by 1/1"), "{:?}", m.refusals());
    // A message from the secondary: refused, counted.
    let msg = MavMessage::GIMBAL_MANAGER_SET_PITCHYAW(GIMBAL_MANAGER_SET_PITCHYAW_DATA {
        target_system: 1,
        target_component: MAV_COMP_ID_GIMBAL,
        pitch: -0.2,
        yaw: 0.0,
        pitch_rate: f32::NAN,
        yaw_rate: f32::NAN,
        flags: GimbalManagerFlags::empty(),
        ..Default::default()
    });
    let before = m.refusals().0;
    assert!(m.on_message(GCS, &msg, NOW).1.is_empty());
    assert_eq!(m.refusals().0, before + 1);
    // The ground station takes control (−2: the sender), the autopilot is secondary.
    let (r, _) = m.on_message(GCS, &configure([-2.0, 0.0, 1.0, 1.0]), NOW);
    assert_eq!(result(&r), MavResult::MAV_RESULT_ACCEPTED);
    assert_eq!(m.control(), Control { primary: GCS, secondary: AUTOPILOT });
    let (_, actions) = m.on_message(GCS, &msg, NOW);
    let e = attitude::to_euler(&attitude_of(&actions));
    assert!((e[1] - 0.2).abs() < 1e-6, "{e:?}");
    let (r, _) = m.on_message(AUTOPILOT, &pitchyaw(-10.0, 0.0, f32::NAN, f32::NAN, 0), NOW);
    assert_eq!(result(&r), MavResult::MAV_RESULT_DENIED);
    // −3 releases control only for the one holding it; −1 leaves it.
    let (_, _) = m.on_message(AUTOPILOT, &configure([-3.0, 0.0, -1.0, 0.0]), NOW);
    assert_eq!(m.control().primary, GCS);
    let (_, _) = m.on_message(GCS, &configure([-3.0, 0.0, -1.0, 0.0]), NOW);
    assert_eq!(m.control(), Control { primary: (0, 0), secondary: AUTOPILOT });
    // A bad value changes nothing and names the parameter.
    let (r, _) = m.on_message(GCS, &configure([300.0, 0.0, 0.0, 0.0]), NOW);
    assert_eq!(result(&r), MavResult::MAV_RESULT_DENIED);
    assert!(m.refusals().1.unwrap().contains("param1 = 300"), "{:?}", m.refusals());
    assert_eq!(m.control(), Control { primary: (0, 0), secondary: AUTOPILOT });
}

#[test]
fn manual_control_scales_to_the_limits_and_the_manual_rate() {
    let mut m = manager();
    let msg = |pitch: f32, yaw: f32, pr: f32, yr: f32| {
        MavMessage::GIMBAL_MANAGER_SET_MANUAL_CONTROL(GIMBAL_MANAGER_SET_MANUAL_CONTROL_DATA {
            target_system: 1,
            target_component: MAV_COMP_ID_GIMBAL,
            pitch,
            yaw,
            pitch_rate: pr,
            yaw_rate: yr,
            // Not Default: the crate's default flags are RETRACT.
            flags: GimbalManagerFlags::empty(),
            ..Default::default()
        })
    };
    // Full down: the pitch limit (−90°, MAVLink), REP-103 +90°.
    let (_, actions) = m.on_message(GCS, &msg(-1.0, 0.0, f32::NAN, f32::NAN), NOW);
    let x = attitude_of(&actions) * Vector3::x();
    assert!((x - Vector3::new(0.0, 0.0, -1.0)).norm() < 1e-5, "{x:?}");
    // Half yaw rate: 15 °/s about the vertical (to the right: −z in FLU).
    let (_, actions) = m.on_message(GCS, &msg(f32::NAN, f32::NAN, 0.0, 0.5), NOW);
    let w = rate_of(&actions);
    assert!((w[2] + 15f64.to_radians()).abs() < 1e-9 && w[0].abs() < 1e-12 && w[1].abs() < 1e-12, "{w:?}");
    // Beyond full travel: refused.
    let (_, actions) = m.on_message(GCS, &msg(1.5, 0.0, f32::NAN, f32::NAN), NOW);
    assert!(actions.is_empty());
    assert!(m.refusals().1.unwrap().contains("1.5 is not within [-1, 1]"), "{:?}", m.refusals());
}

fn gps(lat_deg: f64, lon_deg: f64, alt_m: f64, above_home_m: f64) -> MavMessage {
    MavMessage::GLOBAL_POSITION_INT(GLOBAL_POSITION_INT_DATA {
        lat: (lat_deg * 1e7).round() as i32,
        lon: (lon_deg * 1e7).round() as i32,
        alt: (alt_m * 1e3).round() as i32,
        relative_alt: (above_home_m * 1e3).round() as i32,
        ..Default::default()
    })
}

fn roi_int(lat_deg: f64, lon_deg: f64, alt_m: f32, frame: MavFrame) -> MavMessage {
    MavMessage::COMMAND_INT(COMMAND_INT_DATA {
        target_system: 1,
        target_component: MAV_COMP_ID_GIMBAL,
        command: MavCmd::MAV_CMD_DO_SET_ROI_LOCATION,
        frame,
        x: (lat_deg * 1e7).round() as i32,
        y: (lon_deg * 1e7).round() as i32,
        z: alt_m,
        ..Default::default()
    })
}

#[test]
fn a_region_of_interest_becomes_a_point_in_the_odometry_frame() {
    let mut m = manager();
    // Without a fix: temporarily rejected, with the reason.
    let (r, _) = m.on_message(AUTOPILOT, &roi_int(47.0, 8.0, 0.0, MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT), NOW);
    assert_eq!(result(&r), MavResult::MAV_RESULT_TEMPORARILY_REJECTED);
    assert!(m.refusals().1.unwrap().contains("GLOBAL_POSITION_INT"), "{:?}", m.refusals());
    // The vehicle 10 m up, at (20, 0) in its odometry frame; the place 20 m
    // west of it (the odometry frame's origin) on the ground.
    m.on_vehicle_odometry([20.0, 0.0, 10.0], Some([0.0, 5.0, 0.0]), NOW);
    let (_, a) = m.on_message(AUTOPILOT, &gps(47.0, 8.0, 510.0, 10.0), NOW);
    assert!(a.is_empty(), "no region of interest yet: {a:?}");
    let west = 20.0 / (6_388_838.3 * 47f64.to_radians().cos()); // the east radius at 47° N
    let place_lon = 8.0 - west.to_degrees();
    let (r, a) = m.on_message(AUTOPILOT, &roi_int(47.0, place_lon, 0.0, MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT), NOW);
    assert_eq!(result(&r), MavResult::MAV_RESULT_ACCEPTED);
    let p = point_of(&a).expect("a point setpoint");
    assert!(p.iter().map(|x| x * x).sum::<f64>().sqrt() < 0.02, "{p:?}");
    // In MSL: the same place at 500 m MSL.
    let (_, a) =
        m.on_message(AUTOPILOT, &roi_int(47.0, place_lon, 500.0, MavFrame::MAV_FRAME_GLOBAL), NOW + 200_000_000);
    assert!(point_of(&a).unwrap().iter().all(|x| x.abs() < 0.02), "{a:?}");
    // The odometry 40 ms older than the fix: brought forward at 5 m/s north.
    m.on_vehicle_odometry([20.0, -0.2, 10.0], Some([0.0, 5.0, 0.0]), NOW + 400_000_000);
    let (_, a) = m.on_message(AUTOPILOT, &gps(47.0, 8.0, 510.0, 10.0), NOW + 440_000_000);
    assert!(point_of(&a).unwrap().iter().all(|x| x.abs() < 0.02), "{a:?}");
    // Re-sent at most every 100 ms.
    let (_, a) = m.on_message(AUTOPILOT, &gps(47.0, 8.0, 510.0, 10.0), NOW + 460_000_000);
    assert!(point_of(&a).is_none(), "{a:?}");
    // ROI_NONE: back to neutral, no more points.
    let none = long(MavCmd::MAV_CMD_DO_SET_ROI_NONE, [0.0; 7]);
    let (r, a) = m.on_message(AUTOPILOT, &none, NOW + 500_000_000);
    assert_eq!(result(&r), MavResult::MAV_RESULT_ACCEPTED);
    assert!((attitude_of(&a).angle()).abs() < 1e-9, "{a:?}");
    let (_, a) = m.on_message(AUTOPILOT, &gps(47.0, 8.0, 510.0, 10.0), NOW + 700_000_000);
    assert!(point_of(&a).is_none(), "{a:?}");
}

#[test]
fn regions_of_interest_that_are_no_place_are_refused() {
    let mut m = manager();
    m.on_vehicle_odometry([0.0; 3], None, NOW);
    m.on_message(AUTOPILOT, &gps(47.0, 8.0, 510.0, 10.0), NOW);
    let (r, _) = m.on_message(AUTOPILOT, &roi_int(95.0, 8.0, 0.0, MavFrame::MAV_FRAME_GLOBAL), NOW);
    assert_eq!(result(&r), MavResult::MAV_RESULT_DENIED);
    assert!(m.refusals().1.unwrap().contains("latitude 95"), "{:?}", m.refusals());
    let (r, _) = m.on_message(AUTOPILOT, &roi_int(47.0, 8.0, 0.0, MavFrame::MAV_FRAME_GLOBAL_TERRAIN_ALT), NOW);
    assert_eq!(result(&r), MavResult::MAV_RESULT_UNSUPPORTED);
    let stale = NOW + 2_000_000_000;
    let (r, _) = m.on_message(AUTOPILOT, &roi_int(47.0, 8.0, 0.0, MavFrame::MAV_FRAME_GLOBAL), stale);
    assert_eq!(result(&r), MavResult::MAV_RESULT_TEMPORARILY_REJECTED);
}

#[test]
fn information_and_status_are_answered_on_request_and_device_commands_are_refused() {
    let mut m = manager();
    let req = |id: u32| long(MavCmd::MAV_CMD_REQUEST_MESSAGE, [id as f32, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]);
    let (r, _) = m.on_message(GCS, &req(MSG_ID_GIMBAL_MANAGER_INFORMATION), NOW);
    let Some(MavMessage::GIMBAL_MANAGER_INFORMATION(i)) = r.get(1) else { panic!("{r:?}") };
    assert!(i.cap_flags.contains(GimbalManagerCapFlags::GIMBAL_MANAGER_CAP_FLAGS_CAN_POINT_LOCATION_GLOBAL));
    assert!(i.cap_flags.contains(GimbalManagerCapFlags::GIMBAL_MANAGER_CAP_FLAGS_HAS_YAW_LOCK));
    assert_eq!(i.gimbal_device_id, MAV_COMP_ID_GIMBAL);
    assert!((f64::from(i.pitch_min) + std::f64::consts::FRAC_PI_2).abs() < 1e-6);
    let (r, _) = m.on_message(GCS, &req(MSG_ID_GIMBAL_MANAGER_STATUS), NOW);
    assert!(matches!(r.get(1), Some(MavMessage::GIMBAL_MANAGER_STATUS(_))), "{r:?}");
    // The device's own requests still work, acknowledged to the sender.
    let (r, _) = m.on_message(GCS, &req(super::super::MSG_ID_GIMBAL_DEVICE_INFORMATION), NOW);
    let Some(MavMessage::COMMAND_ACK(a)) = r.first() else { panic!("{r:?}") };
    assert_eq!((a.result, a.target_system, a.target_component), (MavResult::MAV_RESULT_ACCEPTED, 255, 190));
    // No NO_MANAGER: this component is its own manager.
    let MavMessage::GIMBAL_DEVICE_ATTITUDE_STATUS(s) = m.attitude_status(NOW) else { panic!() };
    assert!(
        !s.failure_flags
            .contains(mavlink::dialects::common::GimbalDeviceErrorFlags::GIMBAL_DEVICE_ERROR_FLAGS_NO_MANAGER)
    );
    let set = MavMessage::GIMBAL_DEVICE_SET_ATTITUDE(mavlink::dialects::common::GIMBAL_DEVICE_SET_ATTITUDE_DATA {
        target_system: 1,
        target_component: MAV_COMP_ID_GIMBAL,
        q: [1.0, 0.0, 0.0, 0.0],
        ..Default::default()
    });
    assert!(m.on_message(AUTOPILOT, &set, NOW).1.is_empty());
    assert!(m.refusals().1.unwrap().contains("its own manager"), "{:?}", m.refusals());
}

#[test]
fn with_publish_odometry_the_autopilot_messages_become_rep103_odometry_and_anchor_the_roi() {
    let config = ManagerConfig { publish_odometry: true, ..ManagerConfig::default() };
    let mut d = Device::new(DeviceConfig::default(), 0).unwrap();
    d.on_attitude([0.0, 0.0, 0.0, 1.0], NOW);
    d.on_joints([0.0; 3]);
    let mut m = Manager::new(d, config).unwrap();
    // Nose 30° East of North (NED yaw 30°), yawing right at 0.1 rad/s.
    let q = attitude::from_euler(0.0, 0.0, 30f64.to_radians());
    let att = MavMessage::ATTITUDE_QUATERNION(mavlink::dialects::common::ATTITUDE_QUATERNION_DATA {
        q1: q.w as f32,
        q2: q.i as f32,
        q3: q.j as f32,
        q4: q.k as f32,
        yawspeed: 0.1,
        ..Default::default()
    });
    m.on_message(AUTOPILOT, &att, NOW);
    let (_, a) = m.on_message(AUTOPILOT, &gps(47.0, 8.0, 510.0, 10.0), NOW);
    let Some(Action::VehicleOdometry(o)) = a.first() else { panic!("{a:?}") };
    assert!(o.position_m.iter().all(|x| x.abs() < 1e-9), "the first fix is the origin: {o:?}");
    // ENU yaw 60° (30° East of North), the yaw rate left-positive.
    let qo = UnitQuaternion::new_normalize(Quaternion::new(
        o.orientation_xyzw[3],
        o.orientation_xyzw[0],
        o.orientation_xyzw[1],
        o.orientation_xyzw[2],
    ));
    assert!((attitude::to_euler(&qo)[2].to_degrees() - 60.0).abs() < 1e-4, "{o:?}");
    assert!((o.rate_body_rad_s[2] + 0.1).abs() < 1e-6, "{o:?}");
    // 10 m north, flying north at 5 m/s (GLOBAL_POSITION_INT vx is north, cm/s).
    let north = 10.0 / 6_367_000.0_f64; // rad, about (the meridian radius at 47°: 6.367e6 m)
    let mut g = gps(47.0 + north.to_degrees(), 8.0, 510.0, 10.0);
    if let MavMessage::GLOBAL_POSITION_INT(x) = &mut g {
        x.vx = 500;
    }
    let (_, a) = m.on_message(AUTOPILOT, &g, NOW + 20_000_000);
    let Some(Action::VehicleOdometry(o)) = a.first() else { panic!("{a:?}") };
    assert!((o.position_m[1] - 10.0).abs() < 0.05 && o.position_m[0].abs() < 1e-6, "{o:?}");
    // The body frame (nose 60° left of East): 5 m/s north is forward 4.33, left 2.5.
    assert!((o.velocity_body_m_s[0] - 4.330).abs() < 0.01 && (o.velocity_body_m_s[1] - 2.5).abs() < 0.01, "{o:?}");
    // A region of interest at the first fix, on the ground: the odometry's origin, 10 m down.
    let (r, a) =
        m.on_message(AUTOPILOT, &roi_int(47.0, 8.0, 0.0, MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT), NOW + 30_000_000);
    assert_eq!(result(&r), MavResult::MAV_RESULT_ACCEPTED);
    let p = point_of(&a).expect("a point");
    assert!(p[0].abs() < 0.05 && p[1].abs() < 0.05 && (p[2] + 10.0).abs() < 0.01, "{p:?}");
    // Without a recent attitude, no odometry.
    let (_, a) = m.on_message(AUTOPILOT, &gps(47.0, 8.0, 510.0, 10.0), NOW + 2_000_000_000);
    assert!(!a.iter().any(|x| matches!(x, Action::VehicleOdometry(_))), "{a:?}");
}
