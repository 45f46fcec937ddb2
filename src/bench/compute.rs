//! Phase 1: one FSMC step, one PI step, one plant RK4 substep (as the
//! simulator runs them: ten per control period, the joints' sin/cos carried), ns.

use std::hint::black_box;
use std::time::Instant;

use serde_json::json;

use crate::control::{ControlInput, Controller, Fsmc, FsmcParams, Pi, PiParams, Reference};
use crate::model::{BaseMotion, JointSinCos, Plant, PlantParams, PlantState};
use crate::rt as sys;

use super::Setup;
use super::report::{Report, extra, fmt_num, pct, sorted};

/// Per-call ns of `f`, timed in blocks of `block` calls for about
/// `budget_s`, and the share of the wall time this thread was on a CPU
/// (below 1: preempted by other load; the median over blocks resists that).
pub(crate) fn time_blocks(block: usize, budget_s: f64, mut f: impl FnMut(usize)) -> (Vec<f64>, f64) {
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

pub(crate) fn compute_inputs() -> Vec<ControlInput> {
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

pub(crate) fn compute_phase(s: &Setup, rep: &mut Report) -> Result<(), String> {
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
    // One control period as the simulator integrates it
    // (`Simulator::advance`): one sin_cos of the joints, then SUBSTEPS
    // substeps carrying it by angle addition; per substep.
    const SUBSTEPS: usize = 10;
    let ns = time_blocks(block, budget, |k| {
        let mut x = x0;
        let mut att = nalgebra::UnitQuaternion::identity();
        let mut sc = JointSinCos::of(&x);
        let t0 = (k & 1023) as f64 * 1e-3;
        for i in 0..SUBSTEPS {
            let t = t0 + i as f64 * 1e-4;
            if plant
                .step_rk4_carrying(&mut x, &mut att, &mut sc, black_box(t), black_box(1e-4), black_box(&torque), &base)
                .is_err()
            {
                bad += 1;
            }
        }
        black_box(&x);
    });
    let ns = (ns.0.into_iter().map(|v| v / SUBSTEPS as f64).collect(), ns.1);
    // The same substeps, each computing the joints' sin/cos afresh
    // (`Plant::step_rk4`): beside it, for comparison.
    let fresh = time_blocks(block, budget, |k| {
        let mut x = x0;
        let t0 = (k & 1023) as f64 * 1e-3;
        for i in 0..SUBSTEPS {
            let t = t0 + i as f64 * 1e-4;
            if plant.step_rk4(&mut x, black_box(t), black_box(1e-4), black_box(&torque), &base).is_err() {
                bad += 1;
            }
        }
        black_box(&x);
    });
    let fresh = (fresh.0.into_iter().map(|v| v / SUBSTEPS as f64).collect(), fresh.1);
    if bad > 0 {
        return Err(format!("RK4 substep failed ({bad} errors)"));
    }
    put(rep, "rk4_substep_fresh_ns", fresh);
    put(rep, "rk4_substep_ns", ns);
    Ok(())
}
