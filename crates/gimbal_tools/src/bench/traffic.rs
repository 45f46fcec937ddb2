//! The lockstep traffic floor: back-to-back lockstep steps with the
//! messages of a real one (types, QoS, order, three processes) and none of
//! the work. This process stands in for `gimbal_sim` (setpoint, joint
//! state, IMU, `/clock`, truth; then it waits for the effort), a
//! `--serve-traffic controller` child for `gimbal_controller` (for each IMU
//! sample an effort, then a controller state) and a `--serve-traffic sink`
//! child for `gimbal_experiment` (it takes the truth, the states and
//! `/clock`). What `lockstep_steps_per_s` can reach over this middleware on
//! this machine, measured beside it: `lockstep_floor_steps_per_s` carries
//! one IMU and one effort per step, a real step nine samples.

use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use ros2_client::{Name, NodeName, NodeOptions};

use gimbal_ros::common::qos;
use gimbal_ros::msgs::{Clock, ControllerState, Header, Imu, JointState, RosMessage, SimTruth, Time, Vector3Stamped};
use gimbal_ros::qos::{Reliability, TopicQos};
use gimbal_runtime::realtime;

use crate::bench::latency::{EffortWait, SensorSide, back_to_back};
use crate::bench::proc::{Capture, Proc, wait_for_stop_signal};
use crate::bench::{JOINTS, Setup, context, err, watch};

/// The QoS of the lockstep topics, as `gimbal_sim` and `gimbal_experiment` create them.
fn reliable() -> ros2_client::QosProfile {
    qos(TopicQos { reliability: Reliability::Reliable, depth: 10 })
}

fn keep_all() -> ros2_client::QosProfile {
    reliable().history(ros2_client::qos::History::KeepAll)
}

fn topic(
    node: &mut ros2_client::Node,
    name: &str,
    ty: ros2_client::MessageTypeName,
    q: &ros2_client::QosProfile,
) -> Result<rustdds::Topic, String> {
    let (ns, base) = match name.rsplit_once('/') {
        Some((ns, base)) => (format!("/{ns}"), base),
        None => ("/".to_owned(), name),
    };
    node.create_topic(&Name::new(&ns, base).map_err(err("name"))?, ty, q).map_err(err(name))
}

/// Runs `n` lockstep-shaped steps through fresh `controller` and `sink`
/// stand-ins on `domain`; steps per second.
pub(crate) fn traffic_floor(s: &Setup, domain: u16, n: usize) -> Result<f64, String> {
    let me = std::env::current_exe().map_err(|e| format!("current_exe: {e}"))?;
    let mut ctl = s.spawn("traffic_controller", &me, &["--serve-traffic", "controller"], domain, Capture::Stdout)?;
    let mut sink = s.spawn("traffic_sink", &me, &["--serve-traffic", "sink"], domain, Capture::Stdout)?;
    let r = (|| {
        ctl.wait_for_line("ready", Duration::from_secs(10))?;
        sink.wait_for_line("ready", Duration::from_secs(10))?;
        watch(&mut [&mut ctl, &mut sink], Duration::from_millis(300))?;
        measure(domain, &mut ctl, &mut sink, n)
    })();
    let a = ctl.stop(Duration::from_secs(5));
    let b = sink.stop(Duration::from_secs(5));
    let r = r?;
    a?;
    b?;
    Ok(r)
}

