//! Compute cost of the core: one controller step, one plant RK4 substep,
//! one whole 10 s experiment.

#![allow(clippy::unwrap_used)] // benchmark set-up on known-good values

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use gimbal_core::Axis;
use gimbal_core::control::{
    ControlInput, Controller, ControllerConfig, ControllerKind, Fsmc, FsmcParams, Pi, PiParams, Reference,
};
use gimbal_plant::{BaseMotion, Plant, PlantParams, PlantState};
use gimbal_tools::experiment::{Protocol, run_inprocess};
use nalgebra::Vector3;

fn input(k: u32) -> ControlInput {
    let x = f64::from(k % 100) * 1e-4;
    ControlInput {
        rate_rad_s: [x, -0.5 * x, 0.3 * x],
        reference: Reference { rate_rad_s: [0.01, 0.0, 0.0], angle_error_rad: None },
        freeze_adaptation: false,
        torque_map: None,
        joint_feedforward_nm: [0.0; 3],
    }
}

fn steps(c: &mut Criterion) {
    let mut fsmc = Fsmc::new(FsmcParams::default(), [1.0; 3]);
    let mut k = 0u32;
    c.bench_function("fsmc_step", |b| {
        b.iter(|| {
            k = k.wrapping_add(1);
            // The report is borrowed: black_box its address, so it is built.
            black_box(&fsmc.step(black_box(&input(k)), 1e-3));
        })
    });
    let mut pi = Pi::new(PiParams::default(), [1.0; 3]);
    c.bench_function("pi_step", |b| {
        b.iter(|| {
            k = k.wrapping_add(1);
            // The report is borrowed: black_box its address, so it is built.
            black_box(&pi.step(black_box(&input(k)), 1e-3));
        })
    });
    let plant = Plant::new(PlantParams::default()).unwrap();
    let base = BaseMotion::paper();
    let s = PlantState { q: Vector3::new(0.1, -0.2, 0.3), qd: Vector3::new(0.01, 0.02, -0.01) };
    let torque = Vector3::new(0.1, -0.05, 0.02);
    c.bench_function("plant_rk4_substep", |b| {
        b.iter(|| {
            let mut x = s;
            plant.step_rk4(&mut x, 0.5, 1e-4, black_box(&torque), &base).unwrap();
            black_box(x)
        })
    });
}

fn experiment(c: &mut Criterion) {
    let protocol = Protocol { axes: vec![Axis::Pitch], ..Protocol::default() };
    let plant = PlantParams::default();
    let mut g = c.benchmark_group("experiment");
    g.sample_size(10);
    g.bench_function("fsmc_pitch_10s_inprocess", |b| {
        let config = ControllerConfig { kind: ControllerKind::Fsmc, ..ControllerConfig::default() };
        b.iter(|| black_box(run_inprocess(&protocol, &plant, &config, &mut |_, _| {}).unwrap()))
    });
    g.finish();
}

criterion_group!(benches, steps, experiment);
criterion_main!(benches);
