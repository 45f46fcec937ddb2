//! Runs the paper's section 4 experiment and prints Tables 1 and 2.

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

use crate::experiment::config::ExperimentConfig;
use crate::experiment::protocol::{StepView, run_inprocess_observed};
use crate::experiment::{RunResult, csv, envelope, isolation, plots, report, vibration};
use crate::experiment_client::{RosTargets, run_ros, run_ros_isolation};
use crate::mcap_recorder::{RecordError, Recorder};
use clap::{Parser, ValueEnum};
use gimbal_core::Axis;
use gimbal_core::control::estimator::AttitudeSource;
use gimbal_core::control::{AdaptationLaw, ControllerConfig, ControllerKind};
use gimbal_core::params::Parameters;
use gimbal_core::time::s_to_ns;
use gimbal_ros::convert::{self, LoopTiming};
use gimbal_ros::msgs::{Clock, Time};
use gimbal_runtime::controller::StepOutput;
use gimbal_runtime::controller::{Kinematics, YawMode};

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum Transport {
    /// Plant and controller in this process, no DDS.
    Inprocess,
    /// Drive running gimbal_sim and gimbal_controller nodes over ROS 2 in lockstep.
    Ros,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum Which {
    Fsmc,
    Pi,
    Both,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum Adaptation {
    /// The paper's laws (29), (30) as published.
    Paper,
    /// Projection, leakage, dead zone and anti-windup (see README).
    Bounded,
}

/// The paper's experiment (Zhou, Zhang, Mao, Sensors 2019, section 4):
/// azimuth, pitch and roll tracking under base disturbance, PI vs MIMO FSMC.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum KinematicsArg {
    Paper,
    Jacobian,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum SourceArg {
    Gyro,
    Complementary,
    ImuOrientation,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum YawArg {
    Follow,
    Lock,
}

/// Runs the paper's experiment (Tables 1 and 2) in-process or over ROS 2;
/// or, with --envelope / --hold, holds the payload at poses across the
/// pointing envelope.
#[derive(Debug, Parser)]
#[command(version, about)]
struct Cli {
    /// The controller's payload -> joint torque mapping (default: the paper's
    /// pairing, which reproduces its tables).
    #[arg(long, value_enum, default_value = "paper")]
    kinematics: KinematicsArg,
    /// The controller's attitude source.
    #[arg(long, value_enum, default_value = "gyro")]
    attitude_source: SourceArg,
    /// Start (and, with --hold, hold) the payload at this REP-103 pose:
    /// roll,pitch,yaw in degrees, the vehicle level.
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true, num_args = 1)]
    pose: Option<Vec<f64>>,
    /// Hold the payload over the envelope grid (pitch -90..+30 x roll -30, 0, 30,
    /// three yaws at nadir) for both mappings and print the payload-rate RMS table.
    #[arg(long)]
    envelope: bool,
    /// Hold --pose with an angle setpoint for --duration and report the
    /// attitude error and yaw trace (drift and yaw-mode studies).
    #[arg(long)]
    hold: bool,
    /// Isolation over frequency: the base rate a sinusoid on all axes
    /// (--isolation-amplitude-dps), swept in frequency (--isolation-points
    /// log-spaced frequencies over --isolation-range-hz), rate hold; prints the isolation degree per
    /// axis and controller, writes it into --json and isolation.svg into --plots.
    #[arg(long)]
    isolation: bool,
    /// Number of log-spaced frequencies of --isolation.
    #[arg(long, default_value_t = 16)]
    isolation_points: usize,
    /// Lowest and highest frequency of --isolation, Hz.
    #[arg(long, value_delimiter = ',', num_args = 1, default_value = "0.1,50")]
    isolation_range_hz: Vec<f64>,
    /// Frame vibration added to the base rate on every base axis, Hz (0: none).
    #[arg(long, default_value_t = 0.0)]
    vibration_hz: f64,
    /// Amplitude of the frame vibration, deg/s.
    #[arg(long, default_value_t = 0.0)]
    vibration_dps: f64,
    /// The controller's gyro notch on every axis, Hz (0: off).
    #[arg(long, default_value_t = 0.0)]
    gyro_notch_hz: f64,
    /// Quality factor of the gyro notch.
    #[arg(long, default_value_t = 2.0)]
    gyro_notch_q: f64,
    /// The controller's gyro low-pass on every axis, Hz (0: off).
    #[arg(long, default_value_t = 0.0)]
    gyro_lowpass_hz: f64,
    /// Hold the payload level for --duration on the base disturbance plus
    /// the vibration (--vibration-hz, --vibration-dps): without vibration,
    /// with it and no gyro filter, with a notch at its frequency, with a
    /// low-pass (--gyro-lowpass-hz, default 40); prints payload-rate RMS,
    /// effort RMS and the FSMC gains over time.
    #[arg(long)]
    vibration_study: bool,
    /// Base-rate amplitude of --isolation, deg/s.
    #[arg(long, default_value_t = std::f64::consts::TAU)]
    isolation_amplitude_dps: f64,
    /// Gyro bias added on each axis by the simulator, deg/s.
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    gyro_bias_dps: f64,
    /// Centre-of-mass offset of the pitch frame (payload), mm: X or X,Y,Z in
    /// pitch-frame axes (a single value is along x), with --payload-mass-kg.
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true, num_args = 1)]
    cg_offset_mm: Option<Vec<f64>>,
    /// Mass of the pitch frame and payload for the gravity torque, kg.
    #[arg(long, default_value_t = 0.5)]
    payload_mass_kg: f64,
    /// Yaw mode of the controller for --hold.
    #[arg(long, value_enum, default_value = "follow")]
    yaw_mode: YawArg,
    /// A vehicle turn: constant base yaw rate, deg/s (with --yaw-turn-start-s, --yaw-turn-duration-s).
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    yaw_turn_dps: f64,
    /// Start of the vehicle turn, s.
    #[arg(long, default_value_t = 2.0)]
    yaw_turn_start_s: f64,
    /// Length of the vehicle turn, s.
    #[arg(long, default_value_t = 5.0)]
    yaw_turn_duration_s: f64,
    /// Base disturbance amplitude scale (1 = the paper's 2*pi*cos(2*pi*t) deg/s; 0 = still base).
    #[arg(long, default_value_t = 1.0)]
    base_scale: f64,
    /// Where the plant and controller run.
    #[arg(long, value_enum, default_value = "inprocess")]
    transport: Transport,
    /// Length of each experiment, s.
    #[arg(long, default_value_t = 10.0)]
    duration: f64,
    /// Which controller(s) to run.
    #[arg(long, value_enum, default_value = "both")]
    controller: Which,
    /// Experiments to run, comma separated (default all three, the paper's order).
    #[arg(long, value_delimiter = ',', default_value = "azimuth,pitch,roll")]
    axes: Vec<String>,
    /// Adaptation law of the FSMC runs.
    #[arg(long, value_enum, default_value = "paper")]
    adaptation: Adaptation,
    /// White gyro noise, RMS per axis, °/s.
    #[arg(long, default_value_t = 0.0)]
    gyro_noise_dps: f64,
    /// Actuation delay modelled by the simulator, ms (e.g. 2 to mimic a
    /// real-time loop); 0 is the ideal zero-order hold.
    #[arg(long, default_value_t = 0.0)]
    actuation_delay_ms: f64,
    /// Seed of the gyro noise.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// ROS 2 parameter file (e.g. params/default.yaml) for plant and gains.
    #[arg(long)]
    params: Option<PathBuf>,
    /// Write the results as JSON here.
    #[arg(long)]
    json: Option<PathBuf>,
    /// Write SVG plots (Figures 7-9) into this directory.
    #[arg(long)]
    plots: Option<PathBuf>,
    /// Record every topic the two nodes would publish (in-process runs) into
    /// this MCAP file (ros2msg schemas, CDR), as `ros2 bag record -s mcap`.
    #[arg(long)]
    record: Option<PathBuf>,
    /// Write the time series as CSV into this directory.
    #[arg(long)]
    csv: Option<PathBuf>,
    /// ros transport: real time (gimbal_sim mode:=realtime, gimbal_controller
    /// trigger:=timer) instead of lockstep.
    #[arg(long)]
    realtime: bool,
    /// ros transport: the simulator node.
    #[arg(long, default_value = "/gimbal_sim")]
    sim_node: String,
    /// ros transport: the controller node.
    #[arg(long, default_value = "/gimbal_controller")]
    controller_node: String,
}

