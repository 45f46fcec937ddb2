//! Phase 5: IMU publication → effort arrival through DDS on loopback, this
//! process as sensor and effort subscriber; also the measurement the relay
//! phase uses.

use std::collections::HashSet;
use std::thread;
use std::time::{Duration, Instant};

use futures::{StreamExt, pin_mut};
use ros2_client::{Name, NodeName, NodeOptions};
use serde_json::{Map, json};

use gimbal_ros::common::{DiscoveryRange, Environment, qos};
use gimbal_ros::msgs::{Header, Imu, JointState, Quaternion, RosMessage, Time, Vector3};
use gimbal_ros::qos::{Reliability, TopicQos};
use gimbal_runtime::realtime::{self, Ticker};

use crate::bench::proc::{Capture, CpuWindow, Proc};
use crate::bench::report::{Report, extra, fmt_num, pct, sorted};
use crate::bench::{JOINTS, Setup, err, watch};

pub(crate) struct Latency {
    /// Sorted, µs.
    pub(crate) us: Vec<f64>,
    pub(crate) sent: usize,
    /// CPU of the peer over the measured window, % of one core.
    pub(crate) peer_cpu_pct: Option<f64>,
    /// IMU samples per second sent.
    pub(crate) rate_hz: f64,
    /// Context switches of the peer per sample.
    pub(crate) peer_switches_per_sample: Option<f64>,
    pub(crate) background_pct: Option<f64>,
    /// publish() of the IMU, sorted, µs.
    pub(crate) publish_us: Vec<f64>,
}

impl Latency {
    /// Two windows of the same peer as one: the samples pooled, the CPU
    /// and switch figures averaged (the windows are of equal length).
    pub(crate) fn merge(self, o: Latency) -> Latency {
        let mean = |a: Option<f64>, b: Option<f64>| match (a, b) {
            (Some(a), Some(b)) => Some(0.5 * (a + b)),
            (a, b) => a.or(b),
        };
        Latency {
            us: sorted(self.us.into_iter().chain(o.us).collect()),
            sent: self.sent + o.sent,
            peer_cpu_pct: mean(self.peer_cpu_pct, o.peer_cpu_pct),
            rate_hz: self.rate_hz,
            peer_switches_per_sample: mean(self.peer_switches_per_sample, o.peer_switches_per_sample),
            background_pct: mean(self.background_pct, o.background_pct),
            publish_us: sorted(self.publish_us.into_iter().chain(o.publish_us).collect()),
        }
    }
}

/// The bench's sensor side of a latency peer: a node on `domain` with the
/// `/imu` and `/joint_states` publishers (best effort, as the simulator's)
/// and the `/effort` topic (reliable, keep last 10) for the caller's reader.
pub(crate) struct SensorSide {
    // Dropped in this order: endpoints, node, context.
    imu_pub: ros2_client::Publisher<Imu>,
    js_pub: ros2_client::Publisher<JointState>,
    eff_t: rustdds::Topic,
    node: ros2_client::Node,
    _ctx: ros2_client::Context,
    names: Vec<String>,
}

impl SensorSide {
    pub(crate) fn new(domain: u16, node_name: &str) -> Result<Self, String> {
        Self::in_env(&Environment::unsecured(domain, DiscoveryRange::Localhost), node_name)
    }

