//! The phases of `gimbal_bench`: gimbal_fsmc's performance figures in one
//! run, each against its target (docs/performance.md explains every figure).
//! One file per phase; `report` holds the figures and their table, `proc`
//! the child processes and `/proc` accounting; `src/bin/gimbal_bench.rs`
//! only calls [`main`].
//!
//! Phases, in order (`--only` picks some):
//! 1. `compute`: one FSMC step, one PI step, one plant RK4 substep (ns, batch
//!    timing: blocks of calls timed with `Instant`, median and p99 over
//!    blocks; the figures take turns in six rounds, beside a fixed reference
//!    chain that shows the VM's speed in the run).
//! 2. `sim`: the whole in-process paper experiment (3 experiments × 2
//!    controllers × 10 s) as a multiple of real time.
//! 3. `lockstep`: control steps per second over ROS 2 with `gimbal_sim`
//!    (lockstep) and `gimbal_controller` (sample trigger) driven by
//!    `gimbal_experiment --transport ros`; then the full demo's wall time.
//! 4. `realtime`: `gimbal_controller` on its timer fed by `gimbal_sim` in
//!    real time at each `--rt-rates`: loop period p50/p99/max and deadline
//!    misses (from the controller's shutdown log line), CPU and RSS of both.
//! 5. `latency`: IMU publication → effort arrival through DDS on loopback,
//!    with this process as sensor and effort subscriber, through the
//!    controller on the sample trigger (one step per IMU sample, no timer
//!    wait) and through the minimal ros2-client relay (the middleware's
//!    floor), in windows taking turns; then back-to-back round trips of each.
//! 6. `relay`: the same latency with `launch_scripts/bench_relay.py` (rclpy)
//!    in place of the controller, and the rclpy / ours ratio; the lockstep
//!    traffic floor (`traffic`).
//!
//! DDS stays on this machine: every participant (ours and the children) is
//! confined to loopback (`ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`); run it
//! inside `launch_scripts/netns-run` as `launch_scripts/bench.sh` does.
//! Children get SIGINT (then SIGKILL) when a phase ends, when this process
//! is interrupted, and SIGTERM from the kernel if it dies.

mod compute;
mod figures;
mod latency;
mod lockstep;
mod native;
mod proc;
mod realtime;
mod relay;
mod report;
mod security;
mod sim_phase;
mod traffic;

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::thread;
use std::time::{Duration, Instant};

use clap::{Parser, ValueEnum};
use serde_json::{Value, json};

use compute::compute_phase;
use figures::{declare_all, derived_figures};
use gimbal_ros::common::{DiscoveryRange, Environment};
use latency::latency_phase;
use lockstep::lockstep_phase;
use proc::{Capture, Proc, load_average};
use realtime::{is_1khz, realtime_run, rt_name};
use relay::relay_phase;
use report::{Figure, Report, Target, fmt_num};
use sim_phase::sim_phase;

/// The repository root (the bench runs the scripts and binaries there).
pub(crate) const ROOT: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../..");
pub(crate) const JOINTS: [&str; 3] = ["azimuth_joint", "roll_joint", "pitch_joint"];

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, ValueEnum)]
pub(crate) enum Phase {
    /// Controller steps and the plant substep, ns.
    Compute,
    /// The in-process paper experiment, multiple of real time.
    Sim,
    /// Lockstep over ROS 2: steps/s and the full demo's wall time.
    Lockstep,
    /// Timer-driven controller against the real-time simulator.
    Realtime,
    /// IMU → effort latency through our controller and the minimal relay.
    Latency,
    /// IMU → effort latency through the rclpy relay; the lockstep traffic floor.
    Relay,
    /// DDS Security's cost: latency and controller CPU, secured over unsecured.
    Security,
}

impl Phase {
    pub(crate) fn title(self) -> &'static str {
        match self {
            Phase::Compute => "1. compute (single thread, no DDS)",
            Phase::Sim => "2. simulation speed (in-process paper experiment)",
            Phase::Lockstep => "3. lockstep over ROS 2 (gimbal_sim + gimbal_controller + gimbal_experiment)",
            Phase::Realtime => "4. real time (controller timer, simulator wall clock)",
            Phase::Latency => {
                "5. latency IMU -> effort: gimbal_controller (sample trigger), the minimal ros2-client relay and the rclpy relay, windows taking turns"
            }
            Phase::Relay => "6. the rclpy relay (measured beside ours in phase 5); the lockstep traffic floor",
            Phase::Security => {
                "7. DDS Security: IMU -> effort latency and controller CPU at 1 kHz, secured and unsecured, windows taking turns"
            }
        }
    }
}

