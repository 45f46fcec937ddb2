//! A 2 s link outage across hosts: STALE and zero effort while it lasts,
//! then a bumpless recovery, compared with the same outage in one process.

use super::in_process::{InProcessOutage, in_process_outage};
use super::*;

/// One outage of the link test: payload-rate RMS, °/s.
struct OutageRun {
    clean: f64,
    after: f64,
    recovered: f64,
    settled: f64,
    /// Largest payload rate component 2-4 s after the link, °/s.
    settled_max: f64,
    at_up_dps: f64,
    reference: InProcessOutage,
    /// From the first IMU sample after the gap to the first non-zero effort.
    recovery: Duration,
    /// Largest |effort| in the first 5 ms of the recovery, N·m.
    ramp_start: f64,
}

/// More deadline misses or late samples than this in the controller's ~4 s
/// after the link came back (1 % of its cycles; an unloaded machine gives
/// 0-20): the machine starved the pair, and the recovery it measured says
/// nothing about the controller (see [`Patience`]).
const STARVED_AFTER_UP: f64 = 40.0;

/// How late the ground monitor (rclpy, spinning every 50 ms) may write a
/// diagnostics message it read from its socket before its link went down, s.
const MONITOR_LAG_S: f64 = 0.3;

impl OutageRun {
    /// The criteria this run fails, each with its figures. The 0-2 s window
    /// holds the transient that removes the drift picked up while the effort
    /// was zero: it must be within 1.5x of clean or of the same outage
    /// without DDS, whichever is larger (the physics floor). From 200 ms on
    /// the payload must be back within 1.5x of clean.
    fn failures(&self) -> Vec<String> {
        let mut f = Vec::new();
        if self.recovery > Duration::from_millis(100) {
            f.push(format!("effort came back {:?} after the link", self.recovery));
        }
        if self.ramp_start > 0.25 {
            f.push(format!("the effort jumped to {:.3} N·m at the recovery (not bumpless)", self.ramp_start));
        }
        if !(self.after.is_finite() && self.settled_max < DIVERGED_DPS) {
            f.push(format!("diverged: 0-2 s RMS {:.3} °/s, 2-4 s max {:.2} °/s", self.after, self.settled_max));
        }
        let floor = self.clean.max(self.reference.after);
        if self.after > 1.5 * floor {
            f.push(format!(
                "0-2 s after the link {:.3} °/s, more than 1.5x both clean {:.3} and the same outage without DDS {:.3}",
                self.after, self.clean, self.reference.after
            ));
        }
        for (what, x) in [("0.2-2 s", self.recovered), ("2-4 s", self.settled)] {
            if x > 1.5 * self.clean {
                f.push(format!("{what} after the link came back the RMS is {x:.3} °/s, {:.2}x clean", x / self.clean));
            }
        }
        f
    }
}

#[test]
fn a_2_s_link_outage_gives_stale_and_zero_effort_then_a_bumpless_recovery() {
    crate::common::hosts::unless_stolen(
        "a_2_s_link_outage_gives_stale_and_zero_effort_then_a_bumpless_recovery",
        a_2_s_link_outage_gives_stale_and_zero_effort_then_a_bumpless_recovery_body,
    );
}