    /// The same in `env` (a secured domain with its `ROS_SECURITY_*`
    /// settings; the enclave defaults to `/gimbal_bench`).
    pub(crate) fn in_env(env: &Environment, node_name: &str) -> Result<Self, String> {
        let ctx = env.context("/gimbal_bench").map_err(|e| e.to_string())?;
        let mut node = ctx
            .new_node(NodeName::new("/", node_name).map_err(err("node name"))?, NodeOptions::new().enable_rosout(false))
            .map_err(err("node"))?;
        let sensor = qos(TopicQos { reliability: Reliability::BestEffort, depth: 5 });
        let command = qos(TopicQos { reliability: Reliability::Reliable, depth: 10 });
        let topic =
            |node: &mut ros2_client::Node, n: &str, ty: ros2_client::MessageTypeName, q: &ros2_client::QosProfile| {
                node.create_topic(&Name::new("/", n).map_err(err("name"))?, ty, q).map_err(err(n))
            };
        let imu_t = topic(&mut node, "imu", Imu::type_name(), &sensor)?;
        let js_t = topic(&mut node, "joint_states", JointState::type_name(), &sensor)?;
        let eff_t = topic(&mut node, "effort", JointState::type_name(), &command)?;
        let imu_pub = node.create_publisher::<Imu>(&imu_t, None).map_err(err("publisher /imu"))?;
        let js_pub = node.create_publisher::<JointState>(&js_t, None).map_err(err("publisher /joint_states"))?;
        let names = JOINTS.iter().map(|s| (*s).to_owned()).collect();
        Ok(Self { imu_pub, js_pub, eff_t, node, _ctx: ctx, names })
    }

    /// The node, for the traffic floor's extra topics.
    pub(crate) fn node_mut(&mut self) -> &mut ros2_client::Node {
        &mut self.node
    }

    pub(crate) fn effort_subscription(&mut self) -> Result<ros2_client::Subscription<JointState>, String> {
        self.node.create_subscription::<JointState>(&self.eff_t, None).map_err(err("subscription /effort"))
    }

    /// Sample `k`: the joint state, then the IMU, stamped `stamp(k)` (called
    /// right before each publish()). Returns the IMU stamp.
    pub(crate) fn publish(&self, k: u64, stamp: impl Fn() -> i64) -> Result<i64, String> {
        let x = 0.01 * ((k % 100) as f64 / 100.0 - 0.5);
        let mut no_estimate = [0.0; 9];
        no_estimate[0] = -1.0;
        let _ = self.js_pub.publish(JointState {
            header: Header { stamp: Time::from_nanos(stamp()), frame_id: String::new() },
            name: self.names.clone(),
            position: vec![0.0; 3],
            velocity: vec![0.0; 3],
            effort: Vec::new(),
        });
        let mut imu = Imu {
            header: Header { stamp: Time::ZERO, frame_id: "payload".into() },
            orientation: Quaternion::default(),
            orientation_covariance: no_estimate,
            angular_velocity: Vector3 { x, y: -x, z: 0.5 * x },
            angular_velocity_covariance: [0.0; 9],
            linear_acceleration: Vector3 { x: 0.0, y: 0.0, z: 0.0 },
            linear_acceleration_covariance: no_estimate,
        };
        let t = stamp();
        imu.header.stamp = Time::from_nanos(t);
        self.imu_pub.publish(imu).map_err(|e| format!("publish /imu: {e:?}"))?;
        Ok(t)
    }
}

/// Publishes IMU (+ joint states) at `rate_hz` stamped with the monotonic
/// send time, and takes the latency of each effort whose stamp is one of ours.
pub(crate) fn measure_latency(s: &Setup, domain: u16, peer: &mut Proc, n: usize) -> Result<Latency, String> {
    measure_latency_in(s, &Environment::unsecured(domain, DiscoveryRange::Localhost), peer, n)
}