/// The command: parses `std::env::args`, runs, prints.
#[must_use]
pub fn main() -> ExitCode {
    env_logger::Builder::from_env(env_logger::Env::default().default_filter_or(
        "info,rustdds=warn,rustdds::network::udp_sender=error,rustdds::discovery::discovery_db=off,ros2_client=warn",
    ))
    .init();
    let cli = Cli::parse();
    match run(&cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("gimbal_experiment: error: {e}");
            ExitCode::FAILURE
        }
    }
}

fn run(cli: &Cli) -> Result<(), String> {
    if cli.realtime && cli.transport != Transport::Ros {
        return Err("--realtime needs --transport ros".into());
    }
    if !(cli.gyro_noise_dps.is_finite() && cli.gyro_noise_dps >= 0.0) {
        return Err(format!("--gyro-noise-dps {}: must be finite and >= 0", cli.gyro_noise_dps));
    }
    let mut cfg = ExperimentConfig::default();
    if let Some(p) = &cli.params {
        cfg = cfg.apply_file(p).map_err(|e| e.to_string())?;
    }
    cfg.protocol.duration_s = cli.duration;
    cfg.protocol.axes =
        cli.axes.iter().map(|a| a.parse::<Axis>().map_err(|e| format!("--axes: {e}"))).collect::<Result<_, _>>()?;
    if cfg.protocol.axes.is_empty() {
        return Err("--axes: at least one experiment".into());
    }
    cfg.protocol.sensors.gyro_noise_rad_s = cli.gyro_noise_dps.to_radians();
    cfg.protocol.sensors.seed = cli.seed;
    cfg.protocol.actuation_delay_s = cli.actuation_delay_ms / 1000.0;
    cfg.protocol.record = cli.plots.is_some() || cli.csv.is_some();
    cfg.controller.fsmc.adaptation = match cli.adaptation {
        Adaptation::Paper => AdaptationLaw::Paper,
        Adaptation::Bounded => AdaptationLaw::Bounded,
    };
    cfg.protocol.kinematics = match cli.kinematics {
        KinematicsArg::Paper => Kinematics::Paper,
        KinematicsArg::Jacobian => Kinematics::Jacobian,
    };
    cfg.protocol.attitude_source = match cli.attitude_source {
        SourceArg::Gyro => AttitudeSource::Gyro,
        SourceArg::Complementary => AttitudeSource::Complementary,
        SourceArg::ImuOrientation => AttitudeSource::ImuOrientation,
    };
    if !cli.gyro_bias_dps.is_finite() {
        return Err(format!("--gyro-bias-dps {}: must be finite", cli.gyro_bias_dps));
    }
    cfg.protocol.sensors.gyro_bias_rad_s = [cli.gyro_bias_dps.to_radians(); 3];
    if let Some(v) = &cli.cg_offset_mm {
        let mm: [f64; 3] = match v.as_slice() {
            [x] => [*x, 0.0, 0.0],
            [x, y, z] => [*x, *y, *z],
            _ => return Err(format!("--cg-offset-mm {v:?}: give X or X,Y,Z")),
        };
        if mm.iter().any(|x| !x.is_finite()) {
            return Err(format!("--cg-offset-mm {v:?}: must be finite"));
        }
        if !(cli.payload_mass_kg.is_finite() && cli.payload_mass_kg > 0.0) {
            return Err(format!("--payload-mass-kg {}: must be finite and > 0", cli.payload_mass_kg));
        }
        cfg.plant.mass_kg[2] = cli.payload_mass_kg;
        for i in 0..3 {
            cfg.plant.cg_offset_m[6 + i] = mm[i] / 1000.0;
        }
    }
    let pose = match &cli.pose {
        None => None,
        Some(v) => match v.as_slice() {
            [r, p, y] if v.iter().all(|x| x.is_finite()) && p.abs() <= 90.0 => Some([*r, *p, *y]),
            _ => return Err(format!("--pose {v:?}: give roll,pitch,yaw in degrees, finite, |pitch| <= 90")),
        },
    };
    if let Some(p) = pose {
        cfg.plant.initial_joint_angles_rad = envelope::joint_angles_for_pose(p);
    }
    if !(cli.yaw_turn_dps.is_finite() && cli.yaw_turn_start_s.is_finite() && cli.yaw_turn_duration_s >= 0.0) {
        return Err("--yaw-turn-*: must be finite, the duration >= 0".into());
    }
    cfg.protocol.scenario.yaw_turn_rate_rad_s = cli.yaw_turn_dps.to_radians();
    cfg.protocol.scenario.yaw_turn_start_s = cli.yaw_turn_start_s;
    cfg.protocol.scenario.yaw_turn_duration_s = cli.yaw_turn_duration_s;
    if !(cli.base_scale.is_finite() && cli.base_scale >= 0.0) {
        return Err(format!("--base-scale {}: must be finite and >= 0", cli.base_scale));
    }
    for a in &mut cfg.protocol.scenario.base_amplitude_rad_s {
        *a *= cli.base_scale;
    }
    for (name, x) in [
        ("--vibration-hz", cli.vibration_hz),
        ("--vibration-dps", cli.vibration_dps),
        ("--gyro-notch-hz", cli.gyro_notch_hz),
        ("--gyro-lowpass-hz", cli.gyro_lowpass_hz),
    ] {
        if !(x.is_finite() && x >= 0.0) {
            return Err(format!("{name} {x}: must be finite and >= 0"));
        }
    }
    if !cli.vibration_study {
        cfg.protocol.scenario.vibration_hz = [cli.vibration_hz; 3];
        cfg.protocol.scenario.vibration_rad_s = [cli.vibration_dps.to_radians(); 3];
        cfg.protocol.gyro_filter.notch_hz = [cli.gyro_notch_hz; 3];
        cfg.protocol.gyro_filter.lowpass_hz = [cli.gyro_lowpass_hz; 3];
    }
    cfg.protocol.gyro_filter.notch_q = cli.gyro_notch_q;
    cfg.protocol.gyro_filter.design(cfg.protocol.control_rate_hz).map_err(|e| format!("--gyro-*: {e}"))?;
    cfg.protocol.validate().map_err(|e| e.to_string())?;
    cfg.plant.validate().map_err(|e| e.to_string())?;
    let kinds: Vec<ControllerKind> = match cli.controller {
        Which::Fsmc => vec![ControllerKind::Fsmc],
        Which::Pi => vec![ControllerKind::Pi],
        Which::Both => ControllerKind::ALL.to_vec(),
    };
    let started = Instant::now();
    let configs: Vec<ControllerConfig> =
        kinds.iter().map(|&kind| ControllerConfig { kind, ..cfg.controller.clone() }).collect();
    if cli.isolation {
        return run_isolation_cli(cli, &cfg, &configs, started);
    }
    if cli.vibration_study {
        if cli.transport != Transport::Inprocess {
            return Err("--vibration-study runs in-process (--transport inprocess)".into());
        }
        if !(cli.vibration_hz > 0.0 && cli.vibration_dps > 0.0) {
            return Err("--vibration-study: give --vibration-hz and --vibration-dps (e.g. 120 and 0.5)".into());
        }
        let lowpass = if cli.gyro_lowpass_hz > 0.0 { cli.gyro_lowpass_hz } else { 40.0 };
        let rows = vibration::run_study(
            &cfg.protocol,
            &cfg.plant,
            &configs,
            cli.vibration_hz,
            cli.vibration_dps.to_radians(),
            lowpass,
        )
        .map_err(|e| e.to_string())?;
        println!(
            "Level hold, {:.0} s, base disturbance x{} plus {} Hz {} deg/s vibration on every base axis; adaptation {}; notch Q {}, low-pass {lowpass} Hz",
            cfg.protocol.duration_s,
            cli.base_scale,
            cli.vibration_hz,
            cli.vibration_dps,
            cfg.controller.fsmc.adaptation.as_str(),
            cli.gyro_notch_q
        );
        println!("{}", vibration::format_table(&rows));
        println!("wall time {:.2} s", started.elapsed().as_secs_f64());
        if let Some(path) = &cli.json {
            let text = serde_json::to_string_pretty(&serde_json::json!({
                "vibration_study": rows,
                "vibration_hz": cli.vibration_hz,
                "vibration_dps": cli.vibration_dps,
                "adaptation": cfg.controller.fsmc.adaptation.as_str(),
                "duration_s": cfg.protocol.duration_s,
            }))
            .map_err(|e| e.to_string())?;
            std::fs::write(path, text).map_err(|e| format!("{}: {e}", path.display()))?;
        }
        return Ok(());
    }
    if cli.envelope || cli.hold {
        if cli.transport != Transport::Inprocess {
            return Err("--envelope and --hold run in-process (--transport inprocess)".into());
        }
        return if cli.envelope {
            run_envelope_cli(cli, &cfg, &configs, started)
        } else {
            run_hold_cli(cli, &cfg, &configs, pose.unwrap_or([0.0; 3]), started)
        };
    }
    let mut runs = Vec::new();
    match cli.transport {
        Transport::Inprocess => {
            let mut recorder = match &cli.record {
                Some(p) => Some(Recorder::create(p).map_err(|e| e.to_string())?),
                None => None,
            };
            let mut record_error: Option<String> = None;
            let n_axes = cfg.protocol.axes.len();
            for (run_index, config) in configs.iter().enumerate() {
                let kind = config.kind;
                let mut last = Instant::now();
                let mut progress = |axis: Axis, t: f64| {
                    if last.elapsed().as_secs_f64() > 1.0 {
                        eprintln!("  {kind} {axis}: t = {t:.0} / {:.0} s", cfg.protocol.duration_s);
                        last = Instant::now();
                    }
                };
                let duration = cfg.protocol.duration_s;
                let joints = cfg.protocol.controller_params(config).joints.to_vec();
                let mut step = 0u64;
                let mut observer = |v: StepView<'_>| {
                    let Some(rec) = recorder.as_mut() else { return };
                    if record_error.is_some() {
                        return;
                    }
                    let axis_index = cfg.protocol.axes.iter().position(|a| *a == v.axis).unwrap_or(0);
                    // Runs and experiments laid end to end in time.
                    let offset = s_to_ns((run_index * n_axes + axis_index) as f64 * duration);
                    if let Err(e) = record_step(rec, &v, offset, &joints, step) {
                        record_error = Some(e.to_string());
                    }
                    step += 1;
                };
                runs.push(
                    run_inprocess_observed(&cfg.protocol, &cfg.plant, config, &mut progress, &mut observer)
                        .map_err(|e| e.to_string())?,
                );
                eprintln!("{kind}: done ({:.2} s wall so far)", started.elapsed().as_secs_f64());
            }
            if let Some(e) = record_error {
                return Err(format!("--record: {e}"));
            }
            if let (Some(rec), Some(path)) = (recorder, &cli.record) {
                let summary = rec.finish().map_err(|e| e.to_string())?;
                eprintln!(
                    "recorded {} messages on {} topics to {}",
                    summary.total,
                    summary.messages.len(),
                    path.display()
                );
            }
        }
        Transport::Ros => {
            if cli.record.is_some() {
                return Err(
                    "--record: recording is available for --transport inprocess (ros2 bag records a ROS run)".into()
                );
            }
            let targets = RosTargets {
                sim: cli.sim_node.clone(),
                controller: cli.controller_node.clone(),
                realtime: cli.realtime,
            };
            let mut progress = |m: String| eprintln!("  {m} ({:.1} s)", started.elapsed().as_secs_f64());
            runs = run_ros(&cfg.protocol, &cfg.plant, &configs, &targets, &mut progress).map_err(|e| e.to_string())?;
        }
    }
    print_and_write(cli, &runs, started.elapsed().as_secs_f64())
}

