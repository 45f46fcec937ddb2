//! The control step allocates nothing: a counting global allocator around
//! what the control thread runs per step (input handling, the step of
//! either controller in both triggers, the output channel).

#![allow(clippy::unwrap_used, clippy::expect_used)]
// A counting allocator must implement the unsafe GlobalAlloc trait.
#![allow(unsafe_code)]

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use gimbal_fsmc::control::ControllerKind;
use gimbal_fsmc::runtime::controller::Trigger;
use gimbal_fsmc::runtime::{ControllerNodeParams, ControllerRuntime};

struct Counting;

thread_local! {
    // Per thread: the test harness's own threads may allocate meanwhile.
    static ALLOCATIONS: Cell<u64> = const { Cell::new(0) };
}

fn count() {
    let _ = ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
}

// SAFETY: forwards to the system allocator unchanged; only counts.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count();
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count();
        // SAFETY: same contract as the caller's.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn allocations_during(f: impl FnOnce()) -> u64 {
    let before = ALLOCATIONS.with(Cell::get);
    f();
    ALLOCATIONS.with(Cell::get) - before
}

#[test]
fn control_steps_do_not_allocate() {
    // The counter sees allocations at all.
    assert!(allocations_during(|| drop(std::hint::black_box(vec![1u8; 64]))) >= 1);
    for kind in [ControllerKind::Fsmc, ControllerKind::Pi] {
        for trigger in [Trigger::Timer, Trigger::Sample] {
            let mut p = ControllerNodeParams {
                trigger,
                setpoint_sync: trigger == Trigger::Sample,
                ..ControllerNodeParams::default()
            };
            p.control.kind = kind;
            let mut rt = ControllerRuntime::new(p).unwrap();
            let (tx, rx) = crossbeam_channel::bounded::<[f64; 3]>(16);
            let step = |rt: &mut ControllerRuntime, k: i64| {
                let t = k * 1_000_000;
                let w = 0.01 * ((k % 100) as f64 - 50.0) / 50.0;
                rt.on_rate_setpoint(t, [0.0, 0.05, 0.0], t).unwrap();
                rt.on_joint_arrays(t, [0.1, 0.0, -0.1], [0.0; 3], t).unwrap();
                rt.on_imu(t, [w, -w, 0.5 * w], t).unwrap();
                let out = match trigger {
                    Trigger::Timer => rt.step_timer(t),
                    Trigger::Sample => rt.step_sample().unwrap(),
                };
                tx.try_send(out.effort_nm).unwrap();
                rx.try_recv().unwrap();
            };
            for k in 0..100 {
                step(&mut rt, k); // warm-up
            }
            let n = allocations_during(|| {
                for k in 100..10_100 {
                    step(&mut rt, k);
                }
            });
            assert_eq!(n, 0, "{kind} with trigger {trigger}: {n} allocations in 10 000 steps");
        }
    }
}
