//! Node-to-node tests across hosts: the three-namespace harness of
//! `launch_scripts/hosts.sh` (vehicle: gimbal_controller, platform:
//! gimbal_sim, ground: a monitor), with faults on the wire. Needs root;
//! skipped with a message otherwise. One harness at a time (real time).

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use std::time::{Duration, Instant};

use common::hosts::{Hosts, Probe, applied_age_ms, percentiles, rate_stats};
use common::{params_file, scratch};

/// Not a test: prints the figures of one pair under `PROBE_LOSS` % loss.
#[test]
#[ignore = "investigation probe; run by hand"]
fn probe_loss() {
    let Some(h) = Hosts::up("probe_loss") else { return };
    let domain = 90;
    let dir = scratch("probe_loss");
    let p = params_file("realtime.yaml");
    let loss: u32 = std::env::var("PROBE_LOSS").ok().and_then(|s| s.parse().ok()).unwrap_or(5);
    let extra: Vec<String> =
        std::env::var("PROBE_SIM_ARGS").map(|s| s.split_whitespace().map(str::to_owned).collect()).unwrap_or_default();
    let plat = Probe::start(Some(&h), "platform", domain);
    let veh = Probe::start(Some(&h), "vehicle", domain);
    let mut sim_args = vec!["--ros-args", "--params-file", &p, "-p", "mode:=realtime"];
    sim_args.extend(extra.iter().map(String::as_str));
    let _sim = h.start("platform", "gimbal_sim", &sim_args, domain, dir.join("sim.log"), &[]);
    let _ctl =
        h.start("vehicle", "gimbal_controller", &["--ros-args", "--params-file", &p], domain, dir.join("ctl.log"), &[]);
    plat.wait_for("truth", Duration::from_secs(20), |s| s.truth.len() > 100);
    std::thread::sleep(Duration::from_secs(3));
    let report = |what: &str, t0: Instant, t1: Instant| {
        let (ps, vs) = (plat.seen(), veh.seen());
        let r = rate_stats(&ps.truth, t0, t1);
        let ages = applied_age_ms(&ps.applied, &vs.effort, t0, t1);
        let n_applied = ps.applied.iter().filter(|a| a.0 >= t0 && a.0 < t1).count();
        let zero = ps.applied.iter().filter(|a| a.0 >= t0 && a.0 < t1 && a.2.iter().all(|x| *x == 0.0)).count();
        let (p50, p99, max) = percentiles(&ages);
        let kv = ps
            .diagnostics
            .iter()
            .rev()
            .find(|d| d.0 < t1)
            .map(|d| {
                d.3.iter()
                    .filter(|(k, _)| {
                        [
                            "late_samples",
                            "stale_steps",
                            "limited_steps",
                            "sigma",
                            "f_diagonal",
                            "recoveries",
                            "saturated_steps",
                        ]
                        .contains(&k.as_str())
                    })
                    .map(|(k, v)| format!("{k}={v}"))
                    .collect::<Vec<_>>()
                    .join(" ")
            })
            .unwrap_or_default();
        let pos = ps.joint_pos.iter().rev().find(|d| d.0 < t1).map(|d| format!("{:.3?}", d.1)).unwrap_or_default();
        eprintln!("  q {pos} {kv}");
        eprintln!(
            "{what}: rms {:.3} °/s max {:.2} °/s (n {}); applied torque age ms p50 {p50:.1} p99 {p99:.1} max {max:.1}; matched {}/{n_applied}, zero {zero}",
            r.rms_dps,
            r.max_dps,
            r.n,
            ages.len()
        );
    };
    for _ in 0..2 {
        let t0 = Instant::now();
        std::thread::sleep(Duration::from_secs(5));
        report("clean", t0, Instant::now());
    }
    h.loss("vehicle", loss);
    for _ in 0..4 {
        let t0 = Instant::now();
        std::thread::sleep(Duration::from_secs(5));
        report(&format!("loss {loss}%"), t0, Instant::now());
    }
    eprintln!("dropped {}", h.dropped("vehicle"));
    h.loss("vehicle", 0);
    h.link("vehicle", false);
    let t0 = Instant::now();
    std::thread::sleep(Duration::from_secs(2));
    report("outage", t0, Instant::now());
    h.link("vehicle", true);
    for _ in 0..4 {
        let t0 = Instant::now();
        std::thread::sleep(Duration::from_secs(2));
        report("after outage", t0, Instant::now());
    }
}