fn run_envelope_cli(
    cli: &Cli,
    cfg: &ExperimentConfig,
    configs: &[ControllerConfig],
    started: Instant,
) -> Result<(), String> {
    let mut progress = |r: &envelope::HoldResult| {
        if r.diverged {
            eprintln!("  {} {} {:?}: diverged at t = {:.2} s", r.controller, r.kinematics, r.pose_deg, r.t_end_s);
        }
    };
    let results =
        envelope::run_envelope(&cfg.protocol, &cfg.plant, configs, &mut progress).map_err(|e| e.to_string())?;
    println!("{}", envelope::format_table(&results));
    let wall_s = started.elapsed().as_secs_f64();
    println!("wall time {wall_s:.2} s");
    if let Some(path) = &cli.json {
        let doc = serde_json::json!({
            "envelope": envelope::to_json(&results),
            "settle_s": envelope::SETTLE_S,
            "duration_s": cfg.protocol.duration_s,
            "gyro_noise_dps": cli.gyro_noise_dps,
            "cg_offset_m": cfg.plant.cg_offset_m,
            "mass_kg": cfg.plant.mass_kg,
            "adaptation": cfg.controller.fsmc.adaptation.as_str(),
            "wall_time_s": wall_s,
        });
        let text = serde_json::to_string_pretty(&doc).map_err(|e| e.to_string())?;
        std::fs::write(path, text).map_err(|e| format!("{}: {e}", path.display()))?;
    }
    if let Some(dir) = &cli.plots {
        std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
        for config in configs {
            let panels: Vec<(&str, Vec<plots::HeatCell>)> = [Kinematics::Jacobian, Kinematics::Paper]
                .into_iter()
                .map(|k| {
                    let cells = results
                        .iter()
                        .filter(|r| r.controller == config.kind && r.kinematics == k && r.pose_deg[2] == 0.0)
                        .map(|r| plots::HeatCell {
                            roll_deg: r.pose_deg[0],
                            pitch_deg: r.pose_deg[1],
                            rms_dps: (!r.diverged).then(|| r.worst_rms_dps()),
                        })
                        .collect();
                    (if k == Kinematics::Jacobian { "kinematics: jacobian" } else { "kinematics: paper" }, cells)
                })
                .collect();
            let p = dir.join(format!("envelope_{}.svg", config.kind));
            plots::write_envelope_svg(
                &p,
                &format!("{}: payload-rate RMS holding each pose, deg/s (colour: ratio to level)", config.kind),
                &panels,
            )
            .map_err(|e| e.to_string())?;
        }
    }
    Ok(())
}

