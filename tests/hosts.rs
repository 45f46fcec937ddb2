//! Node-to-node tests across hosts: the three-namespace harness of
//! `launch_scripts/hosts.sh` (vehicle: gimbal_controller, platform:
//! gimbal_sim, ground: a monitor), with faults on the wire. Needs root;
//! skipped with a message otherwise. One harness at a time (real time).
//! One test needs neither: the same outage in one process (the physics
//! floor the outage test compares against).
//!
//! Here: the harness helpers, packet loss, discovery after restarts and
//! domain isolation; `outage`: a link outage and the recovery;
//! `in_process`: the same outage without DDS.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;
#[path = "hosts/in_process.rs"]
mod in_process;
#[path = "hosts/outage.rs"]
mod outage;

use std::path::Path;

use std::time::{Duration, Instant};

use common::hosts::{
    Ground, Hosts, Probe, RateStats, Steal, Topic, applied_age_ms, diag_value, epoch_s, percentiles, rate_stats,
};

use common::{Proc, params_file, scratch};

/// The controller's `imu_timeout_s` (its default) and period at 1 kHz.
const IMU_TIMEOUT: Duration = Duration::from_millis(50);

const PERIOD: Duration = Duration::from_millis(1);

/// Largest |payload rate| component that still counts as stabilized, °/s
/// (clean runs stay under 1 °/s; the base disturbance alone reaches tens).
const DIVERGED_DPS: f64 = 10.0;

/// gimbal_sim on `sim_host` and gimbal_controller on `ctl_host`, params/realtime.yaml.
struct Pair {
    _sim: Proc,
    _ctl: Proc,
}

fn pair(h: &Hosts, domain: u16, dir: &Path, tag: &str, sim_host: &str, ctl_host: &str, extra: &[&str]) -> Pair {
    let p = params_file("realtime.yaml");
    let mut sim_args = vec!["--ros-args", "--params-file", &p, "-p", "mode:=realtime"];
    sim_args.extend(extra);
    let sim = h.start(sim_host, "gimbal_sim", &sim_args, domain, dir.join(format!("sim_{tag}.log")), &[]);
    let mut ctl_args = vec!["--ros-args", "--params-file", &p];
    ctl_args.extend(extra);
    let ctl = h.start(ctl_host, "gimbal_controller", &ctl_args, domain, dir.join(format!("ctl_{tag}.log")), &[]);
    Pair { _sim: sim, _ctl: ctl }
}

/// Waits until the simulator applies the controller's torque (discovery done).
fn wait_engaged(plat: &Probe, since: Instant, what: &str) {
    plat.wait_for(what, Duration::from_secs(30), |s| {
        s.applied.iter().rev().take_while(|a| a.0 > since).filter(|a| a.2.iter().any(|x| *x != 0.0)).nth(200).is_some()
    });
}

/// Sleeps `d`, then the payload-rate figures over it.
fn measure(plat: &Probe, d: Duration) -> (RateStats, Instant, Instant) {
    let t0 = Instant::now();
    std::thread::sleep(d);
    let t1 = Instant::now();
    (rate_stats(&plat.seen().truth, t0, t1), t0, t1)
}

/// [`measure`], measured again while the window has no more than `min_n`
/// truth samples and `patience` lasts: the simulator fell behind its 1 kHz
/// because the machine starved it (see [`Patience`]); a pair that really
/// stopped stays below and fails the caller's check.
fn measure_flowing(
    plat: &Probe,
    d: Duration,
    min_n: usize,
    what: &str,
    patience: &mut Patience,
) -> (RateStats, Instant, Instant) {
    loop {
        let steal = Steal::now();
        let m = measure(plat, d);
        if m.0.n > min_n
            || !patience.again(m.1, &format!("{what}: {} truth samples in {d:?}, {}", m.0.n, steal.since()))
        {
            return m;
        }
    }
}