/// gimbal_fsmc's performance figures against their targets, in one run.
#[derive(Debug, Parser)]
#[command(version, about)]
pub struct Cli {
    /// Write the figures as JSON here: {"figures": [{"name", "value", "unit", "target", "met"}, ...], ...}.
    #[arg(long)]
    pub(crate) json: Option<PathBuf>,
    /// Phases to run (comma separated).
    #[arg(
        long,
        value_enum,
        value_delimiter = ',',
        default_value = "compute,sim,lockstep,realtime,latency,relay,security"
    )]
    pub(crate) only: Vec<Phase>,
    /// Time budget per compute figure, s.
    #[arg(long, default_value_t = 1.5)]
    pub(crate) compute_seconds: f64,
    /// Calls per timed block in the compute phase.
    #[arg(long, default_value_t = 1000)]
    pub(crate) block: usize,
    /// Length of each real-time run, s (after a start-up of about 2 s).
    #[arg(long, default_value_t = 30.0)]
    pub(crate) rt_seconds: f64,
    /// Control rates of the real-time runs, Hz.
    #[arg(long, value_delimiter = ',', default_value = "1000,2000,4000")]
    pub(crate) rt_rates: Vec<f64>,
    /// Latency samples measured (after a warm-up of 500).
    #[arg(long, default_value_t = 5000)]
    pub(crate) latency_samples: usize,
    /// IMU rate of the latency phases, Hz.
    #[arg(long, default_value_t = 1000.0)]
    pub(crate) latency_rate_hz: f64,
    /// Lockstep: run the full demo (10 s, both controllers) only if its
    /// estimated wall time is below this, s; otherwise extrapolate.
    #[arg(long, default_value_t = 60.0)]
    pub(crate) demo_budget_s: f64,
    /// First ROS_DOMAIN_ID; each DDS run takes its own (base .. base+9).
    /// Default: $ROS_DOMAIN_ID if set, else 80.
    #[arg(long)]
    pub(crate) domain_id: Option<u16>,
    /// Where gimbal_sim, gimbal_controller and gimbal_experiment are
    /// (default: this executable's directory).
    #[arg(long)]
    pub(crate) bin_dir: Option<PathBuf>,
    /// Python with rclpy (default: the repository's .venv/bin/python).
    #[arg(long)]
    pub(crate) python: Option<PathBuf>,
    /// The rclpy relay script (default: launch_scripts/bench_relay.py).
    #[arg(long)]
    pub(crate) relay: Option<PathBuf>,
    /// Parameter file of the lockstep run (default: params/default.yaml).
    #[arg(long)]
    pub(crate) params: Option<PathBuf>,
    /// Parameter file of the real-time runs (default: params/realtime.yaml).
    #[arg(long)]
    pub(crate) rt_params: Option<PathBuf>,
    /// Directory for the children's logs (default: a new one under $TMPDIR).
    #[arg(long)]
    pub(crate) logs: Option<PathBuf>,
    /// Exit with status 1 when a target is missed (status 2 on errors always).
    #[arg(long)]
    pub(crate) strict: bool,
    /// Internal: be the minimal ros2-client relay of the relay phase (imu -> effort, same stamp).
    #[arg(long, hide = true)]
    pub(crate) serve_relay: bool,
    /// Internal: be a stand-in of the traffic floor (controller | sink).
    #[arg(long, hide = true)]
    pub(crate) serve_traffic: Option<String>,
}

// ---------------------------------------------------------------------------
// Settings

pub(crate) struct Setup {
    pub(crate) cli: Cli,
    pub(crate) bin: PathBuf,
    pub(crate) python: PathBuf,
    pub(crate) relay: PathBuf,
    pub(crate) params: PathBuf,
    pub(crate) rt_params: PathBuf,
    pub(crate) logs: PathBuf,
    pub(crate) domain: u16,
    pub(crate) in_netns: bool,
}