fn measure(domain: u16, ctl: &mut Proc, sink: &mut Proc, n: usize) -> Result<f64, String> {
    let mut side = SensorSide::new(domain, "gimbal_bench_traffic")?;
    let mut efforts = EffortWait::new(&mut side)?;
    let node = side.node_mut();
    let setpoint = writer::<Vector3Stamped>(node, "setpoint/rate", Vector3Stamped::type_name(), &reliable())?;
    let clock = writer::<Clock>(node, "clock", Clock::type_name(), &reliable())?;
    let truth = writer::<SimTruth>(node, "truth", SimTruth::type_name(), &keep_all())?;
    let origin = realtime::monotonic_ns();
    let header = |stamp: i64| Header { stamp: Time::from_nanos(stamp), frame_id: String::new() };
    // The sensors of step k (setpoint, joint state, IMU), also what is
    // resent when the effort is late, as the simulator resends them.
    let sensors = |k: u64| -> Result<i64, String> {
        let stamp = origin + k as i64;
        let _ = setpoint.publish(Vector3Stamped { header: header(stamp), ..Vector3Stamped::default() });
        side.publish(k, || stamp)
    };
    // One step in the simulator's order: the sensors, /clock, truth (the
    // truth retried while its reliable window is full).
    let publish = |k: u64| -> Result<i64, String> {
        let stamp = sensors(k)?;
        let _ = clock.publish(Clock { clock: Time::from_nanos(stamp) });
        let mut tries = 50;
        while truth.publish(SimTruth { header: header(stamp), ..SimTruth::default() }).is_err() {
            tries -= 1;
            if tries == 0 {
                return Err(format!("truth sample {k} not sent (send window full)"));
            }
        }
        Ok(stamp)
    };
    let mut step = |k: u64, give_up: Duration| -> Result<bool, String> {
        let stamp = publish(k)?;
        efforts.wait(stamp, give_up, || sensors(k).map(|_| ()))
    };
    // Warm-up: until the stand-in answers (discovery), then 500 steps.
    let mut k = 0u64;
    let t_discovery = Instant::now();
    while !step(k, Duration::from_millis(100))? {
        if t_discovery.elapsed() > Duration::from_secs(20) {
            return Err(ctl.failure("answered no step within 20 s (traffic floor)"));
        }
        k += 1;
    }
    sink.check_running()?;
    back_to_back(k, n, ctl, "traffic floor: step", step)
}

/// `--serve-traffic controller|sink`: the stand-ins of [`traffic_floor`],
/// each one thread waiting on one mio poll (no tokio hop, the cheapest
/// wake-up ros2-client offers), woken once per step: by the IMU sample
/// (controller) or the truth (sink), the other readers taken in that
/// wake-up without waiting.
pub(crate) fn serve_traffic(role: &str) -> ExitCode {
    let domain = std::env::var("ROS_DOMAIN_ID").ok().and_then(|d| d.trim().parse().ok()).unwrap_or(0);
    let r = match role {
        "controller" => serve_controller(domain),
        "sink" => serve_sink(domain),
        other => Err(format!("--serve-traffic {other:?}: expected controller or sink")),
    };
    match r {
        Ok(n) => {
            println!("handled {n}");
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("gimbal_bench --serve-traffic {role}: error: {e}");
            ExitCode::from(2)
        }
    }
}

fn stand_in_node(ctx: &ros2_client::Context, name: &str) -> Result<ros2_client::Node, String> {
    ctx.new_node(NodeName::new("/", name).map_err(err("node name"))?, NodeOptions::new().enable_rosout(false))
        .map_err(err("node"))
}

/// Set by SIGINT / SIGTERM (a watcher thread); the stand-ins' loops check it.
fn stop_flag() -> Arc<AtomicBool> {
    let flag = Arc::new(AtomicBool::new(false));
    let f = Arc::clone(&flag);
    let _ = std::thread::Builder::new().name("signals".into()).spawn(move || {
        wait_for_stop_signal();
        f.store(true, Ordering::Relaxed);
    });
    flag
}

/// Until stopped: waits on `source` (one mio poll, as gimbal_sim and
/// gimbal_controller wait on their readers) and calls `on_ready` with it
/// after each wake-up.
fn serve_loop<S: rustdds::mio1::event::Source>(source: &mut S, mut on_ready: impl FnMut(&S)) -> Result<(), String> {
    use rustdds::mio1;
    let stop = stop_flag();
    let mut poll = mio1::Poll::new().map_err(|e| format!("mio poll: {e}"))?;
    poll.registry()
        .register(source, mio1::Token(0), mio1::Interest::READABLE)
        .map_err(|e| format!("mio register: {e}"))?;
    let mut events = mio1::Events::with_capacity(4);
    while !stop.load(Ordering::Relaxed) {
        match poll.poll(&mut events, Some(Duration::from_millis(50))) {
            Err(e) if e.kind() != std::io::ErrorKind::Interrupted => return Err(format!("mio poll: {e}")),
            _ => on_ready(source),
        }
    }
    Ok(())
}