/// Every effort the vehicle saw in [t0, t1) is finite and within the 1 N·m limit.
fn efforts_bounded(veh: &Probe, t0: Instant, t1: Instant) -> f64 {
    let s = veh.seen();
    let mut max = 0.0_f64;
    for (_, stamp, e) in s.effort.iter().filter(|e| e.0 >= t0 && e.0 < t1) {
        assert!(e.len() == 3 && e.iter().all(|x| x.is_finite() && x.abs() <= 1.0), "effort {e:?} at {stamp}");
        max = e.iter().fold(max, |m, x| m.max(x.abs()));
    }
    max
}

/// The controller's `imu_gaps` diagnostic (IMU samples missing by stamp) at `t`.
fn gaps(veh: &Probe, t: Instant) -> f64 {
    diag_value(&veh.seen().diagnostics, "imu_gaps", t).unwrap_or(f64::NAN)
}

/// IMU gaps per 10 s over [t0, t1].
fn gaps_per_10s(veh: &Probe, t0: Instant, t1: Instant) -> f64 {
    (gaps(veh, t1) - gaps(veh, t0)) * 10.0 / t1.duration_since(t0).as_secs_f64()
}

/// More IMU gaps than this per 10 s without packet loss (1 % of the
/// samples): the simulator could not keep its rate, the machine starved the
/// pair, and the window says nothing about the link (see [`Patience`]).
const STARVED_GAPS: f64 = 100.0;

/// Why the clean window [t0, t1) of `veh`'s controller was starved, if it
/// was: more than [`STARVED_GAPS`] IMU gaps per 10 s, or the controller's
/// own deadline misses and late samples, with no fault on the wire.
fn starved_without_loss(veh: &Probe, t0: Instant, t1: Instant) -> Option<String> {
    let g = gaps_per_10s(veh, t0, t1);
    let vs = veh.seen();
    let at = |k: &str, t: Instant| diag_value(&vs.diagnostics, k, t).unwrap_or(f64::NAN);
    let (misses, late) =
        (at("deadline_misses", t1) - at("deadline_misses", t0), at("late_samples", t1) - at("late_samples", t0));
    (g > STARVED_GAPS || misses > 0.0 || late > 0.0)
        .then(|| format!("without loss {g:.0} IMU gaps per 10 s, {misses} deadline misses and {late} late samples"))
}

/// How long a test may spend measuring again the windows a starved machine
/// spoiled (a shared 2-vCPU VM: steal time, a neighbour's burst). A window
/// is starved when the pair could not keep its 1 kHz without any fault on
/// the wire (see [`STARVED_GAPS`]). A starved window in which a criterion
/// fails says nothing about the link, so it is measured again, with a fresh
/// pair where the test needs one, for as long as this lasts; the reference
/// window (both nodes on one host) must not be starved at all. The criteria
/// are never relaxed: once this is spent they apply to whatever was
/// measured last, and a pair that is really broken fails them.
const STARVED_PATIENCE: Duration = Duration::from_secs(180);

/// The time left of [`STARVED_PATIENCE`] in one test.
struct Patience {
    spent: Duration,
    retries: u32,
}

impl Patience {
    fn new() -> Patience {
        Patience { spent: Duration::ZERO, retries: 0 }
    }

    /// Whether the starved attempt that began at `since` may be repeated;
    /// prints `why` and the choice.
    fn again(&mut self, since: Instant, why: &str) -> bool {
        self.spent += since.elapsed();
        let again = self.spent < STARVED_PATIENCE;
        if again {
            self.retries += 1;
        }
        eprintln!(
            "{why}: the machine starved the pair; {}",
            if again {
                format!("measured again ({:.0} s of {STARVED_PATIENCE:?} spent)", self.spent.as_secs_f64())
            } else {
                format!("{STARVED_PATIENCE:?} spent: the criteria apply to this window")
            }
        );
        again
    }
}

