//! Shared helpers of the node tests: spawn the real binaries (DDS kept on
//! this machine), poll logs under timeouts, observe topics.

#![allow(dead_code, clippy::unwrap_used, clippy::expect_used)]

use std::fs;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

pub fn bin(name: &str) -> PathBuf {
    let p = match name {
        "gimbal_controller" => env!("CARGO_BIN_EXE_gimbal_controller"),
        "gimbal_sim" => env!("CARGO_BIN_EXE_gimbal_sim"),
        "gimbal_tune" => env!("CARGO_BIN_EXE_gimbal_tune"),
        "gimbal_bringup" => env!("CARGO_BIN_EXE_gimbal_bringup"),
        "gimbal_policy" => env!("CARGO_BIN_EXE_gimbal_policy"),
        _ => env!("CARGO_BIN_EXE_gimbal_experiment"),
    };
    PathBuf::from(p)
}

pub fn params_file(name: &str) -> String {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("params").join(name).display().to_string()
}

pub fn scratch(test: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("gimbal_nodes_{test}_{}", std::process::id()));
    fs::create_dir_all(&d).unwrap();
    d
}

/// A child process whose stderr goes to a file; killed (SIGINT, then KILL) on drop.
pub struct Proc {
    pub child: Child,
    pub log: PathBuf,
}

impl Proc {
    pub fn start(name: &str, args: &[&str], domain: u16, log: PathBuf) -> Proc {
        Proc::start_env(name, args, domain, log, &[])
    }

    /// [`Proc::start`] with the environment variables `vars` added.
    pub fn start_env(name: &str, args: &[&str], domain: u16, log: PathBuf, vars: &[(&str, String)]) -> Proc {
        let mut cmd = Command::new(bin(name));
        cmd.args(args).stdout(Stdio::null()).stderr(fs::File::create(&log).unwrap());
        env(&mut cmd, domain);
        cmd.envs(vars.iter().map(|(k, v)| (*k, v.as_str())));
        Proc { child: cmd.spawn().unwrap(), log }
    }

    pub fn log(&self) -> String {
        fs::read_to_string(&self.log).unwrap_or_default()
    }

    pub fn wait_for_log(&self, needle: &str, timeout: Duration) -> String {
        let t0 = Instant::now();
        loop {
            let text = self.log();
            if text.contains(needle) {
                return text;
            }
            assert!(t0.elapsed() < timeout, "no {needle:?} in {} within {timeout:?}; log:\n{text}", self.log.display());
            std::thread::sleep(Duration::from_millis(20));
        }
    }

    pub fn interrupt_and_wait(&mut self, timeout: Duration) -> String {
        let _ = Command::new("kill").args(["-INT", &self.child.id().to_string()]).status();
        let t0 = Instant::now();
        while self.child.try_wait().unwrap().is_none() {
            assert!(
                t0.elapsed() < timeout,
                "process did not exit within {timeout:?} after SIGINT; log:\n{}",
                self.log()
            );
            std::thread::sleep(Duration::from_millis(20));
        }
        self.log()
    }
}

impl Drop for Proc {
    fn drop(&mut self) {
        if self.child.try_wait().ok().flatten().is_none() {
            let _ = Command::new("kill").args(["-INT", &self.child.id().to_string()]).status();
            let t0 = Instant::now();
            while self.child.try_wait().ok().flatten().is_none() && t0.elapsed() < Duration::from_secs(3) {
                std::thread::sleep(Duration::from_millis(20));
            }
            let _ = self.child.kill();
            let _ = self.child.wait();
        }
    }
}

pub fn env(cmd: &mut Command, domain: u16) {
    cmd.env("ROS_DOMAIN_ID", domain.to_string()).env("ROS_DISTRO", "kilted").env_remove("RUST_LOG");
    if std::env::var("NETNS_RUN_INSIDE").as_deref() != Ok("1") {
        cmd.env("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST");
    }
}

/// Runs a command to completion under a timeout: (exit code, stdout, stderr).
pub fn run(name: &str, args: &[&str], domain: u16, timeout: Duration) -> (Option<i32>, String, String) {
    run_env(name, args, domain, timeout, &[])
}

/// [`run`] with the environment variables `vars` added.
pub fn run_env(
    name: &str,
    args: &[&str],
    domain: u16,
    timeout: Duration,
    vars: &[(&str, String)],
) -> (Option<i32>, String, String) {
    let dir = scratch(&format!("run_{domain}"));
    let (out, err) = (dir.join("stdout"), dir.join("stderr"));
    let mut cmd = Command::new(bin(name));
    cmd.args(args).stdout(fs::File::create(&out).unwrap()).stderr(fs::File::create(&err).unwrap());
    env(&mut cmd, domain);
    cmd.envs(vars.iter().map(|(k, v)| (*k, v.as_str())));
    let mut child = cmd.spawn().unwrap();
    let t0 = Instant::now();
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        if t0.elapsed() > timeout {
            let _ = child.kill();
            let _ = child.wait();
            panic!(
                "{name} {args:?} still running after {timeout:?}; stderr:\n{}",
                fs::read_to_string(&err).unwrap_or_default()
            );
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    (status.code(), fs::read_to_string(&out).unwrap_or_default(), fs::read_to_string(&err).unwrap_or_default())
}

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};

use futures::{StreamExt, pin_mut};
use gimbal_ros::common::{DiscoveryRange, Environment, qos};
use gimbal_ros::msgs::{DiagnosticArray, Imu, JointState, RosMessage, Vector3Stamped};
use gimbal_ros::qos::{Reliability, TopicQos};

