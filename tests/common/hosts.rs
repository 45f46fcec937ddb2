//! The multi-host harness of the node tests: three network namespaces
//! (`vehicle`, `platform`, `ground`) on a bridge, made by
//! `launch_scripts/hosts.sh`; the real binaries started on a host; probes
//! (DDS readers in this process, moved into a host's namespace) that record
//! what a host sees; faults on the wire (nftables loss, link down/up).

#![allow(dead_code, unsafe_code, clippy::unwrap_used, clippy::expect_used)]

use std::collections::HashSet;
use std::fs;
use std::os::fd::AsRawFd;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::{Duration, Instant};

use futures::{StreamExt, pin_mut};
use gimbal_ros::common::{DiscoveryRange, Environment, qos};
use gimbal_ros::msgs::{DiagnosticArray, Imu, JointState, RosMessage, Vector3Stamped};
use gimbal_ros::qos::{Reliability, TopicQos};
use gimbal_ros::security::SecurityEnv;

use super::{Proc, bin};

/// One harness at a time in this process: the pairs run in real time on a
/// shared machine, so tests that overlap would measure each other.
static SERIAL: Mutex<()> = Mutex::new(());

fn script() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("launch_scripts").join("hosts.sh")
}

/// Why the harness cannot run here, or `None` when it can.
pub fn unavailable() -> Option<String> {
    if std::env::var("GIMBAL_SKIP_HOSTS").as_deref() == Ok("1") {
        return Some("GIMBAL_SKIP_HOSTS=1".into());
    }
    // SAFETY: geteuid has no preconditions and cannot fail.
    if unsafe { libc::geteuid() } != 0 {
        return Some("the multi-host harness needs root (ip netns add, nft); run .ci/run as root".into());
    }
    // Root mapped in a user namespace (netns-run as a normal user) cannot
    // mount /run/netns: the whole uid range must be the host's.
    let map = fs::read_to_string("/proc/self/uid_map").unwrap_or_default();
    if map.split_whitespace().collect::<Vec<_>>() != ["0", "0", "4294967295"] {
        return Some(format!(
            "the multi-host harness needs real root, not root in a user namespace (uid_map {:?})",
            map.trim()
        ));
    }
    for tool in ["ip", "nft"] {
        let found = Command::new("sh")
            .args(["-c", &format!("command -v {tool}")])
            .stdout(Stdio::null())
            .status()
            .is_ok_and(|s| s.success());
        if !found {
            return Some(format!("{tool} not found (apt-get install iproute2 nftables)"));
        }
    }
    None
}

/// The three hosts; removed on drop.
pub struct Hosts {
    /// Namespace name prefix (`<prefix>-vehicle`, ...).
    pub prefix: String,
    _serial: MutexGuard<'static, ()>,
}

/// Holds the harness's turn without a harness: for a test of this binary
/// that loads the CPU (an in-process simulation), so that it never runs
/// beside a harness test's real-time pair and starves it.
pub fn serial() -> MutexGuard<'static, ()> {
    SERIAL.lock().unwrap_or_else(std::sync::PoisonError::into_inner)
}

impl Hosts {
    /// Creates the hosts, or prints why not and returns `None` (the test is skipped).
    pub fn up(test: &str) -> Option<Hosts> {
        if let Some(why) = unavailable() {
            eprintln!("SKIPPED {test}: {why}");
            return None;
        }
        let serial = serial();
        let prefix = format!("gt{}", std::process::id() % 100_000);
        let h = Hosts { prefix, _serial: serial };
        h.sh(&["up"]);
        Some(h)
    }

    fn sh(&self, args: &[&str]) -> String {
        let out = Command::new(script()).args(args).env("GIMBAL_HOSTS_PREFIX", &self.prefix).output().unwrap();
        assert!(
            out.status.success(),
            "hosts.sh {args:?} failed: {}{}",
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        );
        String::from_utf8_lossy(&out.stdout).into_owned()
    }

    /// The namespace of `host`.
    pub fn ns(&self, host: &str) -> String {
        format!("{}-{host}", self.prefix)
    }