#[test]
fn across_hosts_the_pair_stabilizes_clean_and_through_5_and_20_percent_loss() {
    common::hosts::unless_stolen(
        "across_hosts_the_pair_stabilizes_clean_and_through_5_and_20_percent_loss",
        across_hosts_the_pair_stabilizes_clean_and_through_5_and_20_percent_loss_body,
    );
}

fn across_hosts_the_pair_stabilizes_clean_and_through_5_and_20_percent_loss_body() {
    let Some(h) = Hosts::up("across_hosts_loss") else { return };
    let domain = 81;
    let dir = scratch("hosts_loss");
    let mut patience = Patience::new();
    let plat = Probe::start(Some(&h), "platform", domain, &[Topic::Truth, Topic::JointStates]);
    let veh = Probe::start(Some(&h), "vehicle", domain, &[Topic::Effort, Topic::Diagnostics]);
    // Reference: both nodes on one host.
    let single = {
        let t = Instant::now();
        let _p = pair(&h, domain, &dir, "single", "platform", "platform", &[]);
        wait_engaged(&plat, t, "the single-host pair engaged");
        std::thread::sleep(Duration::from_secs(3));
        loop {
            let steal = Steal::now();
            let (r, t0, t1) = measure(&plat, Duration::from_secs(8));
            let g = gaps_per_10s(&veh, t0, t1);
            if (r.n > 7000 && g <= STARVED_GAPS)
                || !patience
                    .again(t0, &format!("single host: {} samples, {g:.0} IMU gaps per 10 s, {}", r.n, steal.since()))
            {
                break r;
            }
        }
    };
    eprintln!(
        "single host: payload-rate RMS {:.3} °/s, max {:.2} °/s ({} samples)",
        single.rms_dps, single.max_dps, single.n
    );
    assert!(single.n > 7000 && single.max_dps < DIVERGED_DPS, "single host: {single:?}");
    std::thread::sleep(Duration::from_secs(1));
    let ground = Ground::start(&h, domain, &dir);
    let mut worst_ratio = 0.0_f64;
    let mut run = 0;
    while run < 5 {
        let t = Instant::now();
        let steal = Steal::now();
        let _p = pair(&h, domain, &dir, &format!("run{run}"), "platform", "vehicle", &[]);
        wait_engaged(&plat, t, "the pair across hosts engaged");
        std::thread::sleep(Duration::from_secs(3));
        let (clean, c0, c1) = measure(&plat, Duration::from_secs(if run == 0 { 8 } else { 5 }));
        // Per 10 s, as the loss window.
        let gaps_clean = gaps_per_10s(&veh, c0, c1);
        let starved_clean = starved_without_loss(&veh, c0, c1);
        if run == 0 {
            let ratio = clean.rms_dps / single.rms_dps;
            if ratio > 1.2
                && let Some(why) = &starved_clean
                && patience.again(
                    t,
                    &format!(
                        "run 0: across hosts {:.3} °/s, {ratio:.2}x single host, {why}, {}",
                        clean.rms_dps,
                        steal.since()
                    ),
                )
            {
                continue;
            }
            eprintln!(
                "across hosts: payload-rate RMS {:.3} °/s ({ratio:.2}x single host), max {:.2} °/s",
                clean.rms_dps, clean.max_dps
            );
            assert!(ratio <= 1.2, "across hosts {clean:?} vs single host {single:?}");
            if let Some(g) = &ground {
                g.wait_for_diagnostics(Duration::from_secs(10));
            }
        }
        let dropped0 = h.dropped("vehicle");
        h.loss("vehicle", 5);
        let (e0, lossy, l0, l1) = {
            let e0 = epoch_s();
            let (r, l0, l1) = measure(&plat, Duration::from_secs(10));
            (e0, r, l0, l1)
        };
        let dropped = h.dropped("vehicle") - dropped0;
        h.loss("vehicle", 0);
        let gaps_lossy = gaps(&veh, l1) - gaps(&veh, l0);
        let (_, age_p99, age_max) = percentiles(&applied_age_ms(&plat.seen().applied, &veh.seen().effort, l0, l1));
        let max_effort = efforts_bounded(&veh, l0, l1);
        let ratio = lossy.rms_dps / clean.rms_dps;
        let line = format!(
            "run {run}: clean {:.3} °/s, 5 % loss {:.3} °/s ({ratio:.2}x), max {:.2} °/s, {dropped} packets dropped in 10 s, IMU gaps counted {gaps_clean:.0} (clean) / {gaps_lossy:.0} (loss) per 10 s, applied torque age p99 {age_p99:.1} ms max {age_max:.1} ms, max |effort| {max_effort:.2} N·m",
            clean.rms_dps, lossy.rms_dps, lossy.max_dps
        );
        let mut failed = Vec::new();
        if dropped <= 500 {
            failed.push(format!("the loss rule dropped only {dropped} packets"));
        }
        if lossy.n <= 9000 {
            failed.push(format!("truth kept flowing: {lossy:?}"));
        }
        if !(lossy.rms_dps.is_finite() && lossy.max_dps < DIVERGED_DPS) {
            failed.push(format!("diverged under 5 % loss: {lossy:?}"));
        }
        if ratio > 1.5 {
            failed.push(format!("5 % loss RMS {:.3} °/s is {ratio:.2}x clean {:.3} °/s", lossy.rms_dps, clean.rms_dps));
        }
        // Diagnostics count the gaps: 5 % of 10 000 IMU samples are lost,
        // and the controller's diagnostics count them (clean windows count a
        // few too, when the loaded machine delays the simulator).
        if gaps_lossy < 300.0 {
            failed.push(format!("imu_gaps counted {gaps_lossy} of ~500 lost IMU samples in 10 s"));
        }
        if let Some(g) = &ground {
            let gap = g.longest_gap_s(e0, epoch_s());
            if gap >= 2.5 {
                failed.push(format!(
                    "the ground monitor went {gap:.1} s without diagnostics under 5 % loss on the vehicle link"
                ));
            }
        }
        // 5 % loss drops about 500 IMU samples in 10 s; more than twice that
        // is the machine, not the link. So is a simulator that fell behind:
        // the truth comes to the probe on its own host, through no lossy link.
        let starved_loss = (gaps_lossy > 2.0 * 500.0 + STARVED_GAPS || lossy.n <= 9000)
            .then(|| format!("{gaps_lossy:.0} IMU gaps and {} truth samples in 10 s under loss", lossy.n));
        if !failed.is_empty()
            && let Some(why) = starved_clean.as_ref().or(starved_loss.as_ref())
            && patience.again(t, &format!("{line}\n  failed: {}; {why}, {}", failed.join("; "), steal.since()))
        {
            continue;
        }
        eprintln!("{line}");
        assert!(failed.is_empty(), "run {run}: {}", failed.join("; "));
        worst_ratio = worst_ratio.max(ratio);
        run += 1;
    }
    eprintln!(
        "5 % loss: worst run {worst_ratio:.2}x clean ({} windows measured again on a starved machine, {:.0} s)",
        patience.retries,
        patience.spent.as_secs_f64()
    );
    // 20 % loss: bounded effort, no divergence; figures reported.
    let t = Instant::now();
    let _p = pair(&h, domain, &dir, "loss20", "platform", "vehicle", &[]);
    wait_engaged(&plat, t, "the pair engaged (20 % run)");
    std::thread::sleep(Duration::from_secs(3));
    let (clean, ..) = measure(&plat, Duration::from_secs(5));
    let dropped0 = h.dropped("vehicle");
    h.loss("vehicle", 20);
    let (lossy, l0, l1) = measure(&plat, Duration::from_secs(10));
    let dropped = h.dropped("vehicle") - dropped0;
    h.loss("vehicle", 0);
    let max_effort = efforts_bounded(&veh, l0, l1);
    let halves = {
        // One guard: a second `plat.seen()` in the same statement would deadlock.
        let seen = plat.seen();
        [rate_stats(&seen.truth, l0, l0 + (l1 - l0) / 2), rate_stats(&seen.truth, l0 + (l1 - l0) / 2, l1)]
    };
    eprintln!(
        "20 % loss: clean {:.3} °/s, loss {:.3} °/s ({:.2}x; halves {:.3} / {:.3}), max {:.2} °/s, {dropped} packets dropped, max |effort| {max_effort:.2} N·m",
        clean.rms_dps,
        lossy.rms_dps,
        lossy.rms_dps / clean.rms_dps,
        halves[0].rms_dps,
        halves[1].rms_dps,
        lossy.max_dps
    );
    assert!(lossy.rms_dps.is_finite() && lossy.max_dps < DIVERGED_DPS, "diverged under 20 % loss: {lossy:?}");
}