fn run_isolation_cli(
    cli: &Cli,
    cfg: &ExperimentConfig,
    configs: &[ControllerConfig],
    started: Instant,
) -> Result<(), String> {
    if !(2..=200).contains(&cli.isolation_points) {
        return Err(format!("--isolation-points {}: must be in 2..=200", cli.isolation_points));
    }
    if !(cli.isolation_amplitude_dps.is_finite() && cli.isolation_amplitude_dps > 0.0) {
        return Err(format!("--isolation-amplitude-dps {}: must be finite and > 0", cli.isolation_amplitude_dps));
    }
    let (lo, hi) = match cli.isolation_range_hz.as_slice() {
        [lo, hi] if lo.is_finite() && hi.is_finite() && *lo > 0.0 && hi > lo => (*lo, *hi),
        v => return Err(format!("--isolation-range-hz {v:?}: give LO,HI with 0 < LO < HI")),
    };
    let plan = isolation::IsolationPlan {
        freqs_hz: isolation::log_spaced(lo, hi, cli.isolation_points),
        amplitude_rad_s: cli.isolation_amplitude_dps.to_radians(),
    };
    eprintln!("isolation: {} frequencies, {:.1} s simulated per controller", plan.freqs_hz.len(), plan.simulated_s());
    let mut progress = |p: &isolation::IsolationPoint| {
        let d = p.isolation_db;
        eprintln!(
            "  {} {:7.3} Hz: {:7.2} {:7.2} {:7.2} dB ({:.1} s)",
            p.controller,
            p.freq_hz,
            d[0],
            d[1],
            d[2],
            started.elapsed().as_secs_f64()
        );
    };
    let points = match cli.transport {
        Transport::Inprocess => isolation::run_isolation(&cfg.protocol, &cfg.plant, configs, &plan, &mut progress)
            .map_err(|e| e.to_string())?,
        Transport::Ros => {
            if cli.realtime {
                return Err("--isolation over ROS runs in lockstep (leave out --realtime)".into());
            }
            let targets =
                RosTargets { sim: cli.sim_node.clone(), controller: cli.controller_node.clone(), realtime: false };
            let mut note = |m: String| eprintln!("  {m} ({:.1} s)", started.elapsed().as_secs_f64());
            run_ros_isolation(&cfg.protocol, &cfg.plant, configs, &plan, &targets, &mut note)
                .map_err(|e| e.to_string())?
        }
    };
    println!("{}", isolation::format_table(&points));
    // The acceptance check of the reference set: FSMC at least as deep as PI below 10 Hz.
    let mut worse = Vec::new();
    for f in points.iter().filter(|p| p.controller == ControllerKind::Fsmc && p.freq_hz < 10.0) {
        if let Some(pi) = points.iter().find(|p| p.controller == ControllerKind::Pi && p.freq_hz == f.freq_hz) {
            for i in 0..3 {
                if f.isolation_db[i] > pi.isolation_db[i] {
                    worse.push(format!("{:.3} Hz {}", f.freq_hz, ["x", "y", "z"][i]));
                }
            }
        }
    }
    if configs.len() == 2 {
        if worse.is_empty() {
            println!("FSMC isolates at least as deeply as PI at every frequency below 10 Hz on every axis.");
        } else {
            println!("FSMC isolates less deeply than PI at: {}", worse.join(", "));
        }
    }
    let wall_s = started.elapsed().as_secs_f64();
    println!("wall time {wall_s:.2} s");
    if let Some(path) = &cli.json {
        let doc = serde_json::json!({
            "isolation": isolation::to_json(&points),
            "transport": match cli.transport { Transport::Inprocess => "inprocess", Transport::Ros => "ros" },
            "amplitude_rad_s": plan.amplitude_rad_s,
            "pose_deg": cli.pose,
            "kinematics": cfg.protocol.kinematics.as_str(),
            "gyro_noise_dps": cli.gyro_noise_dps,
            "vibration_hz": cfg.protocol.scenario.vibration_hz,
            "vibration_rad_s": cfg.protocol.scenario.vibration_rad_s,
            "simulated_s_per_controller": plan.simulated_s(),
            "wall_time_s": wall_s,
        });
        let text = serde_json::to_string_pretty(&doc).map_err(|e| e.to_string())?;
        std::fs::write(path, text).map_err(|e| format!("{}: {e}", path.display()))?;
    }
    if let Some(dir) = &cli.plots {
        std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
        let curves: Vec<plots::IsolationCurve> = configs
            .iter()
            .map(|c| plots::IsolationCurve {
                label: c.kind.as_str().to_uppercase(),
                points: points.iter().filter(|p| p.controller == c.kind).map(|p| (p.freq_hz, p.isolation_db)).collect(),
            })
            .collect();
        let p = dir.join("isolation.svg");
        plots::write_isolation_svg(
            &p,
            &format!(
                "Isolation degree 20 log10(RMS w_E / RMS w_B), base rate {:.2} deg/s on all axes, rate hold",
                cli.isolation_amplitude_dps
            ),
            &curves,
        )
        .map_err(|e| e.to_string())?;
        eprintln!("wrote {}", p.display());
    }
    Ok(())
}

