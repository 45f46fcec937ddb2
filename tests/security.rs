//! DDS Security, the ROS 2 way: a keystore made by `launch_scripts/keystore.sh`
//! from `params/policy.xml`, the nodes started with the `ROS_SECURITY_*`
//! variables, and what a secured graph lets in and keeps out.
//!
//! - `Enforce` without a usable enclave: the node fails fast naming the path
//!   (no DDS is opened; runs anywhere).
//! - Inside netns-run: the secured lockstep experiment gives the in-process
//!   numbers bit for bit; an expired identity certificate is refused; in a
//!   secured real-time pair a participant without
//!   credentials sees nothing and moves nothing, one with valid credentials
//!   but without the permission for `setpoint/rate` cannot create the writer,
//!   one that forges its permissions (signed by a CA of its own) moves
//!   nothing, and the ground station, which has the permission, moves the
//!   payload, and the controller's `/diagnostics` says it joined with its
//!   enclave; everything the controller received for 2 s, captured off the
//!   loopback and sent again, moves nothing: as it was it is dropped as
//!   duplicates, with a bit flipped it is rejected (both counted in the
//!   controller's diagnostics).

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

use common::hosts::{Probe, Topic, diag_value};
use common::{Proc, bin, metrics, params_file, run_env, scratch};
use gimbal_ros::common::{DiscoveryRange, Environment, qos};
use gimbal_ros::msgs::{Header, RosMessage, Time, Vector3, Vector3Stamped};
use gimbal_ros::qos::{Reliability, TopicQos};
use gimbal_ros::security::{SecurityEnv, Strategy};

fn inside() -> bool {
    if std::env::var("NETNS_RUN_INSIDE").as_deref() == Ok("1") {
        return true;
    }
    eprintln!("SKIPPED: needs a private network namespace (launch_scripts/netns-run)");
    false
}

/// One test at a time: the real-time pair needs the CPU.
static SERIAL: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn serial() -> std::sync::MutexGuard<'static, ()> {
    SERIAL.lock().unwrap_or_else(std::sync::PoisonError::into_inner)
}

/// The shipped policy with `extra` enclaves added (test identities).
fn policy_with(dir: &Path, extra: &str) -> PathBuf {
    let shipped = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("params/policy.xml")).unwrap();
    let p = dir.join("policy.xml");
    std::fs::write(&p, shipped.replace("  </enclaves>", &format!("{extra}\n  </enclaves>"))).unwrap();
    p
}

/// `launch_scripts/keystore.sh KEYSTORE POLICY [ENCLAVE...]` on `domain`, with `vars`.
fn keystore(ks: &Path, policy: &Path, domain: u16, enclaves: &[&str], vars: &[(&str, &str)]) {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("launch_scripts/keystore.sh");
    let out = Command::new("bash")
        .arg(script)
        .arg(ks)
        .arg(policy)
        .args(enclaves)
        .env("ROS_DOMAIN_ID", domain.to_string())
        .env("GIMBAL_POLICY", bin("gimbal_policy"))
        .envs(vars.iter().copied())
        .output()
        .unwrap();
    assert!(out.status.success(), "keystore.sh: {}", String::from_utf8_lossy(&out.stderr));
}

/// The `ROS_SECURITY_*` variables of a node under `strategy` with keystore `ks`.
fn secured(ks: &Path, strategy: &str) -> Vec<(&'static str, String)> {
    vec![
        ("ROS_SECURITY_ENABLE", "true".into()),
        ("ROS_SECURITY_STRATEGY", strategy.into()),
        ("ROS_SECURITY_KEYSTORE", ks.display().to_string()),
    ]
}

/// The same settings for a participant in this process, as `enclave`.
fn secured_env(ks: &Path, enclave: &str) -> SecurityEnv {
    SecurityEnv {
        enabled: true,
        strategy: Strategy::Enforce,
        keystore: Some(ks.to_path_buf()),
        enclave_override: Some(enclave.into()),
    }
}