#[test]
fn discovery_re_forms_after_a_controller_restart_and_after_a_platform_restart() {
    common::hosts::unless_stolen(
        "discovery_re_forms_after_a_controller_restart_and_after_a_platform_restart",
        discovery_re_forms_after_a_controller_restart_and_after_a_platform_restart_body,
    );
}

fn discovery_re_forms_after_a_controller_restart_and_after_a_platform_restart_body() {
    let Some(h) = Hosts::up("restarts") else { return };
    let domain = 83;
    let dir = scratch("hosts_restarts");
    let mut patience = Patience::new();
    let p = params_file("realtime.yaml");
    let plat = Probe::start(Some(&h), "platform", domain, &[Topic::Truth, Topic::JointStates, Topic::Diagnostics]);
    let ground = Ground::start(&h, domain, &dir);
    let sim_args = ["--ros-args", "--params-file", &p, "-p", "mode:=realtime"];
    let ctl_args = ["--ros-args", "--params-file", &p];
    let t = Instant::now();
    let mut sim = h.start("platform", "gimbal_sim", &sim_args, domain, dir.join("sim1.log"), &[]);
    let mut ctl = h.start("vehicle", "gimbal_controller", &ctl_args, domain, dir.join("ctl1.log"), &[]);
    wait_engaged(&plat, t, "the pair engaged");
    std::thread::sleep(Duration::from_secs(3));
    let (clean, ..) = measure(&plat, Duration::from_secs(4));
    // The controller restarts on the vehicle while the platform runs.
    ctl.interrupt_and_wait(Duration::from_secs(10));
    let t = Instant::now();
    let _ctl2 = h.start("vehicle", "gimbal_controller", &ctl_args, domain, dir.join("ctl2.log"), &[]);
    wait_engaged(&plat, t, "the simulator applying the restarted controller's effort");
    let back_ctl = t.elapsed();
    std::thread::sleep(Duration::from_secs(2));
    let (after_ctl, ..) =
        measure_flowing(&plat, Duration::from_secs(3), 2500, "after the controller restart", &mut patience);
    // The platform restarts while the controller runs.
    sim.interrupt_and_wait(Duration::from_secs(10));
    let t = Instant::now();
    let _sim2 = h.start("platform", "gimbal_sim", &sim_args, domain, dir.join("sim2.log"), &[]);
    wait_engaged(&plat, t, "the restarted simulator applying the controller's effort");
    let back_sim = t.elapsed();
    std::thread::sleep(Duration::from_secs(2));
    let (after_sim, sim_t0, sim_t1) =
        measure_flowing(&plat, Duration::from_secs(3), 2500, "after the platform restart", &mut patience);
    eprintln!(
        "restarts: clean {:.3} °/s; controller restart: effort applied again after {back_ctl:?}, then {:.3} °/s; platform restart: after {back_sim:?}, then {:.3} °/s",
        clean.rms_dps, after_ctl.rms_dps, after_sim.rms_dps
    );
    // The restarted platform's payload starts level while the controller's
    // estimate held the old payload's attitude: the controller levels it
    // afresh from the accelerometer (`attitude_relevels`) instead of
    // learning the jump as a gyro bias, which the loop would hold as a
    // steady drift (CI once saw ~1 °/s, 2.2x the clean RMS).
    let drift_dps = {
        let s = plat.seen();
        let w: Vec<_> = s.truth.iter().filter(|x| x.0 >= sim_t0 && x.0 < sim_t1).collect();
        let n = w.len().max(1) as f64;
        let mean: [f64; 3] = std::array::from_fn(|i| w.iter().map(|x| x.2[i].to_degrees()).sum::<f64>() / n);
        let relevels = diag_value(&s.diagnostics, "attitude_relevels", Instant::now());
        let bias = s
            .diagnostics
            .iter()
            .rev()
            .find_map(|x| x.3.iter().find(|(k, _)| k == "gyro_bias_rad_s").map(|(_, v)| v.clone()));
        eprintln!(
            "  after the platform restart: payload mean rate {mean:.3?} °/s, controller's attitude_relevels {relevels:?}, gyro bias {bias:?} rad/s"
        );
        assert!(relevels.is_some_and(|r| r >= 1.0), "the controller did not level its attitude afresh: {relevels:?}");
        mean.iter().fold(0.0_f64, |m, x| m.max(x.abs()))
    };
    assert!(drift_dps < 0.03, "the payload drifts at {drift_dps:.3} °/s after the platform restart");
    for (what, r) in [("controller", after_ctl), ("platform", after_sim)] {
        assert!(r.n > 2500 && r.max_dps < DIVERGED_DPS, "after the {what} restart: {r:?}");
        assert!(r.rms_dps <= 1.5 * clean.rms_dps, "after the {what} restart: {r:?} vs clean {clean:?}");
    }
    if let Some(g) = &ground {
        let d = g.diagnostics();
        let now = epoch_s();
        assert!(d.iter().any(|x| x.0 > now - 3.0), "the ground monitor gets diagnostics from the restarted controller");
    }
}

