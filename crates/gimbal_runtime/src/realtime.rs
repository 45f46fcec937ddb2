//! Precise periodic waiting for the control thread, on Linux's monotonic
//! clock with absolute deadlines (`clock_nanosleep(TIMER_ABSTIME)`), so a
//! late wake-up does not shift later deadlines. tokio's timers have
//! millisecond granularity and cannot hold a 1 kHz loop.
//!
//! Also the optional real-time set-up: timer slack, `SCHED_FIFO`,
//! `mlockall`. Each is best effort: a refusal (no privilege) is reported to
//! the caller, who logs a warning and carries on.
//!
//! With `alloc_count.rs`, the crate's only `unsafe`: plain libc calls with valid arguments.
#![allow(unsafe_code)]

/// A monotonic instant, ns.
#[must_use]
pub fn monotonic_ns() -> i64 {
    let mut ts = libc::timespec { tv_sec: 0, tv_nsec: 0 };
    // SAFETY: `ts` is a valid, writable timespec; CLOCK_MONOTONIC always exists on Linux.
    unsafe {
        libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut ts);
    }
    ts.tv_sec * 1_000_000_000 + ts.tv_nsec
}

/// Sleeps until the monotonic instant `deadline_ns` (absolute), resuming
/// after signals. Returns at once if the deadline has passed.
pub fn sleep_until_ns(deadline_ns: i64) {
    let ts = libc::timespec { tv_sec: deadline_ns / 1_000_000_000, tv_nsec: deadline_ns % 1_000_000_000 };
    loop {
        // SAFETY: `ts` is a valid timespec; the remaining-time pointer may be null with TIMER_ABSTIME.
        let r = unsafe { libc::clock_nanosleep(libc::CLOCK_MONOTONIC, libc::TIMER_ABSTIME, &ts, std::ptr::null_mut()) };
        if r != libc::EINTR {
            return;
        }
    }
}

/// Sets this thread's timer slack to 1 ns (default 50 µs), so wake-ups are
/// on time. Returns whether the kernel accepted it.
pub fn minimize_timer_slack() -> bool {
    // SAFETY: PR_SET_TIMERSLACK takes one integer argument.
    unsafe { libc::prctl(libc::PR_SET_TIMERSLACK, 1 as libc::c_ulong, 0, 0, 0) == 0 }
}

/// Makes this thread `SCHED_FIFO` at `priority` (1..=99).
///
/// # Errors
/// The OS error (usually EPERM without CAP_SYS_NICE or an rtprio limit).
pub fn set_fifo_priority(priority: i32) -> Result<(), std::io::Error> {
    let param = libc::sched_param { sched_priority: priority };
    // SAFETY: `param` is a valid sched_param; 0 means the calling thread.
    let r = unsafe { libc::sched_setscheduler(0, libc::SCHED_FIFO, &param) };
    if r == 0 { Ok(()) } else { Err(std::io::Error::last_os_error()) }
}

/// Locks current and future pages in RAM (no page faults in the loop).
///
/// # Errors
/// The OS error (usually EPERM or ENOMEM under RLIMIT_MEMLOCK).
pub fn lock_memory() -> Result<(), std::io::Error> {
    // SAFETY: mlockall takes flags only.
    let r = unsafe { libc::mlockall(libc::MCL_CURRENT | libc::MCL_FUTURE) };
    if r == 0 { Ok(()) } else { Err(std::io::Error::last_os_error()) }
}

/// Periodic deadlines: [`Ticker::wait`] sleeps until the next one and reports how
/// late the wake-up was.
#[derive(Debug, Clone)]
pub struct Ticker {
    period_ns: i64,
    next_ns: i64,
}

impl Ticker {
    /// First deadline one period from now.
    #[must_use]
    pub fn new(period_ns: i64) -> Self {
        let period_ns = period_ns.max(1);
        Self { period_ns, next_ns: monotonic_ns() + period_ns }
    }

    /// Sleeps until the next deadline; returns (wake-up instant, lateness),
    /// ns. When more than one period late, skips the deadlines already
    /// passed (they count as missed: the caller sees the lateness).
    pub fn wait(&mut self) -> (i64, i64) {
        sleep_until_ns(self.next_ns);
        let now = monotonic_ns();
        let late = now - self.next_ns;
        self.next_ns += self.period_ns;
        if now >= self.next_ns {
            let behind = (now - self.next_ns) / self.period_ns + 1;
            self.next_ns += behind * self.period_ns;
        }
        (now, late)
    }
}

/// Sends signal `sig` to process `pid`; whether it was delivered.
pub fn signal(pid: u32, sig: i32) -> bool {
    let Ok(pid) = libc::pid_t::try_from(pid) else { return false };
    // SAFETY: kill(2) takes a pid and a signal number; an invalid one is an error, not UB.
    unsafe { libc::kill(pid, sig) == 0 }
}

/// Reaps child `pid` if it has exited, without blocking (for an interrupt
/// path that has no `std::process::Child`); true also if it is not ours.
pub fn reaped(pid: u32) -> bool {
    let Ok(pid) = libc::pid_t::try_from(pid) else { return true };
    let mut status = 0;
    // SAFETY: waitpid(2) with a valid status pointer, non-blocking.
    let r = unsafe { libc::waitpid(pid, &mut status, libc::WNOHANG) };
    r == pid || r < 0
}