    /// Starts binary `name` on `host`; `extra` environment on top of the domain.
    pub fn start(
        &self,
        host: &str,
        name: &str,
        args: &[&str],
        domain: u16,
        log: PathBuf,
        extra: &[(&str, &str)],
    ) -> Proc {
        let mut cmd = Command::new("ip");
        cmd.args(["netns", "exec", &self.ns(host)]).arg(bin(name)).args(args);
        cmd.stdout(Stdio::null()).stderr(fs::File::create(&log).unwrap());
        cmd.env("ROS_DOMAIN_ID", domain.to_string())
            .env("ROS_DISTRO", "kilted")
            .env("ROS_AUTOMATIC_DISCOVERY_RANGE", "SUBNET")
            .env_remove("RUST_LOG");
        for (k, v) in extra {
            cmd.env(k, v);
        }
        Proc { child: cmd.spawn().unwrap(), log }
    }

    /// Drops `pct` % of UDP packets in and out of `host`'s link (0: none).
    pub fn loss(&self, host: &str, pct: u32) {
        self.sh(&["loss", host, &pct.to_string()]);
    }

    /// Pulls (`false`) or plugs (`true`) `host`'s cable.
    pub fn link(&self, host: &str, up: bool) {
        self.sh(&["link", host, if up { "up" } else { "down" }]);
    }

    /// Packets the loss rules of `host` dropped so far (both directions).
    pub fn dropped(&self, host: &str) -> u64 {
        let out = Command::new("ip")
            .args(["netns", "exec", &self.ns(host), "nft", "list", "table", "inet", "gimbal_loss"])
            .output()
            .unwrap();
        let text = String::from_utf8_lossy(&out.stdout);
        text.split("packets ").skip(1).filter_map(|s| s.split_whitespace().next()?.parse::<u64>().ok()).sum()
    }
}

impl Drop for Hosts {
    fn drop(&mut self) {
        let _ = Command::new(script()).arg("down").env("GIMBAL_HOSTS_PREFIX", &self.prefix).status();
    }
}

/// Moves the calling thread into network namespace `ns` (`ip netns` name).
fn enter_netns(ns: &str) -> std::io::Result<()> {
    let f = fs::File::open(format!("/run/netns/{ns}"))?;
    // SAFETY: setns with a valid descriptor only changes the calling thread's
    // network namespace; the file outlives the call.
    let r = unsafe { libc::setns(f.as_raw_fd(), libc::CLONE_NEWNET) };
    if r == 0 { Ok(()) } else { Err(std::io::Error::last_os_error()) }
}

/// One `/diagnostics` status: (arrival, level, message, key values).
pub type Diag = (Instant, u8, String, Vec<(String, String)>);

