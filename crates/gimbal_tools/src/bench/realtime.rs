//! Phase 4: the controller on its timer against the real-time simulator,
//! beside a bare SCHED_FIFO timer thread of the same ticker.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::thread;
use std::time::{Duration, Instant};

use ros2_client::{Name, NodeName, NodeOptions};
use serde_json::{Map, json};

use gimbal_ros::common::qos;
use gimbal_ros::msgs::{DiagnosticArray, RosMessage};
use gimbal_ros::qos::{Reliability, TopicQos};
use gimbal_runtime::realtime::{self, Ticker};

use crate::bench::proc::{Capture, CpuUse, CpuWindow, status_kib};
use crate::bench::report::{Report, Target, extra, fmt_num, pct, sorted};
use crate::bench::{Setup, context, err, watch};

/// "loop period over the run (N steps): p50 X µs, p99 Y µs, max Z µs, M deadline misses"
#[derive(Debug, Clone, Copy)]
pub(crate) struct LoopLine {
    pub(crate) steps: f64,
    pub(crate) p50_us: f64,
    pub(crate) p99_us: f64,
    pub(crate) max_us: f64,
    pub(crate) misses: f64,
}

pub(crate) fn number_after(line: &str, key: &str) -> Option<f64> {
    let rest = &line[line.find(key)? + key.len()..];
    let end = rest.find(|c: char| !(c.is_ascii_digit() || c == '.' || c == '-' || c == 'e')).unwrap_or(rest.len());
    rest[..end].parse().ok()
}

