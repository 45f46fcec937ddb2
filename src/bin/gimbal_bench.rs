//! `gimbal_bench`: gimbal_fsmc's performance figures in one run, each
//! against its target (docs/performance.md explains every figure).
//!
//! Phases, in order (`--only` picks some):
//! 1. `compute`: one FSMC step, one PI step, one plant RK4 substep (ns, batch
//!    timing: blocks of calls timed with `Instant`, median and p99 over blocks).
//! 2. `sim`: the whole in-process paper experiment (3 experiments × 2
//!    controllers × 10 s) as a multiple of real time.
//! 3. `lockstep`: control steps per second over ROS 2 with `gimbal_sim`
//!    (lockstep) and `gimbal_controller` (sample trigger) driven by
//!    `gimbal_experiment --transport ros`; then the full demo's wall time.
//! 4. `realtime`: `gimbal_controller` on its timer fed by `gimbal_sim` in
//!    real time at each `--rt-rates`: loop period p50/p99/max and deadline
//!    misses (from the controller's shutdown log line), CPU and RSS of both.
//! 5. `latency`: IMU publication → effort arrival through DDS on loopback,
//!    with this process as sensor and effort subscriber and the controller
//!    on the sample trigger (one step per IMU sample, no timer wait).
//! 6. `relay`: the same with `launch_scripts/bench_relay.py` (rclpy) in place
//!    of the controller, and the rclpy / ours ratio.
//!
//! DDS stays on this machine: every participant (ours and the children) is
//! confined to loopback (`ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`); run it
//! inside `launch_scripts/netns-run` as `launch_scripts/bench.sh` does.
//! Children get SIGINT (then SIGKILL) when a phase ends, when this process
//! is interrupted, and SIGTERM from the kernel if it dies.
#![allow(unsafe_code)] // plain libc calls (kill, waitpid, sysconf, prctl): see `sys`

use std::collections::HashSet;
use std::fmt::Write as _;
use std::fs::File;
use std::hint::black_box;
use std::io::{BufRead, BufReader, Write as _};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitCode, ExitStatus, Stdio};
use std::sync::{Arc, Mutex};
use std::thread;
use std::time::{Duration, Instant};

use clap::{Parser, ValueEnum};
use futures::{StreamExt, pin_mut};
use gimbal_fsmc::control::{
    ControlInput, Controller, ControllerConfig, ControllerKind, Fsmc, FsmcParams, Pi, PiParams, Reference,
};
use gimbal_fsmc::experiment::config::ExperimentConfig;
use gimbal_fsmc::experiment::run_inprocess;
use gimbal_fsmc::model::{BaseMotion, Plant, PlantParams, PlantState};
use gimbal_fsmc::ros::common::{DiscoveryRange, Environment, qos};
use gimbal_fsmc::ros::msgs::{DiagnosticArray, Header, Imu, JointState, Quaternion, RosMessage, Time, Vector3};
use gimbal_fsmc::rt::{self, Ticker};
use gimbal_fsmc::runtime::controller::{Reliability, TopicQos};
use ros2_client::{Name, NodeName, NodeOptions};
use serde_json::{Map, Value, json};

const ROOT: &str = env!("CARGO_MANIFEST_DIR");
const JOINTS: [&str; 3] = ["azimuth_joint", "roll_joint", "pitch_joint"];

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, ValueEnum)]
enum Phase {
    /// Controller steps and the plant substep, ns.
    Compute,
    /// The in-process paper experiment, multiple of real time.
    Sim,
    /// Lockstep over ROS 2: steps/s and the full demo's wall time.
    Lockstep,
    /// Timer-driven controller against the real-time simulator.
    Realtime,
    /// IMU → effort latency through our controller.
    Latency,
    /// IMU → effort latency through the rclpy relay.
    Relay,
}

impl Phase {
    fn title(self) -> &'static str {
        match self {
            Phase::Compute => "1. compute (single thread, no DDS)",
            Phase::Sim => "2. simulation speed (in-process paper experiment)",
            Phase::Lockstep => "3. lockstep over ROS 2 (gimbal_sim + gimbal_controller + gimbal_experiment)",
            Phase::Realtime => "4. real time (controller timer, simulator wall clock)",
            Phase::Latency => "5. end-to-end latency IMU -> effort through gimbal_controller (sample trigger)",
            Phase::Relay => "6. the same latency through an rclpy relay",
        }
    }
}

/// gimbal_fsmc's performance figures against their targets, in one run.
#[derive(Debug, Parser)]
#[command(version, about)]
struct Cli {
    /// Write the figures as JSON here: {"figures": [{"name", "value", "unit", "target", "met"}, ...], ...}.
    #[arg(long)]
    json: Option<PathBuf>,
    /// Phases to run (comma separated).
    #[arg(long, value_enum, value_delimiter = ',', default_value = "compute,sim,lockstep,realtime,latency,relay")]
    only: Vec<Phase>,
    /// Time budget per compute figure, s.
    #[arg(long, default_value_t = 1.5)]
    compute_seconds: f64,
    /// Calls per timed block in the compute phase.
    #[arg(long, default_value_t = 1000)]
    block: usize,
    /// Length of each real-time run, s (after a start-up of about 2 s).
    #[arg(long, default_value_t = 30.0)]
    rt_seconds: f64,
    /// Control rates of the real-time runs, Hz.
    #[arg(long, value_delimiter = ',', default_value = "1000,2000,4000")]
    rt_rates: Vec<f64>,
    /// Latency samples measured (after a warm-up of 500).
    #[arg(long, default_value_t = 5000)]
    latency_samples: usize,
    /// IMU rate of the latency phases, Hz.
    #[arg(long, default_value_t = 1000.0)]
    latency_rate_hz: f64,
    /// Lockstep: run the full demo (10 s, both controllers) only if its
    /// estimated wall time is below this, s; otherwise extrapolate.
    #[arg(long, default_value_t = 60.0)]
    demo_budget_s: f64,
    /// First ROS_DOMAIN_ID; each DDS run takes its own (base .. base+6).
    /// Default: $ROS_DOMAIN_ID if set, else 80.
    #[arg(long)]
    domain_id: Option<u16>,
    /// Where gimbal_sim, gimbal_controller and gimbal_experiment are
    /// (default: this executable's directory).
    #[arg(long)]
    bin_dir: Option<PathBuf>,
    /// Python with rclpy (default: the repository's .venv/bin/python).
    #[arg(long)]
    python: Option<PathBuf>,
    /// The rclpy relay script (default: launch_scripts/bench_relay.py).
    #[arg(long)]
    relay: Option<PathBuf>,
    /// Parameter file of the lockstep run (default: params/default.yaml).
    #[arg(long)]
    params: Option<PathBuf>,
    /// Parameter file of the real-time runs (default: params/realtime.yaml).
    #[arg(long)]
    rt_params: Option<PathBuf>,
    /// Directory for the children's logs (default: a new one under $TMPDIR).
    #[arg(long)]
    logs: Option<PathBuf>,
    /// Exit with status 1 when a target is missed (status 2 on errors always).
    #[arg(long)]
    strict: bool,
    /// Internal: be the minimal ros2-client relay of the relay phase (imu -> effort, same stamp).
    #[arg(long, hide = true)]
    serve_relay: bool,
}

// ---------------------------------------------------------------------------
// libc

mod sys {
    use std::process::Command;

    /// Sends `sig` to `pid`; whether it was delivered.
    pub fn signal(pid: u32, sig: i32) -> bool {
        let Ok(pid) = libc::pid_t::try_from(pid) else { return false };
        // SAFETY: kill(2) with a pid this process spawned and a valid signal number.
        unsafe { libc::kill(pid, sig) == 0 }
    }

    /// Reaps `pid` if it has exited (for the interrupt path, which has no `Child`).
    pub fn reaped(pid: u32) -> bool {
        let Ok(pid) = libc::pid_t::try_from(pid) else { return true };
        let mut status = 0;
        // SAFETY: waitpid(2) on our own child with a valid status pointer, non-blocking.
        let r = unsafe { libc::waitpid(pid, &mut status, libc::WNOHANG) };
        r == pid || r < 0
    }

    /// CPU time of the calling thread, ns.
    pub fn thread_cpu_ns() -> i64 {
        let mut ts = libc::timespec { tv_sec: 0, tv_nsec: 0 };
        // SAFETY: a valid, writable timespec; CLOCK_THREAD_CPUTIME_ID always exists on Linux.
        unsafe {
            libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts);
        }
        ts.tv_sec * 1_000_000_000 + ts.tv_nsec
    }

    /// Clock ticks per second of `/proc/<pid>/stat`.
    pub fn clock_ticks_per_s() -> f64 {
        // SAFETY: sysconf(3) takes a constant and has no memory effects.
        let t = unsafe { libc::sysconf(libc::_SC_CLK_TCK) };
        if t > 0 { t as f64 } else { 100.0 }
    }

    /// The child gets SIGTERM when the thread that spawned it ends (we spawn
    /// from the main thread only, so: when this process dies, even by SIGKILL).
    pub fn die_with_parent(cmd: &mut Command) {
        use std::os::unix::process::CommandExt;
        // SAFETY: the closure runs between fork and exec and only makes one
        // async-signal-safe syscall (prctl) with constant arguments.
        unsafe {
            cmd.pre_exec(|| {
                libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGTERM as libc::c_ulong, 0, 0, 0);
                Ok(())
            });
        }
    }
}

// ---------------------------------------------------------------------------
// Children

/// PIDs of running children, for the interrupt handler.
static CHILDREN: Mutex<Vec<u32>> = Mutex::new(Vec::new());

fn registry() -> std::sync::MutexGuard<'static, Vec<u32>> {
    match CHILDREN.lock() {
        Ok(g) => g,
        Err(p) => p.into_inner(),
    }
}

/// SIGINT/SIGTERM to us: stop the children (SIGINT, then SIGKILL after 2 s) and exit 130.
fn install_interrupt_handler() {
    let spawned = thread::Builder::new().name("signals".into()).spawn(|| {
        let Ok(rt) = tokio::runtime::Builder::new_current_thread().enable_all().build() else { return };
        rt.block_on(async {
            let mut term = tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate()).ok();
            tokio::select! {
                _ = tokio::signal::ctrl_c() => {}
                _ = async { if let Some(t) = term.as_mut() { t.recv().await; } else { std::future::pending::<()>().await } } => {}
            }
        });
        let pids = registry().clone();
        eprintln!("gimbal_bench: interrupted; stopping {} child process(es)", pids.len());
        for &p in &pids {
            sys::signal(p, libc::SIGINT);
        }
        let until = Instant::now() + Duration::from_secs(2);
        let mut left = pids;
        while !left.is_empty() && Instant::now() < until {
            left.retain(|&p| !sys::reaped(p));
            thread::sleep(Duration::from_millis(20));
        }
        for &p in &left {
            sys::signal(p, libc::SIGKILL);
        }
        std::process::exit(130);
    });
    if let Err(e) = spawned {
        eprintln!("gimbal_bench: warning: no interrupt handler ({e}); children are still stopped on exit");
    }
}

