#[allow(unused_imports)]
use crate::prelude::*;

use super::*;

const MS: i64 = 1_000_000;

fn cal(s: f64) -> GyroCalibration {
    GyroCalibration::new(CalibrationParams { gyro_bias_s: s, ..CalibrationParams::default() })
}

#[test]
fn a_still_gyro_gives_its_bias_after_the_duration() {
    let mut c = cal(1.0);
    let bias = [0.5_f64.to_radians(), -0.3_f64.to_radians(), 0.2_f64.to_radians()];
    let mut k = 0;
    while !c.ready() {
        // A little deterministic "noise" that averages out per block.
        let w = if k % 2 == 0 { 1e-3 } else { -1e-3 };
        c.on_sample(k * MS, [bias[0] + w, bias[1] - w, bias[2]], 0.05);
        if !c.ready() {
            assert!(matches!(c.check_enable(), Err(EnableRefused::Calibrating { .. })));
        }
        k += 1;
        assert!(k < 2000, "never calibrated");
    }
    assert!((1000..=1060).contains(&k), "calibrated after {k} samples");
    let b = c.bias();
    for i in 0..3 {
        assert!((b[i] - bias[i]).abs() < 1e-6, "{b:?}");
    }
    assert_eq!(c.check_enable(), Ok(()));
}

#[test]
fn a_swinging_payload_is_never_calibrated_and_enabling_says_why() {
    let mut c = cal(0.5);
    for k in 0..3000 {
        let t = k as f64 * 1e-3;
        c.on_sample(k * MS, [0.0, 0.1 * (core::f64::consts::TAU * t).sin(), 0.0], 0.05);
    }
    assert!(!c.ready());
    let e = c.check_enable().unwrap_err();
    assert!(matches!(e, EnableRefused::Moving { motion: Motion::Spread { axis: 1, .. }, .. }), "{e}");
    assert!(e.to_string().contains("moving"), "{e}");
}

#[test]
fn a_steady_turn_is_not_taken_for_a_bias() {
    let mut c = cal(0.5);
    for k in 0..2000 {
        c.on_sample(k * MS, [0.0, 0.0, 0.3], 0.05);
    }
    assert!(!c.ready());
    assert!(matches!(c.check_enable(), Err(EnableRefused::Moving { motion: Motion::Rate { axis: 2, .. }, .. })));
}

#[test]
fn motion_restarts_the_window_and_a_gap_restarts_it_too() {
    let mut c = cal(0.5);
    for k in 0..400 {
        c.on_sample(k * MS, [0.0; 3], 0.05);
    }
    // A bump: the window starts over.
    for k in 400..520 {
        c.on_sample(k * MS, [0.05, 0.0, 0.0], 0.05);
    }
    assert!(matches!(c.state(), CalibrationState::Collecting { still_s } if still_s < 0.11), "{:?}", c.state());
    for k in 520..900 {
        c.on_sample(k * MS, [0.0; 3], 0.05);
    }
    assert!(!c.ready());
    // A gap of 0.2 s > 0.05: starts over too.
    for k in 1100..1400 {
        c.on_sample(k * MS, [0.0; 3], 0.05);
    }
    assert!(matches!(c.state(), CalibrationState::Collecting { still_s } if still_s < 0.31));
    for k in 1400..1700 {
        c.on_sample(k * MS, [0.0; 3], 0.05);
    }
    assert!(c.ready());
}

#[test]
fn after_calibration_a_turn_beyond_the_bias_blocks_enabling() {
    let mut c = cal(0.2);
    for k in 0..300 {
        c.on_sample(k * MS, [0.01, 0.0, 0.0], 0.05);
    }
    assert!(c.ready());
    assert_eq!(c.check_enable(), Ok(()));
    for k in 300..400 {
        c.on_sample(k * MS, [0.01, 0.05, 0.0], 0.05);
    }
    assert!(matches!(c.check_enable(), Err(EnableRefused::Moving { motion: Motion::Rate { axis: 1, .. }, .. })));
    // Still again: allowed.
    for k in 400..500 {
        c.on_sample(k * MS, [0.01, 0.0, 0.0], 0.05);
    }
    assert_eq!(c.check_enable(), Ok(()));
}

#[test]
fn off_means_no_bias_and_no_gate() {
    let mut c = cal(0.0);
    assert_eq!(c.state(), CalibrationState::Off);
    assert!(c.ready());
    c.on_sample(0, [1.0; 3], 0.05);
    assert_eq!(c.bias(), [0.0; 3]);
    assert_eq!(c.check_enable(), Ok(()));
}

#[test]
fn mounting_round_trips_and_rotates_about_z() {
    let m = Mounting::from_rpy_deg([0.0, 0.0, 90.0]);
    // IMU x points along payload y.
    let p = m.to_payload([1.0, 0.0, 0.0]);
    assert!((p[0]).abs() < 1e-12 && (p[1] - 1.0).abs() < 1e-12, "{p:?}");
    let v = [0.3, -0.2, 0.9];
    let back = m.to_payload(m.to_imu(v));
    for i in 0..3 {
        assert!((back[i] - v[i]).abs() < 1e-12);
    }
    let q = crate::geometry::attitude::from_euler(0.1, -0.4, 1.0);
    let qi = m.orientation_to_imu(&q);
    let qp = m.orientation_to_payload([qi.i, qi.j, qi.k, qi.w]);
    let qp = UnitQuaternion::new_normalize(nalgebra::Quaternion::new(qp[3], qp[0], qp[1], qp[2]));
    assert!(qp.angle_to(&q) < 1e-12);
    // The default is the identity, bit for bit.
    assert_eq!(Mounting::from_rpy_deg([0.0; 3]).to_payload([-0.0, 1.0, 2.0]), [-0.0, 1.0, 2.0]);
}

#[test]
fn joint_edges_apply_direction_and_offset() {
    let e = EdgeParams {
        joint_direction: [1.0, 1.0, -1.0],
        joint_zero_offset_rad: [0.0, 0.1, 0.2],
        ..EdgeParams::default()
    };
    assert_eq!(e.joint_position_in([0.5, 0.3, 0.2]), [0.5, 0.3 - 0.1, -0.0]);
    assert_eq!(e.joint_velocity_in([1.0, 2.0, 3.0]), [1.0, 2.0, -3.0]);
    assert_eq!(e.effort_out([0.1, 0.2, 0.3]), [0.1, 0.2, -0.3]);
}

#[test]
fn validation_names_the_field_and_value() {
    let bad = EdgeParams { joint_direction: [1.0, 0.5, 1.0], ..EdgeParams::default() };
    let e = bad.validate().unwrap_err().to_string();
    assert!(e.contains("joints.direction[1]") && e.contains("0.5"), "{e}");
    let bad = EdgeParams { imu_mounting_rpy_deg: [0.0, f64::NAN, 0.0], ..EdgeParams::default() };
    assert!(bad.validate().unwrap_err().to_string().contains("imu.mounting_rpy_deg[1]"));
    let bad = EdgeParams {
        calibration: CalibrationParams { gyro_bias_s: -1.0, ..CalibrationParams::default() },
        ..EdgeParams::default()
    };
    assert!(bad.validate().unwrap_err().to_string().contains("calibration.gyro_bias_s"));
    assert_eq!(EdgeParams::default().validate(), Ok(()));
}