/// [`measure_latency`] with the sensor side in `env` (e.g. a secured domain).
pub(crate) fn measure_latency_in(s: &Setup, env: &Environment, peer: &mut Proc, n: usize) -> Result<Latency, String> {
    let mut side = SensorSide::in_env(env, "gimbal_bench")?;
    let eff_sub = side.effort_subscription()?;

    // Receiver: the same async path as the controller's own subscriptions.
    let (tx, rx) = crossbeam_channel::unbounded::<(i64, i64)>();
    let (stop_tx, stop_rx) = tokio::sync::oneshot::channel::<()>();
    let receiver = thread::Builder::new()
        .name("effort_rx".into())
        .spawn(move || {
            let Ok(rt) = tokio::runtime::Builder::new_current_thread().enable_all().build() else { return };
            rt.block_on(async move {
                let stream = eff_sub.async_stream();
                pin_mut!(stream);
                let mut stop_rx = stop_rx;
                loop {
                    tokio::select! {
                        r = stream.next() => match r {
                            Some(Ok((m, _))) => {
                                let now = realtime::monotonic_ns();
                                let _ = tx.send((m.header.stamp.to_nanos(), now));
                            }
                            Some(Err(_)) => {}
                            None => break,
                        },
                        _ = &mut stop_rx => break,
                    }
                }
            });
        })
        .map_err(|e| format!("receiver thread: {e}"))?;

    // One sample, the IMU stamped with its send time. Returns (IMU stamp,
    // duration of its publish(), µs).
    let publish = |k: u64| -> Result<(i64, f64), String> {
        let t = side.publish(k, realtime::monotonic_ns)?;
        Ok((t, (realtime::monotonic_ns() - t) as f64 / 1e3))
    };

    let result = (|| -> Result<Latency, String> {
        realtime::minimize_timer_slack();
        let period_ns = (1e9 / s.cli.latency_rate_hz).round() as i64;
        let mut ticker = Ticker::new(period_ns);
        let mut k = 0u64;
        // Warm-up: until efforts come back (discovery), then 500 more samples.
        let t0 = Instant::now();
        let mut first: Option<u64> = None;
        loop {
            ticker.wait();
            publish(k)?;
            k += 1;
            if first.is_none() && rx.try_recv().is_ok() {
                first = Some(k);
                eprintln!("  first effort back after {:.2} s", t0.elapsed().as_secs_f64());
            }
            if first.is_some_and(|f| k >= f + 500) {
                break;
            }
            if k.is_multiple_of(100) {
                peer.check_running()?;
                if first.is_none() && t0.elapsed() > Duration::from_secs(20) {
                    return Err(peer.failure("answered no IMU sample with an effort within 20 s"));
                }
            }
        }
        let cpu = CpuWindow::start(&[peer.pid()]);
        let mut sent = HashSet::with_capacity(n);
        let mut publish_us = Vec::with_capacity(n);
        let mut got = Vec::with_capacity(n + 1000);
        for _ in 0..n {
            ticker.wait();
            let (stamp, d) = publish(k)?;
            k += 1;
            sent.insert(stamp);
            publish_us.push(d);
            while let Ok(x) = rx.try_recv() {
                got.push(x);
            }
        }
        let u = cpu.finish();
        let until = Instant::now() + Duration::from_millis(300);
        while Instant::now() < until {
            while let Ok(x) = rx.try_recv() {
                got.push(x);
            }
            thread::sleep(Duration::from_millis(10));
        }
        peer.check_running()?;
        let mut seen = HashSet::with_capacity(n);
        let us = got
            .iter()
            .filter(|(stamp, _)| sent.contains(stamp) && seen.insert(*stamp))
            .map(|&(stamp, at)| (at - stamp) as f64 / 1e3)
            .collect();
        Ok(Latency {
            us: sorted(us),
            sent: n,
            peer_cpu_pct: u.pct[0],
            rate_hz: s.cli.latency_rate_hz,
            peer_switches_per_sample: u.switches_per_s[0].map(|x| x / s.cli.latency_rate_hz),
            background_pct: u.background_pct,
            publish_us: sorted(publish_us),
        })
    })();
    let _ = stop_tx.send(());
    let _ = receiver.join();
    drop(side);
    result
}

