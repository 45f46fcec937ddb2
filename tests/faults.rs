//! Fault handling node to node: sensor dropout, process restarts, hostile
//! faults. The simulator injects the fault; an observer node checks what
//! the controller publishes. Every wait is a condition under a timeout.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use std::time::{Duration, Instant};

use common::{Observer, Proc, scratch};

fn efforts_ok(e: &[(Instant, Vec<f64>, i64)]) {
    for (_, v, stamp) in e {
        assert_eq!(v.len(), 3, "effort at {stamp}");
        assert!(v.iter().all(|x| x.is_finite() && x.abs() <= 1.0), "effort {v:?} at {stamp}");
    }
}

#[test]
fn a_sensor_dropout_gives_zero_effort_within_the_timeout_then_recovers() {
    let domain = 71;
    let dir = scratch("dropout");
    let obs = Observer::start(domain);
    let _sim = Proc::start(
        "gimbal_sim",
        &[
            "--ros-args",
            "-p",
            "mode:=realtime",
            "-p",
            "faults.dropout_start_s:=2.0",
            "-p",
            "faults.dropout_duration_s:=2.0",
        ],
        domain,
        dir.join("sim.log"),
    );
    let _ctl =
        Proc::start("gimbal_controller", &["--ros-args", "-p", "imu_timeout_s:=0.05"], domain, dir.join("ctl.log"));
    // Wait for data, the dropout and the return of data.
    obs.wait_for("a 1.5 s gap in /imu followed by data", Duration::from_secs(30), |s| {
        s.imu.windows(2).any(|w| w[1].0 - w[0].0 > Duration::from_millis(1500))
            && s.imu.last().is_some_and(|l| l.0.elapsed() < Duration::from_millis(200))
    });
    obs.wait_for("efforts 1 s after the dropout", Duration::from_secs(10), |s| {
        let gap_end = s.imu.windows(2).find(|w| w[1].0 - w[0].0 > Duration::from_millis(1500)).map(|w| w[1].0);
        gap_end.is_some_and(|g| s.effort.last().is_some_and(|e| e.0 > g + Duration::from_secs(1)))
    });
    let seen = obs.seen.lock().unwrap();
    efforts_ok(&seen.effort);
    let w = seen.imu.windows(2).find(|w| w[1].0 - w[0].0 > Duration::from_millis(1500)).unwrap();
    let (last_imu, resumed) = (w[0].0, w[1].0);
    // imu_timeout_s + one period + scheduling and delivery slack.
    let deadline = last_imu + Duration::from_millis(50 + 1 + 30);
    let during: Vec<_> = seen.effort.iter().filter(|e| e.0 > deadline && e.0 < resumed).collect();
    // Zero efforts keep coming at the control rate (1 kHz); the observer, on
    // a loaded machine with other tests beside it, took 52 % of them in one run.
    let periods = (resumed - deadline).as_secs_f64() * 1000.0;
    assert!(
        during.len() as f64 > periods / 3.0,
        "the controller kept publishing during the dropout: {} efforts observed in {periods:.0} periods",
        during.len()
    );
    let nonzero: Vec<_> = during.iter().filter(|e| e.1.iter().any(|x| *x != 0.0)).collect();
    assert!(
        nonzero.is_empty(),
        "{} non-zero efforts later than {:?} after the last IMU, e.g. {:?}",
        nonzero.len(),
        deadline - last_imu,
        nonzero.first().map(|e| &e.1)
    );
    let stale = seen.diagnostics.iter().any(|d| d.0 > last_imu && d.0 < resumed && d.1 == 3);
    assert!(
        stale,
        "a STALE diagnostic during the dropout; saw {:?}",
        seen.diagnostics.iter().map(|d| (d.1, &d.2)).collect::<Vec<_>>()
    );
    let after: Vec<_> = seen.effort.iter().filter(|e| e.0 > resumed + Duration::from_millis(200)).collect();
    assert!(after.iter().any(|e| e.1.iter().any(|x| *x != 0.0)), "effort resumes after the dropout");
    drop(seen);
    obs.wait_for("diagnostics reporting the recovery", Duration::from_secs(5), |s| {
        s.diagnostics.iter().any(|d| d.1 == 0 && d.3.iter().any(|(k, v)| k == "recoveries" && v != "0"))
    });
}

