//! Phase 6: the lockstep traffic floor and the rclpy / ours ratio (the
//! rclpy relay's latency is measured by the latency phase, beside ours);
//! `--serve-relay`, the minimal ros2-client relay of the latency phase.

use std::process::ExitCode;

use futures::{StreamExt, pin_mut};
use ros2_client::{Name, NodeName, NodeOptions};
use serde_json::Map;

use gimbal_ros::common::qos;
use gimbal_ros::msgs::{Imu, JointState, RosMessage};
use gimbal_ros::qos::{Reliability, TopicQos};

use crate::bench::report::{Report, fmt_num};
use crate::bench::traffic::traffic_floor;
use crate::bench::{JOINTS, Setup, context, err};

/// The lockstep traffic floor, and the rclpy / ours ratio (both latencies
/// measured by the latency phase, in windows taking turns).
pub(crate) fn relay_phase(s: &Setup, rep: &mut Report, domain: u16) -> Result<(), String> {
    // The same steps with the lockstep's whole traffic (nine samples a step, three processes).
    let tf = traffic_floor(s, domain, 5000)?;
    rep.set(
        "lockstep_traffic_floor_steps_per_s",
        tf,
        "5000 back-to-back steps with the lockstep's messages (setpoint, joint state, IMU, /clock, truth; effort, controller state), types, QoS and three processes, through minimal stand-ins (no simulation, no control): the most steps per second lockstep can make over this middleware on this machine".into(),
        Map::new(),
    );
    eprintln!("  lockstep_traffic_floor_steps_per_s: {} steps/s, back to back", fmt_num(tf));
    match (rep.value("latency_rclpy_p50_us"), rep.value("latency_ours_p50_us")) {
        (Some(py), Some(ours)) if ours > 0.0 => rep.set(
            "latency_ratio_rclpy_over_ours",
            py / ours,
            format!("p50 {} µs (rclpy relay) / {} µs (gimbal_controller)", fmt_num(py), fmt_num(ours)),
            Map::new(),
        ),
        _ => rep.notes.push("latency ratio: needs the latency phase too".into()),
    }
    // The same ratio for the middleware's floor: how far ahead of rclpy a
    // ros2-client node can be at all, in the same windows.
    if let (Some(py), Some(floor)) = (rep.value("latency_rclpy_p50_us"), rep.value("latency_rs_relay_p50_us"))
        && floor > 0.0
    {
        rep.set(
            "latency_ratio_rclpy_over_relay",
            py / floor,
            format!("p50 {} µs (rclpy relay) / {} µs (minimal ros2-client relay)", fmt_num(py), fmt_num(floor)),
            Map::new(),
        );
    }
    Ok(())
}

/// `--serve-relay`: for every Imu on /imu (best effort), a JointState on
/// /effort with the same stamp (reliable, keep last 10), from one task of a
/// single-threaded tokio runtime: the least a ros2-client node can do per
/// sample, the counterpart of launch_scripts/bench_relay.py.
pub(crate) fn serve_relay() -> ExitCode {
    let domain = std::env::var("ROS_DOMAIN_ID").ok().and_then(|d| d.trim().parse().ok()).unwrap_or(0);
    let run = || -> Result<u64, String> {
        let ctx = context(domain)?;
        let mut node = ctx
            .new_node(
                NodeName::new("/", "bench_rs_relay").map_err(err("node name"))?,
                NodeOptions::new().enable_rosout(false),
            )
            .map_err(err("node"))?;
        let sensor = qos(TopicQos { reliability: Reliability::BestEffort, depth: 5 });
        let command = qos(TopicQos { reliability: Reliability::Reliable, depth: 10 });
        let imu_t = node
            .create_topic(&Name::new("/", "imu").map_err(err("name"))?, Imu::type_name(), &sensor)
            .map_err(err("imu"))?;
        let eff_t = node
            .create_topic(&Name::new("/", "effort").map_err(err("name"))?, JointState::type_name(), &command)
            .map_err(err("effort"))?;
        let sub = node.create_subscription::<Imu>(&imu_t, None).map_err(err("subscription /imu"))?;
        let publ = node.create_publisher::<JointState>(&eff_t, None).map_err(err("publisher /effort"))?;
        let rt = tokio::runtime::Builder::new_current_thread().enable_all().build().map_err(|e| e.to_string())?;
        let names: Vec<String> = JOINTS.iter().map(|s| (*s).to_owned()).collect();
        println!("ready");
        let n = rt.block_on(async {
            let mut n = 0u64;
            let stream = sub.async_stream();
            pin_mut!(stream);
            let mut term = tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate()).ok();
            let stop = async {
                tokio::select! {
                    _ = tokio::signal::ctrl_c() => {}
                    _ = async { if let Some(t) = term.as_mut() { t.recv().await; } else { std::future::pending::<()>().await } } => {}
                }
            };
            pin_mut!(stop);
            loop {
                tokio::select! {
                    r = stream.next() => match r {
                        Some(Ok((m, _))) => {
                            let out = JointState {
                                header: m.header,
                                name: names.clone(),
                                position: Vec::new(),
                                velocity: Vec::new(),
                                effort: vec![0.0; 3],
                            };
                            n += u64::from(publ.publish(out).is_ok());
                        }
                        Some(Err(_)) => {}
                        None => break,
                    },
                    () = &mut stop => break,
                }
            }
            n
        });
        drop(publ);
        drop(sub);
        drop(node);
        drop(ctx);
        Ok(n)
    };
    match run() {
        Ok(n) => {
            println!("relayed {n}");
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("gimbal_bench --serve-relay: error: {e}");
            ExitCode::from(2)
        }
    }
}
