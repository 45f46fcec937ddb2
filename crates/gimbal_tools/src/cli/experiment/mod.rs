//! Runs the paper's section 4 experiment and prints Tables 1 and 2.

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

use clap::{Parser, ValueEnum};
use gimbal_core::Axis;
use gimbal_core::control::estimator::{AttitudeSource, HeadingSource};
use gimbal_core::control::{AdaptationLaw, ControllerConfig, ControllerKind};
use gimbal_core::params::Parameters;
use gimbal_core::time::s_to_ns;
use gimbal_plant::runtime::Profile;
use gimbal_runtime::controller::{Kinematics, YawMode};

use super::spelled;
use crate::experiment::config::ExperimentConfig;
use crate::experiment::protocol::{StepView, run_inprocess_observed};
use crate::experiment::{envelope, vibration};
use crate::experiment_client::{RosTargets, run_ros};
use crate::mcap_recorder::Recorder;
use output::{print_and_write, record_step};
use studies::{run_envelope_cli, run_hold_cli, run_isolation_cli, run_point_cli};

mod output;
mod studies;

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum Transport {
    /// Plant and controller in this process, no DDS.
    Inprocess,
    /// Drive running gimbal_sim and gimbal_controller nodes over ROS 2 in lockstep.
    Ros,
}

/// Which feed-forward the controller adds (`feedforward.*`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum Feedforward {
    /// None: the paper's runs.
    Off,
    /// The joints' friction at the measured joint rates, with the
    /// `feedforward.friction.*` coefficients of --params (as gimbal_tune writes them).
    Friction,
    /// The frames' inertial coupling from the vehicle's rate and its
    /// derivative (a frame IMU at the loop rate), with the
    /// `feedforward.frame.inertia_*` of --params, or the simulator's
    /// inertias times --frame-model-scale when --params gives none.
    Frame,
    /// Friction and frame motion.
    Both,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum Which {
    Fsmc,
    Pi,
    Both,
}