#[test]
fn a_second_pair_on_another_domain_on_the_same_links_never_exchanges_a_sample() {
    let Some(h) = Hosts::up("isolation") else { return };
    let (a, b) = (84, 85);
    let dir = scratch("hosts_isolation");
    let joints_b = "joints:=[b_azimuth, b_roll, b_pitch]";
    let ga = Probe::start(Some(&h), "ground", a, &[Topic::Effort, Topic::JointStates]);
    let gb = Probe::start(Some(&h), "ground", b, &[Topic::Effort, Topic::JointStates]);
    let _pa = pair(&h, a, &dir, "a", "platform", "vehicle", &[]);
    let _pb = pair(&h, b, &dir, "b", "platform", "vehicle", &["-p", joints_b]);
    for (g, what) in [(&ga, "domain a"), (&gb, "domain b")] {
        g.wait_for(what, Duration::from_secs(40), |s| {
            ["effort", "joint_states"].iter().all(|t| s.by_joint_name.iter().any(|((tt, _), n)| tt == t && *n > 5000))
        });
    }
    let (sa, sb) = (ga.seen(), gb.seen());
    let count = |s: &common::hosts::Seen, prefix: &str| -> usize {
        s.by_joint_name.iter().filter(|((_, name), _)| name.starts_with(prefix)).map(|(_, n)| n).sum()
    };
    let crossed_into_a = count(&sa, "b_");
    let crossed_into_b = count(&sb, "azimuth");
    eprintln!(
        "isolation: domain {a} saw {:?}, domain {b} saw {:?}; writers {} / {}; crossed {crossed_into_a} / {crossed_into_b}",
        sa.by_joint_name,
        sb.by_joint_name,
        sa.writers.len(),
        sb.writers.len()
    );
    assert_eq!(crossed_into_a, 0, "samples of domain {b} reached domain {a}");
    assert_eq!(crossed_into_b, 0, "samples of domain {a} reached domain {b}");
    assert_eq!(sa.writers.len(), 2, "domain {a}: one effort and one joint_states writer");
    assert_eq!(sb.writers.len(), 2, "domain {b}: one effort and one joint_states writer");
    assert!(sa.writers.is_disjoint(&sb.writers));
    drop((sa, sb));
    // And each pair's own nodes saw nothing foreign: no rejected effort (wrong joint names) in either simulator.
    for log in ["sim_a.log", "sim_b.log"] {
        let text = std::fs::read_to_string(dir.join(log)).unwrap_or_default();
        assert!(!text.contains("rejected effort"), "{log}:\n{text}");
    }
}

