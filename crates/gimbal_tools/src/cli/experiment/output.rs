//! What the experiment command writes: the recorded topics of an in-process
//! run, the tables, JSON, CSV and plots of the paper's experiment.

use gimbal_core::Axis;
use gimbal_core::control::ControllerKind;
use gimbal_ros::convert::{self, LoopTiming};
use gimbal_ros::msgs::{Clock, Time};
use gimbal_runtime::controller::StepOutput;

use super::Cli;
use crate::experiment::protocol::StepView;
use crate::experiment::{RunResult, csv, plots, report};
use crate::mcap_recorder::{RecordError, Recorder};

pub(super) fn record_step(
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

pub(super) fn print_and_write(cli: &Cli, runs: &[RunResult], wall_s: f64) -> Result<(), String> {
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