pub(crate) fn latency_figures(rep: &mut Report, prefix: &str, l: &Latency) -> Result<(), String> {
    if l.us.is_empty() {
        return Err(format!("{prefix}: no effort received in the measured window"));
    }
    let (p50, p99, max) = (pct(&l.us, 0.5), pct(&l.us, 0.99), pct(&l.us, 1.0));
    let mean = l.us.iter().sum::<f64>() / l.us.len() as f64;
    let lost = l.sent.saturating_sub(l.us.len());
    let detail = format!(
        "{} of {} samples back ({lost} lost); mean {} µs, max {} µs; IMU publish() p50 {} µs; peer CPU {} % ({} context switches per sample), background {} %",
        l.us.len(),
        l.sent,
        fmt_num(mean),
        fmt_num(max),
        fmt_num(pct(&l.publish_us, 0.5)),
        l.peer_cpu_pct.map_or("?".into(), fmt_num),
        l.peer_switches_per_sample.map_or("?".into(), fmt_num),
        l.background_pct.map_or("?".into(), fmt_num)
    );
    let ex = extra(&[
        ("p50", json!(p50)),
        ("p99", json!(p99)),
        ("max", json!(max)),
        ("mean", json!(mean)),
        ("received", json!(l.us.len())),
        ("sent", json!(l.sent)),
        ("lost", json!(lost)),
        ("publish_p50_us", json!(pct(&l.publish_us, 0.5))),
        ("peer_cpu_pct", json!(l.peer_cpu_pct)),
        ("peer_switches_per_sample", json!(l.peer_switches_per_sample)),
        ("background_cpu_pct", json!(l.background_pct)),
    ]);
    rep.set(&format!("{prefix}_p50_us"), p50, detail, ex.clone());
    rep.set(&format!("{prefix}_p99_us"), p99, format!("max {} µs", fmt_num(max)), ex.clone());
    rep.set(&format!("{prefix}_max_us"), max, String::new(), Map::new());
    if let Some(c) = l.peer_cpu_pct {
        rep.set(
            &format!("{prefix}_cpu_pct"),
            c,
            format!("utime+stime of the peer over the measured window, at {} samples/s", fmt_num(l.rate_hz)),
            extra(&[("background_cpu_pct", json!(l.background_pct))]),
        );
    }
    if let Some(sw) = l.peer_switches_per_sample {
        rep.set(
            &format!("{prefix}_switches_per_sample"),
            sw,
            "all threads of the peer, voluntary + involuntary".into(),
            Map::new(),
        );
    }
    eprintln!("  {prefix}: p50 {} µs, p99 {} µs, max {} µs, {lost} lost", fmt_num(p50), fmt_num(p99), fmt_num(max));
    Ok(())
}