/// Timestamped output lines of a child.
type Lines = Arc<Mutex<Vec<(Instant, String)>>>;

fn lines_snapshot(l: &Lines) -> Vec<(Instant, String)> {
    match l.lock() {
        Ok(g) => g.clone(),
        Err(p) => p.into_inner().clone(),
    }
}

/// A child process with its log file; stopped (SIGINT, then SIGKILL) on drop.
struct Proc {
    name: String,
    child: Child,
    log: PathBuf,
    status: Option<ExitStatus>,
    /// Stdout lines when captured (the relay's "ready").
    stdout: Option<Lines>,
    reader: Option<thread::JoinHandle<()>>,
}

/// Which output stream to capture line by line (also copied to the log).
#[derive(Clone, Copy, PartialEq, Eq)]
enum Capture {
    None,
    Stdout,
    Stderr,
}

impl Proc {
    fn spawn(
        name: &str,
        program: &Path,
        args: &[String],
        env: &[(String, String)],
        log: PathBuf,
        capture: Capture,
    ) -> Result<Self, String> {
        if !program.is_file() {
            return Err(format!(
                "{name}: {} not found (build first: cargo build --release --bins, or give --bin-dir / --python)",
                program.display()
            ));
        }
        let file = File::create(&log).map_err(|e| format!("{name}: cannot create log {}: {e}", log.display()))?;
        let dup = |f: &File| f.try_clone().map_err(|e| format!("{name}: log {}: {e}", log.display()));
        let mut cmd = Command::new(program);
        cmd.args(args).stdin(Stdio::null()).env_remove("RUST_LOG");
        for (k, v) in env {
            cmd.env(k, v);
        }
        match capture {
            Capture::Stdout => cmd.stdout(Stdio::piped()).stderr(dup(&file)?),
            Capture::Stderr => cmd.stdout(dup(&file)?).stderr(Stdio::piped()),
            Capture::None => cmd.stdout(dup(&file)?).stderr(dup(&file)?),
        };
        sys::die_with_parent(&mut cmd);
        let mut child = cmd.spawn().map_err(|e| format!("{name}: cannot start {}: {e}", program.display()))?;
        registry().push(child.id());
        let (mut stdout, mut reader) = (None, None);
        let stream: Option<Box<dyn std::io::Read + Send>> = match capture {
            Capture::Stdout => child.stdout.take().map(|s| Box::new(s) as Box<dyn std::io::Read + Send>),
            Capture::Stderr => child.stderr.take().map(|s| Box::new(s) as Box<dyn std::io::Read + Send>),
            Capture::None => None,
        };
        if let Some(stream) = stream {
            let lines: Lines = Arc::default();
            let (l, mut file) = (Arc::clone(&lines), file);
            reader = Some(thread::spawn(move || {
                for line in BufReader::new(stream).lines() {
                    let Ok(line) = line else { break };
                    let _ = writeln!(file, "{line}");
                    match l.lock() {
                        Ok(mut g) => g.push((Instant::now(), line)),
                        Err(p) => p.into_inner().push((Instant::now(), line)),
                    }
                }
            }));
            stdout = Some(lines);
        }
        Ok(Self { name: name.to_owned(), child, log, status: None, stdout, reader })
    }

    fn pid(&self) -> u32 {
        self.child.id()
    }

    fn tail(&self, n: usize) -> String {
        let text = std::fs::read_to_string(&self.log).unwrap_or_default();
        let lines: Vec<&str> = text.lines().collect();
        let from = lines.len().saturating_sub(n);
        lines[from..].iter().map(|l| format!("    | {l}\n")).collect()
    }

    fn failure(&self, what: &str) -> String {
        format!("{} {what}; log {} ends with:\n{}", self.name, self.log.display(), self.tail(15))
    }

    /// Err if the process has exited.
    fn check_running(&mut self) -> Result<(), String> {
        if let Some(st) = self.status {
            return Err(self.failure(&format!("is not running ({st})")));
        }
        match self.child.try_wait() {
            Ok(None) => Ok(()),
            Ok(Some(st)) => {
                self.status = Some(st);
                Err(self.failure(&format!("exited early ({st})")))
            }
            Err(e) => Err(format!("{}: cannot query: {e}", self.name)),
        }
    }

    /// Waits up to `timeout` for the process to exit on its own.
    fn wait_timeout(&mut self, timeout: Duration) -> Option<ExitStatus> {
        let until = Instant::now() + timeout;
        loop {
            if let Some(st) = self.status {
                return Some(st);
            }
            if let Ok(Some(st)) = self.child.try_wait() {
                self.status = Some(st);
                self.finish_reader();
                return Some(st);
            }
            if Instant::now() >= until {
                return None;
            }
            thread::sleep(Duration::from_millis(10));
        }
    }

    fn finish_reader(&mut self) {
        if let Some(r) = self.reader.take() {
            let _ = r.join();
        }
    }

    /// SIGINT, then SIGKILL after `timeout`. Err if it had to be killed.
    fn stop(&mut self, timeout: Duration) -> Result<ExitStatus, String> {
        if let Some(st) = self.status {
            return Ok(st);
        }
        sys::signal(self.pid(), libc::SIGINT);
        if let Some(st) = self.wait_timeout(timeout) {
            return Ok(st);
        }
        let _ = self.child.kill();
        let st = self.child.wait().map_err(|e| format!("{}: wait: {e}", self.name))?;
        self.status = Some(st);
        self.finish_reader();
        Err(format!("{} did not stop within {:.0} s of SIGINT: killed", self.name, timeout.as_secs_f64()))
    }

    /// Waits for a stdout line containing `needle` while the process runs.
    fn wait_for_line(&mut self, needle: &str, timeout: Duration) -> Result<(), String> {
        let until = Instant::now() + timeout;
        loop {
            if self.stdout.as_ref().is_some_and(|l| lines_snapshot(l).iter().any(|(_, s)| s.contains(needle))) {
                return Ok(());
            }
            self.check_running()?;
            if Instant::now() >= until {
                return Err(self.failure(&format!("printed no '{needle}' within {:.0} s", timeout.as_secs_f64())));
            }
            thread::sleep(Duration::from_millis(20));
        }
    }
}

impl Drop for Proc {
    fn drop(&mut self) {
        if self.status.is_none() {
            let _ = self.stop(Duration::from_secs(3));
        }
        self.finish_reader();
        let pid = self.pid();
        registry().retain(|&p| p != pid);
    }
}

// ---------------------------------------------------------------------------
// /proc

/// utime + stime of a process, s.
fn cpu_seconds(pid: u32) -> Option<f64> {
    let text = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    let rest = &text[text.rfind(')')? + 2..];
    let f: Vec<&str> = rest.split_whitespace().collect();
    // After the command: state is field 3, utime 14, stime 15 (1-based).
    let ticks = f.get(11)?.parse::<f64>().ok()? + f.get(12)?.parse::<f64>().ok()?;
    Some(ticks / sys::clock_ticks_per_s())
}

/// A field of `/proc/<pid>/status` in kB (VmRSS, VmHWM).
fn status_kib(pid: u32, field: &str) -> Option<f64> {
    let text = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    let line = text.lines().find(|l| l.starts_with(field))?;
    line.split_whitespace().nth(1)?.parse().ok()
}

/// Context switches (voluntary + involuntary) of all threads of a process.
fn context_switches(pid: u32) -> Option<f64> {
    let mut n = 0.0;
    for t in std::fs::read_dir(format!("/proc/{pid}/task")).ok()?.flatten() {
        let text = std::fs::read_to_string(t.path().join("status")).unwrap_or_default();
        for l in text.lines() {
            if l.starts_with("voluntary_ctxt_switches:") || l.starts_with("nonvoluntary_ctxt_switches:") {
                n += l.split_whitespace().nth(1).and_then(|x| x.parse::<f64>().ok()).unwrap_or(0.0);
            }
        }
    }
    Some(n)
}

/// Busy CPU time of the whole machine (all cores), s, from /proc/stat.
fn machine_busy_seconds() -> Option<f64> {
    let text = std::fs::read_to_string("/proc/stat").ok()?;
    let v: Vec<f64> = text.lines().next()?.split_whitespace().skip(1).filter_map(|x| x.parse().ok()).collect();
    let total: f64 = v.iter().take(8).sum();
    let idle = v.get(3)? + v.get(4).unwrap_or(&0.0);
    Some((total - idle) / sys::clock_ticks_per_s())
}

/// CPU use of some processes over a window, and of everything else on the machine.
struct CpuWindow {
    t0: Instant,
    machine0: Option<f64>,
    procs0: Vec<(u32, Option<f64>)>,
    switches0: Vec<Option<f64>>,
    self0: Option<f64>,
}

struct CpuUse {
    /// Per process, % of one core.
    pct: Vec<Option<f64>>,
    /// Per process, context switches per second (all threads).
    switches_per_s: Vec<Option<f64>>,
    /// The rest of the machine (other processes, not this one), % of one core.
    background_pct: Option<f64>,
}

impl CpuWindow {
    fn start(pids: &[u32]) -> Self {
        Self {
            t0: Instant::now(),
            machine0: machine_busy_seconds(),
            procs0: pids.iter().map(|&p| (p, cpu_seconds(p))).collect(),
            switches0: pids.iter().map(|&p| context_switches(p)).collect(),
            self0: cpu_seconds(std::process::id()),
        }
    }

    fn finish(&self) -> CpuUse {
        let dt = self.t0.elapsed().as_secs_f64().max(1e-9);
        let mut sum = 0.0;
        let pct: Vec<Option<f64>> = self
            .procs0
            .iter()
            .map(|&(p, c0)| {
                let d = cpu_seconds(p)? - c0?;
                sum += d;
                Some(100.0 * d / dt)
            })
            .collect();
        if let (Some(a), Some(b)) = (self.self0, cpu_seconds(std::process::id())) {
            sum += b - a;
        }
        let background_pct = match (self.machine0, machine_busy_seconds()) {
            (Some(a), Some(b)) => Some((100.0 * (b - a - sum) / dt).max(0.0)),
            _ => None,
        };
        let switches_per_s = self
            .procs0
            .iter()
            .zip(&self.switches0)
            .map(|(&(p, _), s0)| Some((context_switches(p)? - (*s0)?) / dt))
            .collect();
        CpuUse { pct, switches_per_s, background_pct }
    }
}

