//! Node to node: with `trigger: sample` the controller integrates over the
//! IMU's spacing, whatever `rate_hz` says, and its diagnostics show the
//! measured rate and the sweep's counters. Run inside netns-run like
//! tests/nodes.rs (or with loopback-only discovery).

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use std::collections::BTreeMap;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use common::{Proc, params_file, scratch};
use futures::{StreamExt, pin_mut};
use gimbal_ros::common::{DiscoveryRange, Environment, qos};
use gimbal_ros::msgs::{DiagnosticArray, RosMessage, Vector3Stamped};
use gimbal_ros::qos::{Reliability, TopicQos};

/// One diagnostic status: (level, message, key values).
type Diag = (u8, String, Vec<(String, String)>);

#[derive(Default)]
struct Seen {
    /// Truth payload rate by stamp: (x, y, z), rad/s.
    truth: BTreeMap<i64, [f64; 3]>,
    /// The controller's diagnostics: (level, message, key values).
    diagnostics: Vec<Diag>,
}

/// Records `/gimbal_sim/truth/payload_rate` (reliable, as published) and
/// `/diagnostics` until dropped.
struct Watch {
    stop: Arc<AtomicBool>,
    thread: Option<std::thread::JoinHandle<()>>,
    seen: Arc<Mutex<Seen>>,
}

impl Watch {
    fn start(domain: u16) -> Watch {
        let stop = Arc::new(AtomicBool::new(false));
        let seen = Arc::new(Mutex::new(Seen::default()));
        let (stop2, seen2) = (Arc::clone(&stop), Arc::clone(&seen));
        let thread = std::thread::spawn(move || {
            let inside = std::env::var("NETNS_RUN_INSIDE").as_deref() == Ok("1");
            let env =
                Environment::unsecured(domain, if inside { DiscoveryRange::Subnet } else { DiscoveryRange::Localhost });
            let rt = tokio::runtime::Builder::new_current_thread().enable_all().build().unwrap();
            let ctx = env.context("/").unwrap();
            let mut node = ctx
                .new_node(ros2_client::NodeName::new("/", "test_watch").unwrap(), ros2_client::NodeOptions::new())
                .unwrap();
            let name = |s: &str| ros2_client::Name::parse(s).unwrap();
            let reliable = qos(TopicQos { reliability: Reliability::Reliable, depth: 10_000 });
            let be = qos(TopicQos { reliability: Reliability::BestEffort, depth: 50 });
            let truth = node
                .create_subscription::<Vector3Stamped>(
                    &node
                        .create_topic(&name("/gimbal_sim/truth/payload_rate"), Vector3Stamped::type_name(), &reliable)
                        .unwrap(),
                    None,
                )
                .unwrap();
            let diag = node
                .create_subscription::<DiagnosticArray>(
                    &node.create_topic(&name("/diagnostics"), DiagnosticArray::type_name(), &be).unwrap(),
                    None,
                )
                .unwrap();
            rt.block_on(async {
                let (t, d) = (truth.async_stream(), diag.async_stream());
                pin_mut!(t, d);
                let mut tick = tokio::time::interval(Duration::from_millis(20));
                loop {
                    tokio::select! {
                        Some(Ok((m, _))) = t.next() => {
                            let v = [m.vector.x, m.vector.y, m.vector.z];
                            seen2.lock().unwrap().truth.insert(m.header.stamp.to_nanos(), v);
                        }
                        Some(Ok((m, _))) = d.next() => {
                            for s in m.status.into_iter().filter(|s| s.name.contains("control")) {
                                let kv = s.values.into_iter().map(|k| (k.key, k.value)).collect();
                                seen2.lock().unwrap().diagnostics.push((s.level, s.message, kv));
                            }
                        }
                        _ = tick.tick() => if stop2.load(Ordering::SeqCst) { break },
                    }
                }
            });
            drop((truth, diag));
            drop(node);
            drop(ctx);
        });
        Watch { stop, thread: Some(thread), seen }
    }

    fn wait_for(&self, what: &str, timeout: Duration, cond: impl Fn(&Seen) -> bool) {
        let t0 = Instant::now();
        while !cond(&self.seen.lock().unwrap()) {
            let (n, last) = {
                let s = self.seen.lock().unwrap();
                (s.truth.len(), s.diagnostics.last().cloned())
            };
            assert!(
                t0.elapsed() < timeout,
                "timed out after {timeout:?} waiting for {what}; {n} truth samples, last diagnostics {last:?}"
            );
            std::thread::sleep(Duration::from_millis(20));
        }
    }
}

impl Drop for Watch {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::SeqCst);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

const RUN_S: f64 = 3.0;