/// gimbal_controller (`domain`), the minimal ros2-client relay (`domain +
/// 2`, this binary's `--serve-relay`, the middleware's floor) and, when the
/// relay phase is on, the rclpy relay (`domain + 1`,
/// launch_scripts/bench_relay.py) side by side: the paced latency in
/// windows taking turns (ours, minimal, rclpy, twice), so that the ratios
/// compare the same minutes of this shared VM; then the same relays and the
/// native rcl relay (`domain + 3`) driven by the native rcl pinger, in
/// windows taking turns, and the raw UDP floor ([`native_windows`]); then
/// the back-to-back round trips of ours and the minimal relay.
pub(crate) fn latency_phase(s: &Setup, rep: &mut Report, domain: u16) -> Result<(), String> {
    // The rclpy relay first (the only child that may be missing): without
    // the venv the phase still measures ours and the minimal relay.
    let mut py = None;
    if s.cli.only.contains(&crate::bench::Phase::Relay) {
        if s.python.is_file() {
            let script = Setup::path_arg(&s.relay)?;
            py = Some(s.spawn("latency_rclpy_relay", &s.python, &[script], domain + 1, Capture::Stdout)?);
        } else {
            rep.notes.push(format!(
                "rclpy relay: no {} (create the venv as docs/ros2-notes.md says); its latency and the rclpy ratio not measured",
                s.python.display()
            ));
        }
    }
    let mut ctl = s.spawn(
        "latency_gimbal_controller",
        &s.exe("gimbal_controller"),
        &["--ros-args", "-p", "trigger:=sample"],
        domain,
        Capture::None,
    )?;
    let me = std::env::current_exe().map_err(|e| format!("current_exe: {e}"))?;
    let mut rs = s.spawn("latency_rs_relay", &me, &["--serve-relay"], domain + 2, Capture::Stdout)?;
    let r = (|| -> Result<(), String> {
        rs.wait_for_line("ready", Duration::from_secs(10))?;
        if let Some(p) = py.as_mut() {
            p.wait_for_line("ready", Duration::from_secs(30))?;
        }
        watch(&mut [&mut ctl, &mut rs], Duration::from_millis(200))?;
        let half = (s.cli.latency_samples / 2).max(1);
        let (mut ours, mut relay, mut rclpy): (Option<Latency>, Option<Latency>, Option<Latency>) = (None, None, None);
        let pool = |acc: Option<Latency>, l: Latency| {
            Some(match acc {
                Some(a) => a.merge(l),
                None => l,
            })
        };
        for _ in 0..2 {
            ours = pool(ours, measure_latency(s, domain, &mut ctl, half)?);
            relay = pool(relay, measure_latency(s, domain + 2, &mut rs, half)?);
            if let Some(p) = py.as_mut() {
                rclpy = pool(rclpy, measure_latency(s, domain + 1, p, half)?);
            }
        }
        native_windows(s, rep, domain, &mut ctl, &mut rs, py.as_mut(), half)?;
        let pp_ours = measure_pingpong(domain, &mut ctl, 5000)?;
        let pp_relay = measure_pingpong(domain + 2, &mut rs, 5000)?;
        for (prefix, l) in [("latency_ours", &ours), ("latency_rs_relay", &relay), ("latency_rclpy", &rclpy)] {
            if let Some(l) = l {
                latency_figures(rep, prefix, l)?;
            }
        }
        rep.set(
            "pingpong_ours_steps_per_s",
            pp_ours,
            "5000 back-to-back IMU -> effort round trips through gimbal_controller (trigger: sample), as lockstep_floor_steps_per_s through the minimal relay".into(),
            Map::new(),
        );
        rep.set(
            "lockstep_floor_steps_per_s",
            pp_relay,
            "5000 back-to-back IMU -> effort round trips through the minimal relay (no simulation, no truth topics): the most steps per second a lockstep pair can make over this middleware on this machine with one IMU sample and one effort a step".into(),
            Map::new(),
        );
        eprintln!(
            "  round trips back to back: {} /s (gimbal_controller), {} /s (minimal relay)",
            fmt_num(pp_ours),
            fmt_num(pp_relay)
        );
        Ok(())
    })();
    let a = ctl.stop(Duration::from_secs(5));
    let b = rs.stop(Duration::from_secs(5));
    let c = py.as_mut().map(|p| p.stop(Duration::from_secs(5)));
    r?;
    a?;
    b?;
    c.transpose().map(|_| ())
}

/// Back-to-back round trips through `peer` (it answers each IMU sample with
/// an effort of the same stamp): publish joint state + IMU, wait for that
/// effort, publish the next at once, `n` times after a warm-up. Round trips
/// per second: the most steps per second a lockstep pair can make over this
/// middleware with this peer, with no simulation and no truth topics. The
/// effort is taken in this thread from a mio poll on the reader, as the
/// simulator's lockstep loop takes it.
pub(crate) fn measure_pingpong(domain: u16, peer: &mut Proc, n: usize) -> Result<f64, String> {
    let mut side = SensorSide::new(domain, "gimbal_bench_pingpong")?;
    let mut efforts = EffortWait::new(&mut side)?;
    // Sample k is stamped k ns after this run's start: later than every
    // stamp the peer has seen (the paced run's), the same when resent.
    let origin = realtime::monotonic_ns();
    let publish = |k: u64| side.publish(k, || origin + k as i64);
    let mut round_trip = |k: u64, give_up: Duration| -> Result<bool, String> {
        let stamp = publish(k)?;
        efforts.wait(stamp, give_up, || publish(k).map(|_| ()))
    };
    let k = 0u64;
    if !round_trip(k, Duration::from_secs(20))? {
        return Err(peer.failure("answered no IMU sample within 20 s (ping-pong)"));
    }
    back_to_back(k, n, peer, "ping-pong: sample", round_trip)
}