#[test]
fn enforce_without_a_usable_enclave_fails_fast_naming_the_path_and_opens_no_dds() {
    let dir = scratch("sec_enforce");
    let missing = dir.join("no_such_keystore");
    for name in ["gimbal_controller", "gimbal_sim"] {
        let t0 = Instant::now();
        let (code, _, err) = run_env(name, &[], 41, Duration::from_secs(20), &secured(&missing, "Enforce"));
        assert_eq!(code, Some(2), "{name}: {err}");
        let want = format!("{}/enclaves/{name}", missing.display());
        assert!(err.contains(&want) && err.contains("Enforce"), "{name}: {err}");
        assert!(t0.elapsed() < Duration::from_secs(5), "{name} took {:?}", t0.elapsed());
        eprintln!("{name}: exit 2 in {:?}: {}", t0.elapsed(), err.trim());
    }
    // A keystore whose enclave lacks one file: that file is named.
    let ks = dir.join("ks");
    keystore(&ks, &params_policy(), 41, &["/gimbal_controller"], &[]);
    std::fs::remove_file(ks.join("enclaves/gimbal_controller/permissions.p7s")).unwrap();
    let (code, _, err) = run_env("gimbal_controller", &[], 41, Duration::from_secs(20), &secured(&ks, "Enforce"));
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("gimbal_controller/permissions.p7s"), "{err}");
    // A typo in the variables is refused, not read as "off".
    let mut vars = secured(&ks, "Enforce");
    vars[0].1 = "TRUE".into();
    let (code, _, err) = run_env("gimbal_controller", &[], 41, Duration::from_secs(20), &vars);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("ROS_SECURITY_ENABLE") && err.contains("TRUE"), "{err}");
}

fn params_policy() -> PathBuf {
    PathBuf::from(params_file("policy.xml"))
}

/// A keystore made by sros2's own code (`tests/security/sros2_keystore.py`,
/// what `ros2 security generate_artifacts -k ks -p policy` makes), or None
/// (with a message) without the venv.
fn sros2_keystore(ks: &Path, policy: &Path, domain: u16) -> Option<()> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let py = root.join(".venv/bin/python");
    if !py.is_file() {
        eprintln!("SKIPPED: no {} (tests/interop/requirements.txt): no sros2 keystore", py.display());
        return None;
    }
    let out = Command::new(py)
        .arg(root.join("tests/security/sros2_keystore.py"))
        .arg(ks)
        .arg(policy)
        .env("ROS_DOMAIN_ID", domain.to_string())
        .output()
        .unwrap();
    assert!(out.status.success(), "sros2_keystore.py: {}", String::from_utf8_lossy(&out.stderr));
    Some(())
}

#[test]
fn the_secured_lockstep_experiment_gives_the_in_process_numbers_bit_for_bit() {
    if !inside() {
        return;
    }
    let _turn = serial();
    let domain = 42;
    let dir = scratch("sec_lockstep");
    let ks = dir.join("ks");
    keystore(&ks, &params_policy(), domain, &[], &[]);
    secured_lockstep(&ks, &dir, domain);
}

/// The same with the keystore sros2 makes from `params/policy.xml` (the
/// files of `ros2 security generate_artifacts` on a full install).
#[test]
fn with_a_keystore_made_by_sros2_the_secured_lockstep_experiment_gives_the_same_numbers() {
    if !inside() {
        return;
    }
    let _turn = serial();
    let domain = 46;
    let dir = scratch("sec_lockstep_sros2");
    let ks = dir.join("ks");
    if sros2_keystore(&ks, &params_policy(), domain).is_none() {
        return;
    }
    secured_lockstep(&ks, &dir, domain);
}

