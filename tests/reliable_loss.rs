//! A reliable, KEEP_ALL stream between two RustDDS participants delivers
//! every sample on a loaded machine, as `gimbal_sim`'s `~/truth` to
//! `gimbal_experiment` must: CPU hog threads beside the pair, a consumer
//! that is descheduled now and then (samples pile up in the reading
//! participant, received and acknowledged, before the application takes
//! them), and, inside a private network namespace, nftables packet loss on
//! the loopback (lost DATA and ACKNACKs, repaired by the reliable protocol).
//!
//! Run inside `launch_scripts/netns-run` (DDS stays on a private loopback;
//! the loss rule is only ever added in a private namespace).

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::collections::BTreeSet;
use std::process::{Command, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, MutexGuard, PoisonError};
use std::thread;
use std::time::{Duration, Instant};

use rustdds::policy::{Durability, History, Reliability};
use rustdds::{DomainParticipant, QosPolicies, QosPolicyBuilder, TopicKind};
use serde::{Deserialize, Serialize};

/// One scenario at a time: each loads the whole machine, and the loss rule
/// applies to the whole namespace.
static SERIAL: Mutex<()> = Mutex::new(());

fn serial() -> MutexGuard<'static, ()> {
    SERIAL.lock().unwrap_or_else(PoisonError::into_inner)
}

/// One sample: its phase (0 = warm-up, 1 = counted) and sequence number.
#[derive(Debug, Clone, Serialize, Deserialize)]
struct Probe {
    phase: u8,
    seq: u32,
    /// About the size of a truth sample.
    pad: Vec<u8>,
}

/// The QoS of `~/truth` on both sides: reliable, KEEP_ALL, volatile, no
/// resource limits (as ros2-client builds it).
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

/// The nftables table of the loss rule.
const LOSS_TABLE: &str = "reliable_loss_test";

/// Drops `pct` % of the UDP datagrams sent on the loopback while alive
/// (removed on drop).
struct LoopbackLoss;

impl LoopbackLoss {
    /// The rule, or why it cannot be added here: only in a private network
    /// namespace (never the machine's own loopback), as root, with nft.
    fn add(pct: u32) -> Result<LoopbackLoss, String> {
        // netns-run's namespace has the loopback and nothing else.
        let dev = std::fs::read_to_string("/proc/self/net/dev").map_err(|e| format!("/proc/self/net/dev: {e}"))?;
        let interfaces: Vec<&str> = dev.lines().skip(2).filter_map(|l| l.split(':').next()).map(str::trim).collect();
        if interfaces != ["lo"] || std::env::var("NETNS_RUN_INSIDE").as_deref() != Ok("1") {
            return Err(format!(
                "not inside launch_scripts/netns-run's private network namespace (interfaces {interfaces:?})"
            ));
        }
        let rules = format!(
            "table inet {LOSS_TABLE} {{\n  chain output {{\n    type filter hook output priority 0; policy accept;\n    \
             oifname \"lo\" meta l4proto udp numgen random mod 100 < {pct} counter drop\n  }}\n}}\n"
        );
        let mut child = Command::new("nft")
            .args(["-f", "-"])
            .stdin(Stdio::piped())
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .map_err(|e| format!("nft: {e}"))?;
        std::io::Write::write_all(&mut child.stdin.take().unwrap(), rules.as_bytes()).map_err(|e| e.to_string())?;
        let out = child.wait_with_output().map_err(|e| e.to_string())?;
        if !out.status.success() {
            return Err(format!("nft: {}", String::from_utf8_lossy(&out.stderr).trim()));
        }
        Ok(LoopbackLoss)
    }

    /// Datagrams the rule has dropped so far.
    fn dropped(&self) -> u64 {
        let out = Command::new("nft").args(["list", "table", "inet", LOSS_TABLE]).output().unwrap();
        let text = String::from_utf8_lossy(&out.stdout);
        text.split_whitespace().skip_while(|w| *w != "packets").nth(1).and_then(|n| n.parse().ok()).unwrap_or(0)
    }
}

