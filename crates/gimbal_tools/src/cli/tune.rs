//! Automatic tuning: excite each joint in turn within a torque and angle
//! budget, identify inertia and friction by least squares, derive the FSMC,
//! PI and gyro-filter settings, and write them as a ROS 2 parameter file.

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

use crate::experiment::config::ExperimentConfig;
use crate::experiment::report;
use crate::tune::{self, ExcitationPlan, JOINT_NAMES, Phase, RuleInputs, TuneOutcome, rule};
use clap::{Parser, ValueEnum};
use gimbal_core::Axis;
use gimbal_core::params::Parameters;

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum Transport {
    /// Against the simulator in this process (lockstep, no DDS).
    Inprocess,
    /// Against a running gimbal_sim (mode realtime) or hardware over ROS 2:
    /// subscribe joint_states and imu, publish effort. Stop gimbal_controller first.
    Ros,
}

/// Auto-tunes the gimbal: a safe excitation on each joint, identification of
/// inertia, viscous and Coulomb friction, gains by the rule of
/// docs/tuning.md, written as a params YAML for gimbal_controller.
#[derive(Debug, Parser)]
#[command(version, about)]
struct Cli {
    /// Where the gimbal is.
    #[arg(long, value_enum, default_value = "inprocess")]
    transport: Transport,
    /// The starting parameter file (gimbal_controller: gains the rule does not
    /// set are kept; gimbal_sim: the simulated plant, in-process).
    #[arg(long)]
    params_file: Option<PathBuf>,
    /// Write the tuned parameters here (default: print them on stdout).
    #[arg(long, short)]
    output: Option<PathBuf>,
    /// Print the plan and its budget, move nothing.
    #[arg(long)]
    dry_run: bool,
    /// Largest |torque| on any joint, N·m.
    #[arg(long, default_value_t = 0.3)]
    torque_budget_nm: f64,
    /// Largest joint excursion from the start angles, deg.
    #[arg(long, default_value_t = 10.0)]
    angle_budget_deg: f64,
    /// Chirp length per joint, s.
    #[arg(long, default_value_t = 6.0)]
    chirp_s: f64,
    /// Quiet hold at the start (gyro noise and vibration), s.
    #[arg(long, default_value_t = 2.0)]
    quiet_s: f64,
    /// Control rate the gains are designed for, Hz (default: the file's rate_hz, else 1000).
    #[arg(long)]
    rate_hz: Option<f64>,
    /// In-process: scale the simulated plant's inertias (a different gimbal).
    #[arg(long, default_value_t = 1.0)]
    inertia_scale: f64,
    /// In-process: base disturbance scale (1 = the paper's 2*pi*cos(2*pi*t) deg/s, 0 = still).
    #[arg(long, default_value_t = 1.0)]
    base_scale: f64,
    /// In-process: gyro white noise, deg/s RMS.
    #[arg(long, default_value_t = 0.0)]
    gyro_noise_dps: f64,
    /// In-process: frame vibration frequency on all base axes, Hz (0: none).
    #[arg(long, default_value_t = 0.0)]
    vibration_hz: f64,
    /// In-process: frame vibration amplitude on all base axes, deg/s.
    #[arg(long, default_value_t = 0.0)]
    vibration_dps: f64,
    /// In-process: afterwards run the paper's experiment on the same plant with
    /// the tuned gains and with the starting gains, and print both.
    #[arg(long)]
    verify: bool,
    /// Write identification, gains and verification as JSON here.
    #[arg(long)]
    json: Option<PathBuf>,
    /// ros transport: joint-state topic.
    #[arg(long, default_value = "/joint_states")]
    joint_states_topic: String,
    /// ros transport: IMU topic.
    #[arg(long, default_value = "/imu")]
    imu_topic: String,
    /// ros transport: effort topic.
    #[arg(long, default_value = "/effort")]
    effort_topic: String,
    /// ros transport: joint names (azimuth, roll, pitch).
    #[arg(long, value_delimiter = ',', default_value = "azimuth_joint,roll_joint,pitch_joint")]
    joints: Vec<String>,
}

