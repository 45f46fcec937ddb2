//! A reliable, KEEP_ALL stream between two RustDDS participants delivers
//! every sample while the machine is loaded: CPU hog threads beside the
//! pair, and a consumer that is descheduled now and then (as a loaded
//! machine does to it) so that samples pile up, received and acknowledged,
//! in the reader's cache before the application takes them.
//!
//! Run inside `launch_scripts/netns-run` (DDS stays on a private loopback).

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::collections::BTreeSet;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread;
use std::time::{Duration, Instant};

use rustdds::policy::{Durability, History, Reliability};
use rustdds::{DomainParticipant, QosPolicies, QosPolicyBuilder, TopicKind};
use serde::{Deserialize, Serialize};

/// The DDS domain of this test (60-69 are this test's).
const DOMAIN: u16 = 61;

/// One sample: its phase (0 = warm-up, 1 = counted) and sequence number.
#[derive(Debug, Clone, Serialize, Deserialize)]
struct Probe {
    phase: u8,
    seq: u32,
    /// About the size of a truth sample.
    pad: Vec<u8>,
}

fn reliable_keep_all() -> QosPolicies {
    QosPolicyBuilder::new()
        .reliability(Reliability::Reliable { max_blocking_time: rustdds::Duration::from_secs(1) })
        .history(History::KeepAll)
        .durability(Durability::Volatile)
        .build()
}

/// Busy threads that compete with the pair for the CPU until dropped.
struct CpuHogs {
    stop: Arc<AtomicBool>,
    threads: Vec<thread::JoinHandle<()>>,
}

impl CpuHogs {
    fn start(n: usize) -> CpuHogs {
        let stop = Arc::new(AtomicBool::new(false));
        let threads = (0..n)
            .map(|i| {
                let stop = stop.clone();
                thread::spawn(move || {
                    let mut x = i as u64 + 1;
                    while !stop.load(Ordering::Relaxed) {
                        for _ in 0..10_000 {
                            x = x.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1);
                        }
                        std::hint::black_box(x);
                    }
                })
            })
            .collect();
        CpuHogs { stop, threads }
    }
}

impl Drop for CpuHogs {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        for t in self.threads.drain(..) {
            let _ = t.join();
        }
    }
}

/// What the reader got of the counted samples.
#[derive(Debug)]
struct Outcome {
    sent: u32,
    received: BTreeSet<u32>,
    duplicates: u32,
    /// Warm-up samples written before the counted ones (the writer's RTPS
    /// sequence number of counted sample `k` is `warmups + 1 + k`).
    warmups: u32,
}

impl Outcome {
    fn missing(&self) -> Vec<u32> {
        (0..self.sent).filter(|s| !self.received.contains(s)).collect()
    }
}

/// `[1, 2, 3, 7]` as `"1..=3 7"`.
fn ranges(sns: &[u32]) -> String {
    let mut out: Vec<String> = Vec::new();
    let mut i = 0;
    while i < sns.len() {
        let mut j = i;
        while j + 1 < sns.len() && sns[j + 1] == sns[j] + 1 {
            j += 1;
        }
        out.push(if i == j { sns[i].to_string() } else { format!("{}..={}", sns[i], sns[j]) });
        i = j + 1;
    }
    out.join(" ")
}