impl Setup {
    pub(crate) fn new(cli: Cli) -> Result<Self, String> {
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
        if domain > 223 {
            return Err(format!("domain id {domain}: the runs use {domain}..{}, above 232", domain + 9));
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

    pub(crate) fn exe(&self, name: &str) -> PathBuf {
        self.bin.join(name)
    }

    /// Environment of every DDS child: its domain, loopback only, the distro.
    pub(crate) fn env(&self, domain: u16) -> Vec<(String, String)> {
        vec![
            ("ROS_DOMAIN_ID".into(), domain.to_string()),
            ("ROS_AUTOMATIC_DISCOVERY_RANGE".into(), "LOCALHOST".into()),
            ("ROS_DISTRO".into(), "kilted".into()),
        ]
    }

    pub(crate) fn log(&self, name: &str) -> PathBuf {
        self.logs.join(format!("{name}.log"))
    }

    pub(crate) fn spawn(
        &self,
        name: &str,
        program: &Path,
        args: &[&str],
        domain: u16,
        capture: Capture,
    ) -> Result<Proc, String> {
        let args: Vec<String> = args.iter().map(|s| (*s).to_owned()).collect();
        eprintln!("  starting {name} (ROS_DOMAIN_ID={domain}): {} {}", program.display(), args.join(" "));
        Proc::spawn(name, program, &args, &self.env(domain), self.log(name), capture)
    }

    pub(crate) fn path_arg(p: &Path) -> Result<&str, String> {
        if !p.is_file() {
            return Err(format!("{}: no such file", p.display()));
        }
        p.to_str().ok_or_else(|| format!("{}: not UTF-8", p.display()))
    }
}

/// Sleeps `d` while checking that the processes keep running.
pub(crate) fn watch(procs: &mut [&mut Proc], d: Duration) -> Result<(), String> {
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

/// A DDS participant of our own in `domain` (loopback only).
pub(crate) fn context(domain: u16) -> Result<ros2_client::Context, String> {
    Environment::unsecured(domain, DiscoveryRange::Localhost).context("/gimbal_bench").map_err(|e| e.to_string())
}

pub(crate) fn err<E: std::fmt::Debug>(what: &str) -> impl FnOnce(E) -> String + '_ {
    move |e| format!("{what}: {e:?}")
}

// ---------------------------------------------------------------------------

/// Other load above this (% of one core) during a run that missed a target
/// makes the run count as disturbed: it is repeated once.
pub(crate) const DISTURBED_BACKGROUND_PCT: f64 = 50.0;

/// Runs `f`. If a target among the figures whose names start with one of
/// `prefixes` was missed while
/// other processes used more than [`DISTURBED_BACKGROUND_PCT`] of a core,
/// runs it once more and keeps the less disturbed of the two runs; a note
/// gives both.
pub(crate) fn run_guarded(
    rep: &mut Report,
    prefixes: &[&str],
    mut f: impl FnMut(&mut Report) -> Result<(), String>,
) -> Result<(), String> {
    let prefix = prefixes.first().copied().unwrap_or("");
    let mine = |rep: &Report| -> Vec<Figure> {
        rep.figures.iter().filter(|x| prefixes.iter().any(|p| x.name.starts_with(p))).cloned().collect()
    };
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

/// Runs the bench with command-line arguments `args` (the first is the
/// program name): prints the table, writes `--json`. Exit status 0, 2 when
/// something could not be measured, 1 with `--strict` when a target is missed.
pub fn main(args: impl IntoIterator<Item = std::ffi::OsString>) -> ExitCode {
    let cli = Cli::parse_from(args);
    if cli.serve_relay {
        return relay::serve_relay();
    }
    if let Some(role) = &cli.serve_traffic {
        return traffic::serve_traffic(role);
    }
    proc::install_interrupt_handler();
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
        [Phase::Compute, Phase::Sim, Phase::Lockstep, Phase::Realtime, Phase::Latency, Phase::Relay, Phase::Security]
            .into_iter()
            .filter(|p| s.cli.only.contains(p))
            .collect();
    rep.figures.retain(|f| phases.contains(&f.phase));
    eprintln!(
        "gimbal_bench: {} CPUs, load average {load_start}, logs in {}, ROS_DOMAIN_ID {}..{}",
        thread::available_parallelism().map_or(0, std::num::NonZero::get),
        s.logs.display(),
        s.domain,
        s.domain + 9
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
                    let r = if is_1khz(rate) {
                        run_guarded(&mut rep, &[&tag, "rt_bare_timer"], |rep| realtime_run(&s, rep, rate, d))
                    } else {
                        realtime_run(&s, &mut rep, rate, d)
                    };
                    if let Err(e) = r {
                        eprintln!("  {tag} failed: {e}");
                        rep.errors.push((ph, format!("{tag}: {e}")));
                        out = Err(String::new());
                    }
                }
                if s.cli.rt_rates.iter().any(|&r| is_1khz(r)) {
                    let d = s.domain + 1;
                    let r =
                        run_guarded(&mut rep, &["rt_1000hz_sample"], |rep| realtime::realtime_sample_run(&s, rep, d));
                    if let Err(e) = r {
                        eprintln!("  rt_1000hz_sample failed: {e}");
                        rep.errors.push((ph, format!("rt_1000hz_sample: {e}")));
                        out = Err(String::new());
                    }
                    if let Err(e) = realtime::allocs_run(&s, &mut rep, d) {
                        eprintln!("  allocs_1000hz failed: {e}");
                        rep.errors.push((ph, format!("allocs_1000hz: {e}")));
                        out = Err(String::new());
                    }
                }
                out
            }
            Phase::Latency => run_guarded(
                &mut rep,
                &["latency_ours", "latency_rs_relay", "latency_rclpy", "pingpong_ours", "lockstep_floor"],
                |rep| latency_phase(&s, rep, s.domain + 4),
            ),
            Phase::Relay => run_guarded(&mut rep, &["lockstep_traffic"], |rep| relay_phase(&s, rep, s.domain + 7)),
            Phase::Security => run_guarded(&mut rep, &["security_", "latency_secured", "latency_unsecured"], |rep| {
                security::security_phase(&s, rep, s.domain + 8)
            }),
        };
        if let Err(e) = r
            && !e.is_empty()
        {
            eprintln!("  {ph:?} failed: {e}");
            rep.errors.push((ph, e));
        }
    }
    derived_figures(&mut rep, &s);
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
            "domain_ids": [s.domain, s.domain + 9],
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