fn load_average() -> String {
    std::fs::read_to_string("/proc/loadavg")
        .map(|s| s.split_whitespace().take(3).collect::<Vec<_>>().join(" "))
        .unwrap_or_else(|_| "?".into())
}

// ---------------------------------------------------------------------------
// Figures

#[derive(Debug, Clone, Copy)]
enum Target {
    AtMost(f64),
    AtLeast(f64),
    Below(f64),
    Within {
        center: f64,
        tol: f64,
    },
    Zero,
    /// Informational: no target.
    Info,
}

impl Target {
    fn met(self, v: f64) -> Option<bool> {
        Some(match self {
            Target::AtMost(t) => v <= t,
            Target::AtLeast(t) => v >= t,
            Target::Below(t) => v < t,
            Target::Within { center, tol } => (v - center).abs() <= tol,
            Target::Zero => v == 0.0,
            Target::Info => return None,
        })
    }

    fn describe(self, unit: &str) -> String {
        let u = display_unit(unit);
        match self {
            Target::AtMost(t) => format!("<= {} {u}", fmt_num(t)),
            Target::AtLeast(t) => format!(">= {} {u}", fmt_num(t)),
            Target::Below(t) => format!("< {} {u}", fmt_num(t)),
            Target::Within { center, tol } => format!("{} +/- {} {u}", fmt_num(center), fmt_num(tol)),
            Target::Zero => "0".into(),
            Target::Info => "-".into(),
        }
    }
}

fn display_unit(unit: &str) -> &str {
    match unit {
        "us" => "µs",
        "count" => "",
        u => u,
    }
}

fn fmt_num(v: f64) -> String {
    if !v.is_finite() {
        return format!("{v}");
    }
    let a = v.abs();
    if (v.fract() == 0.0 && a < 1e9) || a >= 1000.0 {
        format!("{v:.0}")
    } else if a >= 10.0 {
        format!("{v:.1}")
    } else if a >= 0.1 {
        format!("{v:.2}")
    } else {
        format!("{v:.3}")
    }
}

#[derive(Clone)]
struct Figure {
    phase: Phase,
    name: String,
    label: String,
    unit: &'static str,
    target: Target,
    value: Option<f64>,
    detail: String,
    extra: Map<String, Value>,
}

#[derive(Default)]
struct Report {
    figures: Vec<Figure>,
    errors: Vec<(Phase, String)>,
    notes: Vec<String>,
}

impl Report {
    /// Declares a figure (not measured until `set`).
    fn declare(&mut self, phase: Phase, name: &str, label: &str, unit: &'static str, target: Target) {
        self.figures.push(Figure {
            phase,
            name: name.into(),
            label: label.into(),
            unit,
            target,
            value: None,
            detail: String::new(),
            extra: Map::new(),
        });
    }

    fn set(&mut self, name: &str, value: f64, detail: String, extra: Map<String, Value>) {
        if let Some(f) = self.figures.iter_mut().find(|f| f.name == name) {
            f.value = Some(value);
            f.detail = detail;
            f.extra = extra;
        } else {
            eprintln!("gimbal_bench: internal: figure {name} not declared");
        }
    }

    fn value(&self, name: &str) -> Option<f64> {
        self.figures.iter().find(|f| f.name == name).and_then(|f| f.value)
    }

    fn table(&self, phases: &[Phase]) -> String {
        let mut s = String::new();
        for &ph in phases {
            let _ = writeln!(s, "\n{}", ph.title());
            let _ = writeln!(s, "  {:<44} {:>12}  {:<16} {:<9} detail", "figure", "value", "target", "result");
            for f in self.figures.iter().filter(|f| f.phase == ph) {
                let (value, result) = match f.value {
                    Some(v) => (
                        format!("{} {}", fmt_num(v), display_unit(f.unit)),
                        match f.target.met(v) {
                            Some(true) => "met",
                            Some(false) => "NOT MET",
                            None => "(info)",
                        },
                    ),
                    None => ("-".into(), "NOT MEASURED"),
                };
                let _ = writeln!(
                    s,
                    "  {:<44} {:>12}  {:<16} {:<9} {}",
                    f.label,
                    value.trim_end(),
                    f.target.describe(f.unit),
                    result,
                    f.detail
                );
            }
            for (_, e) in self.errors.iter().filter(|(p, _)| *p == ph) {
                let _ = writeln!(s, "  ERROR: {}", e.trim_end().replace('\n', "\n  "));
            }
        }
        s
    }

    fn json(&self, meta: Value) -> Value {
        let entry = |f: &Figure| {
            let mut m = Map::new();
            m.insert("name".into(), json!(f.name));
            m.insert("value".into(), f.value.filter(|v| v.is_finite()).map_or(Value::Null, |v| json!(v)));
            m.insert("unit".into(), json!(f.unit));
            m.insert("target".into(), json!(f.target.describe(f.unit).replace('µ', "u")));
            m.insert("label".into(), json!(f.label));
            m.insert("phase".into(), json!(format!("{:?}", f.phase).to_lowercase()));
            m.insert("detail".into(), json!(f.detail));
            for (k, v) in &f.extra {
                m.insert(k.clone(), v.clone());
            }
            m
        };
        let mut figures = Vec::new();
        let mut info = Vec::new();
        for f in &self.figures {
            let mut m = entry(f);
            match f.target {
                Target::Info => info.push(Value::Object(m)),
                t => {
                    let met = f.value.and_then(|v| t.met(v)).unwrap_or(false);
                    m.insert("met".into(), json!(met));
                    if f.value.is_none() {
                        m.insert("measured".into(), json!(false));
                    }
                    figures.push(Value::Object(m));
                }
            }
        }
        json!({
            "figures": figures,
            "info": info,
            "errors": self.errors.iter().map(|(p, e)| json!({"phase": format!("{p:?}").to_lowercase(), "error": e})).collect::<Vec<_>>(),
            "notes": self.notes,
            "meta": meta,
        })
    }

    fn missed(&self) -> usize {
        self.figures.iter().filter(|f| f.value.and_then(|v| f.target.met(v)) == Some(false)).count()
    }
}

fn extra(pairs: &[(&str, Value)]) -> Map<String, Value> {
    pairs.iter().map(|(k, v)| ((*k).to_owned(), v.clone())).collect()
}

/// Nearest-rank percentile of sorted data.
fn pct(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let r = ((q * sorted.len() as f64).ceil() as usize).clamp(1, sorted.len());
    sorted[r - 1]
}

fn sorted(mut v: Vec<f64>) -> Vec<f64> {
    v.sort_by(f64::total_cmp);
    v
}

// ---------------------------------------------------------------------------
// Settings

struct Setup {
    cli: Cli,
    bin: PathBuf,
    python: PathBuf,
    relay: PathBuf,
    params: PathBuf,
    rt_params: PathBuf,
    logs: PathBuf,
    domain: u16,
    in_netns: bool,
}

impl Setup {
    fn new(cli: Cli) -> Result<Self, String> {
        let root = PathBuf::from(ROOT);
        let bin = match &cli.bin_dir {
            Some(b) => b.clone(),
            None => std::env::current_exe()
                .ok()
                .and_then(|p| p.parent().map(Path::to_path_buf))
                .unwrap_or_else(|| root.join("target/release")),
        };
        let domain = match cli.domain_id {
            Some(d) => d,
            None => match std::env::var("ROS_DOMAIN_ID") {
                Ok(s) if !s.trim().is_empty() => {
                    s.trim().parse().map_err(|_| format!("ROS_DOMAIN_ID={s:?}: not an integer"))?
                }
                _ => 80,
            },
        };
        if domain > 226 {
            return Err(format!("domain id {domain}: the runs use {domain}..{}, above 232", domain + 6));
        }
        let logs = match &cli.logs {
            Some(l) => l.clone(),
            None => std::env::temp_dir().join(format!("gimbal_bench.{}", std::process::id())),
        };
        std::fs::create_dir_all(&logs).map_err(|e| format!("{}: {e}", logs.display()))?;
        Ok(Self {
            bin,
            python: cli.python.clone().unwrap_or_else(|| root.join(".venv/bin/python")),
            relay: cli.relay.clone().unwrap_or_else(|| root.join("launch_scripts/bench_relay.py")),
            params: cli.params.clone().unwrap_or_else(|| root.join("params/default.yaml")),
            rt_params: cli.rt_params.clone().unwrap_or_else(|| root.join("params/realtime.yaml")),
            logs,
            domain,
            in_netns: std::env::var("NETNS_RUN_INSIDE").is_ok_and(|v| v == "1"),
            cli,
        })
    }

    fn exe(&self, name: &str) -> PathBuf {
        self.bin.join(name)
    }

    /// Environment of every DDS child: its domain, loopback only, the distro.
    fn env(&self, domain: u16) -> Vec<(String, String)> {
        vec![
            ("ROS_DOMAIN_ID".into(), domain.to_string()),
            ("ROS_AUTOMATIC_DISCOVERY_RANGE".into(), "LOCALHOST".into()),
            ("ROS_DISTRO".into(), "kilted".into()),
        ]
    }

    fn log(&self, name: &str) -> PathBuf {
        self.logs.join(format!("{name}.log"))
    }

    fn spawn(&self, name: &str, program: &Path, args: &[&str], domain: u16, capture: Capture) -> Result<Proc, String> {
        let args: Vec<String> = args.iter().map(|s| (*s).to_owned()).collect();
        eprintln!("  starting {name} (ROS_DOMAIN_ID={domain}): {} {}", program.display(), args.join(" "));
        Proc::spawn(name, program, &args, &self.env(domain), self.log(name), capture)
    }

    fn path_arg(p: &Path) -> Result<&str, String> {
        if !p.is_file() {
            return Err(format!("{}: no such file", p.display()));
        }
        p.to_str().ok_or_else(|| format!("{}: not UTF-8", p.display()))
    }
}

