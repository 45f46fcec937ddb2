//! Phase 3: control steps per second over ROS 2 in lockstep, and the full demo.

use std::time::{Duration, Instant};

use serde_json::json;

use crate::bench::proc::{Capture, CpuUse, CpuWindow, Proc, lines_snapshot};
use crate::bench::report::{Report, extra, fmt_num};
use crate::bench::{Setup, watch};

pub(crate) struct ExpRun {
    /// From the first "running" progress line to exit, s.
    pub(crate) run_s: f64,
    /// The whole command, s.
    pub(crate) total_s: f64,
}

pub(crate) fn run_experiment(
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

pub(crate) fn lockstep_phase(s: &Setup, rep: &mut Report) -> Result<(), String> {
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