/// The `/effort` reader of a back-to-back run, waited on in this thread
/// through a mio poll, as the simulator's lockstep loop waits.
pub(crate) struct EffortWait {
    sub: ros2_client::Subscription<JointState>,
    poll: rustdds::mio1::Poll,
    events: rustdds::mio1::Events,
}

impl EffortWait {
    pub(crate) fn new(side: &mut SensorSide) -> Result<Self, String> {
        use rustdds::mio1;
        let mut sub = side.effort_subscription()?;
        let poll = mio1::Poll::new().map_err(|e| format!("mio poll: {e}"))?;
        poll.registry()
            .register(&mut sub, mio1::Token(0), mio1::Interest::READABLE)
            .map_err(|e| format!("mio register: {e}"))?;
        Ok(Self { sub, poll, events: mio1::Events::with_capacity(4) })
    }

    /// Whether the effort stamped `stamp` came within `give_up`; `resend`
    /// is called every 20 ms meanwhile (a lost best-effort sample, discovery).
    pub(crate) fn wait(
        &mut self,
        stamp: i64,
        give_up: Duration,
        mut resend: impl FnMut() -> Result<(), String>,
    ) -> Result<bool, String> {
        let (start, mut sent) = (Instant::now(), Instant::now());
        loop {
            while let Ok(Some((m, _))) = self.sub.take() {
                if m.header.stamp.to_nanos() == stamp {
                    return Ok(true);
                }
            }
            if start.elapsed() >= give_up {
                return Ok(false);
            }
            if sent.elapsed() >= Duration::from_millis(20) {
                resend()?;
                sent = Instant::now();
            }
            match self.poll.poll(&mut self.events, Some(Duration::from_millis(5))) {
                Err(e) if e.kind() != std::io::ErrorKind::Interrupted => return Err(format!("mio poll: {e}")),
                _ => {}
            }
        }
    }
}

/// After discovery (sample `k` answered): 500 warm-up steps, then `n`
/// timed back to back, each given up after 1 s (an error naming `what` and
/// the sample). Steps per second.
pub(crate) fn back_to_back(
    mut k: u64,
    n: usize,
    peer: &mut Proc,
    what: &str,
    mut step: impl FnMut(u64, Duration) -> Result<bool, String>,
) -> Result<f64, String> {
    for _ in 0..500 {
        k += 1;
        step(k, Duration::from_secs(1))?;
    }
    peer.check_running()?;
    let t0 = Instant::now();
    for _ in 0..n {
        k += 1;
        if !step(k, Duration::from_secs(1))? {
            return Err(peer.failure(&format!("{what} {k} not answered within 1 s")));
        }
    }
    Ok(n as f64 / t0.elapsed().as_secs_f64())
}

