//! The pose and frequency studies of the experiment command: the envelope
//! grid, the isolation sweep and the attitude hold.

use std::time::Instant;

use gimbal_core::control::{ControllerConfig, ControllerKind};
use gimbal_runtime::controller::Kinematics;

use super::{Cli, Transport};
use crate::experiment::config::ExperimentConfig;
use crate::experiment::{envelope, isolation, plots};
use crate::experiment_client::{RosTargets, run_ros_isolation};

pub(super) fn run_envelope_cli(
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

pub(super) fn run_isolation_cli(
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

pub(super) fn run_hold_cli(
    cli: &Cli,
    cfg: &ExperimentConfig,
    configs: &[ControllerConfig],
    pose: [f64; 3],
    started: Instant,
) -> Result<(), String> {
    let mut docs = Vec::new();
    let mut curves = Vec::new();
    for config in configs {
        let mut protocol = cfg.protocol.clone();
        protocol.yaw_mode = cli.yaw_mode;
        let hold = |p: &crate::experiment::Protocol| {
            envelope::run_hold(p, &cfg.plant, config, p.kinematics, pose, envelope::HoldCommand::Angle)
                .map_err(|e| e.to_string())
        };
        let r = hold(&protocol)?;
        let with_ff = protocol.feedforward.any_enabled();
        if cli.plots.is_some() {
            let name = config.kind.as_str().to_uppercase();
            if with_ff {
                // The figure compares: the same hold without the feed-forward.
                let mut off = protocol.clone();
                off.feedforward.friction.enabled = false;
                let r_off = hold(&off)?;
                curves
                    .push(plots::HoldCurve { label: format!("{name}, no feed-forward"), points: r_off.rate_trace_dps });
                curves.push(plots::HoldCurve {
                    label: format!("{name}, feed-forward"),
                    points: r.rate_trace_dps.clone(),
                });
            } else {
                curves.push(plots::HoldCurve { label: name, points: r.rate_trace_dps.clone() });
            }
        }
        let e = r.final_error_rpy_deg;
        println!(
            "{} {} hold {:?} for {:.0} s ({}, {}): rate RMS {:.4} {:.4} {:.4} deg/s{}; final error roll {:+.3} pitch {:+.3} yaw {:+.3} deg, heading {:+.3} deg, tilt {:.3} deg",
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
            e[2],
            r.final_heading_error_deg,
            r.final_tilt_error_deg
        );
        if protocol.scenario.accelerates() {
            let (t0, hold, g) = gimbal_plant::runtime::FLIGHT_TURN;
            let worst = |axis: usize| {
                r.error_trace_deg
                    .iter()
                    .filter(|(t, _)| *t >= t0 + 1.0 && *t <= t0 + hold - 1.0)
                    .map(|(_, e)| e[axis].abs())
                    .fold(0.0, f64::max)
            };
            println!(
                "  coordinated turn ({:.2} g, {t0:.0}-{:.0} s): largest roll error {:.3} deg, pitch {:.3} deg (heading source {})",
                g * protocol.scenario.flight_scale,
                t0 + hold,
                worst(0),
                worst(1),
                protocol.heading_source.as_str()
            );
        }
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
            "final_heading_error_deg": r.final_heading_error_deg,
            "final_tilt_error_deg": r.final_tilt_error_deg,
            "yaw_trace_deg": r.yaw_trace_deg,
        }));
    }
    println!("wall time {:.2} s", started.elapsed().as_secs_f64());
    if let Some(dir) = &cli.plots {
        std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
        let p = dir.join("hold.svg");
        let title = format!(
            "Payload rate, hold {pose:?} deg, scenario {} (x{}), {} yaw, {} mapping",
            cfg.protocol.scenario.profile.as_str(),
            cfg.protocol.scenario.flight_scale,
            cli.yaw_mode.as_str(),
            cfg.protocol.kinematics.as_str()
        );
        plots::write_hold_svg(&p, &title, &curves).map_err(|e| e.to_string())?;
    }
    if let Some(path) = &cli.json {
        let text = serde_json::to_string_pretty(&serde_json::json!({ "hold": docs })).map_err(|e| e.to_string())?;
        std::fs::write(path, text).map_err(|e| format!("{}: {e}", path.display()))?;
    }
    Ok(())
}

/// `--scenario orbit|pass`: the camera pointed at the world origin while the
/// vehicle flies it (in process; the Jacobian mapping, the complementary
/// estimate with the vehicle's heading, the feed-forwards as
/// `--feedforward` sets them), per controller: the angle between the true
/// camera axis and the true line of sight after 2 s.
pub(super) fn run_point_cli(
    cli: &Cli,
    cfg: &ExperimentConfig,
    configs: &[ControllerConfig],
    started: Instant,
) -> Result<(), String> {
    let mut protocol = cfg.protocol.clone();
    protocol.attitude_source = gimbal_core::control::estimator::AttitudeSource::Complementary;
    let scenario = protocol.scenario.profile.as_str();
    let mut rows = Vec::new();
    for config in configs {
        let r = crate::experiment::point_at::run_point_at(&protocol, &cfg.plant, config, [0.0; 3])
            .map_err(|e| e.to_string())?;
        println!(
            "{} {scenario} ({:.0} s, feed-forward {}): camera axis to target RMS {:.3} deg, max {:.3} deg after {} s; closest to the vertical {:.2} deg{}",
            config.kind.as_str(),
            protocol.duration_s,
            if protocol.feedforward.any_enabled() { "on" } else { "off" },
            r.rms_deg,
            r.max_deg,
            crate::experiment::point_at::SETTLE_S,
            r.min_from_vertical_deg,
            if r.diverged { " DIVERGED" } else { "" }
        );
        rows.push(serde_json::json!({
            "controller": config.kind.as_str(),
            "scenario": scenario,
            "rms_deg": r.rms_deg,
            "max_deg": r.max_deg,
            "min_from_vertical_deg": r.min_from_vertical_deg,
            "diverged": r.diverged,
        }));
    }
    println!("wall time {:.2} s", started.elapsed().as_secs_f64());
    if let Some(path) = &cli.json {
        let text =
            serde_json::to_string_pretty(&serde_json::json!({ "point_at": rows, "duration_s": protocol.duration_s }))
                .map_err(|e| e.to_string())?;
        std::fs::write(path, text).map_err(|e| format!("{}: {e}", path.display()))?;
    }
    Ok(())
}