/// One lockstep run: the simulator at 500 Hz, the controller with
/// `trigger: sample` at `rate_hz`. Returns the truth payload rate by stamp
/// and the controller's last diagnostics.
fn lockstep_run(domain: u16, rate_hz: &str) -> (BTreeMap<i64, [f64; 3]>, Diag) {
    let dir = scratch(&format!("sample_rate_{rate_hz}"));
    let p = params_file("default.yaml");
    let watch = Watch::start(domain);
    let ctl = Proc::start(
        "gimbal_controller",
        &[
            "--ros-args",
            "--params-file",
            &p,
            "-p",
            "trigger:=sample",
            "-p",
            "joint_state_sync:=true",
            "-p",
            &format!("rate_hz:={rate_hz}"),
        ],
        domain,
        dir.join("ctl.log"),
    );
    ctl.wait_for_log("trigger sample", Duration::from_secs(20));
    // Discovery before the run starts (the truth is volatile).
    std::thread::sleep(Duration::from_secs(2));
    let sim = Proc::start(
        "gimbal_sim",
        &["--ros-args", "--params-file", &p, "-p", "rate_hz:=500.0", "-p", &format!("scenario.duration_s:={RUN_S}")],
        domain,
        dir.join("sim.log"),
    );
    sim.wait_for_log("run finished", Duration::from_secs(120));
    let n_expected = (RUN_S * 500.0) as usize;
    watch.wait_for("the truth of the whole run", Duration::from_secs(20), |s| s.truth.len() + 5 >= n_expected);
    // The snapshot behind the diagnostics is refreshed every 0.5 s while steps run.
    watch.wait_for("diagnostics late in the run", Duration::from_secs(10), |s| {
        s.diagnostics
            .last()
            .is_some_and(|d| d.2.iter().any(|(k, v)| k == "steps" && v.parse::<usize>().unwrap_or(0) >= n_expected / 2))
    });
    let seen = watch.seen.lock().unwrap();
    (seen.truth.clone(), seen.diagnostics.last().unwrap().clone())
}

fn rms(truth: &BTreeMap<i64, [f64; 3]>, stamps: &[i64]) -> f64 {
    let sum: f64 = stamps.iter().map(|t| truth[t].iter().map(|x| x * x).sum::<f64>()).sum();
    (sum / stamps.len() as f64).sqrt()
}

fn value<'a>(kv: &'a [(String, String)], key: &str) -> &'a str {
    kv.iter().find(|(k, _)| k == key).map(|(_, v)| v.as_str()).unwrap_or_else(|| panic!("no {key:?} in {kv:?}"))
}

#[test]
fn a_500_hz_imu_under_rate_hz_1000_gives_the_rate_hz_500_result() {
    let (fast, diag_fast) = lockstep_run(81, "1000.0");
    let (slow, diag_slow) = lockstep_run(82, "500.0");
    // The same samples of both runs, after the first 0.1 s.
    let stamps: Vec<i64> = fast.keys().filter(|t| slow.contains_key(t) && **t >= 100_000_000).copied().collect();
    assert!(stamps.len() as f64 > 0.9 * RUN_S * 500.0, "{} common truth samples", stamps.len());
    let (a, b) = (rms(&fast, &stamps), rms(&slow, &stamps));
    assert!(b > 0.0);
    let rel = (a - b).abs() / b;
    assert!(
        rel <= 0.05,
        "payload-rate RMS: {a:e} rad/s with rate_hz 1000 vs {b:e} rad/s with rate_hz 500 ({rel:.3} apart)"
    );
    eprintln!(
        "payload-rate RMS over {} samples: rate_hz 1000 {a:e}, rate_hz 500 {b:e} rad/s ({rel:e} apart)",
        stamps.len()
    );
    // The diagnostics show the measured rate, warn about the mismatch, and carry the counters.
    let hz: f64 = value(&diag_fast.2, "measured_sample_rate_hz").parse().unwrap();
    assert!((hz - 500.0).abs() < 5.0, "measured {hz} Hz");
    assert_eq!(diag_fast.0, 1, "WARN with rate_hz 1000: {diag_fast:?}");
    assert!(diag_fast.1.contains("500.0 Hz"), "{}", diag_fast.1);
    assert_eq!(diag_slow.0, 0, "OK with rate_hz 500: {diag_slow:?}");
    for d in [&diag_fast.2, &diag_slow.2] {
        assert_eq!(value(d, "dt_outliers"), "0");
        for key in ["dropped_inputs", "dropped_outputs", "stale_joint_state_steps"] {
            value(d, key).parse::<u64>().unwrap();
        }
    }
}