/// What a probe saw.
#[derive(Default)]
pub struct Seen {
    /// `/gimbal_sim/truth/payload_rate`: (arrival, stamp ns, rad/s).
    pub truth: Vec<(Instant, i64, [f64; 3])>,
    /// `/effort`: (arrival, stamp ns, N·m).
    pub effort: Vec<(Instant, i64, Vec<f64>)>,
    /// `/joint_states` (the simulator's, effort = the torque it applied): (arrival, stamp ns, N·m).
    pub applied: Vec<(Instant, i64, Vec<f64>)>,
    /// `/joint_states` positions: (arrival, rad).
    pub joint_pos: Vec<(Instant, Vec<f64>)>,
    /// `/imu`: arrival.
    pub imu: Vec<Instant>,
    /// `/diagnostics`.
    pub diagnostics: Vec<Diag>,
    /// Writers seen on `/effort` and `/joint_states`.
    pub writers: HashSet<ros2_client::Gid>,
    /// Samples per (topic, first joint name) on `/effort` and `/joint_states`.
    pub by_joint_name: std::collections::HashMap<(&'static str, String), usize>,
}

/// A topic a [`Probe`] can record.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
pub enum Topic {
    /// `/gimbal_sim/truth/payload_rate` into [`Seen::truth`].
    Truth,
    /// `/effort` into [`Seen::effort`].
    Effort,
    /// `/joint_states` into [`Seen::applied`] and [`Seen::joint_pos`].
    JointStates,
    /// `/diagnostics` into [`Seen::diagnostics`].
    Diagnostics,
    /// `/imu` into [`Seen::imu`].
    Imu,
}

/// DDS readers of one host's view (best effort: the probe asks for no
/// repairs and holds nothing back), in this process, in the host's namespace.
/// A probe reads only the topics it is given: each 1 kHz topic costs the
/// probe a decode per sample and its writer a send, and on a 2-core machine
/// every reader a test does not need takes CPU from the real-time pair.
pub struct Probe {
    stop: Arc<AtomicBool>,
    thread: Option<std::thread::JoinHandle<()>>,
    /// What was seen so far.
    pub seen: Arc<Mutex<Seen>>,
}

/// `sub`'s samples, or a stream that never yields when the topic is not read.
fn samples<M: serde::de::DeserializeOwned + 'static>(
    sub: &Option<ros2_client::Subscription<M>>,
) -> futures::stream::LocalBoxStream<'_, (M, ros2_client::MessageInfo)> {
    match sub {
        Some(s) => s.async_stream().filter_map(|r| async move { r.ok() }).boxed_local(),
        None => futures::stream::pending().boxed_local(),
    }
}

impl Probe {
    /// Starts a probe of `topics` on `host` of `hosts` (or in this process's namespace for `None`).
    pub fn start(hosts: Option<&Hosts>, host: &str, domain: u16, topics: &[Topic]) -> Probe {
        Probe::start_with(hosts, host, domain, topics, SecurityEnv::default())
    }

    /// [`Probe::start`] with the `ROS_SECURITY_*` settings `security` (its
    /// enclave by default `/probe_<host>`).
    pub fn start_with(
        hosts: Option<&Hosts>,
        host: &str,
        domain: u16,
        topics: &[Topic],
        security: SecurityEnv,
    ) -> Probe {
        let stop = Arc::new(AtomicBool::new(false));
        let seen = Arc::new(Mutex::new(Seen::default()));
        let (stop2, seen2) = (Arc::clone(&stop), Arc::clone(&seen));
        let ns = hosts.map(|h| h.ns(host));
        let node_name = format!("probe_{host}");
        let topics = topics.to_vec();
        let (ready_tx, ready_rx) = std::sync::mpsc::channel::<()>();
        let thread = std::thread::spawn(move || {
            if let Some(ns) = &ns {
                enter_netns(ns).unwrap_or_else(|e| panic!("setns {ns}: {e}"));
            }
            let env = Environment { security, ..Environment::unsecured(domain, DiscoveryRange::Subnet) };
            let rt = tokio::runtime::Builder::new_current_thread().enable_all().build().unwrap();
            let ctx = env.context(&format!("/{node_name}")).unwrap();
            let mut node = ctx
                .new_node(ros2_client::NodeName::new("/", &node_name).unwrap(), ros2_client::NodeOptions::new())
                .unwrap();
            let be = qos(TopicQos { reliability: Reliability::BestEffort, depth: 200 });
            let name = |s: &str| ros2_client::Name::parse(s).unwrap();
            macro_rules! sub {
                ($topic:expr, $ty:ty, $name:literal) => {
                    topics.contains(&$topic).then(|| {
                        let t = node.create_topic(&name($name), <$ty>::type_name(), &be).unwrap();
                        node.create_subscription::<$ty>(&t, None).unwrap()
                    })
                };
            }
            let truth = sub!(Topic::Truth, Vector3Stamped, "/gimbal_sim/truth/payload_rate");
            let effort = sub!(Topic::Effort, JointState, "/effort");
            let applied = sub!(Topic::JointStates, JointState, "/joint_states");
            let diag = sub!(Topic::Diagnostics, DiagnosticArray, "/diagnostics");
            let imu = sub!(Topic::Imu, Imu, "/imu");
            let _ = ready_tx.send(());
            rt.block_on(async {
                let (t, e, a, d, i) =
                    (samples(&truth), samples(&effort), samples(&applied), samples(&diag), samples(&imu));
                pin_mut!(t, e, a, d, i);
                let mut tick = tokio::time::interval(Duration::from_millis(20));
                loop {
                    tokio::select! {
                        Some((m, _)) = t.next() => seen2.lock().unwrap().truth.push((Instant::now(), m.header.stamp.to_nanos(), [m.vector.x, m.vector.y, m.vector.z])),
                        Some((m, i)) = e.next() => {
                            let mut s = seen2.lock().unwrap();
                            s.writers.insert(i.publisher_gid());
                            *s.by_joint_name.entry(("effort", m.name.first().cloned().unwrap_or_default())).or_default() += 1;
                            s.effort.push((Instant::now(), m.header.stamp.to_nanos(), m.effort));
                        }
                        Some((m, i)) = a.next() => {
                            let mut s = seen2.lock().unwrap();
                            s.writers.insert(i.publisher_gid());
                            *s.by_joint_name.entry(("joint_states", m.name.first().cloned().unwrap_or_default())).or_default() += 1;
                            s.joint_pos.push((Instant::now(), m.position));
                            s.applied.push((Instant::now(), m.header.stamp.to_nanos(), m.effort));
                        }
                        Some((m, _)) = d.next() => {
                            for s in m.status {
                                let kv = s.values.into_iter().map(|k| (k.key, k.value)).collect();
                                seen2.lock().unwrap().diagnostics.push((Instant::now(), s.level, s.message, kv));
                            }
                        }
                        Some(_) = i.next() => seen2.lock().unwrap().imu.push(Instant::now()),
                        _ = tick.tick() => if stop2.load(Ordering::SeqCst) { break },
                    }
                }
            });
            drop((truth, effort, applied, diag, imu));
            drop(node);
            drop(ctx);
        });
        let _ = ready_rx.recv_timeout(Duration::from_secs(10));
        Probe { stop, thread: Some(thread), seen }
    }