/// One diagnostic status seen: (arrival, level, message, key values).
pub type DiagnosticSeen = (Instant, u8, String, Vec<(String, String)>);

/// What an [`Observer`] saw: arrival instant and content.
#[derive(Debug, Default)]
pub struct Seen {
    /// `/effort`: (arrival, efforts, stamp ns).
    pub effort: Vec<(Instant, Vec<f64>, i64)>,
    /// `/imu`: (arrival, stamp ns).
    pub imu: Vec<(Instant, i64)>,
    /// `/diagnostics`: (arrival, level, message, key values).
    pub diagnostics: Vec<DiagnosticSeen>,
    /// `/gimbal_sim/truth/payload_rate`: (arrival, stamp ns).
    pub truth: Vec<(Instant, i64)>,
}

/// A DDS node in the test that records `/effort`, `/imu`, `/diagnostics`
/// and the simulator's truth.
pub struct Observer {
    stop: Arc<AtomicBool>,
    thread: Option<std::thread::JoinHandle<()>>,
    /// What was seen so far.
    pub seen: Arc<Mutex<Seen>>,
}

impl Observer {
    /// Starts observing on `domain`.
    pub fn start(domain: u16) -> Observer {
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
                .new_node(ros2_client::NodeName::new("/", "test_observer").unwrap(), ros2_client::NodeOptions::new())
                .unwrap();
            let be = qos(TopicQos { reliability: Reliability::BestEffort, depth: 50 });
            let name = |s: &str| ros2_client::Name::parse(s).unwrap();
            let effort = node
                .create_subscription::<JointState>(
                    &node.create_topic(&name("/effort"), JointState::type_name(), &be).unwrap(),
                    None,
                )
                .unwrap();
            let imu = node
                .create_subscription::<Imu>(&node.create_topic(&name("/imu"), Imu::type_name(), &be).unwrap(), None)
                .unwrap();
            let diag = node
                .create_subscription::<DiagnosticArray>(
                    &node.create_topic(&name("/diagnostics"), DiagnosticArray::type_name(), &be).unwrap(),
                    None,
                )
                .unwrap();
            let truth = node
                .create_subscription::<Vector3Stamped>(
                    &node
                        .create_topic(&name("/gimbal_sim/truth/payload_rate"), Vector3Stamped::type_name(), &be)
                        .unwrap(),
                    None,
                )
                .unwrap();
            rt.block_on(async {
                let (e, i, d, t) = (effort.async_stream(), imu.async_stream(), diag.async_stream(), truth.async_stream());
                pin_mut!(e, i, d, t);
                let mut tick = tokio::time::interval(Duration::from_millis(20));
                loop {
                    tokio::select! {
                        Some(Ok((m, _))) = e.next() => seen2.lock().unwrap().effort.push((Instant::now(), m.effort, m.header.stamp.to_nanos())),
                        Some(Ok((m, _))) = i.next() => seen2.lock().unwrap().imu.push((Instant::now(), m.header.stamp.to_nanos())),
                        Some(Ok((m, _))) = d.next() => {
                            for s in m.status {
                                let kv = s.values.into_iter().map(|k| (k.key, k.value)).collect();
                                seen2.lock().unwrap().diagnostics.push((Instant::now(), s.level, s.message, kv));
                            }
                        }
                        Some(Ok((m, _))) = t.next() => seen2.lock().unwrap().truth.push((Instant::now(), m.header.stamp.to_nanos())),
                        _ = tick.tick() => if stop2.load(Ordering::SeqCst) { break },
                    }
                }
            });
            drop((effort, imu, diag, truth));
            drop(node);
            drop(ctx);
        });
        Observer { stop, thread: Some(thread), seen }
    }

    /// Polls `cond` on what was seen until it holds or `timeout` passes.
    pub fn wait_for(&self, what: &str, timeout: Duration, cond: impl Fn(&Seen) -> bool) {
        let t0 = Instant::now();
        loop {
            if cond(&self.seen.lock().unwrap()) {
                return;
            }
            assert!(t0.elapsed() < timeout, "timed out after {timeout:?} waiting for {what}");
            std::thread::sleep(Duration::from_millis(20));
        }
    }
}

impl Drop for Observer {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::SeqCst);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

pub mod hosts;

/// Metric name and value of an experiment's JSON (every IAE, ISE and final
/// σ), sorted by name.
pub fn metrics(path: &Path) -> Vec<(String, f64)> {
    let doc: serde_json::Value = serde_json::from_str(&fs::read_to_string(path).unwrap()).unwrap();
    let mut out = Vec::new();
    for run in doc["runs"].as_array().unwrap() {
        let c = run["controller"].as_str().unwrap();
        for (axis, e) in run["experiments"].as_object().unwrap() {
            for m in ["iae", "ise"] {
                out.push((format!("{c}/{axis}/tracking/{m}"), e["tracking"][m].as_f64().unwrap()));
                for (other, v) in e["coupling"].as_object().unwrap() {
                    out.push((format!("{c}/{axis}/{other}/{m}"), v[m].as_f64().unwrap()));
                }
            }
            for (i, v) in e["final_sigma"].as_array().unwrap().iter().enumerate() {
                out.push((format!("{c}/{axis}/sigma[{i}]"), v.as_f64().unwrap()));
            }
        }
    }
    out.sort_by(|a, b| a.0.cmp(&b.0));
    out
}
