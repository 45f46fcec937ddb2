//! Child processes (started, watched, stopped on every exit path) and the
//! `/proc` accounting of CPU, context switches and memory.

use std::fs::File;
use std::io::{BufRead, BufReader, Write as _};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::{Arc, Mutex};
use std::thread;
use std::time::{Duration, Instant};

use gimbal_runtime::realtime as sys;

/// PIDs of running children, for the interrupt handler.
pub(crate) static CHILDREN: Mutex<Vec<u32>> = Mutex::new(Vec::new());

pub(crate) fn registry() -> std::sync::MutexGuard<'static, Vec<u32>> {
    match CHILDREN.lock() {
        Ok(g) => g,
        Err(p) => p.into_inner(),
    }
}

/// Blocks the calling thread until this process gets SIGINT or SIGTERM
/// (returns at once if no signal runtime can be built).
pub(crate) fn wait_for_stop_signal() {
    let Ok(rt) = tokio::runtime::Builder::new_current_thread().enable_all().build() else { return };
    rt.block_on(async {
        let mut term = tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate()).ok();
        tokio::select! {
            _ = tokio::signal::ctrl_c() => {}
            _ = async { if let Some(t) = term.as_mut() { t.recv().await; } else { std::future::pending::<()>().await } } => {}
        }
    });
}

/// SIGINT/SIGTERM to us: stop the children (SIGINT, then SIGKILL after 2 s) and exit 130.
pub(crate) fn install_interrupt_handler() {
    let spawned = thread::Builder::new().name("signals".into()).spawn(|| {
        wait_for_stop_signal();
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
pub(crate) type Lines = Arc<Mutex<Vec<(Instant, String)>>>;

pub(crate) fn lines_snapshot(l: &Lines) -> Vec<(Instant, String)> {
    match l.lock() {
        Ok(g) => g.clone(),
        Err(p) => p.into_inner().clone(),
    }
}

/// A child process with its log file; stopped (SIGINT, then SIGKILL) on drop.
pub(crate) struct Proc {
    pub(crate) name: String,
    pub(crate) child: Child,
    pub(crate) log: PathBuf,
    pub(crate) status: Option<ExitStatus>,
    /// Stdout lines when captured (the relay's "ready").
    pub(crate) stdout: Option<Lines>,
    pub(crate) reader: Option<thread::JoinHandle<()>>,
}

/// Which output stream to capture line by line (also copied to the log).
#[derive(Clone, Copy, PartialEq, Eq)]
pub(crate) enum Capture {
    None,
    Stdout,
    Stderr,
}

impl Proc {
    pub(crate) fn spawn(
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

    pub(crate) fn name(&self) -> &str {
        &self.name
    }

    pub(crate) fn pid(&self) -> u32 {
        self.child.id()
    }

    pub(crate) fn tail(&self, n: usize) -> String {
        let text = std::fs::read_to_string(&self.log).unwrap_or_default();
        let lines: Vec<&str> = text.lines().collect();
        let from = lines.len().saturating_sub(n);
        lines[from..].iter().map(|l| format!("    | {l}\n")).collect()
    }

    pub(crate) fn failure(&self, what: &str) -> String {
        format!("{} {what}; log {} ends with:\n{}", self.name, self.log.display(), self.tail(15))
    }

    /// Err if the process has exited.
    pub(crate) fn check_running(&mut self) -> Result<(), String> {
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
    pub(crate) fn wait_timeout(&mut self, timeout: Duration) -> Option<ExitStatus> {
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

    pub(crate) fn finish_reader(&mut self) {
        if let Some(r) = self.reader.take() {
            let _ = r.join();
        }
    }

    /// SIGINT, then SIGKILL after `timeout`. Err if it had to be killed.
    pub(crate) fn stop(&mut self, timeout: Duration) -> Result<ExitStatus, String> {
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
    pub(crate) fn wait_for_line(&mut self, needle: &str, timeout: Duration) -> Result<(), String> {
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
pub(crate) fn cpu_seconds(pid: u32) -> Option<f64> {
    let text = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    let rest = &text[text.rfind(')')? + 2..];
    let f: Vec<&str> = rest.split_whitespace().collect();
    // After the command: state is field 3, utime 14, stime 15 (1-based).
    let ticks = f.get(11)?.parse::<f64>().ok()? + f.get(12)?.parse::<f64>().ok()?;
    Some(ticks / sys::clock_ticks_per_s())
}

/// A field of `/proc/<pid>/status` in kB (VmRSS, VmHWM).
pub(crate) fn status_kib(pid: u32, field: &str) -> Option<f64> {
    let text = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    let line = text.lines().find(|l| l.starts_with(field))?;
    line.split_whitespace().nth(1)?.parse().ok()
}

/// Context switches (voluntary + involuntary) of all threads of a process.
pub(crate) fn context_switches(pid: u32) -> Option<f64> {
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
pub(crate) fn machine_busy_seconds() -> Option<f64> {
    let text = std::fs::read_to_string("/proc/stat").ok()?;
    let v: Vec<f64> = text.lines().next()?.split_whitespace().skip(1).filter_map(|x| x.parse().ok()).collect();
    let total: f64 = v.iter().take(8).sum();
    let idle = v.get(3)? + v.get(4).unwrap_or(&0.0);
    Some((total - idle) / sys::clock_ticks_per_s())
}

/// CPU use of some processes over a window, and of everything else on the machine.
pub(crate) struct CpuWindow {
    pub(crate) t0: Instant,
    pub(crate) machine0: Option<f64>,
    pub(crate) procs0: Vec<(u32, Option<f64>)>,
    pub(crate) switches0: Vec<Option<f64>>,
    pub(crate) self0: Option<f64>,
}

pub(crate) struct CpuUse {
    /// Per process, % of one core.
    pub(crate) pct: Vec<Option<f64>>,
    /// Per process, context switches per second (all threads).
    pub(crate) switches_per_s: Vec<Option<f64>>,
    /// The rest of the machine (other processes, not this one), % of one core.
    pub(crate) background_pct: Option<f64>,
}

impl CpuWindow {
    pub(crate) fn start(pids: &[u32]) -> Self {
        Self {
            t0: Instant::now(),
            machine0: machine_busy_seconds(),
            procs0: pids.iter().map(|&p| (p, cpu_seconds(p))).collect(),
            switches0: pids.iter().map(|&p| context_switches(p)).collect(),
            self0: cpu_seconds(std::process::id()),
        }
    }

    pub(crate) fn finish(&self) -> CpuUse {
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

pub(crate) fn load_average() -> String {
    std::fs::read_to_string("/proc/loadavg")
        .map(|s| s.split_whitespace().take(3).collect::<Vec<_>>().join(" "))
        .unwrap_or_else(|_| "?".into())
}