pub(crate) fn parse_loop_line(log: &str) -> Option<LoopLine> {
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
/// Listens to /diagnostics in the background (1 Hz, cheap): proves the loop is closed.
pub(crate) struct DiagListener {
    pub(crate) last: Arc<Mutex<Option<DiagnosticArray>>>,
    pub(crate) stop: Arc<std::sync::atomic::AtomicBool>,
    pub(crate) thread: Option<thread::JoinHandle<()>>,
    pub(crate) _ctx: ros2_client::Context,
}

impl DiagListener {
    pub(crate) fn start(domain: u16) -> Result<Self, String> {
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
    pub(crate) fn summary(&self) -> Option<(u8, String, f64, f64)> {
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

/// A bare timer thread beside a real-time run: what this machine's timer and
/// scheduler do without DDS, in the same window as the controller. It runs
/// the controller's ticker (absolute deadlines) in a SCHED_FIFO 50 thread
/// (when permitted) that does nothing else.
pub(crate) struct BareTimer {
    stop: Arc<AtomicBool>,
    handle: thread::JoinHandle<(bool, Vec<f64>, Vec<f64>)>,
    period_ns: i64,
}

/// What the bare timer thread saw.
pub(crate) struct BareStats {
    /// SCHED_FIFO granted.
    pub(crate) fifo: bool,
    /// Wake-to-wake periods, sorted, µs.
    pub(crate) periods_us: Vec<f64>,
    /// Wake-up lateness, sorted, µs.
    pub(crate) late_us: Vec<f64>,
    /// Wake-ups more than half a period late (the controller's definition).
    pub(crate) misses: usize,
}

impl BareTimer {
    pub(crate) fn start(rate_hz: f64) -> Result<Self, String> {
        let period_ns = (1e9 / rate_hz).round() as i64;
        let stop = Arc::new(AtomicBool::new(false));
        let st = Arc::clone(&stop);
        let handle = thread::Builder::new()
            .name("bare_timer".into())
            .spawn(move || {
                realtime::minimize_timer_slack();
                let fifo = realtime::set_fifo_priority(50).is_ok();
                let mut t = Ticker::new(period_ns);
                let (mut periods, mut late) = (Vec::with_capacity(1 << 17), Vec::with_capacity(1 << 17));
                let mut last: Option<i64> = None;
                while !st.load(Ordering::Relaxed) {
                    let (now, l) = t.wait();
                    if let Some(p) = last {
                        periods.push((now - p) as f64 / 1e3);
                    }
                    last = Some(now);
                    late.push(l as f64 / 1e3);
                }
                (fifo, periods, late)
            })
            .map_err(|e| format!("bare timer thread: {e}"))?;
        Ok(Self { stop, handle, period_ns })
    }

    pub(crate) fn finish(self) -> Result<BareStats, String> {
        self.stop.store(true, Ordering::Relaxed);
        let (fifo, periods, late) = self.handle.join().map_err(|_| "bare timer thread panicked".to_string())?;
        let half_period_us = 0.5e-3 * self.period_ns as f64;
        let misses = late.iter().filter(|&&l| l > half_period_us).count();
        Ok(BareStats { fifo, periods_us: sorted(periods), late_us: sorted(late), misses })
    }
}

/// The bare timer's figures, and the controller's period and miss
/// targets relative to them (same window): period p99 excess over the
/// nominal period at most 1.2× the bare thread's (floored at 1 µs), misses
/// at most 1.2× the bare thread's per step (0 where it had 0).
fn bare_timer_figures(rep: &mut Report, tag: &str, b: &BareStats, seconds: f64, ctl_steps: f64, period_us: f64) {
    let (p, l) = (&b.periods_us, &b.late_us);
    let p99 = pct(p, 0.99);
    rep.set(
        &bare_name(tag, "period_p99_us"),
        p99,
        format!(
            "bare timer thread in the same {seconds} s window, no DDS, {}: period p50 {} µs, max {} µs; wake-up lateness p50 {} µs, p99 {} µs, max {} µs",
            if b.fifo { "SCHED_FIFO 50" } else { "SCHED_OTHER (FIFO refused)" },
            fmt_num(pct(p, 0.5)),
            fmt_num(pct(p, 1.0)),
            fmt_num(pct(l, 0.5)),
            fmt_num(pct(l, 0.99)),
            fmt_num(pct(l, 1.0)),
        ),
        extra(&[
            ("fifo", json!(b.fifo)),
            ("period_p50", json!(pct(p, 0.5))),
            ("period_max", json!(pct(p, 1.0))),
            ("lateness_p50", json!(pct(l, 0.5))),
            ("lateness_p99", json!(pct(l, 0.99))),
            ("lateness_max", json!(pct(l, 1.0))),
            ("steps", json!(l.len())),
        ]),
    );
    rep.set(
        &bare_name(tag, "misses"),
        b.misses as f64,
        format!("wake-ups more than half a period late, of {} in {seconds} s", l.len()),
        extra(&[("steps", json!(l.len()))]),
    );
    let allowed_p99 = period_us + 1.2 * (p99 - period_us).max(1.0);
    rep.set_target(&format!("{tag}_period_p99_us"), Target::AtMost((allowed_p99 * 10.0).round() / 10.0));
    let allowed_misses = (1.2 * b.misses as f64 * ctl_steps / (l.len().max(1) as f64)).floor();
    rep.set_target(
        &format!("{tag}_deadline_misses"),
        if b.misses == 0 { Target::Zero } else { Target::AtMost(allowed_misses) },
    );
    eprintln!(
        "  bare timer: period p99 {} µs, lateness p50 {} µs / max {} µs, {} misses",
        fmt_num(p99),
        fmt_num(pct(l, 0.5)),
        fmt_num(pct(l, 1.0)),
        b.misses
    );
}

/// The bare timer's figure `what` beside the run `tag`: `rt_bare_timer_*`
/// at 1 kHz (the run with the CPU and switch targets), `rt_NNNNhz_bare_timer_*`
/// at the other rates.
pub(crate) fn bare_name(tag: &str, what: &str) -> String {
    if tag == rt_name(1000.0) { format!("rt_bare_timer_{what}") } else { format!("{tag}_bare_timer_{what}") }
}

/// The 1 kHz run: the one with the CPU and context-switch targets.
pub(crate) fn is_1khz(rate: f64) -> bool {
    (rate - 1000.0).abs() < 0.5
}

pub(crate) fn rt_name(rate: f64) -> String {
    format!("rt_{}hz", rate.round())
}

/// The real-time simulator and the controller with `trigger` at `rate`,
/// both on the real-time parameter file.
fn spawn_pair(
    s: &Setup,
    tag: &str,
    rate: f64,
    trigger: &str,
    domain: u16,
) -> Result<(crate::bench::proc::Proc, crate::bench::proc::Proc), String> {
    spawn_pair_env(s, tag, rate, trigger, domain, &[])
}

fn spawn_pair_env(
    s: &Setup,
    tag: &str,
    rate: f64,
    trigger: &str,
    domain: u16,
    extra_env: &[(&str, &str)],
) -> Result<(crate::bench::proc::Proc, crate::bench::proc::Proc), String> {
    let rtp = Setup::path_arg(&s.rt_params)?;
    let r = format!("rate_hz:={rate:.1}");
    let mut env = s.env(domain);
    env.extend(extra_env.iter().map(|&(k, v)| (k.to_owned(), v.to_owned())));
    let spawn = |name: String, exe: &str, args: &[&str]| {
        let args: Vec<String> = args.iter().map(|a| (*a).to_owned()).collect();
        eprintln!("  starting {name} (ROS_DOMAIN_ID={domain}): {exe} {}", args.join(" "));
        crate::bench::proc::Proc::spawn(&name, &s.exe(exe), &args, &env, s.log(&name), Capture::None)
    };
    let sim = spawn(
        format!("{tag}_gimbal_sim"),
        "gimbal_sim",
        &["--ros-args", "--params-file", rtp, "-p", "mode:=realtime", "-p", &r],
    )?;
    let t = format!("trigger:={trigger}");
    let ctl = spawn(
        format!("{tag}_gimbal_controller"),
        "gimbal_controller",
        &["--ros-args", "--params-file", rtp, "-p", &t, "-p", &r],
    )?;
    Ok((sim, ctl))
}

/// Heap allocations per control step: the real-time pair at 1 kHz
/// (`trigger: sample`) with `GIMBAL_COUNT_ALLOCS=1`, the controller's
/// `/diagnostics` counts read 2 s after start and 10 s later (the whole
/// process per step: its DDS threads' allocations too), and the
/// simulator's own count per step from its exit log. A run of its own: the
/// counting is off in every other run.
pub(crate) fn allocs_run(s: &Setup, rep: &mut Report, domain: u16) -> Result<(), String> {
    let tag = "allocs_1000hz";
    let (mut sim, mut ctl) =
        spawn_pair_env(s, tag, 1000.0, "sample", domain, &[(gimbal_runtime::alloc_count::ENV, "1")])?;
    let diag = DiagListener::start(domain)?;
    let read = |d: &DiagListener| -> Option<(f64, f64)> {
        let g = d.last.lock().ok()?;
        let st = g.as_ref()?.status.first()?.clone();
        let get = |k: &str| st.values.iter().find(|kv| kv.key == k).and_then(|kv| kv.value.parse::<f64>().ok());
        Some((get("allocations")?, get("steps")?))
    };
    let r = (|| -> Result<(f64, f64, f64), String> {
        watch(&mut [&mut sim, &mut ctl], Duration::from_secs(3))?;
        let a = read(&diag).ok_or_else(|| ctl.failure("no allocations in /diagnostics 3 s after start"))?;
        watch(&mut [&mut sim, &mut ctl], Duration::from_secs(10))?;
        let b = read(&diag).ok_or_else(|| ctl.failure("no allocations in /diagnostics"))?;
        if b.1 <= a.1 {
            return Err(ctl.failure("made no steps in 10 s"));
        }
        Ok(((b.0 - a.0) / (b.1 - a.1), b.1 - a.1, b.0))
    })();
    let st_ctl = ctl.stop(Duration::from_secs(5));
    let st_sim = sim.stop(Duration::from_secs(5));
    drop(diag);
    let (per_step, steps, total) = r?;
    st_ctl?;
    st_sim?;
    rep.set(
        "controller_allocs_per_step",
        per_step,
        format!(
            "heap allocations of the whole gimbal_controller process per control step over {} steps (1 kHz, trigger: sample, against the real-time simulator; {} in all since start)",
            fmt_num(steps),
            fmt_num(total)
        ),
        Map::new(),
    );
    let log = std::fs::read_to_string(&sim.log).map_err(|e| format!("{}: {e}", sim.log.display()))?;
    let sim_per_step = log.lines().rev().find_map(|l| {
        let t = l.split("heap allocations: ").nth(1)?;
        t.split(", ").nth(1)?.split(' ').next()?.parse::<f64>().ok()
    });
    match sim_per_step {
        Some(x) => rep.set(
            "sim_allocs_per_step",
            x,
            "heap allocations of the whole gimbal_sim process per simulation step (from its exit log, after its first 2000 steps)".into(),
            Map::new(),
        ),
        None => rep.notes.push("sim_allocs_per_step: the simulator logged no allocation count at exit".into()),
    }
    eprintln!(
        "  allocations per step: {} (gimbal_controller), {} (gimbal_sim)",
        fmt_num(per_step),
        sim_per_step.map_or("?".into(), fmt_num)
    );
    Ok(())
}

/// The controller's CPU and context switches at 1 kHz as real time runs it
/// (`trigger: sample`, launch_scripts/realtime.sh's choice when the IMU
/// comes at the control rate; README "Real time"), against the real-time
/// simulator, over half the timer run's window: the figures with the CPU
/// and switch targets. The timer run's are printed beside them.
pub(crate) fn realtime_sample_run(s: &Setup, rep: &mut Report, domain: u16) -> Result<(), String> {
    let tag = "rt_1000hz_sample";
    let (mut sim, mut ctl) = spawn_pair(s, tag, 1000.0, "sample", domain)?;
    let seconds = (s.cli.rt_seconds / 2.0).max(1.0);
    let r = (|| -> Result<CpuUse, String> {
        watch(&mut [&mut sim, &mut ctl], Duration::from_secs(2))?;
        let cpu = CpuWindow::start(&[sim.pid(), ctl.pid()]);
        eprintln!("  {tag}: measuring for {seconds} s");
        watch(&mut [&mut sim, &mut ctl], Duration::from_secs_f64(seconds))?;
        Ok(cpu.finish())
    })();
    let st_ctl = ctl.stop(Duration::from_secs(5));
    let st_sim = sim.stop(Duration::from_secs(5));
    let u = r?;
    st_ctl?;
    st_sim?;
    let timer = |n: &str| rep.value(&format!("rt_1000hz_{n}")).map_or("?".into(), fmt_num);
    let (timer_cpu, timer_switches) = (timer("cpu_controller_pct"), timer("switches_per_step_controller"));
    if let Some(c) = u.pct[1] {
        rep.set(
            &format!("{tag}_cpu_controller_pct"),
            c,
            format!(
                "utime+stime over {seconds} s, trigger: sample (launch_scripts/realtime.sh's); simulator {} %; the timer run: {} %",
                u.pct[0].map_or("?".into(), fmt_num),
                timer_cpu
            ),
            extra(&[("sim_cpu_pct", json!(u.pct[0])), ("seconds", json!(seconds))]),
        );
    }
    if let Some(sw) = u.switches_per_s[1] {
        rep.set(
            &format!("{tag}_switches_per_step_controller"),
            sw / 1000.0,
            format!(
                "all threads of gimbal_controller, voluntary + involuntary, over {seconds} s, trigger: sample; the timer run: {timer_switches}"
            ),
            Map::new(),
        );
    }
    Ok(())
}

pub(crate) fn realtime_run(s: &Setup, rep: &mut Report, rate: f64, domain: u16) -> Result<(), String> {
    let tag = rt_name(rate);
    let (mut sim, mut ctl) = spawn_pair(s, &tag, rate, "timer", domain)?;
    let diag = DiagListener::start(domain);
    let started = Instant::now();
    watch(&mut [&mut sim, &mut ctl], Duration::from_secs(2))?;
    let cpu = CpuWindow::start(&[sim.pid(), ctl.pid()]);
    // Every rate has the bare timer beside it: its period and misses set the
    // controller's targets (what this machine's timer gives, not ours).
    let bare = BareTimer::start(rate)?;
    eprintln!("  {tag}: measuring for {} s", s.cli.rt_seconds);
    let watched = watch(&mut [&mut sim, &mut ctl], Duration::from_secs_f64(s.cli.rt_seconds));
    let bare = bare.finish();
    watched?;
    let bare = bare?;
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
    bare_timer_figures(rep, &tag, &bare, s.cli.rt_seconds, l.steps, period_us);
    if let Some(sw) = u.switches_per_s[1] {
        rep.set(
            &format!("{tag}_switches_per_step_controller"),
            sw / rate,
            format!("all threads of gimbal_controller, voluntary + involuntary, over {} s", s.cli.rt_seconds),
            Map::new(),
        );
    }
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