/// CPU time of the calling thread, ns.
#[must_use]
pub fn thread_cpu_ns() -> i64 {
    let mut ts = libc::timespec { tv_sec: 0, tv_nsec: 0 };
    // SAFETY: a valid, writable timespec; CLOCK_THREAD_CPUTIME_ID always exists on Linux.
    unsafe {
        libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts);
    }
    ts.tv_sec * 1_000_000_000 + ts.tv_nsec
}

/// Clock ticks per second of `/proc/<pid>/stat` (usually 100).
#[must_use]
pub fn clock_ticks_per_s() -> f64 {
    // SAFETY: sysconf(3) takes a constant and has no memory effects.
    let t = unsafe { libc::sysconf(libc::_SC_CLK_TCK) };
    if t > 0 { t as f64 } else { 100.0 }
}

/// The child started by `cmd` gets SIGTERM when the thread that spawned it
/// ends (spawned from the main thread: when this process dies, even by SIGKILL).
pub fn die_with_parent(cmd: &mut std::process::Command) {
    use std::os::unix::process::CommandExt;
    // SAFETY: the closure runs between fork and exec and only makes one
    // async-signal-safe syscall (prctl) with constant arguments.
    unsafe {
        cmd.pre_exec(|| {
            libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGTERM as libc::c_ulong, 0, 0, 0);
            Ok(())
        });
    }
}

/// glibc malloc arenas for a long-running node: at most this many.
pub const MALLOC_ARENAS: i32 = 2;

/// Caps glibc's malloc arenas at [`MALLOC_ARENAS`] unless the user set
/// `MALLOC_ARENA_MAX` (which then wins). By default glibc gives threads up
/// to 8 arenas per core and keeps what each has grown to: in a 30-minute
/// two-host soak the controller's live heap was flat (heaptrack: the same
/// per-minute peak from minute 1 to 31) while its RSS stepped by 2.3 MiB
/// in per-thread arenas (smaps); with two arenas the growth over the last
/// 20 minutes was 0.5 MiB. The control thread does not allocate per step,
/// so sharing arenas costs it nothing. Returns whether the cap was set.
pub fn cap_malloc_arenas() -> bool {
    if std::env::var_os("MALLOC_ARENA_MAX").is_some() {
        return false;
    }
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    {
        // SAFETY: mallopt only reads its two integer arguments.
        unsafe { libc::mallopt(libc::M_ARENA_MAX, MALLOC_ARENAS) == 1 }
    }
    #[cfg(not(all(target_os = "linux", target_env = "gnu")))]
    {
        false
    }
}

/// Pre-faults the process's malloc heap for a node whose memory is locked
/// (`mlockall`): one arena (unless `MALLOC_ARENA_MAX` is set), never
/// trimmed, allocations under 1 MiB from it, and `mib` MiB of it touched
/// at start-up and freed again, so the heap is resident from the start.
/// Returns the MiB touched (0 off Linux/glibc or for `mib` 0).
///
/// Why: with memory locked, every page the heap grows to stays resident
/// (glibc cannot give interior pages back: `MADV_DONTNEED` fails on locked
/// pages), so the resident size is the heap's high-water mark. Under load
/// (a starved machine, a lossy link) the middleware's transient buffers
/// (receive chunks, unacknowledged samples) peak higher now and then, and
/// each new peak grew a glibc arena in a step that stayed: +0.75 MiB and
/// +1.5 MiB at minutes 13 and 26 of a 30-minute starved soak, where the
/// live heap swung between 11 and 27 MiB (heaptrack). A pre-faulted heap
/// larger than those peaks takes them without growing, and the loop takes
/// no page fault when it does (the RT practice for `mlockall`ed processes).
/// One arena, so the pre-faulted heap is the one every thread uses; small
/// allocations come from glibc's per-thread caches without its lock, and
/// the control thread allocates nothing per step.
pub fn prefault_heap(mib: usize) -> usize {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    {
        if mib == 0 {
            return 0;
        }
        const BLOCK: usize = 64 * 1024;
        // SAFETY: mallopt only reads its two integer arguments.
        unsafe {
            if std::env::var_os("MALLOC_ARENA_MAX").is_none() {
                libc::mallopt(libc::M_ARENA_MAX, 1);
            }
            libc::mallopt(libc::M_TRIM_THRESHOLD, i32::MAX);
            libc::mallopt(libc::M_MMAP_THRESHOLD, 1024 * 1024);
        }
        let blocks = mib * 1024 * 1024 / BLOCK;
        let mut held: Vec<Vec<u8>> = Vec::with_capacity(blocks);
        for _ in 0..blocks {
            let mut b = Vec::<u8>::with_capacity(BLOCK);
            let p = b.as_mut_ptr();
            for off in (0..BLOCK).step_by(4096) {
                // SAFETY: `off < BLOCK`, within the allocation; volatile so
                // the touch is not optimised away.
                unsafe { std::ptr::write_volatile(p.add(off), 0) };
            }
            held.push(b);
        }
        drop(held);
        mib
    }
    #[cfg(not(all(target_os = "linux", target_env = "gnu")))]
    {
        let _ = mib;
        0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn monotonic_clock_advances() {
        let a = monotonic_ns();
        sleep_until_ns(a + 1_000_000);
        assert!(monotonic_ns() - a >= 1_000_000);
    }

    #[test]
    fn ticker_never_wakes_before_its_deadline() {
        let mut t = Ticker::new(500_000);
        for _ in 0..20 {
            let (_, late) = t.wait();
            assert!(late >= 0);
        }
    }
}
