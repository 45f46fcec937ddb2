//! The flight profile (`--hold --scenario flight`, in process): holding the
//! payload level for 60 s while the base rocks, turns at 60 °/s and flies a
//! 0.3 g coordinated turn, with and without the feed-forwards. Both
//! feed-forwards (the identified friction and the frame motion from a frame
//! IMU) at most halve the payload-rate RMS on every axis, for the FSMC and
//! PI; with the frame model's inertias 30 % off they still do better than
//! without. Over ROS 2 in real time (the simulator node in real time with
//! its frame IMU on `vehicle/imu` at 1 kHz, the controller node with
//! `params/realtime.yaml` and `attitude.heading_source: vehicle`, rate hold
//! at zero) the same halving holds on every axis. The probe
//! `probe_realtime_flight`, run by hand inside netns-run, prints the
//! real-time figures for other settings.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use std::path::Path;
use std::process::Command;
use std::time::{Duration, Instant};

use common::Proc;
use common::hosts::{Probe, Steal, Topic, diag_value};

/// One test at a time in this binary: the in-process runs load the CPU the
/// real-time pair needs.
static SERIAL: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn serial() -> std::sync::MutexGuard<'static, ()> {
    SERIAL.lock().unwrap_or_else(std::sync::PoisonError::into_inner)
}

/// Payload-rate RMS per axis (x, y, z), °/s, per controller ("fsmc", "pi").
fn hold(feedforward: &str, frame_model_scale: f64) -> Vec<(String, [f64; 3])> {
    let dir = common::scratch("flight");
    let json = dir.join(format!("{feedforward}_{frame_model_scale}.json"));
    let friction = Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/results/friction_identified.yaml");
    let out = Command::new(common::bin("gimbal_experiment"))
        .args(["--transport", "inprocess", "--hold", "--scenario", "flight", "--duration", "60"])
        .args(["--kinematics", "jacobian", "--yaw-mode", "lock", "--feedforward", feedforward])
        .args(["--frame-model-scale", &frame_model_scale.to_string()])
        .arg("--params")
        .arg(&friction)
        .arg("--json")
        .arg(&json)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    v["hold"]
        .as_array()
        .unwrap()
        .iter()
        .map(|h| {
            assert_eq!(h["diverged"], false, "{feedforward}: {h}");
            let r = h["rate_rms_dps"].as_array().unwrap();
            (h["controller"].as_str().unwrap().to_owned(), std::array::from_fn(|i| r[i].as_f64().unwrap()))
        })
        .collect()
}

#[test]
fn both_feedforwards_at_least_halve_the_flight_profile_s_payload_rate_on_every_axis() {
    let _turn = serial();
    let off = hold("off", 1.0);
    let runs = [("friction", 1.0), ("frame", 1.0), ("both", 1.0), ("both", 0.7), ("both", 1.3)];
    let with: Vec<_> = runs.iter().map(|(ff, k)| hold(ff, *k)).collect();
    for (ci, (kind, base)) in off.iter().enumerate() {
        eprintln!("{kind} off: {base:.4?} °/s");
        for ((ff, k), w) in runs.iter().zip(&with) {
            let (wk, r) = &w[ci];
            assert_eq!(wk, kind);
            let ratio: [f64; 3] = std::array::from_fn(|i| r[i] / base[i]);
            eprintln!("{kind} {ff} (frame model x{k}): {r:.4?} °/s, {ratio:.2?} of off");
            if *ff == "both" {
                let limit = if *k == 1.0 { 0.5 } else { 1.0 };
                assert!(ratio.iter().all(|x| *x <= limit), "{kind} {ff} x{k}: {ratio:?} of off (limit {limit})");
            }
        }
    }
    // Without feed-forward the FSMC holds better than PI on every axis.
    let (fsmc, pi) = (&off[0].1, &off[1].1);
    assert!((0..3).all(|i| fsmc[i] < pi[i]), "fsmc {fsmc:?} pi {pi:?}");
}

/// Payload-rate RMS per axis (x, y, z), °/s, over the truth that arrived in [from, to), and the sample count.
fn rms_per_axis(truth: &[(Instant, i64, [f64; 3])], from: Instant, to: Instant) -> ([f64; 3], usize) {
    let w: Vec<_> = truth.iter().filter(|t| t.0 >= from && t.0 < to).collect();
    let n = w.len().max(1) as f64;
    (std::array::from_fn(|i| (w.iter().map(|t| t.2[i].to_degrees().powi(2)).sum::<f64>() / n).sqrt()), w.len())
}