/// Writes `n` counted samples at `rate_hz` from one participant to a reader
/// of another, the reader's consumer pausing `stall` every `stall_every`
/// samples, with `hogs` CPU hog threads running; waits up to `settle` after
/// the last write for the rest to arrive.
fn run(n: u32, rate_hz: f64, hogs: usize, stall_every: u32, stall: Duration, settle: Duration) -> Outcome {
    let topic_name = format!("reliable_loss_{}", std::process::id());
    let qos = reliable_keep_all();

    let pub_dp = DomainParticipant::new(DOMAIN).expect("writer participant");
    let sub_dp = DomainParticipant::new(DOMAIN).expect("reader participant");
    let pub_topic = pub_dp
        .create_topic(topic_name.clone(), "gimbal_fsmc::Probe".into(), &qos, TopicKind::NoKey)
        .unwrap();
    let sub_topic = sub_dp.create_topic(topic_name, "gimbal_fsmc::Probe".into(), &qos, TopicKind::NoKey).unwrap();
    let writer = pub_dp.create_publisher(&qos).unwrap().create_datawriter_no_key_cdr::<Probe>(&pub_topic, None).unwrap();
    let reader = sub_dp
        .create_subscriber(&qos)
        .unwrap()
        .create_simple_datareader_no_key::<Probe, rustdds::CDRDeserializerAdapter<Probe>>(&sub_topic, None)
        .unwrap();

    let warm = Arc::new(AtomicBool::new(false));
    let done = Arc::new(AtomicBool::new(false));
    let consumer = {
        let (warm, done) = (warm.clone(), done.clone());
        thread::spawn(move || {
            let mut received = BTreeSet::new();
            let mut duplicates = 0;
            let mut taken = 0u32;
            loop {
                match reader.try_take_one() {
                    Ok(Some(s)) => {
                        let p = s.into_value();
                        if p.phase == 0 {
                            warm.store(true, Ordering::Release);
                            continue;
                        }
                        if !received.insert(p.seq) {
                            duplicates += 1;
                        }
                        taken += 1;
                        if stall_every > 0 && taken.is_multiple_of(stall_every) {
                            thread::sleep(stall);
                        }
                    }
                    Ok(None) => {
                        if done.load(Ordering::Acquire) {
                            break;
                        }
                        thread::sleep(Duration::from_micros(200));
                    }
                    Err(e) => panic!("take: {e:?}"),
                }
            }
            (received, duplicates)
        })
    };

    // Warm-up: until the reader has one sample, both sides have matched.
    let t0 = Instant::now();
    let mut warmups = 0;
    while !warm.load(Ordering::Acquire) {
        assert!(t0.elapsed() < Duration::from_secs(20), "the reader never matched the writer");
        writer.write(Probe { phase: 0, seq: 0, pad: vec![0; 16] }, None).expect("warm-up write");
        warmups += 1;
        thread::sleep(Duration::from_millis(20));
    }

    let hogs = CpuHogs::start(hogs);
    let period = Duration::from_secs_f64(1.0 / rate_hz);
    let t_start = Instant::now();
    for seq in 0..n {
        let due = t_start + period * seq;
        if let Some(wait) = due.checked_duration_since(Instant::now()) {
            thread::sleep(wait);
        }
        let mut sample = Probe { phase: 1, seq, pad: vec![(seq % 251) as u8; 240] };
        // A reliable write blocks (up to max_blocking_time) when the writer's
        // window is full; it never drops. Retry a write that timed out.
        loop {
            match writer.write(sample, None) {
                Ok(()) => break,
                Err(rustdds::dds::WriteError::WouldBlock { data }) => sample = data,
                Err(e) => panic!("write {seq}: {e:?}"),
            }
        }
    }
    drop(hogs);
    // Every counted sample acknowledged by the reader, or the settle time over.
    let _ = writer.wait_for_acknowledgments(settle);
    thread::sleep(Duration::from_millis(500));
    done.store(true, Ordering::Release);
    let (received, duplicates) = consumer.join().unwrap();
    Outcome { sent: n, received, duplicates, warmups }
}

#[test]
fn a_reliable_keep_all_stream_delivers_every_sample_on_a_loaded_machine() {
    let t0 = Instant::now();
    let n = 3000;
    let o = run(n, 3000.0, 2, 500, Duration::from_millis(60), Duration::from_secs(10));
    let missing = o.missing();
    eprintln!(
        "reliable_loss: {} of {} received, {} missing ({}; RTPS SN = that + {}), {} duplicates, {:.1} s",
        o.received.len(),
        o.sent,
        missing.len(),
        ranges(&missing),
        o.warmups + 1,
        o.duplicates,
        t0.elapsed().as_secs_f64()
    );
    assert_eq!(o.duplicates, 0, "a sample delivered twice");
    assert!(missing.is_empty(), "{} of {n} samples never delivered: {}", missing.len(), ranges(&missing));
}