/// Sleeps `d` while checking that the processes keep running.
fn watch(procs: &mut [&mut Proc], d: Duration) -> Result<(), String> {
    let until = Instant::now() + d;
    loop {
        for p in procs.iter_mut() {
            p.check_running()?;
        }
        let now = Instant::now();
        if now >= until {
            return Ok(());
        }
        thread::sleep((until - now).min(Duration::from_millis(100)));
    }
}

// ---------------------------------------------------------------------------
// 1. compute

/// Per-call ns of `f`, timed in blocks of `block` calls for about
/// `budget_s`, and the share of the wall time this thread was on a CPU
/// (below 1: preempted by other load; the median over blocks resists that).
fn time_blocks(block: usize, budget_s: f64, mut f: impl FnMut(usize)) -> (Vec<f64>, f64) {
    let block = block.max(1);
    // Warm-up: caches, branch predictors, CPU frequency.
    let warm = Instant::now();
    let mut k = 0usize;
    while warm.elapsed().as_secs_f64() < 0.1 * budget_s {
        for _ in 0..block {
            f(k);
            k = k.wrapping_add(1);
        }
    }
    let mut out = Vec::new();
    let start = Instant::now();
    let cpu0 = sys::thread_cpu_ns();
    while start.elapsed().as_secs_f64() < budget_s && out.len() < 200_000 {
        let t0 = Instant::now();
        for _ in 0..block {
            f(k);
            k = k.wrapping_add(1);
        }
        out.push(t0.elapsed().as_nanos() as f64 / block as f64);
    }
    let share = (sys::thread_cpu_ns() - cpu0) as f64 / (start.elapsed().as_nanos() as f64).max(1.0);
    (out, share)
}

fn compute_inputs() -> Vec<ControlInput> {
    // Zero-mean rate errors (whole periods of sines over the 1024 inputs), so
    // the integrated error stays bounded and every fuzzy region is visited.
    (0..1024)
        .map(|k| {
            let ph = std::f64::consts::TAU * k as f64 / 1024.0;
            let r = [0.1 * ph.sin(), 0.0, 0.0];
            let a = 2.0_f64.to_radians();
            ControlInput {
                rate_rad_s: [r[0] + a * (3.0 * ph).sin(), a * (7.0 * ph).sin(), a * (11.0 * ph).cos()],
                reference: Reference { rate_rad_s: r, angle_error_rad: None },
                freeze_adaptation: false,
                torque_map: None,
            }
        })
        .collect()
}

fn compute_phase(s: &Setup, rep: &mut Report) -> Result<(), String> {
    let (budget, block) = (s.cli.compute_seconds, s.cli.block);
    let inputs = compute_inputs();
    let dt = 1e-3;
    let put = |rep: &mut Report, name: &str, (ns, share): (Vec<f64>, f64)| {
        let v = sorted(ns);
        let (p50, p99) = (pct(&v, 0.5), pct(&v, 0.99));
        rep.set(
            name,
            p50,
            format!(
                "p99 {} ns, min {} ns; {} blocks x {block} calls; on CPU {:.0} % of the time",
                fmt_num(p99),
                fmt_num(v[0]),
                v.len(),
                100.0 * share
            ),
            extra(&[
                ("p99", json!(p99)),
                ("min", json!(v[0])),
                ("blocks", json!(v.len())),
                ("block", json!(block)),
                ("cpu_share", json!(share)),
            ]),
        );
        eprintln!("  {name}: median {} ns, p99 {} ns (on CPU {:.0} %)", fmt_num(p50), fmt_num(p99), 100.0 * share);
    };

    // The report (about 360 bytes) is consumed through a reference: passing
    // it to black_box by value would time a copy made by this harness.
    let mut fsmc = Fsmc::new(FsmcParams::default(), [1.0; 3]);
    let mut bad = 0u64;
    let ns = time_blocks(block, budget, |k| {
        let r = fsmc.step(black_box(&inputs[k & 1023]), black_box(dt));
        bad += u64::from(r.is_err());
        black_box(&r);
    });
    if bad > 0 || !fsmc.sigma().iter().all(|x| x.is_finite()) {
        return Err(format!("FSMC step failed ({bad} errors, σ = {:?})", fsmc.sigma()));
    }
    put(rep, "fsmc_step_ns", ns);

    let mut pi = Pi::new(PiParams::default(), [1.0; 3]);
    let ns = time_blocks(block, budget, |k| {
        let r = pi.step(black_box(&inputs[k & 1023]), black_box(dt));
        bad += u64::from(r.is_err());
        black_box(&r);
    });
    if bad > 0 {
        return Err(format!("PI step failed ({bad} errors)"));
    }
    put(rep, "pi_step_ns", ns);

    let plant = Plant::new(PlantParams::default()).map_err(|e| e.to_string())?;
    let base = BaseMotion::paper();
    let x0 = PlantState { q: nalgebra::Vector3::new(0.1, -0.2, 0.3), qd: nalgebra::Vector3::new(0.01, 0.02, -0.01) };
    let torque = nalgebra::Vector3::new(0.1, -0.05, 0.02);
    let ns = time_blocks(block, budget, |k| {
        let mut x = x0;
        let t = (k & 1023) as f64 * 1e-4;
        if plant.step_rk4(&mut x, black_box(t), black_box(1e-4), black_box(&torque), &base).is_err() {
            bad += 1;
        }
        black_box(&x);
    });
    if bad > 0 {
        return Err(format!("RK4 substep failed ({bad} errors)"));
    }
    put(rep, "rk4_substep_ns", ns);
    Ok(())
}

// ---------------------------------------------------------------------------
// 2. simulation speed

fn sim_phase(rep: &mut Report) -> Result<(), String> {
    let cfg = ExperimentConfig::default();
    let simulated = cfg.protocol.duration_s * cfg.protocol.axes.len() as f64 * 2.0;
    let (mut walls, mut cpus) = (Vec::new(), Vec::new());
    let started = Instant::now();
    // Up to 3 repetitions (median), within about 20 s.
    while walls.len() < 3 && (walls.is_empty() || started.elapsed().as_secs_f64() < 20.0) {
        let t0 = Instant::now();
        let c0 = sys::thread_cpu_ns();
        for kind in [ControllerKind::Fsmc, ControllerKind::Pi] {
            let config = ControllerConfig { kind, ..cfg.controller.clone() };
            let r = run_inprocess(&cfg.protocol, &cfg.plant, &config, &mut |_, _| {}).map_err(|e| e.to_string())?;
            black_box(&r);
        }
        let w = t0.elapsed().as_secs_f64();
        let c = (sys::thread_cpu_ns() - c0) as f64 / 1e9;
        eprintln!("  in-process paper experiment: {w:.3} s wall ({c:.3} s on CPU) for {simulated} s simulated");
        walls.push(w);
        cpus.push(c);
    }
    let w = sorted(walls);
    let med = pct(&w, 0.5);
    let cpu = pct(&sorted(cpus), 0.5);
    let steps = simulated * cfg.protocol.control_rate_hz;
    rep.set(
        "sim_speed_x",
        simulated / med,
        format!(
            "{simulated:.0} s simulated in {med:.3} s wall (median of {}; {} x per CPU second); {:.0} control steps/s with {} RK4 substeps each",
            w.len(),
            fmt_num(simulated / cpu),
            steps / med,
            cfg.protocol.physics_substeps
        ),
        extra(&[
            ("wall_s", json!(med)),
            ("runs_wall_s", json!(w)),
            ("cpu_s", json!(cpu)),
            ("x_per_cpu_second", json!(simulated / cpu)),
            ("simulated_s", json!(simulated)),
        ]),
    );
    Ok(())
}

// ---------------------------------------------------------------------------
// 3. lockstep

struct ExpRun {
    /// From the first "running" progress line to exit, s.
    run_s: f64,
    /// The whole command, s.
    total_s: f64,
}

fn run_experiment(
    s: &Setup,
    name: &str,
    args: &[&str],
    domain: u16,
    nodes: &mut [&mut Proc],
    timeout: Duration,
) -> Result<ExpRun, String> {
    let t0 = Instant::now();
    let mut exp = s.spawn(name, &s.exe("gimbal_experiment"), args, domain, Capture::Stderr)?;
    let until = t0 + timeout;
    let status = loop {
        if let Some(st) = exp.wait_timeout(Duration::from_millis(100)) {
            break st;
        }
        for n in nodes.iter_mut() {
            n.check_running()?;
        }
        if Instant::now() >= until {
            let _ = exp.stop(Duration::from_secs(3));
            return Err(exp.failure(&format!("did not finish within {:.0} s", timeout.as_secs_f64())));
        }
    };
    let t_end = Instant::now();
    if !status.success() {
        return Err(exp.failure(&format!("failed ({status})")));
    }
    let lines = exp.stdout.as_ref().map(lines_snapshot).unwrap_or_default();
    let first = lines.iter().find(|(_, l)| l.contains(": running (")).map(|(t, _)| *t);
    let Some(first) = first else {
        return Err(exp.failure("printed no ': running' progress line"));
    };
    Ok(ExpRun { run_s: (t_end - first).as_secs_f64(), total_s: (t_end - t0).as_secs_f64() })
}

