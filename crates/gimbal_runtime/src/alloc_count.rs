//! Counting the process's heap allocations, for the bench's
//! allocations-per-step figure.
//!
//! The node binaries use [`Counting`] as their global allocator: the system
//! allocator, plus one atomic increment per allocation (`alloc`,
//! `alloc_zeroed`, `realloc`) while counting is on. It is on only when the
//! environment says `GIMBAL_COUNT_ALLOCS=1` at start-up ([`enable_from_env`]);
//! off, each allocation costs one relaxed load and a branch more. The
//! controller then reports `allocations` and `allocations_per_step` in
//! `/diagnostics`; the simulator logs its count at exit.
//!
//! With `realtime.rs`, the crate's only `unsafe`: a global allocator is an
//! `unsafe` trait, and each method forwards to `System` unchanged.
#![allow(unsafe_code)]

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};

/// The environment variable that turns counting on (`1`).
pub const ENV: &str = "GIMBAL_COUNT_ALLOCS";

static ENABLED: AtomicBool = AtomicBool::new(false);
static COUNT: AtomicU64 = AtomicU64::new(0);

/// The system allocator, counting allocations while counting is on.
#[derive(Debug, Clone, Copy, Default)]
pub struct Counting;

#[inline]
fn note() {
    if ENABLED.load(Ordering::Relaxed) {
        COUNT.fetch_add(1, Ordering::Relaxed);
    }
}

// SAFETY: every call is forwarded to `System` with its arguments unchanged;
// the counter neither allocates nor touches the memory.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        note();
        // SAFETY: the caller's contract, forwarded.
        unsafe { System.alloc(layout) }
    }

    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        note();
        // SAFETY: the caller's contract, forwarded.
        unsafe { System.alloc_zeroed(layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        note();
        // SAFETY: the caller's contract, forwarded.
        unsafe { System.realloc(ptr, layout, new_size) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: the caller's contract, forwarded.
        unsafe { System.dealloc(ptr, layout) }
    }
}

/// Turns counting on when `GIMBAL_COUNT_ALLOCS=1`; returns whether it is on.
/// Any other value is an error naming it (counting stays off).
///
/// # Errors
/// `GIMBAL_COUNT_ALLOCS` set to something other than `0` or `1`.
pub fn enable_from_env() -> Result<bool, String> {
    let on = match std::env::var(ENV) {
        Err(std::env::VarError::NotPresent) => false,
        Ok(v) if v == "0" || v.is_empty() => false,
        Ok(v) if v == "1" => true,
        Ok(v) => return Err(format!("{ENV}={v:?}: must be 1 (count allocations) or 0")),
        Err(std::env::VarError::NotUnicode(v)) => return Err(format!("{ENV}={v:?}: must be 1 or 0")),
    };
    ENABLED.store(on, Ordering::Relaxed);
    Ok(on)
}

/// Allocations so far (since counting was turned on), or `None` when off.
#[must_use]
pub fn count() -> Option<u64> {
    ENABLED.load(Ordering::Relaxed).then(|| COUNT.load(Ordering::Relaxed))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_through_the_allocator_only_when_on() {
        let a = Counting;
        let layout = Layout::from_size_align(64, 8).unwrap();
        ENABLED.store(false, Ordering::Relaxed);
        let before = COUNT.load(Ordering::Relaxed);
        // SAFETY: a valid non-zero layout; freed with the same layout.
        unsafe { a.dealloc(a.alloc(layout), layout) };
        assert_eq!(COUNT.load(Ordering::Relaxed), before, "counted while off");
        assert_eq!(count(), None);
        ENABLED.store(true, Ordering::Relaxed);
        // SAFETY: as above; realloc to a larger size of the same alignment.
        unsafe {
            let p = a.alloc_zeroed(layout);
            let q = a.realloc(p, layout, 128);
            a.dealloc(q, Layout::from_size_align(128, 8).unwrap());
        }
        let n = count().unwrap();
        ENABLED.store(false, Ordering::Relaxed);
        assert!(n >= before + 2, "alloc_zeroed and realloc: {before} -> {n}");
    }
}