/// The paper's experiment (1 s) over a secured lockstep pair with keystore
/// `ks` against the in-process one: every metric equal bit for bit.
fn secured_lockstep(ks: &Path, dir: &Path, domain: u16) {
    let ks = ks.to_path_buf();
    let vars = secured(&ks, "Enforce");
    let p = params_file("default.yaml");
    let sim = Proc::start_env(
        "gimbal_sim",
        &["--ros-args", "--params-file", &p, "-p", "autostart:=false"],
        domain,
        dir.join("sim.log"),
        &vars,
    );
    let ctl = Proc::start_env(
        "gimbal_controller",
        &["--ros-args", "--params-file", &p, "-p", "trigger:=sample", "-p", "setpoint_sync:=true"],
        domain,
        dir.join("ctl.log"),
        &vars,
    );
    let (ros_json, inp_json) = (dir.join("ros.json"), dir.join("inp.json"));
    let common = ["--params", p.as_str(), "--duration", "1", "--gyro-noise-dps", "0.1", "--seed", "5"];
    let mut args = vec!["--transport", "ros", "--json", ros_json.to_str().unwrap()];
    args.extend(common);
    let t0 = Instant::now();
    let (code, out, err) = run_env("gimbal_experiment", &args, domain, Duration::from_secs(180), &vars);
    assert_eq!(code, Some(0), "secured run failed:\n{out}\n{err}\nsim:\n{}\nctl:\n{}", sim.log(), ctl.log());
    eprintln!("secured lockstep experiment: {:.1} s", t0.elapsed().as_secs_f64());
    for (name, log) in [("sim", sim.log()), ("ctl", ctl.log())] {
        assert!(log.contains(&format!("security: joined domain {domain} with enclave")), "{name}:\n{log}");
    }
    let mut args = vec!["--transport", "inprocess", "--json", inp_json.to_str().unwrap()];
    args.extend(common);
    let (code, _, err) = run_env("gimbal_experiment", &args, domain, Duration::from_secs(60), &[]);
    assert_eq!(code, Some(0), "{err}");
    let (a, b) = (metrics(&ros_json), metrics(&inp_json));
    assert_eq!(a.len(), 2 * 3 * (6 + 3));
    for ((name, x), (_, y)) in a.iter().zip(&b) {
        assert_eq!(x.to_bits(), y.to_bits(), "{name}: secured lockstep {x} vs in-process {y}");
    }
    eprintln!("{} metrics equal bit for bit", a.len());
}