/// Not a test: prints the figures of one pair under `PROBE_LOSS` % loss.
#[test]
#[ignore = "investigation probe; run by hand"]
fn probe_loss() {
    let Some(h) = Hosts::up("probe_loss") else { return };
    let domain = 89;
    let dir = scratch("probe_loss");
    let p = params_file("realtime.yaml");
    let loss: u32 = std::env::var("PROBE_LOSS").ok().and_then(|s| s.parse().ok()).unwrap_or(5);
    let extra: Vec<String> =
        std::env::var("PROBE_SIM_ARGS").map(|s| s.split_whitespace().map(str::to_owned).collect()).unwrap_or_default();
    let plat = Probe::start(Some(&h), "platform", domain, &[Topic::Truth, Topic::JointStates, Topic::Diagnostics]);
    let veh = Probe::start(Some(&h), "vehicle", domain, &[Topic::Effort, Topic::Imu]);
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
        if std::env::var("PROBE_TIMELINE").is_ok()
            && let Some(m) = ps.truth.iter().filter(|t| t.0 >= t0 && t.0 < t1).max_by(|a, b| {
                let f = |w: &[f64; 3]| w.iter().fold(0.0_f64, |m, x| m.max(x.abs()));
                f(&a.2).total_cmp(&f(&b.2))
            })
        {
            let tm = m.0;
            for k in -30..6 {
                let b0 = if k < 0 {
                    tm - Duration::from_millis(5 * (-k) as u64)
                } else {
                    tm + Duration::from_millis(5 * k as u64)
                };
                let b1 = b0 + Duration::from_millis(5);
                let imu_gap = vs
                    .imu
                    .windows(2)
                    .filter(|w| w[1] >= b0 && w[1] < b1)
                    .map(|w| (w[1] - w[0]).as_secs_f64() * 1e3)
                    .fold(0.0, f64::max);
                let age = percentiles(&applied_age_ms(&ps.applied, &vs.effort, b0, b1)).2;
                let rate = ps
                    .truth
                    .iter()
                    .filter(|t| t.0 >= b0 && t.0 < b1)
                    .map(|t| t.2.iter().fold(0.0_f64, |m, x| m.max(x.abs())).to_degrees())
                    .fold(0.0, f64::max);
                let eff = ps
                    .applied
                    .iter()
                    .filter(|t| t.0 >= b0 && t.0 < b1)
                    .map(|t| t.2.iter().fold(0.0_f64, |m, x| m.max(x.abs())))
                    .fold(0.0, f64::max);
                let n_eff = vs.effort.iter().filter(|t| t.0 >= b0 && t.0 < b1).count();
                let n_app = ps.applied.iter().filter(|t| t.0 >= b0 && t.0 < b1).count();
                eprintln!(
                    "   {:+4} ms: max rate {rate:6.2} °/s, imu gap {imu_gap:5.1} ms, applied age max {age:5.1} ms, |applied| {eff:.3}, efforts {n_eff} applied {n_app}",
                    5 * k
                );
            }
        }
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
