//! The outage without DDS: the real-time pair in one process, stepped by
//! sample, with the link cut for a while (the physics floor of the outage test).

use gimbal_plant::{SimNodeParams, SimRuntime};
use gimbal_ros::controller_node::ControllerNodeParams;
use gimbal_runtime::controller::ImuExtras;
use gimbal_runtime::{ControllerParams, ControllerRuntime};

use super::common::params_file;

/// Payload-rate RMS (°/s, norm of the three components) of `w` (rad/s).
fn rms_dps(w: &[[f64; 3]]) -> f64 {
    let sum: f64 = w.iter().map(|v| v.iter().map(|x| x.to_degrees().powi(2)).sum::<f64>()).sum();
    (sum / w.len().max(1) as f64).sqrt()
}

/// The figures of one in-process 2 s outage (no DDS): RMS of the 4 s
/// before, of 0-2 s, 0.2-2 s and 2-4 s after, and the payload rate at link up.
#[derive(Debug, Clone, Copy)]
pub(super) struct InProcessOutage {
    pub(super) clean: f64,
    pub(super) after: f64,
    pub(super) after_200ms: f64,
    pub(super) settled: f64,
    pub(super) at_up_dps: f64,
    /// |payload rate| at 0, 2, 5, 10, 20, 50, 100 and 200 ms after link up, °/s.
    pub(super) profile: [f64; 8],
}

/// The real-time pair of params/realtime.yaml in one process, stepped by
/// sample (the controller answers each sample, the simulator applies the
/// answer `delay` samples later, as over the link), with the same 2 s
/// outage as the harness: from `down_s` (simulation time) on the controller
/// gets no sensor data (it goes STALE after `imu_timeout_s`) and the
/// simulator no effort (it holds the last one for `effort_stale_s`, then
/// applies zero), for `out_s`.
pub(super) fn in_process_outage(
    down_s: f64,
    out_s: f64,
    delay: usize,
    tweak: &dyn Fn(&mut ControllerParams),
) -> InProcessOutage {
    use gimbal_core::params::{Parameters, load_ros_params_file};
    let file = std::path::PathBuf::from(params_file("realtime.yaml"));
    let mut sim_set = load_ros_params_file(&file, "/gimbal_sim").unwrap();
    sim_set.insert("mode", gimbal_core::params::ParamValue::String("realtime".into()));
    let sp = SimNodeParams::default().with(&sim_set).unwrap();
    let mut cp = ControllerNodeParams::default()
        .with(&load_ros_params_file(&file, "/gimbal_controller").unwrap())
        .unwrap()
        .runtime;
    tweak(&mut cp);
    let stale_steps = (sp.effort_stale_s * sp.rate_hz).round() as usize;
    let names: Vec<String> = sp.joints.to_vec();
    let mut sim = SimRuntime::new(sp).unwrap();
    let mut ctl = ControllerRuntime::new(cp).unwrap();
    assert!(down_s >= 4.0 && out_s > 0.0, "in_process_outage({down_s}, {out_s}): 4 s of clean run first");
    let (n_down, n_out) = ((down_s * 1000.0).round() as usize, (out_s * 1000.0).round() as usize);
    let n_end = n_down + n_out + 4000;
    let mut in_flight = std::collections::VecDeque::from(vec![[0.0; 3]; delay]);
    let mut applied = [0.0; 3];
    let mut truth = Vec::with_capacity(n_end);
    for k in 0..n_end {
        let s = *sim.sample();
        truth.push(s.truth.payload_rate_rad_s);
        let link = k < n_down || k >= n_down + n_out;
        if link {
            let m = &s.measurement;
            ctl.on_joint_state(s.stamp_ns, &names, &m.joint_position_rad, &m.joint_velocity_rad_s, s.stamp_ns).unwrap();
            let extras = ImuExtras { accel_m_s2: Some(m.accel_m_s2), orientation_xyzw: None };
            ctl.on_imu_full(s.stamp_ns, m.gyro_rad_s, extras, s.stamp_ns).unwrap();
        }
        let out = ctl.step_timer(s.stamp_ns);
        if link {
            in_flight.push_back(out.effort_nm);
            applied = in_flight.pop_front().unwrap();
        } else if k >= n_down + stale_steps {
            in_flight.iter_mut().for_each(|e| *e = [0.0; 3]);
            applied = [0.0; 3];
        }
        sim.advance(applied).unwrap();
    }
    let up = n_down + n_out;
    let norm = |k: usize| truth[k].iter().map(|x| x.to_degrees().powi(2)).sum::<f64>().sqrt();
    let at_up = norm(up);
    let profile = [0, 2, 5, 10, 20, 50, 100, 200].map(|ms| norm(up + ms));
    InProcessOutage {
        clean: rms_dps(&truth[n_down - 4000..n_down]),
        after: rms_dps(&truth[up..up + 2000]),
        after_200ms: rms_dps(&truth[up + 200..up + 2000]),
        settled: rms_dps(&truth[up + 2000..up + 4000]),
        at_up_dps: at_up,
        profile,
    }
}

