//! The control step allocates nothing: a counting global allocator around
//! what the control thread runs per step (input handling, the step of
//! either controller in both triggers, the output channel), first on the
//! runtime alone, then on the node's real control thread body
//! (`control_loop`: its input queue, timer or sample loop, staleness checks
//! and output hand-off) driven through its channels.

#![allow(clippy::unwrap_used, clippy::expect_used)]
// A counting allocator must implement the unsafe GlobalAlloc trait.
#![allow(unsafe_code)]

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use gimbal_core::control::ControllerKind;
use gimbal_ros::controller_node::ControllerNodeParams;
use gimbal_ros::controller_node::test_support::ControlThread;
use gimbal_runtime::controller::Trigger;
use gimbal_runtime::{ControllerParams, ControllerRuntime};

struct Counting;

thread_local! {
    // Per thread: the test harness's own threads may allocate meanwhile.
    static ALLOCATIONS: Cell<u64> = const { Cell::new(0) };
    // Set on the control thread under test.
    static IS_CONTROL_THREAD: Cell<bool> = const { Cell::new(false) };
}

/// Counting on the control thread is on (after its warm-up).
static ARMED: AtomicBool = AtomicBool::new(false);
/// Allocations on the control thread while armed.
static CONTROL_THREAD_ALLOCATIONS: AtomicU64 = AtomicU64::new(0);

fn count() {
    let _ = ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
    if ARMED.load(Ordering::SeqCst) && IS_CONTROL_THREAD.try_with(Cell::get).unwrap_or(false) {
        CONTROL_THREAD_ALLOCATIONS.fetch_add(1, Ordering::SeqCst);
    }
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
            let mut p =
                ControllerParams { trigger, setpoint_sync: trigger == Trigger::Sample, ..ControllerParams::default() };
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

fn wall_ns() -> i64 {
    SystemTime::now().duration_since(UNIX_EPOCH).map_or(0, |d| d.as_nanos() as i64)
}

#[test]
fn the_control_thread_body_does_not_allocate() {
    for kind in [ControllerKind::Fsmc, ControllerKind::Pi] {
        for trigger in [Trigger::Timer, Trigger::Sample] {
            let mut p = ControllerParams {
                trigger,
                rate_hz: 2000.0,
                // Not lockstep: the wall-clock staleness check between samples runs.
                setpoint_sync: false,
                ..ControllerParams::default()
            };
            p.control.kind = kind;
            // Armed from the start: the counter must see the thread's
            // start-up allocations (the channel's first blocking receive).
            CONTROL_THREAD_ALLOCATIONS.store(0, Ordering::SeqCst);
            ARMED.store(true, Ordering::SeqCst);
            let ct = ControlThread::spawn(ControllerNodeParams::around(p), 1 << 16, || {
                IS_CONTROL_THREAD.with(|c| c.set(true))
            })
            .unwrap();
            let feed = |k: i64| {
                let t = wall_ns();
                let w = 0.01 * ((k % 100) as f64 - 50.0) / 50.0;
                ct.rate_setpoint(t, [0.0, 0.05, 0.0], t);
                ct.joints(t, [0.1, 0.0, -0.1], [0.0; 3], t);
                ct.imu(t, [w, -w, 0.5 * w], t);
                t
            };
            // Runs the thread for `d`: one sample every 0.5 ms, outputs drained.
            let run = |d: Duration, k0: i64| -> u64 {
                let (t0, mut k, mut outputs) = (Instant::now(), k0, 0u64);
                while t0.elapsed() < d {
                    let t = feed(k);
                    k += 1;
                    if trigger == Trigger::Sample {
                        let (stamp, _, _) = ct.next_output(Duration::from_secs(1)).expect("an output per sample");
                        assert_eq!(stamp, t);
                        outputs += 1;
                    }
                    std::thread::sleep(Duration::from_micros(500));
                    while ct.next_output(Duration::ZERO).is_some() {
                        outputs += 1;
                    }
                }
                outputs
            };
            run(Duration::from_millis(300), 0); // warm-up
            ARMED.store(false, Ordering::SeqCst);
            let at_start = CONTROL_THREAD_ALLOCATIONS.swap(0, Ordering::SeqCst);
            if trigger == Trigger::Sample {
                assert!(at_start >= 1, "the counter sees the control thread's allocations");
            }
            ARMED.store(true, Ordering::SeqCst);
            let outputs = run(Duration::from_secs(1), 1_000_000);
            // An IMU that stops: the stale path (zero effort) runs too.
            std::thread::sleep(Duration::from_millis(150));
            ARMED.store(false, Ordering::SeqCst);
            let n = CONTROL_THREAD_ALLOCATIONS.load(Ordering::SeqCst);
            let mut stale = 0;
            while let Some((_, effort, _)) = ct.next_output(Duration::ZERO) {
                stale += u32::from(effort == [0.0; 3]);
            }
            assert!(outputs > 500, "{kind} / {trigger}: only {outputs} outputs in 1 s");
            assert!(stale >= 1, "{kind} / {trigger}: no zero-effort output after the IMU stopped");
            assert_eq!(
                n, 0,
                "{kind} with trigger {trigger}: {n} allocations on the control thread over {outputs} steps"
            );
        }
    }
}
