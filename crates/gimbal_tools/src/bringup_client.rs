//! `gimbal_bringup`: the bring-up check ([`gimbal_runtime::bringup`]) as a command,
//! in process against the simulator (`--sim`) or over ROS 2 against the
//! hardware's drivers (or `gimbal_sim` in real time): it subscribes `imu`
//! and `joint_states`, publishes `effort` itself, so `gimbal_controller`
//! must not be running.
//!
//! Usage: `gimbal_bringup [OPTIONS] [--ros-args ...]`; see [`USAGE`].

use std::time::{Duration, Instant};

use crossbeam_channel::bounded;
use futures::{StreamExt, pin_mut};

use crate::bringup_sim::run_sim;
use gimbal_core::params::Parameters;
use gimbal_plant::SimNodeParams;
use gimbal_plant::runtime::Scenario;
use gimbal_ros::args::parse_command_line;
use gimbal_ros::common::{Environment, NodeError, Startup, mw, node_runtime, publisher, qos, subscription};
use gimbal_ros::convert;
use gimbal_ros::msgs::{Imu, JointState};
use gimbal_ros::qos::{Reliability, TopicQos};
use gimbal_runtime::bringup::{BringUpError, BringUpParams, Input, Report, Sequencer};
use gimbal_runtime::controller::match_joint_state;

/// The options.
pub const USAGE: &str = "\
gimbal_bringup: small torque pulses per joint; prints the controller's edge parameters as YAML.
Run with the vehicle on the ground, level, the payload still, near the joints' zero, and
gimbal_controller NOT running (this command publishes effort itself).

  --sim                 in process against the simulator (base still); its parameters from
                        --ros-args (-p sensors.imu_mounting_rpy_deg:=[0.0,0.0,90.0], --params-file)
  --forward AXIS        the IMU axis pointing roughly where the camera looks (+x, -x, +y, -y, +z, -z):
                        needed to tell roll+pitch reversed from the gimbal facing backwards
  --torque-nm X         pulse torque, N·m (default 0.15)
  --pulse-s X           push length, s (default 0.15; then as long a brake)
  --max-angle-rad X     angle budget per joint, rad (default 0.2)
  --settle-s X          pause between pulses, s (default 0.4)
  --zero-offset-rad A,B,C  the encoder offsets in force (default 0,0,0)
  --zero-here           report the encoder readings at the start as joints.zero_offset_rad
  --joints A,B,C        joint names (default azimuth_joint,roll_joint,pitch_joint)
  --timeout-s X         over ROS: give up without imu or joint_states for this long (default 5)
  --output FILE         also write the YAML to FILE
Exit status: 0 found and unambiguous, 3 found but ambiguous (see --forward), 1 refused or failed, 2 usage.";

