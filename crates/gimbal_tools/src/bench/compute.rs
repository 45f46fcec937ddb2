//! Phase 1: one FSMC step, one PI step, one plant RK4 substep (as the
//! simulator runs them: ten per control period, the joints' sin/cos carried), ns.

use std::hint::black_box;
use std::time::Instant;

use serde_json::json;

use gimbal_core::control::{ControlInput, Controller, Fsmc, FsmcParams, Pi, PiParams, Reference};
use gimbal_plant::{BaseMotion, JointSinCos, Plant, PlantParams, PlantState};
use gimbal_runtime::realtime as sys;

use crate::bench::Setup;
use crate::bench::report::{Report, extra, fmt_num, pct, sorted};

/// Rounds the compute figures are timed in: each round times every figure
/// for `budget / ROUNDS` in turn, so a slow minute of this shared VM falls
/// on all of them alike instead of on whichever ran then.
const ROUNDS: usize = 6;

/// Per-call ns of each of `fs`, timed in blocks of `block` calls, the
/// figures taking turns in [`ROUNDS`] rounds of about `budget_s / ROUNDS`
/// each (after a warm-up of a tenth of that: caches, branch predictors,
/// CPU frequency), and for each the share of its wall time this thread
/// was on a CPU (below 1: preempted by other load; the median over blocks
/// resists that).
pub(crate) fn time_interleaved(block: usize, budget_s: f64, fs: &mut [&mut dyn FnMut(usize)]) -> Vec<(Vec<f64>, f64)> {
    let block = block.max(1);
    let slice = budget_s / ROUNDS as f64;
    let mut out: Vec<(Vec<f64>, i64, f64)> = fs.iter().map(|_| (Vec::new(), 0, 0.0)).collect();
    let mut k = 0usize;
    for _ in 0..ROUNDS {
        for (f, o) in fs.iter_mut().zip(out.iter_mut()) {
            let warm = Instant::now();
            while warm.elapsed().as_secs_f64() < 0.1 * slice {
                for _ in 0..block {
                    f(k);
                    k = k.wrapping_add(1);
                }
            }
            let start = Instant::now();
            let cpu0 = sys::thread_cpu_ns();
            while start.elapsed().as_secs_f64() < slice && o.0.len() < 200_000 {
                let t0 = Instant::now();
                for _ in 0..block {
                    f(k);
                    k = k.wrapping_add(1);
                }
                o.0.push(t0.elapsed().as_nanos() as f64 / block as f64);
            }
            o.1 += sys::thread_cpu_ns() - cpu0;
            o.2 += start.elapsed().as_nanos() as f64;
        }
    }
    out.into_iter().map(|(v, cpu, wall)| (v, cpu as f64 / wall.max(1.0))).collect()
}

/// The machine's speed in this run: a fixed chain of 1000 dependent
/// multiply-adds (no memory, no branch, no call), timed in the same rounds
/// as the figures. It takes the same time on the same CPU in every build; when
/// it is slow the host gave this VM less (docs/performance.md).
pub(crate) fn reference_chain(seed: f64) -> f64 {
    let mut x = seed;
    for _ in 0..1000 {
        x = x * 0.999_999_9 + 1e-9;
    }
    x
}

/// The median time of one [`reference_chain`], ns, over `blocks` blocks of
/// 100 chains timed now: the machine's speed in these milliseconds.
pub(crate) fn reference_now_ns(blocks: usize) -> f64 {
    let mut per_chain: Vec<f64> = (0..blocks)
        .map(|b| {
            let t0 = std::time::Instant::now();
            for k in 0..100 {
                black_box(reference_chain(black_box(1.0 + ((b + k) & 7) as f64)));
            }
            t0.elapsed().as_nanos() as f64 / 100.0
        })
        .collect();
    per_chain.sort_by(f64::total_cmp);
    per_chain.get(per_chain.len() / 2).copied().unwrap_or(f64::NAN)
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
                joint_feedforward_nm: [0.0; 3],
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

    // The report is the controller's own, borrowed: black_box its address,
    // so it is built (and nothing of this harness is copied).
    let mut fsmc = Fsmc::new(FsmcParams::default(), [1.0; 3]);
    let mut pi = Pi::new(PiParams::default(), [1.0; 3]);
    let (mut bad_fsmc, mut bad_pi, mut bad_rk4) = (0u64, 0u64, 0u64);
    let plant = Plant::new(PlantParams::default()).map_err(|e| e.to_string())?;
    let base = BaseMotion::paper();
    let x0 = PlantState { q: nalgebra::Vector3::new(0.1, -0.2, 0.3), qd: nalgebra::Vector3::new(0.01, 0.02, -0.01) };
    let torque = nalgebra::Vector3::new(0.1, -0.05, 0.02);
    // One control period as the simulator integrates it
    // (`Simulator::advance`): one sin_cos of the joints, then SUBSTEPS
    // substeps carrying it by angle addition; per substep.
    const SUBSTEPS: usize = 10;
    let mut fsmc_step = |k: usize| {
        let r = fsmc.step(black_box(&inputs[k & 1023]), black_box(dt));
        bad_fsmc += u64::from(r.is_err());
        black_box(&r);
    };
    let mut pi_step = |k: usize| {
        let r = pi.step(black_box(&inputs[k & 1023]), black_box(dt));
        bad_pi += u64::from(r.is_err());
        black_box(&r);
    };
    let mut bad_carried = 0u64;
    let mut rk4_period = |k: usize| {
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
                bad_carried += 1;
            }
        }
        black_box(&x);
    };
    // The same substeps, each computing the joints' sin/cos afresh
    // (`Plant::step_rk4`): beside it, for comparison.
    let mut rk4_fresh = |k: usize| {
        let mut x = x0;
        let t0 = (k & 1023) as f64 * 1e-3;
        for i in 0..SUBSTEPS {
            let t = t0 + i as f64 * 1e-4;
            if plant.step_rk4(&mut x, black_box(t), black_box(1e-4), black_box(&torque), &base).is_err() {
                bad_rk4 += 1;
            }
        }
        black_box(&x);
    };
    let mut reference = |k: usize| {
        black_box(reference_chain(black_box(1.0 + (k & 7) as f64)));
    };
    let mut timed = time_interleaved(
        block,
        budget,
        &mut [&mut fsmc_step, &mut pi_step, &mut rk4_period, &mut rk4_fresh, &mut reference],
    )
    .into_iter();
    let mut next = || timed.next().unwrap_or_default();
    let (fsmc_ns, pi_ns, period_ns, fresh_ns, reference_ns) = (next(), next(), next(), next(), next());
    if bad_fsmc > 0 || !fsmc.sigma().iter().all(|x| x.is_finite()) {
        return Err(format!("FSMC step failed ({bad_fsmc} errors, σ = {:?})", fsmc.sigma()));
    }
    if bad_pi > 0 {
        return Err(format!("PI step failed ({bad_pi} errors)"));
    }
    if bad_rk4 + bad_carried > 0 {
        return Err(format!("RK4 substep failed ({} errors)", bad_rk4 + bad_carried));
    }
    let per_substep = |(v, share): (Vec<f64>, f64)| (v.into_iter().map(|x| x / SUBSTEPS as f64).collect(), share);
    put(rep, "fsmc_step_ns", fsmc_ns);
    put(rep, "pi_step_ns", pi_ns);
    put(rep, "rk4_substep_fresh_ns", per_substep(fresh_ns));
    put(rep, "rk4_substep_ns", per_substep(period_ns));
    put(rep, "compute_reference_ns", reference_ns);
    Ok(())
}
