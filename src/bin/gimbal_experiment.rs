//! Runs the paper's section 4 experiment and prints Tables 1 and 2.

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

use clap::{Parser, ValueEnum};
use gimbal_fsmc::control::{AdaptationLaw, ControllerConfig, ControllerKind};
use gimbal_fsmc::experiment::config::ExperimentConfig;
use gimbal_fsmc::experiment::protocol::{StepView, run_inprocess_observed};
use gimbal_fsmc::experiment::{Axis, RunResult, csv, plots, report};
use gimbal_fsmc::ros::convert::{self, LoopTiming};
use gimbal_fsmc::ros::experiment_client::{RosTargets, run_ros};
use gimbal_fsmc::ros::msgs::{Clock, Time};
use gimbal_fsmc::ros::record::{RecordError, Recorder};
use gimbal_fsmc::runtime::controller::StepOutput;
use gimbal_fsmc::runtime::s_to_ns;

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
#[derive(Debug, Parser)]
#[command(version, about)]
struct Cli {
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
    /// ros transport: the controller's effort topic.
    #[arg(long, default_value = "/effort")]
    effort_topic: String,
}

fn main() -> ExitCode {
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
    cfg.protocol.validate().map_err(|e| e.to_string())?;
    let kinds: Vec<ControllerKind> = match cli.controller {
        Which::Fsmc => vec![ControllerKind::Fsmc],
        Which::Pi => vec![ControllerKind::Pi],
        Which::Both => ControllerKind::ALL.to_vec(),
    };
    let started = Instant::now();
    let configs: Vec<ControllerConfig> =
        kinds.iter().map(|&kind| ControllerConfig { kind, ..cfg.controller.clone() }).collect();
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
                effort_topic: cli.effort_topic.clone(),
                realtime: cli.realtime,
            };
            let mut progress = |m: String| eprintln!("  {m} ({:.1} s)", started.elapsed().as_secs_f64());
            runs = run_ros(&cfg.protocol, &cfg.plant, &configs, &targets, &mut progress).map_err(|e| e.to_string())?;
        }
    }
    print_and_write(cli, &runs, started.elapsed().as_secs_f64())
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
            let series: Vec<(&str, &gimbal_fsmc::experiment::TimeSeries)> = runs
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