/// What went wrong.
#[derive(Debug, thiserror::Error)]
pub enum BringUpCliError {
    /// A bad option.
    #[error("{0}\n\n{USAGE}")]
    Usage(String),
    /// The node.
    #[error(transparent)]
    Node(#[from] NodeError),
    /// The check.
    #[error(transparent)]
    Check(#[from] BringUpError),
    /// Writing the output.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// Why.
        source: std::io::Error,
    },
}

impl BringUpCliError {
    /// The process exit status.
    #[must_use]
    pub fn exit_code(&self) -> u8 {
        match self {
            BringUpCliError::Usage(_) => 2,
            _ => 1,
        }
    }
}

fn parse_f64(flag: &str, v: Option<String>) -> Result<f64, BringUpCliError> {
    let v = v.ok_or_else(|| BringUpCliError::Usage(format!("{flag} needs a value")))?;
    v.parse::<f64>().map_err(|_| BringUpCliError::Usage(format!("{flag} {v:?}: not a number")))
}

fn parse_three<T>(flag: &str, v: Option<String>, f: impl Fn(&str) -> Option<T>) -> Result<[T; 3], BringUpCliError> {
    let v = v.ok_or_else(|| BringUpCliError::Usage(format!("{flag} needs a value")))?;
    let parts: Option<Vec<T>> = v.split(',').map(|s| f(s.trim())).collect();
    parts
        .and_then(|p| <[T; 3]>::try_from(p).ok())
        .ok_or_else(|| BringUpCliError::Usage(format!("{flag} {v:?}: three comma-separated values")))
}

struct Options {
    sim: bool,
    params: BringUpParams,
    timeout_s: f64,
    output: Option<String>,
}

fn parse_options(user: Vec<String>) -> Result<Options, BringUpCliError> {
    let mut o = Options { sim: false, params: BringUpParams::default(), timeout_s: 5.0, output: None };
    let mut it = user.into_iter();
    while let Some(a) = it.next() {
        match a.as_str() {
            "--sim" => o.sim = true,
            "--zero-here" => o.params.zero_here = true,
            "--forward" => {
                let v = it.next().ok_or_else(|| BringUpCliError::Usage("--forward needs an axis".into()))?;
                o.params.forward = Some(v.parse().map_err(BringUpCliError::Usage)?);
            }
            "--torque-nm" => o.params.torque_nm = parse_f64(&a, it.next())?,
            "--pulse-s" => o.params.pulse_s = parse_f64(&a, it.next())?,
            "--max-angle-rad" => o.params.max_angle_rad = parse_f64(&a, it.next())?,
            "--settle-s" => o.params.settle_s = parse_f64(&a, it.next())?,
            "--timeout-s" => o.timeout_s = parse_f64(&a, it.next())?,
            "--zero-offset-rad" => o.params.zero_offset_rad = parse_three(&a, it.next(), |s| s.parse().ok())?,
            "--joints" => {
                o.params.joints = parse_three(&a, it.next(), |s| (!s.is_empty()).then(|| s.to_owned()))?;
            }
            "--output" => {
                o.output = Some(it.next().ok_or_else(|| BringUpCliError::Usage("--output needs a file".into()))?);
            }
            "-h" | "--help" => return Err(BringUpCliError::Usage("usage:".into())),
            other => return Err(BringUpCliError::Usage(format!("unknown option {other:?}"))),
        }
    }
    o.params.validate()?;
    if !(o.timeout_s.is_finite() && o.timeout_s > 0.0) {
        return Err(BringUpCliError::Usage(format!("--timeout-s {}: must be > 0", o.timeout_s)));
    }
    Ok(o)
}

/// Runs the command; `Ok(report)` when the check completed.
///
/// # Errors
/// [`BringUpCliError`].
pub fn run(args: Vec<String>) -> Result<Report, BringUpCliError> {
    let default_name = "gimbal_bringup";
    let cl = parse_command_line(args, default_name).map_err(NodeError::from)?;
    let o = parse_options(cl.user_args)?;
    let node_name = cl.ros.node_name_or(default_name).to_owned();
    let namespace = cl.ros.namespace_or_root().to_owned();
    let st = Startup { ros: cl.ros, node_name, namespace, env: Environment::from_env()? };
    let _ = st.init_logging();
    let report = if o.sim {
        // The simulator's parameters: its defaults with the base still,
        // then whatever --ros-args give (a section /**/gimbal_bringup or -p).
        let base = SimNodeParams {
            scenario: Scenario { base_amplitude_rad_s: [0.0; 3], ..Scenario::default() },
            ..SimNodeParams::default()
        };
        let sim = base.with(&st.overrides()?).map_err(NodeError::from)?;
        run_sim(&sim, &o.params)?
    } else {
        run_ros(&st, &o)?
    };
    let yaml = report.params_yaml();
    if let Some(path) = &o.output {
        std::fs::write(path, &yaml).map_err(|source| BringUpCliError::Io { path: path.clone(), source })?;
    }
    Ok(report)
}

fn run_ros(st: &Startup, o: &Options) -> Result<Report, BringUpCliError> {
    let tokio_rt = node_runtime()?;
    let ctx = st.context()?;
    let mut node = ctx.new_node(st.ros_node_name()?, ros2_client::NodeOptions::new()).map_err(mw)?;
    let sensor = qos(TopicQos { reliability: Reliability::BestEffort, depth: 5 });
    let reliable = qos(TopicQos { reliability: Reliability::Reliable, depth: 10 });
    let imu_sub = subscription::<Imu>(&mut node, st, "imu", &sensor)?;
    let js_sub = subscription::<JointState>(&mut node, st, "joint_states", &sensor)?;
    let effort_pub = publisher::<JointState>(&mut node, st, "effort", &reliable)?;
    let spinner = node.spinner().map_err(mw)?;
    let _guard = tokio_rt.enter();
    let spin = tokio_rt.spawn(spinner.spin());
    let (imu_tx, imu_rx) = bounded::<(i64, [f64; 3], Option<[f64; 3]>)>(1024);
    let (js_tx, js_rx) = bounded::<Result<[f64; 3], String>>(1024);
    let joints = o.params.joints.clone();
    let t1 = tokio_rt.spawn(async move {
        let s = imu_sub.async_stream();
        pin_mut!(s);
        while let Some(r) = s.next().await {
            if let Ok((m, _)) = r {
                let v = m.angular_velocity;
                let _ =
                    imu_tx.try_send((m.header.stamp.to_nanos(), [v.x, v.y, v.z], convert::imu_extras(&m).accel_m_s2));
            }
        }
    });
    let t2 = tokio_rt.spawn(async move {
        let s = js_sub.async_stream();
        pin_mut!(s);
        while let Some(r) = s.next().await {
            if let Ok((m, _)) = r {
                let out = match_joint_state(&joints, &m.name, &m.position, &m.velocity)
                    .map(|(p, _)| p)
                    .map_err(|e| e.to_string());
                let _ = js_tx.try_send(out);
            }
        }
    });
    let send = |stamp_ns: i64, e: [f64; 3]| {
        let m = JointState {
            header: convert::header(stamp_ns, ""),
            name: o.params.joints.to_vec(),
            position: Vec::new(),
            velocity: Vec::new(),
            effort: e.to_vec(),
        };
        let _ = effort_pub.publish(m);
    };
    let mut seq = Sequencer::new(o.params.clone())?;
    let mut joints_now: Option<([f64; 3], Instant)> = None;
    let timeout = Duration::from_secs_f64(o.timeout_s);
    let started = Instant::now();
    let mut last_imu = Instant::now();
    let mut last_stamp = 0;
    let mut js_error: Option<String> = None;
    let result = loop {
        while let Ok(j) = js_rx.try_recv() {
            match j {
                Ok(p) => joints_now = Some((p, Instant::now())),
                // Kept to explain a timeout (wrong --joints names, say).
                Err(e) => js_error = Some(e),
            }
        }
        match imu_rx.recv_timeout(Duration::from_millis(100)) {
            Ok((stamp_ns, gyro, accel)) => {
                last_imu = Instant::now();
                last_stamp = stamp_ns;
                let Some((q, at)) = joints_now else { continue };
                if at.elapsed() > Duration::from_millis(100) {
                    continue;
                }
                let e = seq.on_sample(&Input {
                    t_s: gimbal_core::time::ns_to_s(stamp_ns),
                    gyro_rad_s: gyro,
                    accel_m_s2: accel,
                    joint_position_rad: q,
                });
                send(stamp_ns, e);
                if seq.finished() {
                    break seq.report().map_err(BringUpCliError::from);
                }
            }
            Err(_) if last_imu.elapsed() > timeout || (joints_now.is_none() && started.elapsed() > timeout) => {
                let what = if joints_now.is_none() { "joint_states (with the --joints names)" } else { "imu" };
                let why = js_error.as_ref().map_or(String::new(), |e| format!(" (last joint_states refused: {e})"));
                break Err(BringUpError::Input(format!("no {what} for {} s{why}", o.timeout_s)).into());
            }
            Err(_) => {}
        }
    };
    // Leave the motors at zero torque whatever happened.
    for _ in 0..5 {
        send(last_stamp, [0.0; 3]);
        std::thread::sleep(Duration::from_millis(5));
    }
    std::thread::sleep(Duration::from_millis(50));
    t1.abort();
    t2.abort();
    spin.abort();
    result
}