fn run_hold_cli(
    cli: &Cli,
    cfg: &ExperimentConfig,
    configs: &[ControllerConfig],
    pose: [f64; 3],
    started: Instant,
) -> Result<(), String> {
    let mut docs = Vec::new();
    for config in configs {
        let mut protocol = cfg.protocol.clone();
        protocol.yaw_mode = match cli.yaw_mode {
            YawArg::Follow => YawMode::Follow,
            YawArg::Lock => YawMode::Lock,
        };
        let r =
            envelope::run_hold(&protocol, &cfg.plant, config, protocol.kinematics, pose, envelope::HoldCommand::Angle)
                .map_err(|e| e.to_string())?;
        let e = r.final_error_rpy_deg;
        println!(
            "{} {} hold {:?} for {:.0} s ({}, {}): rate RMS {:.4} {:.4} {:.4} deg/s{}; final error roll {:+.3} pitch {:+.3} yaw {:+.3} deg",
            r.controller,
            r.kinematics,
            pose,
            r.t_end_s,
            protocol.attitude_source.as_str(),
            protocol.yaw_mode.as_str(),
            r.rate_rms_dps[0],
            r.rate_rms_dps[1],
            r.rate_rms_dps[2],
            if r.diverged { " DIVERGED" } else { "" },
            e[0],
            e[1],
            e[2]
        );
        if cli.yaw_turn_dps != 0.0 {
            let at =
                |t: f64| r.yaw_trace_deg.iter().min_by(|a, b| (a.0 - t).abs().total_cmp(&(b.0 - t).abs())).copied();
            let t0 = cli.yaw_turn_start_s;
            let t1 = t0 + cli.yaw_turn_duration_s;
            let wrap = |a: f64| (a + 180.0).rem_euclid(360.0) - 180.0;
            if let (Some(a), Some(b), Some(c)) = (at(t0), at(t1), at(t1 + 1.5)) {
                println!(
                    "  vehicle turn {:+.1} deg/s for {:.1} s: payload yaw {:+.2} -> {:+.2} -> {:+.2} deg (start, end, end + 1.5 s); \
                     vehicle {:+.2} -> {:+.2} -> {:+.2}; payload - vehicle at end + 1.5 s {:+.2} deg; payload yaw change {:+.2} deg",
                    cli.yaw_turn_dps,
                    cli.yaw_turn_duration_s,
                    a.1,
                    b.1,
                    c.1,
                    a.2,
                    b.2,
                    c.2,
                    wrap(c.1 - c.2),
                    wrap(c.1 - a.1)
                );
            }
        }
        docs.push(serde_json::json!({
            "controller": r.controller.as_str(),
            "kinematics": r.kinematics.as_str(),
            "attitude_source": protocol.attitude_source.as_str(),
            "yaw_mode": protocol.yaw_mode.as_str(),
            "pose_deg": r.pose_deg,
            "duration_s": r.t_end_s,
            "rate_rms_dps": r.rate_rms_dps,
            "diverged": r.diverged,
            "final_error_rpy_deg": r.final_error_rpy_deg,
            "yaw_trace_deg": r.yaw_trace_deg,
        }));
    }
    println!("wall time {:.2} s", started.elapsed().as_secs_f64());
    if let Some(path) = &cli.json {
        let text = serde_json::to_string_pretty(&serde_json::json!({ "hold": docs })).map_err(|e| e.to_string())?;
        std::fs::write(path, text).map_err(|e| format!("{}: {e}", path.display()))?;
    }
    Ok(())
}