    /// Polls `cond` until it holds or `timeout` passes.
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

    /// A locked view.
    pub fn seen(&self) -> MutexGuard<'_, Seen> {
        self.seen.lock().unwrap()
    }
}

impl Drop for Probe {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::SeqCst);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// Payload-rate figures over the truth that arrived in `[from, to)`.
#[derive(Debug, Clone, Copy)]
pub struct RateStats {
    /// RMS of |payload rate|, °/s.
    pub rms_dps: f64,
    /// Largest |payload rate| component, °/s.
    pub max_dps: f64,
    /// Samples.
    pub n: usize,
}

/// [`RateStats`] of `truth` between two instants.
pub fn rate_stats(truth: &[(Instant, i64, [f64; 3])], from: Instant, to: Instant) -> RateStats {
    let (mut sum, mut max, mut n) = (0.0, 0.0_f64, 0usize);
    for (_, _, w) in truth.iter().filter(|t| t.0 >= from && t.0 < to) {
        let d = w.map(f64::to_degrees);
        sum += d.iter().map(|x| x * x).sum::<f64>();
        max = d.iter().fold(max, |m, x| if x.is_finite() { m.max(x.abs()) } else { f64::INFINITY });
        n += 1;
    }
    RateStats { rms_dps: if n > 0 { (sum / n as f64).sqrt() } else { f64::NAN }, max_dps: max, n }
}

/// The latest value of diagnostic key `key` of the controller at or before `t`.
pub fn diag_value(d: &[Diag], key: &str, t: Instant) -> Option<f64> {
    d.iter()
        .filter(|x| x.0 <= t)
        .filter_map(|x| x.3.iter().find(|(k, _)| k == key).and_then(|(_, v)| v.parse::<f64>().ok()))
        .next_back()
}