/// The command: parses `std::env::args`, runs, prints.
#[must_use]
pub fn main() -> ExitCode {
    gimbal_ros::console::tool_logger().init();
    let cli = Cli::parse();
    match run(&cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("gimbal_tune: error: {e}");
            ExitCode::FAILURE
        }
    }
}

fn finite_pos(name: &str, x: f64) -> Result<(), String> {
    if x.is_finite() && x > 0.0 { Ok(()) } else { Err(format!("{name} {x}: must be finite and > 0")) }
}

fn finite_nonneg(name: &str, x: f64) -> Result<(), String> {
    if x.is_finite() && x >= 0.0 { Ok(()) } else { Err(format!("{name} {x}: must be finite and >= 0")) }
}

fn run(cli: &Cli) -> Result<(), String> {
    let started = Instant::now();
    finite_pos("--torque-budget-nm", cli.torque_budget_nm)?;
    finite_pos("--angle-budget-deg", cli.angle_budget_deg)?;
    finite_pos("--inertia-scale", cli.inertia_scale)?;
    finite_nonneg("--base-scale", cli.base_scale)?;
    finite_nonneg("--gyro-noise-dps", cli.gyro_noise_dps)?;
    finite_nonneg("--vibration-hz", cli.vibration_hz)?;
    finite_nonneg("--vibration-dps", cli.vibration_dps)?;
    if cli.joints.len() != 3 || cli.joints.iter().any(String::is_empty) {
        return Err(format!("--joints {:?}: give three names (azimuth, roll, pitch)", cli.joints));
    }
    let mut cfg = ExperimentConfig::default();
    if let Some(p) = &cli.params_file {
        cfg = cfg.apply_file(p).map_err(|e| e.to_string())?;
    }
    let rate_hz = cli.rate_hz.unwrap_or(cfg.protocol.control_rate_hz);
    finite_pos("--rate-hz", rate_hz)?;
    let plan = ExcitationPlan {
        torque_budget_nm: cli.torque_budget_nm,
        angle_budget_rad: cli.angle_budget_deg.to_radians(),
        chirp_s: cli.chirp_s,
        quiet_s: cli.quiet_s,
        ..ExcitationPlan::default()
    };
    plan.validate().map_err(|e| e.to_string())?;
    let transport = match cli.transport {
        Transport::Inprocess => "in-process simulator",
        Transport::Ros => "ROS 2 (joint_states, imu in; effort out)",
    };
    eprintln!("gimbal_tune: plan against the {transport}, {rate_hz} Hz:\n{}", plan.describe());
    if cli.dry_run {
        println!("{}", plan.describe());
        println!("dry run: nothing moved.");
        return Ok(());
    }
    if cli.verify && cli.transport != Transport::Inprocess {
        return Err("--verify runs the experiment in-process (--transport inprocess)".into());
    }
    let plant = tune::scaled_inertia(&cfg.plant, cli.inertia_scale);
    let mut progress = |phase: Phase, t: f64| {
        let what = match phase {
            Phase::Quiet => "quiet hold: gyro noise and vibration".to_owned(),
            Phase::Excite(j) => format!("exciting {}", JOINT_NAMES[j]),
            Phase::Rest(j) => format!("{} done, settling", JOINT_NAMES[j]),
            Phase::Done => "done".to_owned(),
        };
        eprintln!("  t = {t:6.2} s: {what} ({:.1} s wall)", started.elapsed().as_secs_f64());
    };
    let outcome: TuneOutcome = match cli.transport {
        Transport::Inprocess => {
            let mut sp = cfg.protocol.sim_params(&plant, Axis::Azimuth);
            sp.rate_hz = rate_hz;
            sp.gyro_noise_rad_s = cli.gyro_noise_dps.to_radians();
            for a in &mut sp.scenario.base_amplitude_rad_s {
                *a *= cli.base_scale;
            }
            sp.scenario.vibration_hz = [cli.vibration_hz; 3];
            sp.scenario.vibration_rad_s = [cli.vibration_dps.to_radians(); 3];
            tune::tune_inprocess(&sp, plan.clone(), &mut progress).map_err(|e| e.to_string())?.0
        }
        Transport::Ros => {
            let topics = crate::tune_client::TuneTopics {
                joint_states: cli.joint_states_topic.clone(),
                imu: cli.imu_topic.clone(),
                effort: cli.effort_topic.clone(),
                joints: [cli.joints[0].clone(), cli.joints[1].clone(), cli.joints[2].clone()],
            };
            crate::tune_client::tune_over_ros(plan.clone(), rate_hz, &topics, &mut progress)
                .map_err(|e| e.to_string())?
        }
    };
    let inputs = RuleInputs {
        models: outcome.models,
        rate_hz,
        gyro_noise_rad_s: outcome.gyro_noise_rad_s,
        vibration: outcome.vibration,
    };
    let gains = rule::derive_gains(&inputs, &cfg.controller.fsmc, &cfg.controller.pi);
    let truth = (cli.transport == Transport::Inprocess).then(|| tune::true_models(&plant));
    eprintln!("\nidentified (joint: inertia kg·m², viscous N·m·s/rad, Coulomb N·m; residual N·m):");
    for (i, m) in outcome.models.iter().enumerate() {
        let vs = truth.map_or(String::new(), |t| {
            let t = t[i];
            format!(
                "   simulator {:.5} {:.4} {:.4}: errors {:+.1} % {:+.1} % {:+.1} %",
                t.inertia_kg_m2,
                t.viscous_nm_s_per_rad,
                t.coulomb_nm,
                100.0 * (m.inertia_kg_m2 / t.inertia_kg_m2 - 1.0),
                100.0 * (m.viscous_nm_s_per_rad / t.viscous_nm_s_per_rad - 1.0),
                100.0 * (m.coulomb_nm / t.coulomb_nm - 1.0)
            )
        });
        eprintln!(
            "  {:8} {:.5} {:.4} {:.4}; {:.4} ({} windows, latency {} samples){vs}",
            JOINT_NAMES[i],
            m.inertia_kg_m2,
            m.viscous_nm_s_per_rad,
            m.coulomb_nm,
            m.residual_rms_nm,
            m.windows,
            m.delay_samples
        );
    }
    let n = outcome.gyro_noise_rad_s.map(f64::to_degrees);
    eprintln!("  gyro noise x/y/z {:.4} {:.4} {:.4} deg/s RMS", n[0], n[1], n[2]);
    for (axis, v) in ["x", "y", "z"].iter().zip(&outcome.vibration) {
        if let Some(v) = v {
            eprintln!("  vibration on gyro {axis}: {:.1} Hz, {:.3} deg/s", v.freq_hz, v.amplitude_rad_s.to_degrees());
        }
    }
    eprintln!(
        "  peak torque {:.3} N·m (budget {:.3}), peak excursion {:.2} deg (budget {:.2}); {:.1} s of excitation",
        outcome.peak_torque_nm,
        plan.torque_budget_nm,
        outcome.peak_excursion_rad.to_degrees(),
        cli.angle_budget_deg,
        outcome.duration_s
    );
    let header = vec![
        format!("gimbal_tune {} ({transport}, {rate_hz} Hz): rule of docs/tuning.md", env!("CARGO_PKG_VERSION")),
        format!(
            "identified J = [{:.5}, {:.5}, {:.5}] kg·m², crossover {:.2} Hz",
            outcome.models[0].inertia_kg_m2,
            outcome.models[1].inertia_kg_m2,
            outcome.models[2].inertia_kg_m2,
            gains.crossover_hz
        ),
    ];
    let yaml = rule::to_params_yaml(&gains, "/**/gimbal_controller", &header);
    match &cli.output {
        Some(p) => {
            std::fs::write(p, &yaml).map_err(|e| format!("{}: {e}", p.display()))?;
            eprintln!("wrote {}", p.display());
        }
        None => print!("{yaml}"),
    }
    let mut verify_json = serde_json::Value::Null;
    if cli.verify {
        // Read the YAML back as the nodes would: proof it is ready for --params-file.
        let tmp = std::env::temp_dir().join(format!("gimbal_tune_{}.yaml", std::process::id()));
        std::fs::write(&tmp, &yaml).map_err(|e| format!("{}: {e}", tmp.display()))?;
        let tuned_cfg = cfg.apply_file(&tmp).map_err(|e| format!("the written YAML does not load: {e}"));
        let _ = std::fs::remove_file(&tmp);
        let tuned_cfg = tuned_cfg?;
        let mut protocol = cfg.protocol.clone();
        protocol.control_rate_hz = rate_hz;
        let v = tune::verify(&protocol, &plant, &tuned_cfg.controller, &cfg.controller).map_err(|e| e.to_string())?;
        let ((pi_t, fsmc_t), (pi_s, fsmc_s)) = (&v.tuned, &v.starting);
        let (nt, tt) = tune::fsmc_below_pi(pi_t, fsmc_t);
        let (ns, ts) = tune::fsmc_below_pi(pi_s, fsmc_s);
        let tracking = tune::tracking_iae;
        println!("\nverification on this plant (the paper's experiment, {} s per axis):", protocol.duration_s);
        println!("  tuned gains:    FSMC below PI on {nt} of {tt} entries");
        for e in report::entries(pi_t, fsmc_t) {
            let what = e
                .coupling_into
                .map_or_else(|| format!("{} tracking", e.experiment), |c| format!("{} -> {c} coupling", e.experiment));
            for (m, f, p) in [("IAE", e.fsmc.iae, e.pi.iae), ("ISE", e.fsmc.ise, e.pi.ise)] {
                if f >= p {
                    println!("    not below: {what} {m}: FSMC {f:.4e} vs PI {p:.4e}");
                }
            }
        }
        println!("  starting gains: FSMC below PI on {ns} of {ts} entries");
        let fmt = |v: &[f64]| v.iter().map(|x| format!("{x:.4}")).collect::<Vec<_>>().join(" ");
        println!("  tracking IAE (azimuth pitch roll), deg/s·s:");
        println!("    FSMC tuned {}   starting {}", fmt(&tracking(fsmc_t)), fmt(&tracking(fsmc_s)));
        println!("    PI   tuned {}   starting {}", fmt(&tracking(pi_t)), fmt(&tracking(pi_s)));
        verify_json = serde_json::json!({
            "tuned": { "fsmc_below_pi": nt, "entries": tt, "fsmc_tracking_iae": tracking(fsmc_t), "pi_tracking_iae": tracking(pi_t),
                       "tables": report::results_json(&[pi_t.clone(), fsmc_t.clone()], serde_json::Value::Null) },
            "starting": { "fsmc_below_pi": ns, "entries": ts, "fsmc_tracking_iae": tracking(fsmc_s), "pi_tracking_iae": tracking(pi_s) },
        });
    }
    if let Some(p) = &cli.json {
        let doc = serde_json::json!({
            "models": outcome.models,
            "simulator_models": truth,
            "gyro_noise_rad_s": outcome.gyro_noise_rad_s,
            "vibration": outcome.vibration,
            "peak_torque_nm": outcome.peak_torque_nm,
            "peak_excursion_rad": outcome.peak_excursion_rad,
            "excitation_s": outcome.duration_s,
            "gains": gains.fsmc.describe().into_iter().chain(gains.pi.describe()).map(|d| (d.name, d.value.to_string())).collect::<std::collections::BTreeMap<_, _>>(),
            "notch_hz": gains.gyro_filter.notch_hz,
            "crossover_hz": gains.crossover_hz,
            "inertia_scale": cli.inertia_scale,
            "verify": verify_json,
            "wall_time_s": started.elapsed().as_secs_f64(),
        });
        let text = serde_json::to_string_pretty(&doc).map_err(|e| e.to_string())?;
        std::fs::write(p, text).map_err(|e| format!("{}: {e}", p.display()))?;
    }
    Ok(())
}