fn record_step(
    rec: &mut Recorder,
    v: &StepView<'_>,
    offset_ns: i64,
    joints: &[String],
    step: u64,
) -> Result<(), RecordError> {
    let stamp = offset_ns + v.sample.stamp_ns;
    let sensors = convert::sensor_messages(v.sim, v.sample, stamp, v.applied_nm);
    let truth = convert::truth_messages(v.sim, v.sample, stamp);
    rec.write("/clock", stamp, stamp, &Clock { clock: Time::from_nanos(stamp) })?;
    if let Some(sp) = &sensors.setpoint {
        rec.write("/setpoint/rate", stamp, stamp, sp)?;
    }
    rec.write("/joint_states", stamp, stamp, &sensors.joint_states)?;
    rec.write("/imu", stamp, stamp, &sensors.imu)?;
    rec.write("/gimbal_sim/truth/payload_rate", stamp, stamp, &truth.payload_rate)?;
    rec.write("/gimbal_sim/truth/base_rate", stamp, stamp, &truth.base_rate)?;
    let out = StepOutput { stamp_ns: stamp, ..*v.output };
    let m = convert::controller_messages(&out, v.kind, true, joints, LoopTiming::default(), 0);
    rec.write("/effort", stamp, stamp, &m.effort)?;
    rec.write("/effort_commands", stamp, stamp, &m.effort_commands)?;
    rec.write("/gimbal_controller/state", stamp, stamp, &m.state)?;
    // As the node: debug topics at debug_rate_hz (50 Hz of 1 kHz).
    if step.is_multiple_of(20) {
        rec.write("/gimbal_controller/sliding_surface", stamp, stamp, &m.sliding_surface)?;
        rec.write("/gimbal_controller/sigma", stamp, stamp, &m.sigma)?;
    }
    Ok(())
}

