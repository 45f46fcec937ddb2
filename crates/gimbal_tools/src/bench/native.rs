//! The native baselines of the latency phase: a C relay and a C pinger on
//! rcl with Fast DDS (what an rclcpp node does, without rclcpp: no rclcpp
//! wheel exists), built here from the ROS 2 wheels of the interop venv by
//! `crates/gimbal_tools/native/build.sh`, and a raw UDP ping-pong between
//! two processes (the kernel's loopback round trip, the floor of any DDS).
//!
//! The native pinger drives every relay in windows that take turns, so
//! its own cost (about 30 µs per `rcl_publish`) is the same for each and
//! the ratios compare the same minutes of the machine.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

use serde_json::{Map, json};

use crate::bench::proc::{CpuWindow, Proc};
use crate::bench::report::{Report, extra, fmt_num, pct, sorted};
use crate::bench::{ROOT, Setup};

/// Untimed samples before each pinger window (discovery, caches).
const WARMUP: usize = 200;

/// The built native programs.
pub(crate) struct Native {
    pub(crate) relay: PathBuf,
    pub(crate) pinger: PathBuf,
    pub(crate) udp: PathBuf,
}

/// Builds the native programs into `target/…/native` from the venv of
/// `s.python`. Err names what is missing (the venv's rcl headers, gcc).
pub(crate) fn build(s: &Setup) -> Result<Native, String> {
    let venv = s
        .python
        .parent()
        .and_then(Path::parent)
        .ok_or_else(|| format!("{}: not a venv's bin/python", s.python.display()))?;
    let out = s.bin.join("native");
    let script = Path::new(ROOT).join("crates/gimbal_tools/native/build.sh");
    let r = Command::new("bash")
        .arg(&script)
        .arg(venv)
        .arg(&out)
        .output()
        .map_err(|e| format!("{}: {e}", script.display()))?;
    if !r.status.success() {
        return Err(format!(
            "native/build.sh failed ({}): {}",
            r.status,
            String::from_utf8_lossy(&r.stderr).lines().take(8).collect::<Vec<_>>().join(" | ")
        ));
    }
    Ok(Native {
        relay: out.join("gimbal_native_relay"),
        pinger: out.join("gimbal_native_pinger"),
        udp: out.join("gimbal_native_udp"),
    })
}

/// One relay's round trips under the native pinger, pooled over windows.
#[derive(Default)]
pub(crate) struct Pinged {
    /// Round trips, µs (unsorted until [`Pinged::finish`]).
    pub(crate) us: Vec<f64>,
    pub(crate) sent: usize,
    /// CPU of the relay per sample (warm-up included), µs.
    cpu_us: Vec<f64>,
    /// Context switches of the relay per sample.
    switches: Vec<f64>,
}

impl Pinged {
    fn mean(v: &[f64]) -> Option<f64> {
        (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64)
    }
}

/// Drives `peer` (on `domain`) with the native pinger for `n` timed samples.
pub(crate) fn ping(
    s: &Setup,
    nat: &Native,
    domain: u16,
    peer: &mut Proc,
    n: usize,
    acc: &mut Pinged,
) -> Result<(), String> {
    peer.check_running()?;
    let out = s.logs.join(format!("native_ping_{domain}_{}.txt", acc.sent));
    let rate = s.cli.latency_rate_hz;
    let cpu = CpuWindow::start(&[peer.pid()]);
    let t0 = Instant::now();
    let r = Command::new(&nat.pinger)
        .args([fmt_num(rate), n.to_string(), WARMUP.to_string(), out.display().to_string()])
        .envs(s.env(domain))
        .output()
        .map_err(|e| format!("{}: {e}", nat.pinger.display()))?;
    let u = cpu.finish();
    let dt = t0.elapsed().as_secs_f64();
    if !r.status.success() {
        return Err(format!(
            "native pinger against {} failed ({}): {}",
            peer.name(),
            r.status,
            String::from_utf8_lossy(&r.stderr).trim()
        ));
    }
    peer.check_running()?;
    let text = std::fs::read_to_string(&out).map_err(|e| format!("{}: {e}", out.display()))?;
    let mut got = 0;
    for line in text.lines() {
        let v: f64 = line.trim().parse().map_err(|_| format!("{}: bad line {line:?}", out.display()))?;
        if v >= 0.0 {
            acc.us.push(v);
            got += 1;
        }
    }
    if got == 0 {
        return Err(format!("{} answered none of {n} native pings", peer.name()));
    }
    acc.sent += n;
    // The pinger's whole run (match, settle, warm-up, timed samples): the
    // relay's CPU per sample sent.
    let samples = (n + WARMUP) as f64;
    if let Some(p) = u.pct[0] {
        acc.cpu_us.push(p / 100.0 * dt / samples * 1e6);
    }
    if let Some(sw) = u.switches_per_s[0] {
        acc.switches.push(sw * dt / samples);
    }
    Ok(())
}