/// One real-time run of the flight profile: the pair started afresh, the
/// payload-rate RMS per axis over seconds 5-25 of the profile.
fn realtime_run(domain: u16, kind: &str, feedforward: &str) -> Window {
    realtime_run_with(domain, kind, feedforward, &std::env::var("FLIGHT_CTL_ARGS").unwrap_or_default())
}

/// What one real-time run measured over seconds 5-25 of the profile.
struct Window {
    /// Payload-rate RMS per axis, °/s.
    rms: [f64; 3],
    /// Truth samples that arrived (1 kHz: 20 000).
    samples: usize,
    /// The controller's deadline misses and late samples in the window
    /// (from its `/diagnostics`; NaN when none was seen).
    misses: f64,
    late: f64,
    /// The CPU time the hypervisor stole over the window, %.
    steal: f64,
}

impl Window {
    /// Why the machine starved this run, if it did: fewer samples than
    /// [`STARVED_BELOW`], the controller late or missing its deadlines more
    /// than [`STARVED_LATE`] times, or more than [`STARVED_STEAL`] % stolen.
    fn starved(&self) -> Option<String> {
        (self.samples < STARVED_BELOW
            || (self.misses + self.late).is_nan()
            || self.misses + self.late > STARVED_LATE
            || self.steal > STARVED_STEAL)
            .then(|| self.describe())
    }

    fn describe(&self) -> String {
        format!(
            "{} of 20 000 samples, {} deadline misses and {} late samples, steal {:.0} %",
            self.samples, self.misses, self.late, self.steal
        )
    }
}

/// [`realtime_run`] with `extra` added to the controller's arguments.
fn realtime_run_with(domain: u16, kind: &str, feedforward: &str, extra: &str) -> Window {
    let dir = common::scratch("flight_realtime");
    let rt = common::params_file("realtime.yaml");
    let friction = Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/results/friction_identified.yaml");
    let friction = friction.display().to_string();
    let probe = Probe::start(None, "flight", domain, &[Topic::Truth, Topic::Diagnostics]);
    let sim_args = ["--ros-args", "--params-file", &rt, "-p", "mode:=realtime", "-p", "scenario:=flight"];
    let sim_extra = ["-p", "vehicle.rate_hz:=1000.0"];
    let kind_arg = format!("controller:={kind}");
    let mut ctl_args = vec!["--ros-args", "--params-file", &rt, "-p", &kind_arg];
    // The frames' model: the simulator's inertias, as from CAD.
    let frame = [
        "feedforward.frame.enabled:=true",
        "feedforward.frame.inertia_azimuth_kg_m2:=[0.020, 0.022, 0.018]",
        "feedforward.frame.inertia_roll_kg_m2:=[0.012, 0.010, 0.014]",
        "feedforward.frame.inertia_pitch_kg_m2:=[0.020, 0.016, 0.022]",
    ];
    if feedforward == "friction" || feedforward == "both" {
        ctl_args.extend(["--params-file", &friction]);
    }
    if feedforward == "frame" || feedforward == "both" {
        for f in &frame {
            ctl_args.extend(["-p", f]);
        }
    }
    ctl_args.extend(extra.split_whitespace());
    let tag = format!("{kind}_{feedforward}");
    let ctl = Proc::start("gimbal_controller", &ctl_args, domain, dir.join(format!("ctl_{tag}.log")));
    // The profile starts with the simulator: after the controller is up.
    std::thread::sleep(Duration::from_secs(2));
    let all_sim: Vec<&str> = sim_args.iter().chain(&sim_extra).copied().collect();
    let _sim = Proc::start("gimbal_sim", &all_sim, domain, dir.join(format!("sim_{tag}.log")));
    probe.wait_for("the simulator's truth", Duration::from_secs(30), |s| !s.truth.is_empty());
    let t0 = probe.seen().truth[0].0;
    let (w0, w1) = (t0 + Duration::from_secs(5), t0 + Duration::from_secs(25));
    std::thread::sleep(w0.saturating_duration_since(Instant::now()));
    let steal = Steal::now();
    // The controller's diagnostics come at 1 Hz: the window's counters are
    // read from the last report before each end, so wait for one after it.
    std::thread::sleep((w1 + Duration::from_millis(1500)).saturating_duration_since(Instant::now()));
    let steal = steal.percent();
    let seen = probe.seen();
    let (rms, samples) = rms_per_axis(&seen.truth, w0, w1);
    let at = |k: &str, t: Instant| diag_value(&seen.diagnostics, k, t).unwrap_or(f64::NAN);
    let (misses, late) =
        (at("deadline_misses", w1) - at("deadline_misses", w0), at("late_samples", w1) - at("late_samples", w0));
    if std::env::var("FLIGHT_WINDOWS").is_ok() {
        let w: Vec<String> = (0..25)
            .map(|k| {
                let from = t0 + Duration::from_secs(k);
                let (x, n) = rms_per_axis(&seen.truth, from, from + Duration::from_secs(1));
                format!("{k}s {:.2}/{:.2}/{:.2} ({n})", x[0], x[1], x[2])
            })
            .collect();
        eprintln!("  {tag} per second (x/y/z °/s): {}", w.join(", "));
    }
    drop(ctl);
    Window { rms, samples, misses, late, steal }
}

