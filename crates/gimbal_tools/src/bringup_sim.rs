//! The bring-up check run in process against the simulator (`gimbal_bringup
//! --sim`): the sequencer of `gimbal_runtime::bringup` fed by the plant.

use gimbal_runtime::bringup::{BringUpError, BringUpParams, Input, Report, Sequencer};

/// Runs the check in process against the simulator (base still).
///
/// # Errors
/// [`BringUpError`]; a simulator failure as [`BringUpError::Input`].
pub fn run_sim(sim: &gimbal_plant::SimNodeParams, params: &BringUpParams) -> Result<Report, BringUpError> {
    let mut rt = gimbal_plant::SimRuntime::new(sim.clone()).map_err(|e| BringUpError::Input(e.to_string()))?;
    let mut seq = Sequencer::new(params.clone())?;
    // A generous bound: still check plus three pulses and settles.
    let max_s = params.still_s + 1.0 + 3.0 * (2.0 * params.pulse_s + params.settle_s + 0.5);
    while !seq.finished() {
        let s = *rt.sample();
        if s.truth.t_s > max_s {
            return Err(BringUpError::Input("the check did not finish in time".into()));
        }
        let m = &s.measurement;
        let e = seq.on_sample(&Input {
            t_s: s.truth.t_s,
            gyro_rad_s: m.gyro_rad_s,
            accel_m_s2: Some(m.accel_m_s2),
            joint_position_rad: m.joint_position_rad,
        });
        rt.advance(e).map_err(|e| BringUpError::Input(e.to_string()))?;
    }
    seq.report()
}

#[cfg(test)]
mod tests {
    use super::*;
    use gimbal_plant::SimNodeParams;
    use gimbal_plant::runtime::{HardwareEmulation, Scenario};
    use gimbal_runtime::bringup::*;

    fn still_sim(hw: HardwareEmulation) -> SimNodeParams {
        SimNodeParams {
            scenario: Scenario { base_amplitude_rad_s: [0.0; 3], ..Scenario::default() },
            gyro_noise_rad_s: 0.002,
            gyro_bias_rad_s: [0.004, -0.003, 0.002],
            accel_noise_m_s2: 0.02,
            hardware: hw,
            ..SimNodeParams::default()
        }
    }

    #[test]
    fn a_correct_gimbal_is_reported_as_correct() {
        let r = run_sim(&still_sim(HardwareEmulation::default()), &BringUpParams::default()).unwrap();
        assert_eq!(r.chosen.direction, [1.0; 3], "{}", r.summary());
        assert_eq!(r.chosen.mounting_rpy_deg, [0.0; 3], "{}", r.summary());
        assert!(r.chosen.residual < 0.02, "{}", r.summary());
        for x in r.gyro_to_encoder_ratio {
            assert!((0.9..1.1).contains(&x), "{}", r.summary());
        }
        // No forward hint: the facing-backwards twin is reported, not chosen.
        let alt = r.alternative.as_ref().expect("the twin");
        assert_eq!(alt.direction, [1.0, -1.0, -1.0]);
        assert_eq!(alt.mounting_rpy_deg.map(f64::abs), [0.0, 0.0, 180.0]);
    }

    #[test]
    fn a_reversed_pitch_motor_and_an_imu_turned_90_deg_about_z_are_found() {
        let hw = HardwareEmulation {
            imu_mounting_rpy_deg: [0.0, 0.0, 90.0],
            motor_direction: [1.0, 1.0, -1.0],
            ..HardwareEmulation::default()
        };
        // Turned +90° about z: the camera looks along the IMU's −y.
        let forward = Some("-y".parse().unwrap());
        let r = run_sim(&still_sim(hw.clone()), &BringUpParams { forward, ..BringUpParams::default() }).unwrap();
        assert!(r.resolved, "{}", r.summary());
        assert_eq!(r.chosen.direction, [1.0, 1.0, -1.0], "{}", r.summary());
        assert_eq!(r.chosen.mounting_rpy_deg, [0.0, 0.0, 90.0], "{}", r.summary());
        assert!(r.params_yaml().contains("imu.mounting_rpy_deg: [0.0, 0.0, 90.0]"), "{}", r.params_yaml());
        assert!(r.params_yaml().contains("joints.direction: [1.0, 1.0, -1.0]"), "{}", r.params_yaml());
        // Without the hint: the twin (roll reversed, IMU at −90°) is just as
        // consistent, and the check says so instead of guessing.
        let r = run_sim(&still_sim(hw), &BringUpParams::default()).unwrap();
        assert!(!r.resolved, "{}", r.summary());
        let alt = r.alternative.as_ref().unwrap();
        let mut pair = [r.chosen.direction, alt.direction];
        pair.sort_by(|a, b| a.partial_cmp(b).unwrap());
        assert_eq!(pair, [[1.0, -1.0, 1.0], [1.0, 1.0, -1.0]], "{}", r.summary());
        assert!(r.params_yaml().contains("AMBIGUOUS"));
    }

    #[test]
    fn a_reversed_azimuth_and_a_flipped_imu_are_told_apart_by_gravity() {
        // Azimuth reversed, IMU upside down (180° about x): gravity decides.
        let hw = HardwareEmulation {
            imu_mounting_rpy_deg: [180.0, 0.0, 0.0],
            motor_direction: [-1.0, 1.0, 1.0],
            encoder_offset_rad: [0.0, 0.05, -0.03],
        };
        let p = BringUpParams {
            forward: Some("+x".parse().unwrap()),
            zero_offset_rad: [0.0, 0.05, -0.03],
            ..BringUpParams::default()
        };
        let r = run_sim(&still_sim(hw), &p).unwrap();
        assert_eq!(r.chosen.direction, [-1.0, 1.0, 1.0], "{}", r.summary());
        assert_eq!(r.chosen.mounting_rpy_deg.map(f64::abs), [180.0, 0.0, 0.0], "{}", r.summary());
    }