/// A reader of `M` on `/name` with QoS `q`.
fn reader<M: 'static + serde::de::DeserializeOwned>(
    node: &mut ros2_client::Node,
    name: &str,
    ty: ros2_client::MessageTypeName,
    q: &ros2_client::QosProfile,
) -> Result<ros2_client::Subscription<M>, String> {
    let t = topic(node, name, ty, q)?;
    node.create_subscription::<M>(&t, None).map_err(err(name))
}

/// A writer of `M` on `/name` with QoS `q`.
fn writer<M: serde::Serialize>(
    node: &mut ros2_client::Node,
    name: &str,
    ty: ros2_client::MessageTypeName,
    q: &ros2_client::QosProfile,
) -> Result<ros2_client::Publisher<M>, String> {
    let t = topic(node, name, ty, q)?;
    node.create_publisher::<M>(&t, None).map_err(err(name))
}

fn serve_controller(domain: u16) -> Result<u64, String> {
    let ctx = context(domain)?;
    let mut node = stand_in_node(&ctx, "bench_traffic_controller")?;
    let sensor = qos(TopicQos { reliability: Reliability::BestEffort, depth: 5 });
    let mut imu = reader::<Imu>(&mut node, "imu", Imu::type_name(), &sensor)?;
    let js = reader::<JointState>(&mut node, "joint_states", JointState::type_name(), &sensor)?;
    let sp = reader::<Vector3Stamped>(&mut node, "setpoint/rate", Vector3Stamped::type_name(), &reliable())?;
    let clock = reader::<Clock>(&mut node, "clock", Clock::type_name(), &reliable())?;
    let effort = writer::<JointState>(&mut node, "effort", JointState::type_name(), &reliable())?;
    let state = writer::<ControllerState>(&mut node, "state", ControllerState::type_name(), &keep_all())?;
    let names: Vec<String> = JOINTS.iter().map(|s| (*s).to_owned()).collect();
    println!("ready");
    let mut n = 0u64;
    // One wake-up per step, on the IMU; the joint state, setpoint and
    // /clock (sent before it) are taken in it without waiting, as
    // gimbal_controller takes its quiet readers.
    serve_loop(&mut imu, |imu| {
        while let Ok(Some((m, _))) = imu.take() {
            while let Ok(Some(_)) = js.take() {}
            while let Ok(Some(_)) = sp.take() {}
            while let Ok(Some(_)) = clock.take() {}
            let out = JointState {
                header: m.header.clone(),
                name: names.clone(),
                position: Vec::new(),
                velocity: Vec::new(),
                effort: vec![0.0; 3],
            };
            n += u64::from(effort.publish(out).is_ok());
            let _ = state.publish(ControllerState {
                header: m.header,
                controller: "fsmc".into(),
                joint_names: names.clone(),
                ..ControllerState::default()
            });
        }
    })?;
    Ok(n)
}

fn serve_sink(domain: u16) -> Result<u64, String> {
    let ctx = context(domain)?;
    let mut node = stand_in_node(&ctx, "bench_traffic_sink")?;
    let mut truth = reader::<SimTruth>(&mut node, "truth", SimTruth::type_name(), &keep_all())?;
    let state = reader::<ControllerState>(&mut node, "state", ControllerState::type_name(), &keep_all())?;
    let clock = reader::<Clock>(&mut node, "clock", Clock::type_name(), &reliable())?;
    println!("ready");
    let mut n = 0u64;
    // One wake-up per truth sample; the state and /clock taken in it.
    serve_loop(&mut truth, |truth| {
        while let Ok(Some(_)) = truth.take() {
            n += 1;
        }
        while let Ok(Some(_)) = state.take() {}
        while let Ok(Some(_)) = clock.take() {}
    })?;
    Ok(n)
}
