//! The real-time pair on a loaded machine, in one process (no DDS): the
//! control loop stalls now and then (0.5-1 per second, up to 250 ms: the
//! controller neither reads nor answers, the simulated motor driver holds
//! the last torque for `effort_stale_s`, then zero), and every effort
//! reaches the plant 1-3 periods late. With `params/realtime.yaml` (the
//! bounded law) the loop must ride it out for minutes.
//!
//! This is the in-process form of what a 30-minute two-host soak on a
//! starved VM showed: after ~18 min the pair diverged for good. The cause
//! was the f projection: bounding each |f_ij| alone let all nine grow
//! positive together (the axes' surfaces move together after a stall), so
//! each axis saw up to 3 f_max of fuzzy torque, past the chatter threshold.
//! The bounded law now keeps each row's Σ_j |f_ij| <= f_max.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::collections::VecDeque;

use gimbal_core::params::{Parameters, load_ros_params_file};
use gimbal_plant::{SimNodeParams, SimRuntime};
use gimbal_ros::controller_node::ControllerNodeParams;
use gimbal_runtime::ControllerRuntime;
use gimbal_runtime::controller::ImuExtras;

/// A small deterministic generator (the run must be repeatable).
struct Lcg(u64);

impl Lcg {
    fn uniform(&mut self) -> f64 {
        self.0 = self.0.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1_442_695_040_888_963_407);
        (self.0 >> 11) as f64 / (1_u64 << 53) as f64
    }
}

/// Per 10 s window: the integral of |payload rate| (°), and the largest
/// |payload rate| (°/s). Also the largest row sum of |f| seen.
fn stalled_run(seed: u64, stalls_per_s: f64, seconds: usize) -> (Vec<(f64, f64)>, f64) {
    let file = std::path::PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/params/realtime.yaml"));
    let mut sim_set = load_ros_params_file(&file, "/gimbal_sim").unwrap();
    sim_set.insert("mode", gimbal_core::params::ParamValue::String("realtime".into()));
    let sp = SimNodeParams::default().with(&sim_set).unwrap();
    let cp = ControllerNodeParams::default()
        .with(&load_ros_params_file(&file, "/gimbal_controller").unwrap())
        .unwrap()
        .runtime;
    let rate_hz = sp.rate_hz;
    let stale_steps = (sp.effort_stale_s * rate_hz).round() as usize;
    let names: Vec<String> = sp.joints.to_vec();
    let mut sim = SimRuntime::new(sp).unwrap();
    let mut ctl = ControllerRuntime::new(cp).unwrap();
    let mut rng = Lcg(seed);
    let p_stall = stalls_per_s / rate_hz;
    let (mut stall_left, mut since_effort) = (0_usize, 0_usize);
    let mut applied = [0.0; 3];
    let mut in_flight: VecDeque<(usize, [f64; 3])> = VecDeque::new();
    let (mut windows, mut iae, mut peak, mut f_row_max) = (Vec::new(), 0.0, 0.0_f64, 0.0_f64);
    let steps_per_window = (10.0 * rate_hz) as usize;
    for k in 0..seconds * rate_hz as usize {
        let s = *sim.sample();
        let rate = s.truth.payload_rate_rad_s.iter().map(|x| x.to_degrees().powi(2)).sum::<f64>().sqrt();
        iae += rate / rate_hz;
        peak = peak.max(rate);
        if stall_left == 0 && rng.uniform() < p_stall {
            stall_left = 1 + (rng.uniform() * 250.0) as usize;
        }
        if stall_left > 0 {
            stall_left -= 1;
        } else {
            let m = &s.measurement;
            ctl.on_joint_state(s.stamp_ns, &names, &m.joint_position_rad, &m.joint_velocity_rad_s, s.stamp_ns).unwrap();
            let extras = ImuExtras { accel_m_s2: Some(m.accel_m_s2), orientation_xyzw: None };
            ctl.on_imu_full(s.stamp_ns, m.gyro_rad_s, extras, s.stamp_ns).unwrap();
            let out = ctl.step_timer(s.stamp_ns);
            let row_max = out.report.f.iter().map(|r| r.iter().map(|x| x.abs()).sum::<f64>()).fold(0.0, f64::max);
            f_row_max = f_row_max.max(row_max);
            in_flight.push_back((k + 1 + (rng.uniform() * 3.0) as usize, out.effort_nm));
        }
        while in_flight.front().is_some_and(|&(due, _)| due <= k) {
            applied = in_flight.pop_front().unwrap().1;
            since_effort = 0;
        }
        since_effort += 1;
        if since_effort > stale_steps {
            applied = [0.0; 3];
        }
        sim.advance(applied).unwrap();
        if (k + 1) % steps_per_window == 0 {
            windows.push((iae, peak));
            (iae, peak) = (0.0, 0.0);
        }
    }
    (windows, f_row_max)
}

#[test]
fn the_bounded_fsmc_rides_out_stalls_of_a_loaded_machine_for_five_minutes() {
    for (seed, stalls_per_s) in [(1, 0.5), (2, 1.0), (3, 1.0)] {
        let (windows, f_row_max) = stalled_run(seed, stalls_per_s, 300);
        let iae: Vec<String> = windows.iter().map(|w| format!("{:.1}", w.0)).collect();
        let peak = windows.iter().map(|w| w.1).fold(0.0, f64::max);
        eprintln!(
            "seed {seed}, {stalls_per_s} stalls/s: IAE per 10 s window (°) [{}], peak {peak:.1} °/s, max row sum |f| {f_row_max:.4} N·m",
            iae.join(", ")
        );
        assert!(f_row_max <= 0.15 + 1e-9, "row sum of |f| {f_row_max} over fsmc.f_max_nm 0.15");
        // Diverged runs (the per-entry bound) reach 40-170 ° per window and
        // 280 °/s; a stall alone costs a few degrees, and with the torque
        // held for 100 ms it can swing the payload to ~70 °/s.
        assert!(windows.iter().all(|w| w.0 < 20.0), "seed {seed}: a window over 20 °: [{}]", iae.join(", "));
        assert!(peak < 150.0, "seed {seed}: peak payload rate {peak:.1} °/s");
    }
}