fn a_2_s_link_outage_gives_stale_and_zero_effort_then_a_bumpless_recovery_body() {
    let Some(h) = Hosts::up("link_outage") else { return };
    let domain = 82;
    let dir = scratch("hosts_outage");
    let plat = Probe::start(Some(&h), "platform", domain, &[Topic::Truth, Topic::JointStates]);
    let veh = Probe::start(Some(&h), "vehicle", domain, &[Topic::Imu, Topic::Effort, Topic::Diagnostics]);
    let ground = Ground::start(&h, domain, &dir);
    let mut last_pair = None;
    let mut clean = None;
    let mut runs: Vec<OutageRun> = Vec::new();
    let mut patience = Patience::new();
    // Five runs, each a fresh pair: consecutive outages in one run add up
    // (the payload drifts while the effort is zero, and the joints with it).
    // A run the machine starved after link up, and that fails a criterion,
    // is run again while the patience lasts.
    let mut attempt = 0;
    while runs.len() < 5 {
        let run = runs.len();
        attempt += 1;
        drop(last_pair.take());
        let t = Instant::now();
        let steal = Steal::now();
        last_pair = Some(pair(&h, domain, &dir, &format!("outage{attempt}"), "platform", "vehicle", &[]));
        wait_engaged(&plat, t, "the pair across hosts engaged");
        std::thread::sleep(Duration::from_secs(3));
        let (c, ..) = measure(&plat, Duration::from_secs(4));
        eprintln!("run {run} clean: payload-rate RMS {:.3} °/s, max {:.2} °/s", c.rms_dps, c.max_dps);
        let clean = *clean.insert(c);
        let down = Instant::now();
        h.link("vehicle", false);
        std::thread::sleep(Duration::from_secs(2));
        h.link("vehicle", true);
        let up = Instant::now();
        std::thread::sleep(Duration::from_millis(5000));
        let s = veh.seen();
        // The controller's view: the last IMU before the gap and the first after.
        let w = s
            .imu
            .windows(2)
            .filter(|w| w[0] >= down - Duration::from_millis(200) && w[1] <= up + Duration::from_secs(2))
            .max_by_key(|w| w[1] - w[0])
            .expect("IMU samples around the outage");
        let (last_imu, resumed) = (w[0], w[1]);
        // The link is back when the vehicle hears the platform again: `ip
        // link` itself takes up to a few hundred ms on the loaded machine,
        // so the windows below start at the first IMU sample after the gap.
        let back = resumed;
        assert!(resumed - last_imu > Duration::from_millis(1500), "run {run}: no IMU gap: {:?}", resumed - last_imu);
        // STALE and zero effort within imu_timeout_s plus one period (plus
        // this probe's delivery slack, as in tests/faults.rs).
        let deadline = last_imu + IMU_TIMEOUT + PERIOD + Duration::from_millis(30);
        let during: Vec<_> = s.effort.iter().filter(|e| e.0 > deadline && e.0 < resumed).collect();
        assert!(during.len() > 1000, "run {run}: the controller kept publishing during the outage ({})", during.len());
        let nonzero = during.iter().filter(|e| e.2.iter().any(|x| *x != 0.0)).count();
        assert_eq!(nonzero, 0, "run {run}: non-zero efforts later than {:?} after the last IMU", deadline - last_imu);
        let first_zero =
            s.effort.iter().find(|e| e.0 > last_imu && e.2.iter().all(|x| *x == 0.0)).map(|e| e.0 - last_imu);
        let stale = s.diagnostics.iter().any(|d| d.0 > last_imu && d.0 < resumed && d.1 == 3);
        assert!(stale, "run {run}: a STALE diagnostic during the outage");
        // Recovery: non-zero effort within 100 ms of the link coming back, ramped in.
        let first =
            s.effort.iter().find(|e| e.0 > resumed && e.2.iter().any(|x| *x != 0.0)).expect("effort after the outage");
        let recovery = first.0.saturating_duration_since(back);
        let ramp_start = s
            .effort
            .iter()
            .filter(|e| e.0 >= first.0 && e.0 < first.0 + Duration::from_millis(5))
            .map(|e| e.2.iter().fold(0.0_f64, |m, x| m.max(x.abs())))
            .fold(0.0, f64::max);
        let in_ramp = s
            .effort
            .iter()
            .filter(|e| e.0 >= first.0 && e.0 < first.0 + Duration::from_millis(60))
            .map(|e| e.2.iter().fold(0.0_f64, |m, x| m.max(x.abs())))
            .fold(0.0, f64::max);
        let gains = |t: Instant| {
            s.diagnostics
                .iter()
                .rfind(|d| d.0 <= t && d.3.iter().any(|(k, _)| k == "sigma"))
                .map(|d| {
                    d.3.iter()
                        .filter(|(k, _)| k == "sigma" || k == "f_diagonal")
                        .map(|(k, v)| format!("{k} {v}"))
                        .collect::<Vec<_>>()
                        .join(", ")
                })
                .unwrap_or_default()
        };
        eprintln!("  before: {}\n  after:  {}", gains(down), gains(Instant::now()));
        drop(s);
        let ps = plat.seen();
        let after = rate_stats(&ps.truth, back, back + Duration::from_secs(2));
        let settled = rate_stats(&ps.truth, back + Duration::from_secs(2), back + Duration::from_secs(4));
        let during_rate = rate_stats(&ps.truth, last_imu, back);
        // The first ~200 ms remove the drift the payload picked up while the
        // effort was zero (2-4 °/s at link up, the base motion's phase decides);
        // that transient is reported (0-2 s), the rest must be back to clean.
        let recovered = rate_stats(&ps.truth, back + Duration::from_millis(200), back + Duration::from_secs(2));
        let profile: Vec<String> = [(0, 50), (50, 100), (100, 200), (200, 500), (500, 1000), (1000, 2000)]
            .iter()
            .map(|(a, b)| {
                let r = rate_stats(&ps.truth, back + Duration::from_millis(*a), back + Duration::from_millis(*b));
                format!("{a}-{b} ms {:.2}/{:.2}", r.rms_dps, r.max_dps)
            })
            .collect();
        eprintln!("  recovery profile (RMS/max °/s): {}", profile.join(", "));
        // The same outage without DDS: the in-process pair at the same
        // simulation times (the base motion's phase sets how fast the
        // payload turns when the link returns).
        let sim_t = |at: Instant| ps.truth.iter().find(|t| t.0 >= at).map(|t| t.1 as f64 * 1e-9);
        let (t_down, t_up) = (sim_t(last_imu).expect("truth at link down"), sim_t(back).expect("truth at link up"));
        let at_up = ps
            .truth
            .iter()
            .find(|t| t.0 >= back)
            .map(|t| t.2.iter().map(|x| x.to_degrees().powi(2)).sum::<f64>().sqrt());
        drop(ps);
        let reference = in_process_outage(t_down, t_up - t_down, 1, &|_| {});
        let vs = veh.seen();
        let ps = plat.seen();
        let (_, age_p99, age_max) =
            percentiles(&applied_age_ms(&ps.applied, &vs.effort, back, back + Duration::from_millis(200)));
        drop((ps, vs));
        eprintln!(
            "  without DDS (in process, link down at t = {t_down:.3} s for {:.3} s): payload rate at link up {:.2} °/s (here {:.2}), 0-2 s after {:.3} °/s ({:.2}x its clean {:.3}), 0.2-2 s {:.2}x, 2-4 s {:.2}x; here the torque applied in the 200 ms after link up was p99 {age_p99:.1} ms, max {age_max:.1} ms old",
            t_up - t_down,
            reference.at_up_dps,
            at_up.unwrap_or(f64::NAN),
            reference.after,
            reference.after / reference.clean,
            reference.clean,
            reference.after_200ms / reference.clean,
            reference.settled / reference.clean
        );
        eprintln!(
            "outage {run}: zero effort {:?} after the last IMU, effort back {:?} after the first IMU sample after the gap (first 5 ms <= {ramp_start:.3} N·m, first 60 ms <= {in_ramp:.3} N·m); payload rate during {:.2} °/s RMS; 0-2 s after {:.3} °/s ({:.1}x clean, max {:.2}), 0.2-2 s after {:.3} °/s ({:.2}x clean), 2-4 s after {:.3} °/s ({:.2}x clean)",
            first_zero.unwrap_or_default(),
            recovery,
            during_rate.rms_dps,
            after.rms_dps,
            after.rms_dps / clean.rms_dps,
            after.max_dps,
            recovered.rms_dps,
            recovered.rms_dps / clean.rms_dps,
            settled.rms_dps,
            settled.rms_dps / clean.rms_dps
        );
        // Machine starvation (the shared VM) shows up as deadline misses and
        // late samples: the controller's counts over the 4 s after link up.
        let starved = {
            let vs = veh.seen();
            let at = |k: &str, t: Instant| diag_value(&vs.diagnostics, k, t).unwrap_or(f64::NAN);
            let t1 = Instant::now();
            (at("deadline_misses", t1) - at("deadline_misses", back), at("late_samples", t1) - at("late_samples", back))
        };
        eprintln!(
            "  controller after link up (diagnostics, ~4 s): {} deadline misses, {} late samples",
            starved.0, starved.1
        );
        let r = OutageRun {
            clean: clean.rms_dps,
            after: after.rms_dps,
            recovered: recovered.rms_dps,
            settled: settled.rms_dps,
            settled_max: settled.max_dps,
            at_up_dps: at_up.unwrap_or(f64::NAN),
            reference,
            recovery,
            ramp_start,
        };
        let failed = r.failures();
        if !failed.is_empty()
            && (starved.0 > STARVED_AFTER_UP || starved.1 > STARVED_AFTER_UP)
            && patience.again(
                t,
                &format!(
                    "outage {run}: {}; {} deadline misses and {} late samples after link up, {}",
                    failed.join("; "),
                    starved.0,
                    starved.1,
                    steal.since()
                ),
            )
        {
            continue;
        }
        runs.push(r);
    }
    // Every run's figures, then the checks: the acceptance's 0-2 s ratio is
    // printed for each run; what physics allows is the same outage without
    // DDS (in process, same simulation times): the pair across hosts must
    // be within 1.5x of clean or of that, whichever is larger, and back to
    // within 1.5x of clean after 200 ms.
    eprintln!("outage summary (payload-rate RMS, °/s; ratio to the clean 4 s before):");
    eprintln!("  run  rate at up  0-2 s (ratio)    without DDS 0-2 s (ratio)  0.2-2 s  2-4 s");
    for (k, r) in runs.iter().enumerate() {
        eprintln!(
            "  {k}    {:6.2}      {:.3} ({:.2}x)   {:.3} ({:.2}x)              {:.2}x    {:.2}x",
            r.at_up_dps,
            r.after,
            r.after / r.clean,
            r.reference.after,
            r.reference.after / r.reference.clean,
            r.recovered / r.clean,
            r.settled / r.clean
        );
    }
    let within_clean = runs.iter().filter(|r| r.after <= 1.5 * r.clean).count();
    eprintln!("  0-2 s within 1.5x clean in {within_clean} of {} runs", runs.len());
    for (k, r) in runs.iter().enumerate() {
        let failed = r.failures();
        assert!(failed.is_empty(), "run {k}: {}", failed.join("; "));
    }
    let clean = clean.unwrap();
    // The ground link goes down: the monitor misses diagnostics only then,
    // and the pair does not notice.
    if let Some(g) = &ground {
        loop {
            g.wait_for_diagnostics(Duration::from_secs(5));
            let (t, steal) = (Instant::now(), Steal::now());
            let e0 = epoch_s();
            std::thread::sleep(Duration::from_secs(3));
            let before_gap = g.longest_gap_s(e0, epoch_s());
            h.link("ground", false);
            // The link is down once `ip link` returns; what the monitor
            // writes up to MONITOR_LAG_S later it may have read from its
            // socket before (a loaded machine delays the rclpy spin).
            let down = epoch_s();
            let (r, r0, r1) = measure(&plat, Duration::from_secs(2));
            h.link("ground", true);
            let up = epoch_s();
            std::thread::sleep(Duration::from_secs(4));
            let d = g.diagnostics();
            let in_outage = d.iter().filter(|x| x.0 > down + MONITOR_LAG_S && x.0 < up).count();
            let after = d.iter().filter(|x| x.0 > up).count();
            let surface = g.surface_samples(up + 1.0, up + 3.0);
            eprintln!(
                "ground link outage: diagnostics {in_outage} during, {after} in 4 s after (longest gap before {before_gap:.2} s), sliding surface {surface} samples in 2 s after; pair RMS {:.3} °/s meanwhile ({} samples)",
                r.rms_dps, r.n
            );
            // The pair's window, measured again when the machine starved it
            // (the ground's link is not the pair's: a starved window says
            // nothing about it).
            if r.rms_dps > 1.5 * clean.rms_dps
                && let Some(why) = starved_without_loss(&veh, r0, r1)
                && patience.again(t, &format!("ground outage: pair RMS {:.3} °/s, {why}, {}", r.rms_dps, steal.since()))
            {
                continue;
            }
            assert!(before_gap < 2.5, "the monitor had a {before_gap:.1} s gap before its outage");
            let late: Vec<String> =
                d.iter().filter(|x| x.0 > down && x.0 < up).map(|x| format!("{:.2} s", x.0 - down)).collect();
            assert_eq!(
                in_outage, 0,
                "diagnostics reached the ground while its link was down (at {late:?} after it went down)"
            );
            assert!(after >= 2, "diagnostics came back to the ground after its link did ({after})");
            assert!(surface > 50, "~/sliding_surface came back to the ground ({surface} in 2 s)");
            assert!(r.rms_dps <= 1.5 * clean.rms_dps, "the pair suffered from the ground's outage: {r:?}");
            break;
        }
    }
    drop(last_pair);
}