fn print_and_write(cli: &Cli, runs: &[RunResult], wall_s: f64) -> Result<(), String> {
    let find = |k| runs.iter().find(|r| r.controller == k);
    if let (Some(pi), Some(fsmc)) = (find(ControllerKind::Pi), find(ControllerKind::Fsmc)) {
        println!("{}", report::format_tables(pi, fsmc));
    } else {
        for r in runs {
            for e in &r.experiments {
                println!(
                    "{} {:<8} tracking IAE {:.5e} ISE {:.5e}; coupling {} IAE {:.5e}, {} IAE {:.5e}",
                    r.controller,
                    e.axis,
                    e.tracking.iae,
                    e.tracking.ise,
                    e.coupling[0].0,
                    e.coupling[0].1.iae,
                    e.coupling[1].0,
                    e.coupling[1].1.iae
                );
            }
        }
    }
    for r in runs {
        print!("{}", report::format_final_gains(r));
    }
    println!("wall time {wall_s:.2} s");
    if let Some(path) = &cli.json {
        let extra = serde_json::json!({"wall_time_s": wall_s, "gyro_noise_dps": cli.gyro_noise_dps, "seed": cli.seed});
        let doc = report::results_json(runs, extra);
        let text = serde_json::to_string_pretty(&doc).map_err(|e| e.to_string())?;
        std::fs::write(path, text).map_err(|e| format!("{}: {e}", path.display()))?;
    }
    if let Some(dir) = &cli.csv {
        std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
        for r in runs {
            for e in &r.experiments {
                if let Some(s) = &e.series {
                    let p = dir.join(format!("{}_{}.csv", r.controller, e.axis));
                    csv::write_csv(&p, s).map_err(|e| e.to_string())?;
                }
            }
        }
    }
    if let Some(dir) = &cli.plots {
        std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
        for (n, axis) in Axis::ALL.iter().enumerate() {
            let series: Vec<(&str, &crate::experiment::TimeSeries)> = runs
                .iter()
                .filter_map(|r| {
                    r.experiments
                        .iter()
                        .find(|e| e.axis == *axis)
                        .and_then(|e| e.series.as_ref())
                        .map(|s| (r.controller.as_str(), s))
                })
                .collect();
            if series.is_empty() {
                continue;
            }
            let coupled = axis.coupled();
            let p = dir.join(format!("figure{}_{axis}.svg", n + 7));
            plots::write_experiment_svg(
                &p,
                &format!("Figure {}: {axis} frame tracking", n + 7),
                axis.payload_index(),
                [coupled[0].payload_index(), coupled[1].payload_index()],
                &series,
            )
            .map_err(|e| e.to_string())?;
        }
    }
    Ok(())
}
