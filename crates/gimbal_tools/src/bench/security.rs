//! Phase 7: what DDS Security costs. The same IMU → effort latency as
//! phase 5 through two `gimbal_controller`s (`trigger: sample`, 1 kHz), one
//! in a secured domain (its enclave and the bench's from a keystore made by
//! `launch_scripts/keystore.sh` from `params/policy.xml`), one unsecured, in
//! windows taking turns; the ratios compare the same minutes of this VM.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Duration;

use serde_json::Map;

use gimbal_ros::common::{DiscoveryRange, Environment};
use gimbal_ros::security::{SecurityEnv, Strategy};

use crate::bench::latency::{Latency, latency_figures, measure_latency_in};
use crate::bench::proc::{Capture, Proc};
use crate::bench::report::{Report, fmt_num};
use crate::bench::{ROOT, Setup, watch};

/// The enclaves the phase signs: the controller's and the bench's sensor side.
const ENCLAVES: [&str; 2] = ["/gimbal_controller", "/gimbal_bench"];

/// Makes the keystore in `dir` for `domain` with `launch_scripts/keystore.sh`.
fn keystore(s: &Setup, dir: &Path, domain: u16) -> Result<(), String> {
    let script = PathBuf::from(ROOT).join("launch_scripts/keystore.sh");
    let policy = PathBuf::from(ROOT).join("params/policy.xml");
    let out = Command::new("bash")
        .arg(&script)
        .arg(dir)
        .arg(&policy)
        .args(ENCLAVES)
        .env("ROS_DOMAIN_ID", domain.to_string())
        .env("GIMBAL_POLICY", s.exe("gimbal_policy"))
        .output()
        .map_err(|e| format!("{}: {e}", script.display()))?;
    if !out.status.success() {
        return Err(format!(
            "{} {}: {}; {}",
            script.display(),
            dir.display(),
            out.status,
            String::from_utf8_lossy(&out.stderr).trim()
        ));
    }
    Ok(())
}

pub(crate) fn security_phase(s: &Setup, rep: &mut Report, domain: u16) -> Result<(), String> {
    let ks = s.logs.join("keystore");
    keystore(s, &ks, domain)?;
    let security =
        SecurityEnv { enabled: true, strategy: Strategy::Enforce, keystore: Some(ks.clone()), enclave_override: None };
    let secured_env = Environment { domain_id: domain, discovery: DiscoveryRange::Localhost, security };
    let plain_env = Environment::unsecured(domain + 1, DiscoveryRange::Localhost);
    let args: Vec<String> = ["--ros-args", "-p", "trigger:=sample"].map(String::from).to_vec();
    let exe = s.exe("gimbal_controller");
    let mut env = s.env(domain);
    env.extend([
        ("ROS_SECURITY_ENABLE".into(), "true".into()),
        ("ROS_SECURITY_STRATEGY".into(), "Enforce".into()),
        ("ROS_SECURITY_KEYSTORE".into(), ks.display().to_string()),
    ]);
    eprintln!("  starting security_controller_secured (ROS_DOMAIN_ID={domain}, keystore {})", ks.display());
    let mut secured = Proc::spawn(
        "security_controller_secured",
        &exe,
        &args,
        &env,
        s.log("security_controller_secured"),
        Capture::None,
    )?;
    let mut plain = s.spawn(
        "security_controller_unsecured",
        &exe,
        &["--ros-args", "-p", "trigger:=sample"],
        domain + 1,
        Capture::None,
    )?;
    let r = (|| -> Result<(), String> {
        watch(&mut [&mut secured, &mut plain], Duration::from_millis(500))?;
        let half = (s.cli.latency_samples / 2).max(1);
        let (mut on, mut off): (Option<Latency>, Option<Latency>) = (None, None);
        let pool = |acc: Option<Latency>, l: Latency| {
            Some(match acc {
                Some(a) => a.merge(l),
                None => l,
            })
        };
        for _ in 0..2 {
            off = pool(off, measure_latency_in(s, &plain_env, &mut plain, half)?);
            on = pool(on, measure_latency_in(s, &secured_env, &mut secured, half)?);
        }
        let (Some(on), Some(off)) = (on, off) else { return Err("no window measured".into()) };
        latency_figures(rep, "latency_unsecured", &off)?;
        latency_figures(rep, "latency_secured", &on)?;
        ratios(rep, s, &on, &off);
        Ok(())
    })();
    let a = secured.stop(Duration::from_secs(5));
    let b = plain.stop(Duration::from_secs(5));
    r?;
    a?;
    b.map(|_| ())
}

/// The secured-over-unsecured ratios of latency and controller CPU.
fn ratios(rep: &mut Report, s: &Setup, on: &Latency, off: &Latency) {
    use crate::bench::report::pct;
    for (q, f) in [("p50", 0.5), ("p99", 0.99)] {
        let (a, b) = (pct(&on.us, f), pct(&off.us, f));
        if b > 0.0 {
            rep.set(
                &format!("security_latency_ratio_{q}"),
                a / b,
                format!("{q} {} µs secured / {} µs unsecured", fmt_num(a), fmt_num(b)),
                Map::new(),
            );
        }
    }
    if let (Some(a), Some(b)) = (on.peer_cpu_pct, off.peer_cpu_pct)
        && b > 0.0
    {
        rep.set(
            "security_cpu_ratio",
            a / b,
            format!(
                "gimbal_controller CPU {} % secured / {} % unsecured, at {} IMU samples/s (trigger: sample)",
                fmt_num(a),
                fmt_num(b),
                fmt_num(s.cli.latency_rate_hz)
            ),
            Map::new(),
        );
    }
}