/// Sets `{prefix}_p50_us`, `_p99_us`, `_cpu_us_per_sample`,
/// `_switches_per_sample` of one relay; returns (p50, p99, CPU µs per sample).
pub(crate) fn figures(
    rep: &mut Report,
    prefix: &str,
    who: &str,
    mut p: Pinged,
) -> Result<(f64, f64, Option<f64>), String> {
    if p.us.is_empty() {
        return Err(format!("{prefix}: no round trip"));
    }
    p.us = sorted(p.us);
    let (p50, p99, max) = (pct(&p.us, 0.5), pct(&p.us, 0.99), pct(&p.us, 1.0));
    let lost = p.sent.saturating_sub(p.us.len());
    let cpu = Pinged::mean(&p.cpu_us);
    let sw = Pinged::mean(&p.switches);
    let detail = format!(
        "{who} driven by the native rcl pinger: {} of {} back ({lost} lost), max {} µs; {} µs CPU and {} context switches per sample",
        p.us.len(),
        p.sent,
        fmt_num(max),
        cpu.map_or("?".into(), fmt_num),
        sw.map_or("?".into(), fmt_num)
    );
    let ex = extra(&[("received", json!(p.us.len())), ("sent", json!(p.sent)), ("max", json!(max))]);
    rep.set(&format!("{prefix}_p50_us"), p50, detail, ex.clone());
    rep.set(&format!("{prefix}_p99_us"), p99, format!("max {} µs", fmt_num(max)), ex);
    if let Some(c) = cpu {
        rep.set(&format!("{prefix}_cpu_us_per_sample"), c, format!("utime+stime of {who} per sample"), Map::new());
    }
    if let Some(x) = sw {
        rep.set(&format!("{prefix}_switches_per_sample"), x, format!("{who}, all threads"), Map::new());
    }
    eprintln!(
        "  {prefix}: p50 {} µs, p99 {} µs, max {} µs, {lost} lost, CPU {} µs/sample",
        fmt_num(p50),
        fmt_num(p99),
        fmt_num(max),
        cpu.map_or("?".into(), fmt_num)
    );
    Ok((p50, p99, cpu))
}

/// The raw UDP ping-pong on loopback at the latency rate: (p50, p99), µs.
pub(crate) fn udp_floor(s: &Setup, nat: &Native, n: usize) -> Result<(f64, f64), String> {
    let port = 40_000 + u32::from(s.domain) * 3;
    let mut echo = Proc::spawn(
        "native_udp_echo",
        &nat.udp,
        &["echo".to_owned(), port.to_string()],
        &[],
        s.log("native_udp_echo"),
        crate::bench::proc::Capture::Stdout,
    )?;
    let r = (|| {
        echo.wait_for_line("ready", std::time::Duration::from_secs(5))?;
        let r = Command::new(&nat.udp)
            .args(["ping".to_owned(), port.to_string(), fmt_num(s.cli.latency_rate_hz), n.to_string()])
            .output()
            .map_err(|e| format!("{}: {e}", nat.udp.display()))?;
        if !r.status.success() {
            return Err(format!("udp ping failed: {}", String::from_utf8_lossy(&r.stderr).trim()));
        }
        let v: serde_json::Value = serde_json::from_slice(&r.stdout).map_err(|e| format!("udp ping output: {e}"))?;
        let f = |k: &str| v.get(k).and_then(serde_json::Value::as_f64).ok_or_else(|| format!("udp ping: no {k}"));
        Ok((f("p50_us")?, f("p99_us")?))
    })();
    let _ = echo.stop(std::time::Duration::from_secs(2));
    r
}