/// Runs the paper's experiment (Tables 1 and 2) in-process or over ROS 2;
/// or, with --envelope / --hold, holds the payload at poses across the
/// pointing envelope.
#[derive(Debug, Parser)]
#[command(version, about)]
struct Cli {
    /// The controller's payload -> joint torque mapping (default: the paper's
    /// pairing, which reproduces its tables).
    #[arg(long, value_parser = spelled::<Kinematics>(Kinematics::SPELLINGS), default_value = "paper")]
    kinematics: Kinematics,
    /// The controller's attitude source.
    #[arg(long, value_parser = spelled::<AttitudeSource>(AttitudeSource::SPELLINGS), default_value = "gyro")]
    attitude_source: AttitudeSource,
    /// What holds the controller's heading: none, or vehicle (the simulator's
    /// base attitude as the autopilot's; needs --attitude-source complementary).
    #[arg(long, value_parser = spelled::<HeadingSource>(HeadingSource::SPELLINGS), default_value = "none")]
    heading_source: HeadingSource,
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
    #[arg(long, value_parser = spelled::<YawMode>(YawMode::SPELLINGS), default_value = "follow")]
    yaw_mode: YawMode,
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
    /// The vehicle's motion on top of the base sinusoids: paper (none),
    /// flight (rocking, 60 deg/s yaw turns, a 0.3 g coordinated turn; see
    /// docs/flight.md); orbit and pass fly about the world origin (radius
    /// 20 m, 5 m/s, 10 m up, the rocking on top) with the camera pointed at
    /// it, and print the pointing error (in process).
    #[arg(long, default_value = "paper")]
    scenario: String,
    /// Scale of the flight profile (1: as described; 0: none).
    #[arg(long, default_value_t = 1.0)]
    flight_scale: f64,
    /// The controller's feed-forward: off (the paper's runs), friction
    /// (coefficients from --params), frame, both.
    #[arg(long, value_enum, default_value = "off")]
    feedforward: Feedforward,
    /// With --feedforward frame|both and no feedforward.frame.inertia_* in
    /// --params: the frame model's inertias are the simulator's times this
    /// (1: an exact model; 0.7 or 1.3: a 30 % error).
    #[arg(long, default_value_t = 1.0)]
    frame_model_scale: f64,
    /// Bias of the simulated frame IMU's rate on each axis (vehicle.gyro_bias_rad_s), deg/s.
    #[arg(long, default_value_t = 0.0)]
    frame_gyro_bias_dps: f64,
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
    /// Adaptation law of the FSMC runs: paper, the paper's laws (29), (30)
    /// as published; bounded, projection, leakage, dead zone and anti-windup
    /// (see README).
    #[arg(long, value_parser = spelled::<AdaptationLaw>(AdaptationLaw::SPELLINGS), default_value = "paper")]
    adaptation: AdaptationLaw,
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
    gimbal_ros::console::tool_logger().init();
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
    // The switch decides, whatever the file's `enabled` flags say.
    cfg.protocol.scenario.profile = cli.scenario.parse::<Profile>().map_err(|e| format!("--scenario: {e}"))?;
    if !(cli.flight_scale.is_finite() && cli.flight_scale >= 0.0) {
        return Err(format!("--flight-scale {}: must be finite and >= 0", cli.flight_scale));
    }
    cfg.protocol.scenario.flight_scale = cli.flight_scale;
    let ff = &mut cfg.protocol.feedforward;
    ff.friction.enabled = matches!(cli.feedforward, Feedforward::Friction | Feedforward::Both);
    if ff.friction.enabled && ff.friction.viscous_nm_s_per_rad == [0.0; 3] && ff.friction.coulomb_nm == [0.0; 3] {
        return Err("--feedforward friction: the feedforward.friction.* coefficients are all zero: give --params with them (gimbal_tune writes them)".into());
    }
    ff.frame.enabled = matches!(cli.feedforward, Feedforward::Frame | Feedforward::Both);
    let frame = &mut ff.frame;
    if frame.enabled
        && [frame.inertia_azimuth_kg_m2, frame.inertia_roll_kg_m2, frame.inertia_pitch_kg_m2]
            .iter()
            .flatten()
            .all(|&j| j == 0.0)
    {
        // The frames' model as an integrator has it from CAD: here the
        // simulator's own inertias (scale them with --frame-model-scale).
        let k = cli.frame_model_scale;
        if !(k.is_finite() && k >= 0.0) {
            return Err(format!("--frame-model-scale {k}: must be finite and >= 0"));
        }
        frame.inertia_azimuth_kg_m2 = cfg.plant.inertia_azimuth_kg_m2.map(|j| j * k);
        frame.inertia_roll_kg_m2 = cfg.plant.inertia_roll_kg_m2.map(|j| j * k);
        frame.inertia_pitch_kg_m2 = cfg.plant.inertia_pitch_kg_m2.map(|j| j * k);
    }
    cfg.protocol.axes =
        cli.axes.iter().map(|a| a.parse::<Axis>().map_err(|e| format!("--axes: {e}"))).collect::<Result<_, _>>()?;
    if cfg.protocol.axes.is_empty() {
        return Err("--axes: at least one experiment".into());
    }
    cfg.protocol.sensors.gyro_noise_rad_s = cli.gyro_noise_dps.to_radians();
    cfg.protocol.sensors.seed = cli.seed;
    cfg.protocol.actuation_delay_s = cli.actuation_delay_ms / 1000.0;
    cfg.protocol.record = cli.plots.is_some() || cli.csv.is_some();
    cfg.controller.fsmc.adaptation = cli.adaptation;
    cfg.protocol.kinematics = cli.kinematics;
    cfg.protocol.attitude_source = cli.attitude_source;
    cfg.protocol.heading_source = cli.heading_source;
    if !cli.gyro_bias_dps.is_finite() {
        return Err(format!("--gyro-bias-dps {}: must be finite", cli.gyro_bias_dps));
    }
    cfg.protocol.sensors.gyro_bias_rad_s = [cli.gyro_bias_dps.to_radians(); 3];
    if !cli.frame_gyro_bias_dps.is_finite() {
        return Err(format!("--frame-gyro-bias-dps {}: must be finite", cli.frame_gyro_bias_dps));
    }
    cfg.protocol.frame_gyro_bias_rad_s = [cli.frame_gyro_bias_dps.to_radians(); 3];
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
    if matches!(cfg.protocol.scenario.profile, Profile::Orbit | Profile::Pass) {
        if cli.transport != Transport::Inprocess || cli.envelope || cli.hold || cli.isolation {
            return Err(format!(
                "--scenario {}: the camera pointed at the world origin while the vehicle flies it, in process (--transport inprocess; over ROS 2 the controller's ~/point_at action does it)",
                cli.scenario
            ));
        }
        return run_point_cli(cli, &cfg, &configs, started);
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