/// Truth samples in the 20 s window below which the machine starved the
/// real-time pair (1 kHz: 20 000; a starved VM delivers 15 000-19 000).
const STARVED_BELOW: usize = 19_000;

/// The controller's deadline misses plus late samples in the 20 s window
/// above which the machine starved it (0.25 %; an unloaded run has 4-10).
const STARVED_LATE: f64 = 50.0;

/// Stolen CPU time over the window above which the machine starved the pair, %.
const STARVED_STEAL: f64 = 5.0;

/// [`realtime_run`], run again (at most twice more) while the machine
/// starved it and its RMS is above `limit` on some axis (when given).
fn realtime_run_fed(domain: u16, kind: &str, feedforward: &str, args: &str, limit: Option<[f64; 3]>) -> [f64; 3] {
    for attempt in 0..3 {
        let w = realtime_run_with(domain, kind, feedforward, args);
        eprintln!("real time, {kind}, {feedforward}: {:.4?} °/s ({})", w.rms, w.describe());
        let fails = limit.is_some_and(|l| (0..3).any(|i| w.rms[i] > l[i]));
        match w.starved() {
            Some(why) if fails && attempt < 2 => eprintln!("  the machine starved the pair ({why}): run again"),
            _ => return w.rms,
        }
    }
    unreachable!()
}

#[test]
fn over_ros2_in_real_time_both_feedforwards_at_least_halve_the_flight_profile_s_payload_rate() {
    common::hosts::unless_stolen(
        "over_ros2_in_real_time_both_feedforwards_at_least_halve_the_flight_profile_s_payload_rate",
        over_ros2_in_real_time_both_feedforwards_at_least_halve_the_flight_profile_s_payload_rate_body,
    );
}

fn over_ros2_in_real_time_both_feedforwards_at_least_halve_the_flight_profile_s_payload_rate_body() {
    if std::env::var("NETNS_RUN_INSIDE").as_deref() != Ok("1") {
        eprintln!("SKIPPED: needs a private network namespace (launch_scripts/netns-run)");
        return;
    }
    let _turn = serial();
    // The simulator's vehicle/imu carries the vehicle's attitude: the
    // estimator takes its gravity direction (and heading) from it, so the
    // 0.3 g turn does not tilt the horizon or charge the gyro-bias estimate.
    let args = "-p attitude.heading_source:=vehicle";
    for (i, kind) in ["fsmc", "pi"].into_iter().enumerate() {
        let domain = 94 + 2 * i as u16;
        let off = realtime_run_fed(domain, kind, "off", args, None);
        let both = realtime_run_fed(domain + 1, kind, "both", args, Some(off.map(|x| 0.5 * x)));
        let ratio: [f64; 3] = std::array::from_fn(|k| both[k] / off[k]);
        eprintln!("real time, {kind}: both {ratio:.2?} of off");
        assert!(ratio.iter().all(|x| *x <= 0.5), "{kind}: both feed-forwards give {ratio:.2?} of off");
    }
}

/// Not a test: the real-time flight profile for `FLIGHT_KIND` (fsmc) with
/// the feed-forwards `FLIGHT_FF` (off friction frame both),
/// `FLIGHT_CTL_ARGS` added to the controller's arguments, and with
/// `FLIGHT_WINDOWS` the RMS of every second. Inside netns-run:
/// `launch_scripts/netns-run cargo test --release --test flight probe_realtime -- --ignored --nocapture`.
#[test]
#[ignore = "investigation probe; run by hand"]
fn probe_realtime_flight() {
    if std::env::var("NETNS_RUN_INSIDE").as_deref() != Ok("1") {
        eprintln!("SKIPPED: needs a private network namespace (launch_scripts/netns-run)");
        return;
    }
    let kind = std::env::var("FLIGHT_KIND").unwrap_or_else(|_| "fsmc".into());
    let which = std::env::var("FLIGHT_FF").unwrap_or_else(|_| "off friction frame both".into());
    for (i, ff) in which.split_whitespace().enumerate() {
        let w = realtime_run(76 + i as u16, &kind, ff);
        eprintln!("real time, {kind}, {ff}: {:.4?} °/s ({})", w.rms, w.describe());
    }
}