fn lockstep_phase(s: &Setup, rep: &mut Report) -> Result<(), String> {
    let domain = s.domain;
    let params = Setup::path_arg(&s.params)?;
    let mut sim = s.spawn(
        "lockstep_gimbal_sim",
        &s.exe("gimbal_sim"),
        &["--ros-args", "--params-file", params, "-p", "autostart:=false"],
        domain,
        Capture::None,
    )?;
    let mut ctl = s.spawn(
        "lockstep_gimbal_controller",
        &s.exe("gimbal_controller"),
        &["--ros-args", "--params-file", params, "-p", "trigger:=sample", "-p", "setpoint_sync:=true"],
        domain,
        Capture::None,
    )?;
    watch(&mut [&mut sim, &mut ctl], Duration::from_millis(300))?;
    let (duration, rate) = (2.0, 1000.0);
    let steps = 3.0 * duration * rate;
    let cpu = CpuWindow::start(&[sim.pid(), ctl.pid()]);
    let r = run_experiment(
        s,
        "lockstep_experiment_2s_fsmc",
        &["--transport", "ros", "--params", params, "--duration", "2", "--controller", "fsmc"],
        domain,
        &mut [&mut sim, &mut ctl],
        Duration::from_secs(120),
    )?;
    let u = cpu.finish();
    let sps = steps / r.run_s;
    let pcts = |u: &CpuUse| {
        format!(
            "sim {} %, controller {} %, rest of machine (incl. gimbal_experiment) {} %",
            u.pct[0].map_or("?".into(), fmt_num),
            u.pct[1].map_or("?".into(), fmt_num),
            u.background_pct.map_or("?".into(), fmt_num)
        )
    };
    rep.set(
        "lockstep_steps_per_s",
        sps,
        format!(
            "{steps:.0} steps (3 x {duration} s, fsmc) in {:.2} s from the first run to exit ({:.2} s with start-up); CPU {}",
            r.run_s,
            r.total_s,
            pcts(&u)
        ),
        extra(&[
            ("steps", json!(steps)),
            ("run_s", json!(r.run_s)),
            ("total_s", json!(r.total_s)),
            ("startup_s", json!(r.total_s - r.run_s)),
        ]),
    );
    eprintln!("  lockstep: {} steps/s", fmt_num(sps));

    let st_sim = sim.stop(Duration::from_secs(5));
    let st_ctl = ctl.stop(Duration::from_secs(5));
    st_sim?;
    st_ctl?;

    // The full demo as launch_scripts/demo.sh runs it: fresh nodes, then the
    // experiment (10 s, both controllers); timed from the nodes' start.
    let demo_steps = 2.0 * 3.0 * 10.0 * rate;
    let overhead = (r.total_s - r.run_s).max(0.0) + 0.3;
    let estimate = overhead + demo_steps / sps;
    if estimate > s.cli.demo_budget_s {
        rep.set(
            "lockstep_demo_wall_s",
            estimate,
            format!(
                "EXTRAPOLATED, not run (estimate above --demo-budget-s {} s): {demo_steps:.0} steps at {} steps/s + {overhead:.1} s start-up",
                s.cli.demo_budget_s,
                fmt_num(sps)
            ),
            extra(&[("measured", json!(false)), ("steps", json!(demo_steps))]),
        );
        return Ok(());
    }
    let t0 = Instant::now();
    let mut sim = s.spawn(
        "demo_gimbal_sim",
        &s.exe("gimbal_sim"),
        &["--ros-args", "--params-file", params, "-p", "autostart:=false"],
        domain,
        Capture::None,
    )?;
    let mut ctl = s.spawn(
        "demo_gimbal_controller",
        &s.exe("gimbal_controller"),
        &["--ros-args", "--params-file", params, "-p", "trigger:=sample", "-p", "setpoint_sync:=true"],
        domain,
        Capture::None,
    )?;
    let cpu = CpuWindow::start(&[sim.pid(), ctl.pid()]);
    let d = run_experiment(
        s,
        "demo_experiment",
        &["--transport", "ros", "--params", params, "--duration", "10", "--controller", "both"],
        domain,
        &mut [&mut sim, &mut ctl],
        Duration::from_secs_f64((4.0 * estimate).max(60.0)),
    )?;
    let wall = t0.elapsed().as_secs_f64();
    let u = cpu.finish();
    rep.set(
        "lockstep_demo_wall_s",
        wall,
        format!(
            "measured, nodes' start to the tables: {demo_steps:.0} steps, {} steps/s over the runs ({:.2} s); CPU {}",
            fmt_num(demo_steps / d.run_s),
            d.run_s,
            pcts(&u)
        ),
        extra(&[
            ("measured", json!(true)),
            ("steps", json!(demo_steps)),
            ("run_s", json!(d.run_s)),
            ("steps_per_s", json!(demo_steps / d.run_s)),
        ]),
    );
    let st_sim = sim.stop(Duration::from_secs(5));
    let st_ctl = ctl.stop(Duration::from_secs(5));
    st_sim?;
    st_ctl?;
    Ok(())
}

// ---------------------------------------------------------------------------
// 4. real time

/// "loop period over the run (N steps): p50 X µs, p99 Y µs, max Z µs, M deadline misses"
#[derive(Debug, Clone, Copy)]
struct LoopLine {
    steps: f64,
    p50_us: f64,
    p99_us: f64,
    max_us: f64,
    misses: f64,
}

fn number_after(line: &str, key: &str) -> Option<f64> {
    let rest = &line[line.find(key)? + key.len()..];
    let end = rest.find(|c: char| !(c.is_ascii_digit() || c == '.' || c == '-' || c == 'e')).unwrap_or(rest.len());
    rest[..end].parse().ok()
}

fn parse_loop_line(log: &str) -> Option<LoopLine> {
    let line = log.lines().rev().find(|l| l.contains("loop period over the run ("))?;
    let misses = {
        let i = line.find(" deadline misses")?;
        let head = &line[..i];
        let j = head.rfind(' ')?;
        head[j + 1..].parse().ok()?
    };
    Some(LoopLine {
        steps: number_after(line, "over the run (")?,
        p50_us: number_after(line, "p50 ")?,
        p99_us: number_after(line, "p99 ")?,
        max_us: number_after(line, "max ")?,
        misses,
    })
}

/// A DDS participant of our own in `domain` (loopback only).
fn context(domain: u16) -> Result<ros2_client::Context, String> {
    Environment { domain_id: domain, discovery: DiscoveryRange::Localhost }.context().map_err(|e| e.to_string())
}

fn err<E: std::fmt::Debug>(what: &str) -> impl FnOnce(E) -> String + '_ {
    move |e| format!("{what}: {e:?}")
}

/// Listens to /diagnostics in the background (1 Hz, cheap): proves the loop is closed.
struct DiagListener {
    last: Arc<Mutex<Option<DiagnosticArray>>>,
    stop: Arc<std::sync::atomic::AtomicBool>,
    thread: Option<thread::JoinHandle<()>>,
    _ctx: ros2_client::Context,
}

impl DiagListener {
    fn start(domain: u16) -> Result<Self, String> {
        let ctx = context(domain)?;
        let mut node = ctx
            .new_node(
                NodeName::new("/", "gimbal_bench_diag").map_err(err("node name"))?,
                NodeOptions::new().enable_rosout(false),
            )
            .map_err(err("node"))?;
        let t = node
            .create_topic(
                &Name::new("/", "diagnostics").map_err(err("name"))?,
                DiagnosticArray::type_name(),
                &qos(TopicQos { reliability: Reliability::Reliable, depth: 10 }),
            )
            .map_err(err("topic /diagnostics"))?;
        let sub = node.create_subscription::<DiagnosticArray>(&t, None).map_err(err("subscription /diagnostics"))?;
        let last: Arc<Mutex<Option<DiagnosticArray>>> = Arc::default();
        let stop = Arc::new(std::sync::atomic::AtomicBool::new(false));
        let (l, st) = (Arc::clone(&last), Arc::clone(&stop));
        let thread = thread::spawn(move || {
            let _node = node;
            while !st.load(std::sync::atomic::Ordering::Relaxed) {
                while let Ok(Some((m, _))) = sub.take() {
                    if let Ok(mut g) = l.lock() {
                        *g = Some(m);
                    }
                }
                thread::sleep(Duration::from_millis(50));
            }
        });
        Ok(Self { last, stop, thread: Some(thread), _ctx: ctx })
    }

    /// (level, message, steps, stale_steps) of the last report.
    fn summary(&self) -> Option<(u8, String, f64, f64)> {
        let g = self.last.lock().ok()?;
        let st = g.as_ref()?.status.first()?.clone();
        let get = |k: &str| st.values.iter().find(|kv| kv.key == k).and_then(|kv| kv.value.parse::<f64>().ok());
        Some((st.level, st.message.clone(), get("steps").unwrap_or(f64::NAN), get("stale_steps").unwrap_or(f64::NAN)))
    }
}

