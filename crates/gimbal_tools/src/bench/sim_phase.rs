//! Phase 2: the whole in-process paper experiment as a multiple of real time.

use std::hint::black_box;
use std::time::Instant;

use serde_json::json;

use crate::experiment::config::ExperimentConfig;
use crate::experiment::run_inprocess;
use gimbal_core::control::{ControllerConfig, ControllerKind};
use gimbal_runtime::realtime as sys;

use crate::bench::report::{Report, extra, fmt_num, pct, sorted};

pub(crate) fn sim_phase(rep: &mut Report) -> Result<(), String> {
    let cfg = ExperimentConfig::default();
    let simulated = cfg.protocol.duration_s * cfg.protocol.axes.len() as f64 * 2.0;
    let (mut walls, mut cpus, mut refs) = (Vec::new(), Vec::new(), Vec::new());
    let started = Instant::now();
    // Up to 7 repetitions (median), within about 20 s, each after the
    // reference chain of the compute phase timed for ~20 ms: the machine's
    // speed in these seconds, which on this shared VM moves by a third
    // within a minute (docs/performance.md).
    while walls.len() < 7 && (walls.is_empty() || started.elapsed().as_secs_f64() < 20.0) {
        refs.push(crate::bench::compute::reference_now_ns(100));
        let t0 = Instant::now();
        let c0 = sys::thread_cpu_ns();
        for kind in [ControllerKind::Fsmc, ControllerKind::Pi] {
            let config = ControllerConfig { kind, ..cfg.controller.clone() };
            let r = run_inprocess(&cfg.protocol, &cfg.plant, &config, &mut |_, _| {}).map_err(|e| e.to_string())?;
            black_box(&r);
        }
        let w = t0.elapsed().as_secs_f64();
        let c = (sys::thread_cpu_ns() - c0) as f64 / 1e9;
        eprintln!(
            "  in-process paper experiment: {w:.3} s wall ({c:.3} s on CPU) for {simulated} s simulated; reference chain {:.0} ns just before",
            refs[refs.len() - 1]
        );
        walls.push(w);
        cpus.push(c);
    }
    let w = sorted(walls);
    let med = pct(&w, 0.5);
    let cpu = pct(&sorted(cpus), 0.5);
    let reference = pct(&sorted(refs.clone()), 0.5);
    let steps = simulated * cfg.protocol.control_rate_hz;
    rep.set(
        "sim_speed_x",
        simulated / med,
        format!(
            "{simulated:.0} s simulated in {med:.3} s wall (median of {}, {:.3}-{:.3} s; {} x per CPU second); {:.0} control steps/s with {} RK4 substeps each; reference chain {reference:.0} ns in these seconds (compute_reference_ns is its median in phase 1)",
            w.len(),
            w[0],
            w[w.len() - 1],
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
            ("reference_ns", json!(reference)),
            ("runs_reference_ns", json!(refs)),
        ]),
    );
    Ok(())
}