/// The physics floor of the outage test, no DDS and no root: the pair in one
/// process, the same 2 s of zero torque at ten phases of the base motion.
/// After 200 ms every run is back within 1.5x of clean; over 0-2 s the
/// excess is set by how fast the base has dragged the payload by link up.
#[test]
fn without_dds_the_same_2_s_outage_recovers_and_its_excess_follows_the_base_motion() {
    // Ten simulations keep a core busy: not beside a harness test's pair.
    let _turn = super::common::hosts::serial();
    let runs: Vec<InProcessOutage> =
        (0..10).map(|i| in_process_outage(8.0 + 0.05 * f64::from(i), 2.0, 1, &|_| {})).collect();
    for (i, r) in runs.iter().enumerate() {
        eprintln!(
            "link down at {:.2} s: payload rate at link up {:5.2} °/s; 0-2 s after {:.3} °/s ({:.2}x clean {:.3}), 0.2-2 s {:.2}x, 2-4 s {:.2}x; |rate| at 0/5/10/20/50/100 ms {:.2?}",
            8.0 + 0.05 * i as f64,
            r.at_up_dps,
            r.after,
            r.after / r.clean,
            r.clean,
            r.after_200ms / r.clean,
            r.settled / r.clean,
            [r.profile[0], r.profile[2], r.profile[3], r.profile[4], r.profile[5], r.profile[6]]
        );
        assert!(r.clean < 0.5, "clean run {r:?}");
        assert!(r.after_200ms <= 1.5 * r.clean && r.settled <= 1.5 * r.clean, "not recovered after 200 ms: {r:?}");
        if r.at_up_dps < 1.0 {
            assert!(
                r.after <= 1.5 * r.clean,
                "little motion at link up, yet {:.2}x clean over 0-2 s: {r:?}",
                r.after / r.clean
            );
        }
    }
    // The base motion decides: the faster the payload turns at link up, the larger the 0-2 s RMS.
    let mut by_rate: Vec<&InProcessOutage> = runs.iter().collect();
    by_rate.sort_by(|a, b| a.at_up_dps.total_cmp(&b.at_up_dps));
    assert!(by_rate[0].after < by_rate[9].after && by_rate[9].at_up_dps > 5.0, "{by_rate:?}");
}

/// Not in CI by itself: the physics of the outage without DDS (printed).
/// `PROBE_SET="fsmc.a=[5.0,5.0,5.0] recovery_ramp_s=0.001"` overrides
/// controller parameters (ROS literals).
#[test]
#[ignore = "investigation probe; run by hand"]
fn probe_in_process_outage() {
    use gimbal_core::params::{ParamSet, Parameters, parse_param_literal};
    let mut set = ParamSet::default();
    for kv in std::env::var("PROBE_SET").unwrap_or_default().split_whitespace() {
        let (k, v) = kv.split_once('=').expect("PROBE_SET: name=value");
        set.insert(k, parse_param_literal(v).unwrap());
    }
    for delay in [1, 2] {
        for i in 0..10 {
            let down = 8.0 + 0.05 * f64::from(i);
            let r = in_process_outage(down, 2.0, delay, &|p| *p = p.with(&set).unwrap());
            eprintln!(
                "delay {delay} down at {down:.2} s: clean {:.3}, at up {:.2} °/s, 0-2 s {:.3} ({:.2}x), 0.2-2 s {:.2}x, 2-4 s {:.2}x; |rate| at 0/2/5/10/20/50/100/200 ms {:.2?}",
                r.clean,
                r.at_up_dps,
                r.after,
                r.after / r.clean,
                r.after_200ms / r.clean,
                r.settled / r.clean,
                r.profile
            );
        }
    }
}