/// A participant in this process that publishes `setpoint/rate` (0, 0, z)
/// rad/s at 50 Hz as node `/<node>` until dropped, or the error that
/// refused its writer.
struct RateSender {
    stop: std::sync::Arc<std::sync::atomic::AtomicBool>,
    /// The commanded z rate, rad/s (f64 bits).
    z: std::sync::Arc<std::sync::atomic::AtomicU64>,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl RateSender {
    fn start(domain: u16, security: SecurityEnv, node: &str, z: f64) -> Result<RateSender, String> {
        let env = Environment { security, ..Environment::unsecured(domain, DiscoveryRange::Subnet) };
        let ctx = env.context(&format!("/{node}")).map_err(|e| e.to_string())?;
        let mut n = ctx
            .new_node(
                ros2_client::NodeName::new("/", node).unwrap(),
                ros2_client::NodeOptions::new().enable_rosout(false),
            )
            .map_err(|e| format!("{e:?}"))?;
        let q = qos(TopicQos { reliability: Reliability::Reliable, depth: 10 });
        let name = ros2_client::Name::new("/setpoint", "rate").unwrap();
        let topic = n.create_topic(&name, Vector3Stamped::type_name(), &q).map_err(|e| format!("{e:?}"))?;
        let writer = n.create_publisher::<Vector3Stamped>(&topic, None).map_err(|e| format!("{e:?}"))?;
        let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
        let stop2 = std::sync::Arc::clone(&stop);
        let zs = std::sync::Arc::new(std::sync::atomic::AtomicU64::new(z.to_bits()));
        let z2 = std::sync::Arc::clone(&zs);
        let thread = std::thread::spawn(move || {
            let _keep = (ctx, n);
            let t0 = std::time::SystemTime::now();
            while !stop2.load(std::sync::atomic::Ordering::Relaxed) {
                let ns = t0.elapsed().unwrap_or_default().as_nanos() as i64;
                let m = Vector3Stamped {
                    header: Header { stamp: Time::from_nanos(ns), frame_id: String::new() },
                    vector: Vector3 {
                        x: 0.0,
                        y: 0.0,
                        z: f64::from_bits(z2.load(std::sync::atomic::Ordering::Relaxed)),
                    },
                };
                let _ = writer.publish(m);
                std::thread::sleep(Duration::from_millis(20));
            }
        });
        Ok(RateSender { stop, z: zs, thread: Some(thread) })
    }

    /// Commands `z` rad/s from now on.
    fn set(&self, z: f64) {
        self.z.store(z.to_bits(), std::sync::atomic::Ordering::Relaxed);
    }
}

/// Runs tests/security/replay.py with `args`; its JSON summary.
fn replay_py(args: &[&str], domain: u16) -> serde_json::Value {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/security/replay.py");
    let out =
        Command::new("python3").arg(&script).args(args).env("ROS_DOMAIN_ID", domain.to_string()).output().unwrap();
    assert!(out.status.success(), "replay.py {args:?}: {}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).unwrap_or_else(|e| panic!("replay.py {args:?}: {e}"))
}

/// Waits until the payload's z rate is within 0.03 rad/s of `z` (mean over
/// 0.5 s); how long it took, or None after `limit`.
fn settles_at(probe: &Probe, z: f64, limit: Duration) -> Option<Duration> {
    let t0 = Instant::now();
    loop {
        std::thread::sleep(Duration::from_millis(200));
        let (m, n) = mean_z(probe, Duration::from_millis(500));
        if (m - z).abs() < 0.03 && n > 200 {
            return Some(t0.elapsed());
        }
        if t0.elapsed() > limit {
            return None;
        }
    }
}

impl Drop for RateSender {
    fn drop(&mut self) {
        self.stop.store(true, std::sync::atomic::Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// Mean payload rate about z (rad/s) over the truth that arrived in the last `window`.
fn mean_z(probe: &Probe, window: Duration) -> (f64, usize) {
    let from = Instant::now() - window;
    let s = probe.seen();
    let z: Vec<f64> = s.truth.iter().filter(|t| t.0 >= from).map(|t| t.2[2]).collect();
    (z.iter().sum::<f64>() / z.len().max(1) as f64, z.len())
}

const TEST_ENCLAVES: &str = r#"
    <!-- Valid credentials, no permission to command: reads the truth only. -->
    <enclave path="/intruder">
      <profiles>
        <profile ns="/" node="intruder">
          <topics subscribe="ALLOW"><topic>/gimbal_sim/*</topic></topics>
          <topics publish="ALLOW"><topic>/rosout</topic><topic>/parameter_events</topic></topics>
        </profile>
      </profiles>
    </enclave>"#;

/// The permissions the intruder would like (commanding the gimbal),
/// signed by a CA of its own.
const FORGED: &str = r#"
    <enclave path="/intruder">
      <profiles>
        <profile ns="/" node="intruder">
          <topics subscribe="ALLOW"><topic>/*</topic></topics>
          <topics publish="ALLOW"><topic>/*</topic></topics>
        </profile>
      </profiles>
    </enclave>"#;

#[test]
fn in_a_secured_graph_only_what_the_policy_permits_reads_or_moves_anything() {
    if !inside() {
        return;
    }
    let _turn = serial();
    let domain = 43;
    let dir = scratch("sec_graph");
    let ks = dir.join("ks");
    keystore(&ks, &policy_with(&dir, TEST_ENCLAVES), domain, &[], &[]);
    // The forger: its own CA and a permissions document granting itself
    // everything, with the intruder's valid identity.
    let rogue = dir.join("rogue");
    let forged_policy = dir.join("forged.xml");
    std::fs::write(
        &forged_policy,
        format!("<policy version=\"0.2.0\">\n  <enclaves>{FORGED}\n  </enclaves>\n</policy>\n"),
    )
    .unwrap();
    keystore(&rogue, &forged_policy, domain, &[], &[]);
    let forger = rogue.join("enclaves/intruder");
    for f in ["cert.pem", "key.pem", "identity_ca.cert.pem"] {
        std::fs::remove_file(forger.join(f)).unwrap();
        std::fs::copy(ks.join("enclaves/intruder").join(f), forger.join(f)).unwrap();
    }

    let vars = secured(&ks, "Enforce");
    let rt = params_file("realtime.yaml");
    let ctl =
        Proc::start_env("gimbal_controller", &["--ros-args", "--params-file", &rt], domain, dir.join("ctl.log"), &vars);
    let sim = Proc::start_env(
        "gimbal_sim",
        &["--ros-args", "--params-file", &rt, "-p", "mode:=realtime"],
        domain,
        dir.join("sim.log"),
        &vars,
    );
    let ground = Probe::start_with(
        None,
        "ground",
        domain,
        &[Topic::Truth, Topic::Effort, Topic::Diagnostics],
        secured_env(&ks, "/ground_station"),
    );
    ground.wait_for("the secured truth", Duration::from_secs(30), |s| s.truth.len() > 1000);
    ground.wait_for("the controller's diagnostics", Duration::from_secs(10), |s| {
        s.diagnostics.iter().any(|d| d.3.iter().any(|(k, _)| k == "security"))
    });
    let diag = |key: &str| diag_value(&ground.seen().diagnostics, key, Instant::now());
    let joined = ground
        .seen()
        .diagnostics
        .iter()
        .rev()
        .find_map(|d| d.3.iter().find(|(k, _)| k == "security").map(|(_, v)| v.clone()));
    assert_eq!(joined.as_deref(), Some("enclave /gimbal_controller"));

    // No credentials: sees nothing, moves nothing.
    let open = Probe::start(None, "open", domain, &[Topic::Truth, Topic::Effort, Topic::Imu, Topic::Diagnostics]);
    let unsecured = RateSender::start(domain, SecurityEnv::default(), "open_sender", 0.3).unwrap();
    std::thread::sleep(Duration::from_secs(4));
    let (z, n) = mean_z(&ground, Duration::from_secs(1));
    let seen = {
        let s = open.seen();
        (s.truth.len(), s.effort.len(), s.imu.len(), s.diagnostics.len())
    };
    eprintln!(
        "no credentials: saw {seen:?} samples (truth, effort, imu, diagnostics); payload z {z:.4} rad/s ({n} samples)"
    );
    assert_eq!(seen, (0, 0, 0, 0));
    assert!(z.abs() < 0.03 && n > 500, "the unsecured command moved the payload: {z} rad/s");
    drop(unsecured);
    drop(open);

    // Valid credentials without the permission: the writer is refused.
    let refused = RateSender::start(domain, secured_env(&ks, "/intruder"), "intruder", 0.3);
    let why = refused.err().expect("the intruder created a setpoint/rate writer");
    eprintln!("valid credentials, no permission: {why}");
    assert!(why.contains("not allowed"), "{why}");

    // Forged permissions (its own CA): accepted by itself, refused by the graph.
    let rejected0 = diag("security_messages_rejected").unwrap_or(f64::NAN);
    let forged = RateSender::start(domain, secured_env(&rogue, "/intruder"), "intruder", 0.3).unwrap();
    std::thread::sleep(Duration::from_secs(4));
    let (z, n) = mean_z(&ground, Duration::from_secs(1));
    eprintln!(
        "forged permissions: payload z {z:.4} rad/s ({n} samples); the controller's rejected messages {rejected0} -> {}",
        diag("security_messages_rejected").unwrap_or(f64::NAN)
    );
    assert!(z.abs() < 0.03 && n > 500, "the forged command moved the payload: {z} rad/s");
    drop(forged);

    // The ground station has the permission: it moves the payload.
    let effort0 = ground.seen().effort.len();
    let station = RateSender::start(domain, secured_env(&ks, "/ground_station"), "ground_station", 0.3).unwrap();
    let t0 = Instant::now();
    let moved = loop {
        std::thread::sleep(Duration::from_millis(200));
        let (z, n) = mean_z(&ground, Duration::from_millis(500));
        if (z - 0.3).abs() < 0.03 && n > 200 {
            break Some(z);
        }
        if t0.elapsed() > Duration::from_secs(10) {
            break None;
        }
    };
    eprintln!("ground station: payload z {moved:?} rad/s after {:?}", t0.elapsed());
    assert!(moved.is_some(), "the ground station's command did not move the payload");
    assert!(ground.seen().effort.len() > effort0 + 500, "the ground station reads the effort");

    // Replayed and tampered packets. Everything other processes send the
    // controller (the ground station's 0.3 rad/s commands, the simulator's
    // sensors, acknowledgements) is captured off the loopback for 2 s; the
    // ground station then commands 0, and the capture is sent again, first
    // as it was (a replay), then with one bit flipped (tampered).
    let capture = dir.join("captured.jsonl");
    let pid = ctl.child.id().to_string();
    let cap = replay_py(&["capture", "--pid", &pid, "--seconds", "2", "--out", capture.to_str().unwrap()], domain);
    let captured = cap["captured"].as_u64().unwrap();
    eprintln!("captured: {cap}");
    assert!(captured > 100, "captured only {captured} datagrams to the controller: {cap}");
    station.set(0.0);
    let still = settles_at(&ground, 0.0, Duration::from_secs(10));
    assert!(still.is_some(), "the payload did not stop on the ground station's 0");
    let counts = |at: Instant| {
        let d = |k: &str| diag_value(&ground.seen().diagnostics, k, at).unwrap_or(f64::NAN);
        (d("duplicates_ignored"), d("security_messages_rejected") + d("security_submessages_rejected"))
    };
    // The diagnostics are published at 1 Hz: a count read after 1.5 s
    // includes everything received before the wait began.
    let settle = || std::thread::sleep(Duration::from_millis(1500));
    for tamper in [false, true] {
        let what = if tamper { "tampered" } else { "replayed" };
        let before = counts(Instant::now());
        let t = Instant::now();
        let mut args = vec!["send", "--file", capture.to_str().unwrap()];
        if tamper {
            args.push("--tamper");
        }
        let sent = replay_py(&args, domain)["sent"].as_u64().unwrap();
        let sent_in = t.elapsed();
        settle();
        let (z, n) = mean_z(&ground, t.elapsed());
        let worst = {
            let s = ground.seen();
            s.truth.iter().filter(|x| x.0 >= t).map(|x| x.2[2].abs()).fold(0.0, f64::max)
        };
        settle();
        let after = counts(Instant::now());
        let (dups, rejected) = (after.0 - before.0, after.1 - before.1);
        eprintln!(
            "{what}: {sent} datagrams in {sent_in:?}; duplicates ignored +{dups}, protected messages rejected +{rejected}; payload z mean {z:.4}, worst {worst:.4} rad/s ({n} samples)"
        );
        assert!(n > 500, "{what}: the truth stopped ({n} samples)");
        assert!(z.abs() < 0.03 && worst < 0.1, "{what} packets moved the payload: mean {z}, worst {worst} rad/s");
        if tamper {
            assert!(rejected >= 0.9 * sent as f64, "{what}: {rejected} of {sent} rejected");
        } else {
            assert!(dups >= 0.5 * sent as f64, "{what}: {dups} duplicates ignored of {sent} sent");
        }
    }
    drop(station);
    drop(sim);
    drop(ctl);
}

#[test]
fn an_expired_identity_certificate_is_refused() {
    if !inside() {
        return;
    }
    let _turn = serial();
    let domain = 44;
    let dir = scratch("sec_expired");
    let ks = dir.join("ks");
    keystore(&ks, &params_policy(), domain, &["/gimbal_controller"], &[("KEYSTORE_DAYS", "-1")]);
    let (code, _, err) = run_env("gimbal_controller", &[], domain, Duration::from_secs(30), &secured(&ks, "Enforce"));
    eprintln!("expired certificate: exit {code:?}: {}", err.lines().last().unwrap_or(""));
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("not valid now"), "{err}");
}

/// Not a test: which sample sizes a secured writer gets through to a
/// secured reader (`setpoint/rate` with a long frame_id), printed.
#[test]
#[ignore = "investigation probe; run by hand inside netns-run"]
fn probe_secured_sample_sizes() {
    if !inside() {
        return;
    }
    let domain = 45;
    let dir = scratch("sec_sizes");
    let ks = dir.join("ks");
    keystore(&ks, &params_policy(), domain, &["/ground_station", "/gimbal_controller"], &[]);
    let mk_as = |name: &str, enclave: &str| {
        let env = Environment {
            security: secured_env(&ks, enclave),
            ..Environment::unsecured(domain, DiscoveryRange::Subnet)
        };
        let ctx = env.context("/x").unwrap();
        let n = ctx
            .new_node(
                ros2_client::NodeName::new("/", name).unwrap(),
                ros2_client::NodeOptions::new().enable_rosout(false),
            )
            .unwrap();
        (ctx, n)
    };
    let mk = |name: &str| mk_as(name, "/ground_station");
    let (_c1, mut n1) = mk("a");
    // A writer that writes from before the reader's participant exists.
    {
        let q = qos(TopicQos { reliability: Reliability::Reliable, depth: 10 });
        let name = ros2_client::Name::new("/setpoint", "early").unwrap();
        let t = n1.create_topic(&name, Vector3Stamped::type_name(), &q).unwrap();
        let w = n1.create_publisher::<Vector3Stamped>(&t, None).unwrap();
        let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
        let stop2 = std::sync::Arc::clone(&stop);
        let th = std::thread::spawn(move || {
            let mut k = 0;
            while !stop2.load(std::sync::atomic::Ordering::Relaxed) {
                let m = Vector3Stamped {
                    header: Header { stamp: Time::from_nanos(k), frame_id: format!("early{k}") },
                    vector: Vector3 { x: 0.0, y: 0.0, z: 0.0 },
                };
                let _ = w.publish(m);
                k += 1;
                std::thread::sleep(Duration::from_millis(100));
            }
        });
        std::thread::sleep(Duration::from_secs(1));
        let (_c3, mut n3) = mk("c");
        let t3 = n3.create_topic(&name, Vector3Stamped::type_name(), &q).unwrap();
        let r3 = n3.create_subscription::<Vector3Stamped>(&t3, None).unwrap();
        std::thread::sleep(Duration::from_secs(4));
        let mut got = Vec::new();
        while let Ok(Some((m, _))) = r3.take() {
            got.push(m.header.stamp.nanosec);
        }
        eprintln!("early writer: got {} samples {:?}", got.len(), got);
        stop.store(true, std::sync::atomic::Ordering::Relaxed);
        let _ = th.join();
    }
    // The controller's diagnostics' type and size, between two participants.
    {
        use gimbal_ros::msgs::{DiagnosticArray, DiagnosticStatus, KeyValue};
        let q = qos(TopicQos { reliability: Reliability::Reliable, depth: 10 });
        let name = ros2_client::Name::new("/", "diagnostics").unwrap();
        let (_c5, mut n5) = mk_as("gimbal_controller", "/gimbal_controller");
        let t = n5.create_topic(&name, DiagnosticArray::type_name(), &q).unwrap();
        let w = n5.create_publisher::<DiagnosticArray>(&t, None).unwrap();
        let (_c4, mut n4) = mk("d");
        let t4 = n4.create_topic(&name, DiagnosticArray::type_name(), &q).unwrap();
        let r4 = n4.create_subscription::<DiagnosticArray>(&t4, None).unwrap();
        std::thread::sleep(Duration::from_secs(3));
        for k in 0..3 {
            let values =
                (0..70).map(|i| KeyValue::new(format!("key_number_{i}"), format!("[{k}.0, 1.0, 2.0]"))).collect();
            let m = DiagnosticArray {
                header: Header { stamp: Time::from_nanos(k), frame_id: String::new() },
                status: vec![DiagnosticStatus {
                    level: 0,
                    name: "x".into(),
                    message: "ok".into(),
                    hardware_id: "g".into(),
                    values,
                }],
            };
            w.publish(m).unwrap();
        }
        std::thread::sleep(Duration::from_millis(500));
        let mut got = 0;
        while let Ok(Some(_)) = r4.take() {
            got += 1;
        }
        eprintln!("diagnostics-like: got {got} of 3");
    }
    let (_c2, mut n2) = mk("b");
    let q = qos(TopicQos { reliability: Reliability::Reliable, depth: 100 });
    let name = ros2_client::Name::new("/setpoint", "rate").unwrap();
    let t1 = n1.create_topic(&name, Vector3Stamped::type_name(), &q).unwrap();
    let t2 = n2.create_topic(&name, Vector3Stamped::type_name(), &q).unwrap();
    let w = n1.create_publisher::<Vector3Stamped>(&t1, None).unwrap();
    let w2 = n1.create_publisher::<Vector3Stamped>(&t1, None).unwrap();
    let r = n2.create_subscription::<Vector3Stamped>(&t2, None).unwrap();
    std::thread::sleep(Duration::from_secs(3));
    // Two writers of one participant, one reader.
    for (i, wr) in [&w, &w2].into_iter().enumerate() {
        let m = Vector3Stamped {
            header: Header { stamp: Time::from_nanos(0), frame_id: format!("writer{i}") },
            vector: Vector3 { x: 0.0, y: 0.0, z: 0.0 },
        };
        wr.publish(m).unwrap();
    }
    std::thread::sleep(Duration::from_millis(500));
    let mut got = Vec::new();
    while let Ok(Some((m, _))) = r.take() {
        got.push(m.header.frame_id);
    }
    eprintln!("two writers: got {got:?}");
    for size in [10usize, 100, 1000, 1500, 4000, 20000, 70000] {
        for k in 0..3 {
            let m = Vector3Stamped {
                header: Header { stamp: Time::from_nanos(size as i64), frame_id: "f".repeat(size + k) },
                vector: Vector3 { x: 0.0, y: 0.0, z: 0.0 },
            };
            if k == 2 {
                futures::executor::block_on(w.async_publish(m)).unwrap();
            } else {
                w.publish(m).unwrap();
            }
        }
        std::thread::sleep(Duration::from_millis(500));
        let mut got = Vec::new();
        while let Ok(Some((m, _))) = r.take() {
            got.push(m.header.frame_id.len());
        }
        eprintln!("size {size}: got {got:?}");
    }
}