#[test]
fn the_pair_survives_either_process_restarting() {
    let domain = 72;
    let dir = scratch("restart");
    let obs = Observer::start(domain);
    let mut sim = Proc::start("gimbal_sim", &["--ros-args", "-p", "mode:=realtime"], domain, dir.join("sim1.log"));
    let mut ctl = Proc::start("gimbal_controller", &[], domain, dir.join("ctl1.log"));
    let nonzero_since =
        |t: Instant| move |s: &common::Seen| s.effort.iter().any(|e| e.0 > t && e.1.iter().any(|x| *x != 0.0));
    obs.wait_for("control effort", Duration::from_secs(20), nonzero_since(Instant::now()));
    // The controller restarts while the simulator runs.
    ctl.interrupt_and_wait(Duration::from_secs(10));
    let t = Instant::now();
    let _ctl2 = Proc::start("gimbal_controller", &[], domain, dir.join("ctl2.log"));
    obs.wait_for("effort from the restarted controller", Duration::from_secs(20), nonzero_since(t));
    // The simulator restarts while the controller runs.
    sim.interrupt_and_wait(Duration::from_secs(10));
    let t = Instant::now();
    let _sim2 = Proc::start("gimbal_sim", &["--ros-args", "-p", "mode:=realtime"], domain, dir.join("sim2.log"));
    obs.wait_for(
        "effort again after the simulator restarted",
        Duration::from_secs(20),
        nonzero_since(t + Duration::from_millis(500)),
    );
    efforts_ok(&obs.seen.lock().unwrap().effort);
}

#[test]
fn a_lockstep_simulator_waits_out_a_controller_restart() {
    let domain = 73;
    let dir = scratch("lockstep_restart");
    let obs = Observer::start(domain);
    let _sim = Proc::start("gimbal_sim", &["--ros-args", "-p", "effort_timeout_s:=30.0"], domain, dir.join("sim.log"));
    let ctl_args = ["--ros-args", "-p", "trigger:=sample"];
    let mut ctl = Proc::start("gimbal_controller", &ctl_args, domain, dir.join("ctl1.log"));
    obs.wait_for("lockstep progress", Duration::from_secs(20), |s| s.truth.len() > 500);
    ctl.interrupt_and_wait(Duration::from_secs(10));
    let stalled_at = obs.seen.lock().unwrap().truth.last().map(|t| t.1).unwrap();
    let _ctl2 = Proc::start("gimbal_controller", &ctl_args, domain, dir.join("ctl2.log"));
    obs.wait_for("lockstep progress after the restart", Duration::from_secs(30), |s| {
        s.truth.last().is_some_and(|t| t.1 > stalled_at + 500_000_000)
    });
    efforts_ok(&obs.seen.lock().unwrap().effort);
}

#[test]
fn stuck_gyro_dead_motor_noise_burst_and_base_step_keep_effort_finite_and_bounded() {
    let domain = 74;
    let dir = scratch("hostile_faults");
    let obs = Observer::start(domain);
    let _sim = Proc::start(
        "gimbal_sim",
        &[
            "--ros-args",
            "-p",
            "mode:=realtime",
            "-p",
            "faults.stuck_gyro_axis:=y",
            "-p",
            "faults.stuck_gyro_start_s:=0.5",
            "-p",
            "faults.dead_motor:=roll",
            "-p",
            "faults.dead_motor_start_s:=1.0",
            "-p",
            "faults.noise_burst_start_s:=1.5",
            "-p",
            "faults.noise_burst_duration_s:=0.5",
            "-p",
            "faults.noise_burst_rad_s:=0.5",
            "-p",
            "scenario.base_step_time_s:=2.0",
            "-p",
            "scenario.base_step_rad_s:=[0.0, 0.0, 1.0]",
        ],
        domain,
        dir.join("sim.log"),
    );
    let _ctl = Proc::start(
        "gimbal_controller",
        &["--ros-args", "-p", "fsmc.adaptation:=bounded"],
        domain,
        dir.join("ctl.log"),
    );
    obs.wait_for("3 s of efforts", Duration::from_secs(30), |s| s.effort.len() > 3000);
    let seen = obs.seen.lock().unwrap();
    efforts_ok(&seen.effort);
    // The controller stays up and keeps publishing through every fault.
    let last = seen.effort.last().unwrap().0;
    assert!(last.elapsed() < Duration::from_millis(500), "effort still flowing");
}