/// The native baselines (see [`crate::bench::native`]): every relay driven
/// by the native pinger in windows taking turns (four rounds of `n / 2`),
/// the raw UDP ping-pong, and the ratios of ours to both. Without the
/// venv's rcl headers or gcc the figures are left out, with a note.
fn native_windows(
    s: &Setup,
    rep: &mut Report,
    domain: u16,
    ctl: &mut Proc,
    rs: &mut Proc,
    mut py: Option<&mut Proc>,
    n: usize,
) -> Result<(), String> {
    use crate::bench::native;
    let nat = match native::build(s) {
        Ok(n) => n,
        Err(e) => {
            rep.notes.push(format!("native baselines not measured: {e}"));
            return Ok(());
        }
    };
    let relay_path = nat.relay.clone();
    let mut nr = s.spawn("latency_native_relay", &relay_path, &[], domain + 3, Capture::None)?;
    // The same relay with Fast DDS's UDP transport only: between two Fast
    // DDS processes on one host the default is shared memory, which ours
    // (RustDDS, UDP only) cannot use.
    let mut env = s.env(domain + 4);
    env.push(("FASTDDS_BUILTIN_TRANSPORTS".into(), "UDPv4".into()));
    eprintln!("  starting latency_native_relay_udp (ROS_DOMAIN_ID={}, FASTDDS_BUILTIN_TRANSPORTS=UDPv4)", domain + 4);
    let mut nu = Proc::spawn(
        "latency_native_relay_udp",
        &relay_path,
        &[],
        &env,
        s.log("latency_native_relay_udp"),
        Capture::None,
    )?;
    let r = (|| -> Result<(), String> {
        watch(&mut [&mut nr, &mut nu], Duration::from_millis(500))?;
        let half = (n / 2).max(1);
        let (mut ours, mut rsr, mut nat_p, mut rclpy, mut nat_u) = (
            native::Pinged::default(),
            native::Pinged::default(),
            native::Pinged::default(),
            native::Pinged::default(),
            native::Pinged::default(),
        );
        for _ in 0..4 {
            native::ping(s, &nat, domain, ctl, half, &mut ours)?;
            native::ping(s, &nat, domain + 2, rs, half, &mut rsr)?;
            native::ping(s, &nat, domain + 3, &mut nr, half, &mut nat_p)?;
            native::ping(s, &nat, domain + 4, &mut nu, half, &mut nat_u)?;
            if let Some(p) = py.as_deref_mut() {
                native::ping(s, &nat, domain + 1, p, half, &mut rclpy)?;
            }
        }
        let (o50, o99, ocpu) =
            native::figures(rep, "latency_native_ping_ours", "gimbal_controller (trigger: sample)", ours)?;
        native::figures(rep, "latency_native_ping_rs_relay", "the minimal ros2-client relay", rsr)?;
        let (n50, n99, ncpu) = native::figures(rep, "latency_native", "the native rcl/Fast DDS relay", nat_p)?;
        let (nu50, nu99, _) =
            native::figures(rep, "latency_native_udp", "the native rcl/Fast DDS relay, UDP transport only", nat_u)?;
        if let (Some(o), Some(n)) = (ocpu, ncpu)
            && n > 0.0
        {
            rep.set(
                "cpu_ours_over_native",
                o / n,
                format!(
                    "{} µs (gimbal_controller) / {} µs (native rcl relay) of CPU per sample under the native pinger",
                    fmt_num(o),
                    fmt_num(n)
                ),
                Map::new(),
            );
        }
        if py.is_some() {
            native::figures(rep, "latency_native_ping_rclpy", "the rclpy relay", rclpy)?;
        }
        for (suffix, who, native) in [
            ("native", "native rcl relay", [n50, n99]),
            ("native_udp", "native rcl relay, FASTDDS_BUILTIN_TRANSPORTS=UDPv4", [nu50, nu99]),
        ] {
            for ((q, ours), native) in [("p50", o50), ("p99", o99)].into_iter().zip(native) {
                rep.set(
                    &format!("latency_ours_over_{suffix}_{q}"),
                    ours / native,
                    format!(
                        "{q} {} µs (gimbal_controller) / {} µs ({who}), both driven by the native pinger",
                        fmt_num(ours),
                        fmt_num(native)
                    ),
                    Map::new(),
                );
            }
        }
        let (u50, u99) = native::udp_floor(s, &nat, 2 * n)?;
        rep.set(
            "latency_udp_roundtrip_p50_us",
            u50,
            format!("raw UDP ping-pong between two processes on loopback, 64 bytes; p99 {} µs", fmt_num(u99)),
            extra(&[("p99", json!(u99))]),
        );
        rep.set(
            "latency_ours_over_udp_p50",
            o50 / u50,
            format!("p50 {} µs (gimbal_controller, native pinger) / {} µs (raw UDP)", fmt_num(o50), fmt_num(u50)),
            Map::new(),
        );
        eprintln!("  raw UDP round trip: p50 {} µs, p99 {} µs", fmt_num(u50), fmt_num(u99));
        Ok(())
    })();
    let stopped = nr.stop(Duration::from_secs(5));
    let stopped_u = nu.stop(Duration::from_secs(5));
    r?;
    stopped?;
    stopped_u.map(|_| ())
}