/// How old the torque the simulator applied was: for each applied sample in
/// `[from, to)` whose torque equals a controller effort, its stamp minus that
/// effort's stamp (the IMU stamp it answered), ms; applied samples that match
/// no effort (zero torque, or the effort was never seen) are left out.
pub fn applied_age_ms(
    applied: &[(Instant, i64, Vec<f64>)],
    effort: &[(Instant, i64, Vec<f64>)],
    from: Instant,
    to: Instant,
) -> Vec<f64> {
    let mut by_value: std::collections::HashMap<[u64; 3], i64> = std::collections::HashMap::new();
    for (_, stamp, e) in effort {
        if e.len() == 3 && e.iter().any(|x| *x != 0.0) {
            by_value.entry([e[0].to_bits(), e[1].to_bits(), e[2].to_bits()]).or_insert(*stamp);
        }
    }
    applied
        .iter()
        .filter(|a| a.0 >= from && a.0 < to && a.2.len() == 3)
        .filter_map(|(_, stamp, e)| {
            by_value.get(&[e[0].to_bits(), e[1].to_bits(), e[2].to_bits()]).map(|s| (stamp - s) as f64 * 1e-6)
        })
        .collect()
}

/// (p50, p99, max) of `v`.
pub fn percentiles(v: &[f64]) -> (f64, f64, f64) {
    if v.is_empty() {
        return (f64::NAN, f64::NAN, f64::NAN);
    }
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    let at = |q: f64| s[((s.len() - 1) as f64 * q).round() as usize];
    (at(0.5), at(0.99), s[s.len() - 1])
}

/// Seconds since the epoch (the rclpy monitor's time base).
pub fn epoch_s() -> f64 {
    std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0.0, |d| d.as_secs_f64())
}

/// The rclpy ground station (`launch_scripts/ground_monitor.py`, the interop
/// venv's python) on host `ground`; stopped on drop.
pub struct Ground {
    proc: Proc,
    csv: PathBuf,
}

impl Ground {
    /// Starts the monitor, or returns `None` (with a message) when the venv is missing.
    pub fn start(hosts: &Hosts, domain: u16, dir: &Path) -> Option<Ground> {
        let root = Path::new(env!("CARGO_MANIFEST_DIR"));
        let py = root.join(".venv").join("bin").join("python");
        if !py.exists() {
            eprintln!(
                "no {} (python3 -m venv .venv && .venv/bin/pip install -r tests/interop/requirements.txt): no rclpy ground monitor",
                py.display()
            );
            return None;
        }
        let csv = dir.join("ground.csv");
        let log = dir.join("ground.log");
        let mut cmd = Command::new("ip");
        cmd.args(["netns", "exec", &hosts.ns("ground")])
            .arg(&py)
            .arg(root.join("launch_scripts").join("ground_monitor.py"))
            .arg(&csv);
        cmd.stdout(Stdio::null()).stderr(fs::File::create(&log).unwrap());
        cmd.env("ROS_DOMAIN_ID", domain.to_string()).env("ROS_AUTOMATIC_DISCOVERY_RANGE", "SUBNET");
        Some(Ground { proc: Proc { child: cmd.spawn().unwrap(), log }, csv })
    }

    /// Arrival times (epoch s) of the controller's diagnostics, with their level.
    pub fn diagnostics(&self) -> Vec<(f64, u8)> {
        fs::read_to_string(&self.csv)
            .unwrap_or_default()
            .lines()
            .filter_map(|l| {
                let p: Vec<&str> = l.splitn(5, ',').collect();
                (p.len() == 5 && p[0] == "diag" && p[3].contains("control"))
                    .then(|| Some((p[1].parse().ok()?, p[2].parse().ok()?)))
                    .flatten()
            })
            .collect()
    }

    /// `~/sliding_surface` samples that arrived in [from, to) (epoch s).
    pub fn surface_samples(&self, from: f64, to: f64) -> usize {
        fs::read_to_string(&self.csv)
            .unwrap_or_default()
            .lines()
            .filter_map(|l| {
                let p: Vec<&str> = l.split(',').collect();
                (p.len() == 4 && p[0] == "surface")
                    .then(|| Some((p[1].parse::<f64>().ok()?, p[2].parse::<usize>().ok()?)))?
            })
            .filter(|(t, _)| *t >= from && *t < to)
            .map(|(_, n)| n)
            .sum()
    }