impl Drop for LoopbackLoss {
    fn drop(&mut self) {
        let _ = Command::new("nft").args(["delete", "table", "inet", LOSS_TABLE]).status();
    }
}

/// How a run loads the pair.
struct Load {
    /// DDS domain (one per scenario, used by no other test).
    domain: u16,
    /// Counted samples.
    n: u32,
    /// Write rate.
    rate_hz: f64,
    /// CPU hog threads beside the pair.
    hogs: usize,
    /// The consumer pauses `stall` after every `stall_every` samples taken (0: never).
    stall_every: u32,
    stall: Duration,
    /// Longest wait, after the last write, for the rest.
    settle: Duration,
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
    /// Whether the writer saw every sample acknowledged within the settle time.
    acked: bool,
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

/// Writes `load.n` counted samples from one participant to a reader of
/// another, under `load`.
fn run(load: &Load) -> Outcome {
    let topic_name = format!("reliable_loss_{}_{}", std::process::id(), load.domain);
    let qos = reliable_keep_all();

    let pub_dp = DomainParticipant::new(load.domain).expect("writer participant");
    let sub_dp = DomainParticipant::new(load.domain).expect("reader participant");
    let pub_topic =
        pub_dp.create_topic(topic_name.clone(), "gimbal_fsmc::Probe".into(), &qos, TopicKind::NoKey).unwrap();
    let sub_topic = sub_dp.create_topic(topic_name, "gimbal_fsmc::Probe".into(), &qos, TopicKind::NoKey).unwrap();
    let writer =
        pub_dp.create_publisher(&qos).unwrap().create_datawriter_no_key_cdr::<Probe>(&pub_topic, None).unwrap();
    let reader = sub_dp
        .create_subscriber(&qos)
        .unwrap()
        .create_simple_datareader_no_key::<Probe, rustdds::CDRDeserializerAdapter<Probe>>(&sub_topic, None)
        .unwrap();

    let warm = Arc::new(AtomicBool::new(false));
    let all_in = Arc::new(AtomicBool::new(false));
    let give_up = Arc::new(AtomicBool::new(false));
    let consumer = {
        let (warm, all_in, give_up) = (warm.clone(), all_in.clone(), give_up.clone());
        let (n, stall_every, stall) = (load.n, load.stall_every, load.stall);
        thread::spawn(move || {
            let mut received = BTreeSet::new();
            let mut duplicates = 0;
            let mut taken = 0u32;
            while !give_up.load(Ordering::Acquire) {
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
                        if received.len() == n as usize {
                            all_in.store(true, Ordering::Release);
                        }
                        taken += 1;
                        if stall_every > 0 && taken.is_multiple_of(stall_every) {
                            thread::sleep(stall);
                        }
                    }
                    Ok(None) => thread::sleep(Duration::from_micros(200)),
                    Err(e) => panic!("take: {e:?}"),
                }
            }
            (received, duplicates)
        })
    };

    // Warm-up: once the reader has one sample, both sides have matched.
    let t0 = Instant::now();
    let mut warmups = 0;
    while !warm.load(Ordering::Acquire) {
        assert!(t0.elapsed() < Duration::from_secs(20), "the reader never matched the writer");
        writer.write(Probe { phase: 0, seq: 0, pad: vec![0; 16] }, None).expect("warm-up write");
        warmups += 1;
        thread::sleep(Duration::from_millis(20));
    }

    let hogs = CpuHogs::start(load.hogs);
    let period = Duration::from_secs_f64(1.0 / load.rate_hz);
    let t_start = Instant::now();
    for seq in 0..load.n {
        if let Some(wait) = (t_start + period * seq).checked_duration_since(Instant::now()) {
            thread::sleep(wait);
        }
        let mut sample = Probe { phase: 1, seq, pad: vec![(seq % 251) as u8; 240] };
        // A reliable write blocks (up to max_blocking_time) while the
        // writer's window is full, and never drops: retry one that timed out.
        loop {
            match writer.write(sample, None) {
                Ok(()) => break,
                Err(rustdds::dds::WriteError::WouldBlock { data }) => sample = data,
                Err(e) => panic!("write {seq}: {e:?}"),
            }
        }
    }
    drop(hogs);
    let acked = writer.wait_for_acknowledgments(load.settle).unwrap_or(false);
    // Acknowledged samples are in the reader's participant: give the consumer
    // (which may be paused) time to take them.
    let t_end = Instant::now();
    while !all_in.load(Ordering::Acquire) && t_end.elapsed() < load.settle {
        thread::sleep(Duration::from_millis(10));
    }
    give_up.store(true, Ordering::Release);
    let (received, duplicates) = consumer.join().unwrap();
    Outcome { sent: load.n, received, duplicates, warmups, acked }
}