    #[test]
    fn a_moving_payload_is_refused_without_a_pulse() {
        let sim = SimNodeParams { gyro_noise_rad_s: 0.002, ..SimNodeParams::default() };
        let e = run_sim(&sim, &BringUpParams::default()).unwrap_err();
        assert!(matches!(e, BringUpError::NotStill(_)), "{e}");
        assert!(e.to_string().contains("refused"), "{e}");
    }

    #[test]
    fn the_angle_budget_stops_the_check() {
        // A torque far above friction with a tiny budget: the brake cannot
        // keep the joint within it.
        let p = BringUpParams { torque_nm: 0.9, pulse_s: 0.3, max_angle_rad: 0.01, ..BringUpParams::default() };
        let e = run_sim(&still_sim(HardwareEmulation::default()), &p).unwrap_err();
        assert!(matches!(e, BringUpError::Budget { .. }), "{e}");
    }

    #[test]
    fn settings_are_validated() {
        let e = Sequencer::new(BringUpParams { torque_nm: -1.0, ..BringUpParams::default() }).unwrap_err();
        assert!(e.to_string().contains("torque_nm = -1"), "{e}");
        assert!("+q".parse::<SignedAxis>().is_err());
        assert_eq!("-y".parse::<SignedAxis>().unwrap().to_string(), "-y");
    }

    /// Payload-rate RMS (truth) over the last 3 s of a 4 s attitude hold
    /// under the paper's base motion, or None if the plant diverged.
    fn hold_rms(hw: HardwareEmulation, edges: gimbal_core::edges::EdgeParams) -> Option<f64> {
        use crate::experiment::protocol::{Protocol, Setpoint, run_pair};
        let protocol = Protocol {
            kinematics: gimbal_runtime::controller::Kinematics::Jacobian,
            attitude_source: gimbal_core::control::estimator::AttitudeSource::Complementary,
            ..Protocol::default()
        };
        let mut cparams = protocol.controller_params(&gimbal_core::control::ControllerConfig::default());
        cparams.setpoint_sync = false;
        cparams.edges = edges;
        let sim = SimNodeParams {
            gyro_noise_rad_s: 0.002,
            accel_noise_m_s2: 0.02,
            scenario: Scenario { duration_s: 4.0, ..Scenario::default() },
            hardware: hw,
            ..SimNodeParams::default()
        };
        let (mut sum, mut n) = (0.0, 0u32);
        let r = run_pair(&sim, cparams, gimbal_core::Axis::Pitch, &|_| Setpoint::Angle([0.0; 3]), &mut |s, _, _| {
            if s.truth.t_s >= 1.0 {
                sum += s.truth.payload_rate_rad_s.iter().map(|x| x * x).sum::<f64>();
                n += 1;
            }
            s.truth.payload_rate_rad_s.iter().all(|x| x.abs() < 20.0)
        });
        (r.is_ok() && n > 2900).then(|| (sum / f64::from(n)).sqrt())
    }

    #[test]
    fn with_the_printed_parameters_the_miswired_gimbal_stabilizes_as_a_correct_one() {
        let hw = HardwareEmulation {
            imu_mounting_rpy_deg: [0.0, 0.0, 90.0],
            motor_direction: [1.0, 1.0, -1.0],
            ..HardwareEmulation::default()
        };
        let forward = Some("-y".parse().unwrap());
        let r = run_sim(&still_sim(hw.clone()), &BringUpParams { forward, ..BringUpParams::default() }).unwrap();
        let edges = gimbal_core::edges::EdgeParams {
            imu_mounting_rpy_deg: r.chosen.mounting_rpy_deg,
            joint_direction: r.chosen.direction,
            joint_zero_offset_rad: r.zero_offset_rad,
            ..gimbal_core::edges::EdgeParams::default()
        };
        let correct = hold_rms(HardwareEmulation::default(), gimbal_core::edges::EdgeParams::default()).unwrap();
        let fixed = hold_rms(hw.clone(), edges).unwrap();
        let ratio = fixed / correct;
        eprintln!(
            "payload-rate RMS: correct {correct:.3e}, miswired with the printed parameters {fixed:.3e} rad/s, ratio {ratio:.3}"
        );
        assert!(ratio <= 1.2, "ratio {ratio}");
        // The twin (roll reversed, IMU at -90 deg) stabilizes as well: the
        // ambiguity costs pointing, not stability.
        let no_hint = run_sim(&still_sim(hw.clone()), &BringUpParams::default()).unwrap();
        let twin = [Some(&no_hint.chosen), no_hint.alternative.as_ref()]
            .into_iter()
            .flatten()
            .find(|c| c.direction == [1.0, -1.0, 1.0])
            .unwrap();
        let twin_edges = gimbal_core::edges::EdgeParams {
            imu_mounting_rpy_deg: twin.mounting_rpy_deg,
            joint_direction: twin.direction,
            ..gimbal_core::edges::EdgeParams::default()
        };
        let twin_rms = hold_rms(hw.clone(), twin_edges).unwrap();
        eprintln!("the twin's parameters: {twin_rms:.3e} rad/s");
        assert!(twin_rms / correct <= 1.2, "twin ratio {}", twin_rms / correct);
        // Without them the same gimbal is far worse (positive feedback).
        let untreated = hold_rms(hw, gimbal_core::edges::EdgeParams::default());
        eprintln!("miswired without them: {untreated:?}");
        assert!(untreated.is_none_or(|x| x > 3.0 * correct), "{untreated:?} vs {correct}");
    }
}