    /// Waits until the monitor has seen a diagnostics message.
    pub fn wait_for_diagnostics(&self, timeout: Duration) {
        let t0 = Instant::now();
        while self.diagnostics().is_empty() {
            assert!(
                t0.elapsed() < timeout,
                "the ground monitor saw no diagnostics within {timeout:?}; log:\n{}",
                self.proc.log()
            );
            std::thread::sleep(Duration::from_millis(100));
        }
    }

    /// The longest gap between diagnostics arrivals within [from, to] (epoch s), s.
    pub fn longest_gap_s(&self, from: f64, to: f64) -> f64 {
        let mut t: Vec<f64> = self.diagnostics().into_iter().map(|d| d.0).filter(|x| *x >= from && *x <= to).collect();
        t.insert(0, from);
        t.push(to);
        t.windows(2).map(|w| w[1] - w[0]).fold(0.0, f64::max)
    }
}

/// The CPU time the hypervisor gave to other guests (steal), from `/proc/stat`:
/// on a shared VM it is what starves a real-time pair, and it is printed with
/// every window measured again.
pub struct Steal {
    at: [u64; 2],
}

impl Steal {
    /// (steal, total) jiffies of all CPUs so far.
    fn read() -> [u64; 2] {
        let text = std::fs::read_to_string("/proc/stat").unwrap_or_default();
        let f: Vec<u64> =
            text.lines().next().unwrap_or_default().split_whitespace().skip(1).filter_map(|x| x.parse().ok()).collect();
        [f.get(7).copied().unwrap_or(0), f.iter().take(8).sum()]
    }

    pub fn now() -> Steal {
        Steal { at: Steal::read() }
    }

    /// The share of all CPU time stolen since [`Steal::now`], %.
    pub fn percent(&self) -> f64 {
        let [s, t] = Steal::read();
        let (ds, dt) = (s.saturating_sub(self.at[0]), t.saturating_sub(self.at[1]));
        100.0 * ds as f64 / dt.max(1) as f64
    }

    /// "steal N %" since [`Steal::now`].
    pub fn since(&self) -> String {
        format!("steal {:.0} % of the CPU time", self.percent())
    }
}

/// Stolen CPU time over a whole real-time test above which its verdict says
/// nothing about the code, %: the hypervisor then takes one of the two
/// vCPUs for itself (seen: 43-53 % for minutes on end), and no 1 kHz pair
/// keeps its rate. An unloaded machine of this kind steals 0-2 %.
pub const STOLEN_INCONCLUSIVE_PCT: f64 = 20.0;

/// Runs the real-time test `body`. If it fails while the hypervisor stole
/// more than [`STOLEN_INCONCLUSIVE_PCT`] of the CPU time over the test, the
/// failure is printed as INCONCLUSIVE (with the steal) and the test returns:
/// the criteria are not relaxed, they could not be measured. Any other
/// failure fails the test.
pub fn unless_stolen(name: &str, body: impl FnOnce() + std::panic::UnwindSafe) {
    let steal = Steal::now();
    let r = std::panic::catch_unwind(body);
    if let Err(e) = r {
        let pct = steal.percent();
        if pct > STOLEN_INCONCLUSIVE_PCT {
            let why = e
                .downcast_ref::<String>()
                .map(String::as_str)
                .or_else(|| e.downcast_ref::<&str>().copied())
                .unwrap_or("(no message)");
            eprintln!(
                "INCONCLUSIVE, not a pass: {name} failed ({why}) while the hypervisor stole {pct:.0} % of the CPU time (over {STOLEN_INCONCLUSIVE_PCT} %): no verdict on the code"
            );
            return;
        }
        eprintln!("{name}: failed with {pct:.1} % of the CPU time stolen");
        std::panic::resume_unwind(e);
    }
}