/// Runs `load` and asserts that every counted sample arrived exactly once.
fn check(what: &str, load: &Load, loss: Option<&LoopbackLoss>) {
    let t0 = Instant::now();
    let o = run(load);
    let missing = o.missing();
    eprintln!(
        "{what}: {} of {} received, {} missing ({}; RTPS SN = that + {}), {} duplicates, acknowledged: {}, \
         datagrams dropped by the loss rule: {}, {:.1} s",
        o.received.len(),
        o.sent,
        missing.len(),
        ranges(&missing),
        o.warmups + 1,
        o.duplicates,
        o.acked,
        loss.map_or_else(|| "no rule".to_string(), |l| l.dropped().to_string()),
        t0.elapsed().as_secs_f64()
    );
    assert_eq!(o.duplicates, 0, "{what}: a sample delivered twice");
    assert!(
        missing.is_empty(),
        "{what}: {} of {} samples never delivered (acknowledged by the reader: {}): {}",
        missing.len(),
        o.sent,
        o.acked,
        ranges(&missing)
    );
}

/// The consumer descheduled for 60 ms every 500 samples of a 3 kHz stream:
/// about 180 samples arrive, and are acknowledged, while it sleeps.
#[test]
fn a_reliable_keep_all_stream_delivers_every_sample_to_a_consumer_that_falls_behind() {
    let _serial = serial();
    let load = Load {
        domain: 66,
        n: 3000,
        rate_hz: 3000.0,
        hogs: 2,
        stall_every: 500,
        stall: Duration::from_millis(60),
        settle: Duration::from_secs(10),
    };
    check("consumer falls behind", &load, None);
}

/// 10 000 samples at 3 kHz beside CPU hogs (more runnable threads than
/// cores) and, in a private namespace, 5 % loss on the loopback.
#[test]
fn a_reliable_keep_all_stream_delivers_every_sample_under_cpu_load_and_packet_loss() {
    let _serial = serial();
    let loss = LoopbackLoss::add(5).inspect_err(|why| eprintln!("no packet loss in this run: {why}")).ok();
    let load = Load {
        domain: 67,
        n: 10_000,
        rate_hz: 3000.0,
        hogs: 3,
        stall_every: 0,
        stall: Duration::ZERO,
        settle: Duration::from_secs(15),
    };
    check("CPU load and 5 % loss", &load, loss.as_ref());
    if let Some(l) = &loss {
        assert!(l.dropped() > 0, "the loss rule dropped nothing");
    }
}

/// The consumer that falls behind, with 5 % loss on the loopback: repaired
/// samples arrive after later ones, which pile up untaken meanwhile.
#[test]
fn a_reliable_keep_all_stream_delivers_every_sample_to_a_consumer_that_falls_behind_under_packet_loss() {
    let _serial = serial();
    let loss = LoopbackLoss::add(5).inspect_err(|why| eprintln!("no packet loss in this run: {why}")).ok();
    let load = Load {
        domain: 68,
        n: 6000,
        rate_hz: 3000.0,
        hogs: 2,
        stall_every: 500,
        stall: Duration::from_millis(60),
        settle: Duration::from_secs(15),
    };
    check("consumer falls behind, 5 % loss", &load, loss.as_ref());
}