impl Drop for DiagListener {
    fn drop(&mut self) {
        self.stop.store(true, std::sync::atomic::Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// What this machine's timer can do without DDS: a SCHED_FIFO thread (when
/// permitted) on the same absolute-deadline ticker as the controller, at
/// `rate` for `seconds`. Periods (wake to wake) and wake-up lateness, µs.
fn timer_baseline(rep: &mut Report, rate: f64, seconds: f64) -> Result<(), String> {
    let period_ns = (1e9 / rate).round() as i64;
    let n = (seconds * rate) as usize;
    let h = thread::Builder::new()
        .name("timer_baseline".into())
        .spawn(move || {
            rt::minimize_timer_slack();
            let fifo = rt::set_fifo_priority(50).is_ok();
            let mut t = Ticker::new(period_ns);
            let (mut periods, mut late) = (Vec::with_capacity(n), Vec::with_capacity(n));
            let mut last: Option<i64> = None;
            for _ in 0..n {
                let (now, l) = t.wait();
                if let Some(p) = last {
                    periods.push((now - p) as f64 / 1e3);
                }
                last = Some(now);
                late.push(l as f64 / 1e3);
            }
            (fifo, periods, late)
        })
        .map_err(|e| format!("timer thread: {e}"))?;
    let cpu = CpuWindow::start(&[]);
    let (fifo, periods, late) = h.join().map_err(|_| "timer thread panicked".to_string())?;
    let bg = cpu.finish().background_pct;
    let misses = late.iter().filter(|&&l| l > 0.5e-3 * period_ns as f64).count();
    let (p, l) = (sorted(periods), sorted(late));
    let tag = rt_name(rate);
    rep.set(
        &format!("timer_baseline_{tag}_period_p99_us"),
        pct(&p, 0.99),
        format!(
            "bare timer thread, no DDS, {}: period p50 {} µs, max {} µs; wake-up lateness p50 {} µs, p99 {} µs, max {} µs; {misses} misses in {seconds} s; background CPU {} %",
            if fifo { "SCHED_FIFO 50" } else { "SCHED_OTHER (FIFO refused)" },
            fmt_num(pct(&p, 0.5)),
            fmt_num(pct(&p, 1.0)),
            fmt_num(pct(&l, 0.5)),
            fmt_num(pct(&l, 0.99)),
            fmt_num(pct(&l, 1.0)),
            bg.map_or("?".into(), fmt_num)
        ),
        extra(&[
            ("fifo", json!(fifo)),
            ("period_p50", json!(pct(&p, 0.5))),
            ("period_max", json!(pct(&p, 1.0))),
            ("lateness_p50", json!(pct(&l, 0.5))),
            ("lateness_p99", json!(pct(&l, 0.99))),
            ("lateness_max", json!(pct(&l, 1.0))),
            ("misses", json!(misses)),
            ("background_cpu_pct", json!(bg)),
        ]),
    );
    eprintln!(
        "  {tag} timer baseline: period p99 {} µs, lateness p50 {} µs / max {} µs, {misses} misses",
        fmt_num(pct(&p, 0.99)),
        fmt_num(pct(&l, 0.5)),
        fmt_num(pct(&l, 1.0))
    );
    Ok(())
}

fn rt_name(rate: f64) -> String {
    format!("rt_{}hz", rate.round())
}

fn realtime_run(s: &Setup, rep: &mut Report, rate: f64, domain: u16) -> Result<(), String> {
    let rtp = Setup::path_arg(&s.rt_params)?;
    let r = format!("rate_hz:={rate:.1}");
    let tag = rt_name(rate);
    let mut sim = s.spawn(
        &format!("{tag}_gimbal_sim"),
        &s.exe("gimbal_sim"),
        &["--ros-args", "--params-file", rtp, "-p", "mode:=realtime", "-p", &r],
        domain,
        Capture::None,
    )?;
    let mut ctl = s.spawn(
        &format!("{tag}_gimbal_controller"),
        &s.exe("gimbal_controller"),
        &["--ros-args", "--params-file", rtp, "-p", "trigger:=timer", "-p", &r],
        domain,
        Capture::None,
    )?;
    let diag = DiagListener::start(domain);
    let started = Instant::now();
    watch(&mut [&mut sim, &mut ctl], Duration::from_secs(2))?;
    let cpu = CpuWindow::start(&[sim.pid(), ctl.pid()]);
    eprintln!("  {tag}: measuring for {} s", s.cli.rt_seconds);
    watch(&mut [&mut sim, &mut ctl], Duration::from_secs_f64(s.cli.rt_seconds))?;
    let u = cpu.finish();
    let rss: Vec<(Option<f64>, Option<f64>)> =
        [sim.pid(), ctl.pid()].iter().map(|&p| (status_kib(p, "VmRSS:"), status_kib(p, "VmHWM:"))).collect();
    let diag_summary = diag.as_ref().ok().and_then(DiagListener::summary);
    let lifetime = started.elapsed().as_secs_f64();
    let st_ctl = ctl.stop(Duration::from_secs(5));
    let st_sim = sim.stop(Duration::from_secs(5));
    drop(diag);
    st_ctl?;
    st_sim?;
    let log = std::fs::read_to_string(&ctl.log).map_err(|e| format!("{}: {e}", ctl.log.display()))?;
    let Some(l) = parse_loop_line(&log) else {
        return Err(ctl.failure("logged no 'loop period over the run' line at shutdown"));
    };
    let period_us = 1e6 / rate;
    let closed = match &diag_summary {
        Some((level, msg, steps, stale)) => {
            format!("/diagnostics: level {level} '{msg}', {steps} steps, {stale} stale")
        }
        None => "no /diagnostics received".into(),
    };
    if let Some((_, _, steps, stale)) = &diag_summary
        && *stale > 0.05 * steps
    {
        rep.notes.push(format!("{tag}: {stale} of {steps} steps were stale (no fresh IMU): loop not closed"));
    }
    let bg = u.background_pct.map_or("?".into(), fmt_num);
    rep.set(
        &format!("{tag}_period_p99_us"),
        l.p99_us,
        format!(
            "p50 {} µs, max {} µs over {} steps ({lifetime:.0} s incl. start-up); background CPU {bg} %",
            fmt_num(l.p50_us),
            fmt_num(l.max_us),
            l.steps
        ),
        extra(&[
            ("p50", json!(l.p50_us)),
            ("max", json!(l.max_us)),
            ("steps", json!(l.steps)),
            ("nominal", json!(period_us)),
            ("run_s", json!(lifetime)),
            ("background_cpu_pct", json!(u.background_pct)),
        ]),
    );
    rep.set(
        &format!("{tag}_deadline_misses"),
        l.misses,
        format!("a miss = a step starting more than half a period late; {closed}"),
        extra(&[("steps", json!(l.steps)), ("run_s", json!(lifetime))]),
    );
    let mib = |k: Option<f64>| k.map(|k| k / 1024.0);
    for (i, who) in ["sim", "controller"].iter().enumerate() {
        if let Some(c) = u.pct[i] {
            rep.set(
                &format!("{tag}_cpu_{who}_pct"),
                c,
                format!(
                    "utime+stime over {} s; {} context switches per step; RSS {} MiB (peak {} MiB)",
                    s.cli.rt_seconds,
                    u.switches_per_s[i].map_or("?".into(), |x| fmt_num(x / rate)),
                    mib(rss[i].0).map_or("?".into(), fmt_num),
                    mib(rss[i].1).map_or("?".into(), fmt_num)
                ),
                extra(&[
                    ("rss_mib", json!(mib(rss[i].0))),
                    ("rss_peak_mib", json!(mib(rss[i].1))),
                    ("switches_per_step", json!(u.switches_per_s[i].map(|x| x / rate))),
                ]),
            );
        }
        if let Some(r) = mib(rss[i].0) {
            rep.set(
                &format!("{tag}_rss_{who}_mib"),
                r,
                format!("VmRSS at the end; peak {}", mib(rss[i].1).map_or("?".into(), fmt_num)),
                Map::new(),
            );
        }
    }
    eprintln!(
        "  {tag}: p50 {} µs, p99 {} µs, max {} µs, {} misses; CPU ctl {} %, sim {} %; {closed}",
        fmt_num(l.p50_us),
        fmt_num(l.p99_us),
        fmt_num(l.max_us),
        l.misses,
        u.pct[1].map_or("?".into(), fmt_num),
        u.pct[0].map_or("?".into(), fmt_num)
    );
    Ok(())
}

// ---------------------------------------------------------------------------
// 5, 6. latency

struct Latency {
    /// Sorted, µs.
    us: Vec<f64>,
    sent: usize,
    /// CPU of the peer over the measured window, % of one core.
    peer_cpu_pct: Option<f64>,
    /// Context switches of the peer per sample.
    peer_switches_per_sample: Option<f64>,
    background_pct: Option<f64>,
    /// publish() of the IMU, sorted, µs.
    publish_us: Vec<f64>,
}

/// Publishes IMU (+ joint states) at `rate_hz` stamped with the monotonic
/// send time, and takes the latency of each effort whose stamp is one of ours.
fn measure_latency(s: &Setup, domain: u16, peer: &mut Proc) -> Result<Latency, String> {
    let ctx = context(domain)?;
    let mut node = ctx
        .new_node(
            NodeName::new("/", "gimbal_bench").map_err(err("node name"))?,
            NodeOptions::new().enable_rosout(false),
        )
        .map_err(err("node"))?;
    let sensor = qos(TopicQos { reliability: Reliability::BestEffort, depth: 5 });
    let command = qos(TopicQos { reliability: Reliability::Reliable, depth: 10 });
    let topic =
        |node: &mut ros2_client::Node, n: &str, ty: ros2_client::MessageTypeName, q: &ros2_client::QosProfile| {
            node.create_topic(&Name::new("/", n).map_err(err("name"))?, ty, q).map_err(err(n))
        };
    let imu_t = topic(&mut node, "imu", Imu::type_name(), &sensor)?;
    let js_t = topic(&mut node, "joint_states", JointState::type_name(), &sensor)?;
    let eff_t = topic(&mut node, "effort", JointState::type_name(), &command)?;
    let imu_pub = node.create_publisher::<Imu>(&imu_t, None).map_err(err("publisher /imu"))?;
    let js_pub = node.create_publisher::<JointState>(&js_t, None).map_err(err("publisher /joint_states"))?;
    let eff_sub = node.create_subscription::<JointState>(&eff_t, None).map_err(err("subscription /effort"))?;

    // Receiver: the same async path as the controller's own subscriptions.
    let (tx, rx) = crossbeam_channel::unbounded::<(i64, i64)>();
    let (stop_tx, stop_rx) = tokio::sync::oneshot::channel::<()>();
    let receiver = thread::Builder::new()
        .name("effort_rx".into())
        .spawn(move || {
            let Ok(rt) = tokio::runtime::Builder::new_current_thread().enable_all().build() else { return };
            rt.block_on(async move {
                let stream = eff_sub.async_stream();
                pin_mut!(stream);
                let mut stop_rx = stop_rx;
                loop {
                    tokio::select! {
                        r = stream.next() => match r {
                            Some(Ok((m, _))) => {
                                let now = rt::monotonic_ns();
                                let _ = tx.send((m.header.stamp.to_nanos(), now));
                            }
                            Some(Err(_)) => {}
                            None => break,
                        },
                        _ = &mut stop_rx => break,
                    }
                }
            });
        })
        .map_err(|e| format!("receiver thread: {e}"))?;

    let names: Vec<String> = JOINTS.iter().map(|s| (*s).to_owned()).collect();
    let mut no_estimate = [0.0; 9];
    no_estimate[0] = -1.0;
    // One sample: the joint state, then the IMU stamped right before its
    // publish(). Returns (IMU stamp, duration of its publish(), µs).
    let publish = |k: u64| -> Result<(i64, f64), String> {
        let x = 0.01 * ((k % 100) as f64 / 100.0 - 0.5);
        let js = JointState {
            header: Header { stamp: Time::from_nanos(rt::monotonic_ns()), frame_id: String::new() },
            name: names.clone(),
            position: vec![0.0; 3],
            velocity: vec![0.0; 3],
            effort: Vec::new(),
        };
        let _ = js_pub.publish(js);
        let mut imu = Imu {
            header: Header { stamp: Time::ZERO, frame_id: "payload".into() },
            orientation: Quaternion::default(),
            orientation_covariance: no_estimate,
            angular_velocity: Vector3 { x, y: -x, z: 0.5 * x },
            angular_velocity_covariance: [0.0; 9],
            linear_acceleration: Vector3 { x: 0.0, y: 0.0, z: 0.0 },
            linear_acceleration_covariance: no_estimate,
        };
        let t = rt::monotonic_ns();
        imu.header.stamp = Time::from_nanos(t);
        imu_pub.publish(imu).map_err(|e| format!("publish /imu: {e:?}"))?;
        Ok((t, (rt::monotonic_ns() - t) as f64 / 1e3))
    };

    let result = (|| -> Result<Latency, String> {
        rt::minimize_timer_slack();
        let period_ns = (1e9 / s.cli.latency_rate_hz).round() as i64;
        let mut ticker = Ticker::new(period_ns);
        let mut k = 0u64;
        // Warm-up: until efforts come back (discovery), then 500 more samples.
        let t0 = Instant::now();
        let mut first: Option<u64> = None;
        loop {
            ticker.wait();
            publish(k)?;
            k += 1;
            if first.is_none() && rx.try_recv().is_ok() {
                first = Some(k);
                eprintln!("  first effort back after {:.2} s", t0.elapsed().as_secs_f64());
            }
            if first.is_some_and(|f| k >= f + 500) {
                break;
            }
            if k.is_multiple_of(100) {
                peer.check_running()?;
                if first.is_none() && t0.elapsed() > Duration::from_secs(20) {
                    return Err(peer.failure("answered no IMU sample with an effort within 20 s"));
                }
            }
        }
        let cpu = CpuWindow::start(&[peer.pid()]);
        let n = s.cli.latency_samples;
        let mut sent = HashSet::with_capacity(n);
        let mut publish_us = Vec::with_capacity(n);
        let mut got = Vec::with_capacity(n + 1000);
        for _ in 0..n {
            ticker.wait();
            let (stamp, d) = publish(k)?;
            k += 1;
            sent.insert(stamp);
            publish_us.push(d);
            while let Ok(x) = rx.try_recv() {
                got.push(x);
            }
        }
        let u = cpu.finish();
        let until = Instant::now() + Duration::from_millis(300);
        while Instant::now() < until {
            while let Ok(x) = rx.try_recv() {
                got.push(x);
            }
            thread::sleep(Duration::from_millis(10));
        }
        peer.check_running()?;
        let mut seen = HashSet::with_capacity(n);
        let us = got
            .iter()
            .filter(|(stamp, _)| sent.contains(stamp) && seen.insert(*stamp))
            .map(|&(stamp, at)| (at - stamp) as f64 / 1e3)
            .collect();
        Ok(Latency {
            us: sorted(us),
            sent: n,
            peer_cpu_pct: u.pct[0],
            peer_switches_per_sample: u.switches_per_s[0].map(|x| x / s.cli.latency_rate_hz),
            background_pct: u.background_pct,
            publish_us: sorted(publish_us),
        })
    })();
    let _ = stop_tx.send(());
    let _ = receiver.join();
    drop(imu_pub);
    drop(js_pub);
    drop(node);
    drop(ctx);
    result
}

fn latency_figures(rep: &mut Report, prefix: &str, l: &Latency) -> Result<(), String> {
    if l.us.is_empty() {
        return Err(format!("{prefix}: no effort received in the measured window"));
    }
    let (p50, p99, max) = (pct(&l.us, 0.5), pct(&l.us, 0.99), pct(&l.us, 1.0));
    let mean = l.us.iter().sum::<f64>() / l.us.len() as f64;
    let lost = l.sent.saturating_sub(l.us.len());
    let detail = format!(
        "{} of {} samples back ({lost} lost); mean {} µs, max {} µs; IMU publish() p50 {} µs; peer CPU {} % ({} context switches per sample), background {} %",
        l.us.len(),
        l.sent,
        fmt_num(mean),
        fmt_num(max),
        fmt_num(pct(&l.publish_us, 0.5)),
        l.peer_cpu_pct.map_or("?".into(), fmt_num),
        l.peer_switches_per_sample.map_or("?".into(), fmt_num),
        l.background_pct.map_or("?".into(), fmt_num)
    );
    let ex = extra(&[
        ("p50", json!(p50)),
        ("p99", json!(p99)),
        ("max", json!(max)),
        ("mean", json!(mean)),
        ("received", json!(l.us.len())),
        ("sent", json!(l.sent)),
        ("lost", json!(lost)),
        ("publish_p50_us", json!(pct(&l.publish_us, 0.5))),
        ("peer_cpu_pct", json!(l.peer_cpu_pct)),
        ("peer_switches_per_sample", json!(l.peer_switches_per_sample)),
        ("background_cpu_pct", json!(l.background_pct)),
    ]);
    rep.set(&format!("{prefix}_p50_us"), p50, detail, ex.clone());
    rep.set(&format!("{prefix}_p99_us"), p99, format!("max {} µs", fmt_num(max)), ex.clone());
    rep.set(&format!("{prefix}_max_us"), max, String::new(), Map::new());
    eprintln!("  {prefix}: p50 {} µs, p99 {} µs, max {} µs, {lost} lost", fmt_num(p50), fmt_num(p99), fmt_num(max));
    Ok(())
}

fn latency_phase(s: &Setup, rep: &mut Report, domain: u16) -> Result<(), String> {
    let mut ctl = s.spawn(
        "latency_gimbal_controller",
        &s.exe("gimbal_controller"),
        &["--ros-args", "-p", "trigger:=sample"],
        domain,
        Capture::None,
    )?;
    watch(&mut [&mut ctl], Duration::from_millis(200))?;
    let l = measure_latency(s, domain, &mut ctl);
    let st = ctl.stop(Duration::from_secs(5));
    let l = l?;
    st?;
    latency_figures(rep, "latency_ours", &l)
}

fn relay_phase(s: &Setup, rep: &mut Report, domain: u16) -> Result<(), String> {
    let relay = Setup::path_arg(&s.relay)?;
    let mut py = s.spawn("latency_rclpy_relay", &s.python, &[relay], domain, Capture::Stdout)?;
    py.wait_for_line("ready", Duration::from_secs(30))?;
    let l = measure_latency(s, domain, &mut py);
    let st = py.stop(Duration::from_secs(5));
    let l = l?;
    st?;
    latency_figures(rep, "latency_rclpy", &l)?;
    // The floor of our middleware: a minimal ros2-client relay (this binary, --serve-relay).
    let me = std::env::current_exe().map_err(|e| format!("current_exe: {e}"))?;
    let mut rs = s.spawn("latency_rs_relay", &me, &["--serve-relay"], domain + 1, Capture::Stdout)?;
    rs.wait_for_line("ready", Duration::from_secs(10))?;
    let l = measure_latency(s, domain + 1, &mut rs);
    let st = rs.stop(Duration::from_secs(5));
    let l = l?;
    st?;
    latency_figures(rep, "latency_rs_relay", &l)?;
    match (rep.value("latency_rclpy_p50_us"), rep.value("latency_ours_p50_us")) {
        (Some(py), Some(ours)) if ours > 0.0 => rep.set(
            "latency_ratio_rclpy_over_ours",
            py / ours,
            format!("p50 {} µs (rclpy relay) / {} µs (gimbal_controller)", fmt_num(py), fmt_num(ours)),
            Map::new(),
        ),
        _ => rep.notes.push("latency ratio: needs the latency phase too".into()),
    }
    Ok(())
}

// ---------------------------------------------------------------------------

/// Other load above this (% of one core) during a run that missed a target
/// makes the run count as disturbed: it is repeated once.
const DISTURBED_BACKGROUND_PCT: f64 = 50.0;

/// Runs `f`. If a target among the figures named `prefix*` was missed while
/// other processes used more than [`DISTURBED_BACKGROUND_PCT`] of a core,
/// runs it once more and keeps the less disturbed of the two runs; a note
/// gives both.
fn run_guarded(
    rep: &mut Report,
    prefix: &str,
    mut f: impl FnMut(&mut Report) -> Result<(), String>,
) -> Result<(), String> {
    let mine =
        |rep: &Report| -> Vec<Figure> { rep.figures.iter().filter(|x| x.name.starts_with(prefix)).cloned().collect() };
    let background = |figs: &[Figure]| -> f64 {
        figs.iter().filter_map(|x| x.extra.get("background_cpu_pct").and_then(Value::as_f64)).fold(0.0, f64::max)
    };
    let missed = |figs: &[Figure]| figs.iter().any(|x| x.value.and_then(|v| x.target.met(v)) == Some(false));
    let before = mine(rep);
    f(rep)?;
    let first = mine(rep);
    let bg1 = background(&first);
    if !(missed(&first) && bg1 > DISTURBED_BACKGROUND_PCT) {
        return Ok(());
    }
    eprintln!("  {prefix}: target missed while other load took {bg1:.0} % of a core: repeating once");
    for x in &before {
        if let Some(slot) = rep.figures.iter_mut().find(|y| y.name == x.name) {
            *slot = x.clone();
        }
    }
    let second = f(rep).map(|()| mine(rep));
    let keep_first = match &second {
        Ok(sec) => background(sec) > bg1,
        Err(_) => true,
    };
    let bg2 = second.as_ref().map_or(f64::NAN, |x| background(x));
    if keep_first {
        for x in &first {
            if let Some(slot) = rep.figures.iter_mut().find(|y| y.name == x.name) {
                *slot = x.clone();
            }
        }
    }
    let summary = |figs: &[Figure]| {
        figs.iter()
            .filter(|x| !matches!(x.target, Target::Info))
            .map(|x| format!("{} {}", x.name, x.value.map_or("-".into(), fmt_num)))
            .collect::<Vec<_>>()
            .join(", ")
    };
    rep.notes.push(format!(
        "{prefix}: disturbed run repeated (other load {} % then {} % of a core); kept the {} run. First: {}. Second: {}",
        fmt_num(bg1),
        fmt_num(bg2),
        if keep_first { "first" } else { "second" },
        summary(&first),
        second.as_ref().map_or_else(|e| format!("failed: {}", e.lines().next().unwrap_or("")), |x| summary(x))
    ));
    Ok(())
}

fn declare_all(rep: &mut Report, s: &Setup) {
    use Phase::*;
    use Target::*;
    rep.declare(Compute, "fsmc_step_ns", "FSMC step (median)", "ns", AtMost(100.0));
    rep.declare(Compute, "pi_step_ns", "PI step (median)", "ns", AtMost(20.0));
    rep.declare(Compute, "rk4_substep_ns", "plant RK4 substep (median)", "ns", AtMost(400.0));
    rep.declare(Sim, "sim_speed_x", "paper experiment, x real time", "x", AtLeast(200.0));
    rep.declare(Lockstep, "lockstep_steps_per_s", "lockstep control steps/s", "steps/s", AtLeast(5000.0));
    rep.declare(Lockstep, "lockstep_demo_wall_s", "full demo (10 s, both) wall time", "s", Info);
    for &rate in &s.cli.rt_rates {
        let tag = rt_name(rate);
        let hz = format!("{} kHz", fmt_num(rate / 1000.0));
        let period = 1e6 / rate;
        rep.declare(
            Realtime,
            &format!("{tag}_period_p99_us"),
            &format!("{hz}: loop period p99"),
            "us",
            Within { center: period, tol: 50.0 },
        );
        rep.declare(Realtime, &format!("{tag}_deadline_misses"), &format!("{hz}: deadline misses"), "count", Zero);
        if (rate - 1000.0).abs() < 0.5 {
            rep.declare(
                Realtime,
                &format!("timer_baseline_{tag}_period_p99_us"),
                &format!("{hz}: bare timer thread period p99"),
                "us",
                Info,
            );
        }
        let cpu_target = if (rate - 1000.0).abs() < 0.5 { Below(10.0) } else { Info };
        rep.declare(Realtime, &format!("{tag}_cpu_controller_pct"), &format!("{hz}: controller CPU"), "%", cpu_target);
        rep.declare(Realtime, &format!("{tag}_cpu_sim_pct"), &format!("{hz}: simulator CPU"), "%", Info);
        rep.declare(Realtime, &format!("{tag}_rss_controller_mib"), &format!("{hz}: controller RSS"), "MiB", Info);
        rep.declare(Realtime, &format!("{tag}_rss_sim_mib"), &format!("{hz}: simulator RSS"), "MiB", Info);
    }
    rep.declare(Latency, "latency_ours_p50_us", "IMU -> effort p50 (ours)", "us", AtMost(100.0));
    rep.declare(Latency, "latency_ours_p99_us", "IMU -> effort p99 (ours)", "us", AtMost(300.0));
    rep.declare(Latency, "latency_ours_max_us", "IMU -> effort max (ours)", "us", Info);
    rep.declare(Relay, "latency_rclpy_p50_us", "IMU -> effort p50 (rclpy relay)", "us", Info);
    rep.declare(Relay, "latency_rclpy_p99_us", "IMU -> effort p99 (rclpy relay)", "us", Info);
    rep.declare(Relay, "latency_rclpy_max_us", "IMU -> effort max (rclpy relay)", "us", Info);
    rep.declare(Relay, "latency_ratio_rclpy_over_ours", "p50 ratio rclpy / ours", "x", AtLeast(5.0));
    rep.declare(Relay, "latency_rs_relay_p50_us", "IMU -> effort p50 (minimal ros2-client relay)", "us", Info);
    rep.declare(Relay, "latency_rs_relay_p99_us", "IMU -> effort p99 (minimal ros2-client relay)", "us", Info);
    rep.declare(Relay, "latency_rs_relay_max_us", "IMU -> effort max (minimal ros2-client relay)", "us", Info);
}

/// `--serve-relay`: for every Imu on /imu (best effort), a JointState on
/// /effort with the same stamp (reliable, keep last 10), from one task of a
/// single-threaded tokio runtime: the least a ros2-client node can do per
/// sample, the counterpart of launch_scripts/bench_relay.py.
fn serve_relay() -> ExitCode {
    let domain = std::env::var("ROS_DOMAIN_ID").ok().and_then(|d| d.trim().parse().ok()).unwrap_or(0);
    let run = || -> Result<u64, String> {
        let ctx = context(domain)?;
        let mut node = ctx
            .new_node(
                NodeName::new("/", "bench_rs_relay").map_err(err("node name"))?,
                NodeOptions::new().enable_rosout(false),
            )
            .map_err(err("node"))?;
        let sensor = qos(TopicQos { reliability: Reliability::BestEffort, depth: 5 });
        let command = qos(TopicQos { reliability: Reliability::Reliable, depth: 10 });
        let imu_t = node
            .create_topic(&Name::new("/", "imu").map_err(err("name"))?, Imu::type_name(), &sensor)
            .map_err(err("imu"))?;
        let eff_t = node
            .create_topic(&Name::new("/", "effort").map_err(err("name"))?, JointState::type_name(), &command)
            .map_err(err("effort"))?;
        let sub = node.create_subscription::<Imu>(&imu_t, None).map_err(err("subscription /imu"))?;
        let publ = node.create_publisher::<JointState>(&eff_t, None).map_err(err("publisher /effort"))?;
        let rt = tokio::runtime::Builder::new_current_thread().enable_all().build().map_err(|e| e.to_string())?;
        let names: Vec<String> = JOINTS.iter().map(|s| (*s).to_owned()).collect();
        println!("ready");
        let n = rt.block_on(async {
            let mut n = 0u64;
            let stream = sub.async_stream();
            pin_mut!(stream);
            let mut term = tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate()).ok();
            let stop = async {
                tokio::select! {
                    _ = tokio::signal::ctrl_c() => {}
                    _ = async { if let Some(t) = term.as_mut() { t.recv().await; } else { std::future::pending::<()>().await } } => {}
                }
            };
            pin_mut!(stop);
            loop {
                tokio::select! {
                    r = stream.next() => match r {
                        Some(Ok((m, _))) => {
                            let out = JointState {
                                header: m.header,
                                name: names.clone(),
                                position: Vec::new(),
                                velocity: Vec::new(),
                                effort: vec![0.0; 3],
                            };
                            n += u64::from(publ.publish(out).is_ok());
                        }
                        Some(Err(_)) => {}
                        None => break,
                    },
                    () = &mut stop => break,
                }
            }
            n
        });
        drop(publ);
        drop(sub);
        drop(node);
        drop(ctx);
        Ok(n)
    };
    match run() {
        Ok(n) => {
            println!("relayed {n}");
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("gimbal_bench --serve-relay: error: {e}");
            ExitCode::from(2)
        }
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    if cli.serve_relay {
        return serve_relay();
    }
    install_interrupt_handler();
    let s = match Setup::new(cli) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("gimbal_bench: error: {e}");
            return ExitCode::from(2);
        }
    };
    let started = Instant::now();
    let load_start = load_average();
    let mut rep = Report::default();
    declare_all(&mut rep, &s);
    if !s.in_netns {
        rep.notes.push(
            "not inside launch_scripts/netns-run: DDS confined to loopback with ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST"
                .into(),
        );
    }
    let phases: Vec<Phase> =
        [Phase::Compute, Phase::Sim, Phase::Lockstep, Phase::Realtime, Phase::Latency, Phase::Relay]
            .into_iter()
            .filter(|p| s.cli.only.contains(p))
            .collect();
    rep.figures.retain(|f| phases.contains(&f.phase));
    eprintln!(
        "gimbal_bench: {} CPUs, load average {load_start}, logs in {}, ROS_DOMAIN_ID {}..{}",
        thread::available_parallelism().map_or(0, std::num::NonZero::get),
        s.logs.display(),
        s.domain,
        s.domain + 6
    );
    for &ph in &phases {
        eprintln!("== {} ({:.0} s)", ph.title(), started.elapsed().as_secs_f64());
        let r = match ph {
            Phase::Compute => compute_phase(&s, &mut rep),
            Phase::Sim => sim_phase(&mut rep),
            Phase::Lockstep => match lockstep_phase(&s, &mut rep) {
                Err(e) => {
                    eprintln!("  lockstep failed ({e}); trying once more with fresh nodes");
                    rep.notes.push(format!(
                        "lockstep: the first attempt failed and was repeated: {}",
                        e.lines().last().unwrap_or("").trim_start_matches([' ', '|'])
                    ));
                    lockstep_phase(&s, &mut rep)
                }
                ok => ok,
            },
            Phase::Realtime => {
                let mut out = Ok(());
                for (i, &rate) in s.cli.rt_rates.iter().enumerate() {
                    let d = s.domain + 1 + u16::try_from(i % 3).unwrap_or(0);
                    let tag = rt_name(rate);
                    // Only the 1 kHz run (the one with the brief's targets) is repeated when disturbed: budget.
                    let r = if (rate - 1000.0).abs() < 0.5 {
                        if let Err(e) = timer_baseline(&mut rep, rate, 10.0) {
                            rep.errors.push((ph, format!("timer baseline: {e}")));
                        }
                        run_guarded(&mut rep, &tag, |rep| realtime_run(&s, rep, rate, d))
                    } else {
                        realtime_run(&s, &mut rep, rate, d)
                    };
                    if let Err(e) = r {
                        eprintln!("  {tag} failed: {e}");
                        rep.errors.push((ph, format!("{tag}: {e}")));
                        out = Err(String::new());
                    }
                }
                out
            }
            Phase::Latency => run_guarded(&mut rep, "latency_ours", |rep| latency_phase(&s, rep, s.domain + 4)),
            Phase::Relay => run_guarded(&mut rep, "latency_r", |rep| relay_phase(&s, rep, s.domain + 5)),
        };
        if let Err(e) = r
            && !e.is_empty()
        {
            eprintln!("  {ph:?} failed: {e}");
            rep.errors.push((ph, e));
        }
    }
    let wall = started.elapsed().as_secs_f64();
    let load_end = load_average();
    let kernel = std::fs::read_to_string("/proc/sys/kernel/osrelease").unwrap_or_default().trim().to_owned();
    println!(
        "gimbal_bench: gimbal_fsmc performance ({} CPUs, kernel {kernel})",
        thread::available_parallelism().map_or(0, std::num::NonZero::get)
    );
    print!("{}", rep.table(&phases));
    for n in &rep.notes {
        println!("note: {n}");
    }
    let missed = rep.missed();
    let unmeasured = rep.figures.iter().filter(|f| f.value.is_none() && !matches!(f.target, Target::Info)).count();
    println!(
        "\n{} targets: {} met, {missed} not met, {unmeasured} not measured; {wall:.0} s wall; load average {load_start} -> {load_end}; logs {}",
        rep.figures.iter().filter(|f| !matches!(f.target, Target::Info)).count(),
        rep.figures.iter().filter(|f| f.value.and_then(|v| f.target.met(v)) == Some(true)).count(),
        s.logs.display()
    );
    if let Some(path) = &s.cli.json {
        let meta = json!({
            "wall_time_s": wall,
            "cpus": thread::available_parallelism().map_or(0, std::num::NonZero::get),
            "kernel": kernel,
            "load_average_start": load_start,
            "load_average_end": load_end,
            "netns": s.in_netns,
            "domain_ids": [s.domain, s.domain + 6],
            "logs": s.logs.display().to_string(),
            "phases": phases.iter().map(|p| format!("{p:?}").to_lowercase()).collect::<Vec<_>>(),
        });
        let text = match serde_json::to_string_pretty(&rep.json(meta)) {
            Ok(t) => t,
            Err(e) => {
                eprintln!("gimbal_bench: error: JSON: {e}");
                return ExitCode::from(2);
            }
        };
        if let Err(e) = std::fs::write(path, text + "\n") {
            eprintln!("gimbal_bench: error: {}: {e}", path.display());
            return ExitCode::from(2);
        }
        println!("wrote {}", path.display());
    }
    if !rep.errors.is_empty() {
        ExitCode::from(2)
    } else if s.cli.strict && missed > 0 {
        ExitCode::from(1)
    } else {
        ExitCode::SUCCESS
    }
}
