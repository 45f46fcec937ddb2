//! `gimbal_tune --transport ros`: the tuner as a ROS 2 node in place of
//! `gimbal_controller`, against `gimbal_sim` in real time or a hardware
//! driver: it subscribes `joint_states` and `imu`, steps the
//! [`Tuner`] on every IMU sample (with the newest joint
//! state) and publishes the answer on `effort`, stamped with the sample's
//! stamp. Time is the samples' stamps, so it works on wall or sim time.

use std::sync::{Arc, Mutex};
use std::time::Duration;

use futures::{StreamExt, pin_mut};
use ros2_client::NodeOptions;

use crate::tune::{ExcitationPlan, Phase, TuneOutcome, Tuner, TunerSample};
use gimbal_ros::common::{Environment, NodeError, mw, qos};
use gimbal_ros::msgs::{Header, Imu, JointState, RosMessage, Time};
use gimbal_ros::qos::{Reliability, TopicQos};
use gimbal_runtime::controller::match_joint_state;

/// Topics and joint names.
#[derive(Debug, Clone)]
pub struct TuneTopics {
    /// Joint states in.
    pub joint_states: String,
    /// IMU in.
    pub imu: String,
    /// Effort out.
    pub effort: String,
    /// Joint names, azimuth, roll, pitch.
    pub joints: [String; 3],
}

/// Joint positions and velocities (azimuth, roll, pitch).
type JointArrays = ([f64; 3], [f64; 3]);

/// No IMU sample for this long (wall) stops the run, s.
const SAMPLE_TIMEOUT_S: f64 = 5.0;

fn name(s: &str) -> Result<ros2_client::Name, NodeError> {
    ros2_client::Name::parse(s).map_err(mw)
}

/// Runs the tuning over ROS 2 and identifies the joints. Zero effort is
/// published at the end (and when the run stops early).
///
/// # Errors
/// [`NodeError`] for the middleware, a missing stream (no IMU or joint
/// states within 5 s), or the tuner's refusal (budget, identification).
pub fn tune_over_ros(
    plan: ExcitationPlan,
    rate_hz: f64,
    topics: &TuneTopics,
    progress: &mut dyn FnMut(Phase, f64),
) -> Result<TuneOutcome, NodeError> {
    let mut tuner = Tuner::new(plan, rate_hz).map_err(|e| NodeError::Runtime(e.to_string()))?;
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .map_err(|e| NodeError::Runtime(e.to_string()))?;
    let env = Environment::from_env()?;
    let ctx = env.context("/gimbal_tune")?;
    let mut node = ctx
        .new_node(ros2_client::NodeName::new("/", "gimbal_tune").map_err(mw)?, NodeOptions::new().enable_rosout(false))
        .map_err(mw)?;
    let sensor = qos(TopicQos { reliability: Reliability::BestEffort, depth: 5 });
    let command = qos(TopicQos { reliability: Reliability::Reliable, depth: 10 });
    let js_sub = node
        .create_subscription::<JointState>(
            &node.create_topic(&name(&topics.joint_states)?, JointState::type_name(), &sensor).map_err(mw)?,
            None,
        )
        .map_err(mw)?;
    let imu_sub = node
        .create_subscription::<Imu>(
            &node.create_topic(&name(&topics.imu)?, Imu::type_name(), &sensor).map_err(mw)?,
            None,
        )
        .map_err(mw)?;
    let effort_pub = node
        .create_publisher::<JointState>(
            &node.create_topic(&name(&topics.effort)?, JointState::type_name(), &command).map_err(mw)?,
            None,
        )
        .map_err(mw)?;
    let spinner = node.spinner().map_err(mw)?;
    let _g = rt.enter();
    let spin = rt.spawn(spinner.spin());
    let latest_js: Arc<Mutex<Option<JointArrays>>> = Arc::new(Mutex::new(None));
    let js_task = {
        let latest = Arc::clone(&latest_js);
        let joints = topics.joints.clone();
        rt.spawn(async move {
            let s = js_sub.async_stream();
            pin_mut!(s);
            while let Some(r) = s.next().await {
                if let Ok((m, _)) = r
                    && let Ok((p, v)) = match_joint_state(&joints, &m.name, &m.position, &m.velocity)
                    && let Ok(mut g) = latest.lock()
                {
                    *g = Some((p, v));
                }
            }
        })
    };
    let names = topics.joints.to_vec();
    let publish = |stamp_ns: i64, effort: [f64; 3]| {
        let msg = JointState {
            header: Header { stamp: Time::from_nanos(stamp_ns), frame_id: String::new() },
            name: names.clone(),
            position: Vec::new(),
            velocity: Vec::new(),
            effort: effort.to_vec(),
        };
        if let Err(e) = effort_pub.publish(msg) {
            log::warn!("effort not sent: {e:?}");
        }
    };
    let result = rt.block_on(async {
        let s = imu_sub.async_stream();
        pin_mut!(s);
        let mut t0_ns: Option<i64> = None;
        let mut last_stamp = 0_i64;
        let mut last_phase = None;
        loop {
            let next = tokio::time::timeout(Duration::from_secs_f64(SAMPLE_TIMEOUT_S), s.next()).await;
            let msg = match next {
                Err(_) => {
                    return Err(NodeError::Runtime(format!(
                        "no IMU sample on {} for {SAMPLE_TIMEOUT_S} s (is gimbal_sim running, mode realtime, on ROS_DOMAIN_ID={}?)",
                        topics.imu, env.domain_id
                    )));
                }
                Ok(None) => return Err(NodeError::Runtime("IMU stream ended".into())),
                Ok(Some(Err(e))) => {
                    log::warn!("imu: receive error {e:?}");
                    continue;
                }
                Ok(Some(Ok((m, _)))) => m,
            };
            let stamp = msg.header.stamp.to_nanos();
            let Some((q, qd)) = latest_js.lock().ok().and_then(|g| *g) else { continue };
            if stamp <= last_stamp {
                continue;
            }
            last_stamp = stamp;
            let t0 = *t0_ns.get_or_insert(stamp);
            let sample = TunerSample {
                t_s: (stamp - t0) as f64 * 1e-9,
                joint_position_rad: q,
                joint_velocity_rad_s: qd,
                gyro_rad_s: [msg.angular_velocity.x, msg.angular_velocity.y, msg.angular_velocity.z],
            };
            let phase = tuner.phase(sample.t_s);
            if last_phase != Some(phase) {
                progress(phase, sample.t_s);
                last_phase = Some(phase);
            }
            let effort = tuner.step(&sample);
            publish(stamp, effort);
            if tuner.done() {
                break;
            }
        }
        Ok(last_stamp)
    });
    // Leave the gimbal unpowered, whatever happened (stamped after the last sample).
    let last = *result.as_ref().unwrap_or(&0);
    for k in 1..=5 {
        publish(last + k * 1_000_000, [0.0; 3]);
        std::thread::sleep(Duration::from_millis(10));
    }
    js_task.abort();
    drop(effort_pub);
    drop(node);
    rt.block_on(async {
        let _ = js_task.await;
        let _ = tokio::time::timeout(Duration::from_secs(2), spin).await;
    });
    drop(ctx);
    result?;
    tuner.finish().map_err(|e| NodeError::Runtime(e.to_string()))
}
