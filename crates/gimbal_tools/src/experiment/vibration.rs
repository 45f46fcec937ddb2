//! Frame vibration against the gyro filters: the payload held level (rate
//! hold at zero) on the protocol's base motion (by default the paper's
//! disturbance) plus a vibration line, with and without the controller's
//! gyro filter, measuring payload-rate RMS, effort and the FSMC's adaptive
//! gains over time.

use crate::experiment::protocol::{Protocol, ProtocolError, Setpoint, run_pair};
use gimbal_core::Axis;
use gimbal_core::control::ControllerConfig;
use gimbal_core::control::filter::GyroFilterParams;
use gimbal_plant::PlantParams;

/// Settling time left out of the RMS figures, s.
pub const SETTLE_S: f64 = 1.0;

/// One level hold.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct HoldStats {
    /// Case label.
    pub case: String,
    /// The controller.
    pub controller: gimbal_core::control::ControllerKind,
    /// Payload-rate RMS after the settling time (x, y, z), rad/s.
    pub payload_rms_rad_s: [f64; 3],
    /// Effort RMS per joint (azimuth, roll, pitch), N·m.
    pub effort_rms_nm: [f64; 3],
    /// Largest |f_ij| at the checkpoints (one per `checkpoints_s`), N·m (FSMC).
    pub f_max_abs_nm: Vec<f64>,
    /// Largest σ_i at the checkpoints, N·m·s/rad (FSMC).
    pub sigma_max: Vec<f64>,
    /// The checkpoint times, s.
    pub checkpoints_s: Vec<f64>,
    /// Steps with a saturated joint.
    pub saturated_steps: u64,
}

impl HoldStats {
    /// The largest of the three payload-rate RMS values, rad/s.
    #[must_use]
    pub fn worst_rms_rad_s(&self) -> f64 {
        self.payload_rms_rad_s.iter().fold(0.0_f64, |m, x| m.max(*x))
    }
}

/// Holds the payload level for `protocol.duration_s` with the vibration
/// (`vibration_hz`, `vibration_rad_s` on every base axis) and the gyro
/// filter given; gains are sampled at `checkpoints` (each ≤ the duration).
///
/// # Errors
/// [`ProtocolError`] for invalid settings or a diverging run.
#[allow(clippy::too_many_arguments)]
pub fn run_hold(
    protocol: &Protocol,
    plant: &PlantParams,
    config: &ControllerConfig,
    case: &str,
    vibration_hz: f64,
    vibration_rad_s: f64,
    filter: GyroFilterParams,
    checkpoints: &[f64],
) -> Result<HoldStats, ProtocolError> {
    let mut p = protocol.clone();
    p.scenario.vibration_hz = [vibration_hz; 3];
    p.scenario.vibration_rad_s = [vibration_rad_s; 3];
    p.gyro_filter = filter;
    p.validate()?;
    let mut sp = p.sim_params(plant, Axis::Azimuth);
    sp.scenario.command_axis = None;
    let (mut n, mut w2, mut e2, mut sat) = (0u64, [0.0; 3], [0.0; 3], 0u64);
    let (mut fmax, mut smax) = (Vec::new(), Vec::new());
    let mut next = 0usize;
    let zero = |_: &gimbal_plant::runtime::SimSample| Setpoint::Rate([0.0; 3]);
    run_pair(&sp, p.controller_params(config), Axis::Azimuth, &zero, &mut |s, _, out| {
        let t = s.truth.t_s;
        if t >= SETTLE_S {
            n += 1;
            for i in 0..3 {
                w2[i] += s.truth.payload_rate_rad_s[i].powi(2);
                e2[i] += out.effort_nm[i].powi(2);
            }
        }
        sat += u64::from(out.report.saturated.iter().any(|&x| x));
        while next < checkpoints.len() && t + 0.5 * p.period_s() >= checkpoints[next] {
            fmax.push(out.report.f.iter().flatten().fold(0.0_f64, |m, x| m.max(x.abs())));
            smax.push(out.report.sigma.iter().fold(0.0_f64, |m, x| m.max(*x)));
            next += 1;
        }
        true
    })?;
    let k = n.max(1) as f64;
    Ok(HoldStats {
        case: case.to_owned(),
        controller: config.kind,
        payload_rms_rad_s: w2.map(|x| (x / k).sqrt()),
        effort_rms_nm: e2.map(|x| (x / k).sqrt()),
        f_max_abs_nm: fmax,
        sigma_max: smax,
        checkpoints_s: checkpoints[..next].to_vec(),
        saturated_steps: sat,
    })
}

/// The study: per controller, no vibration, vibration without a filter,
/// vibration with a notch at its frequency (Q 2), vibration with a
/// low-pass at `lowpass_hz`.
///
/// # Errors
/// As [`run_hold`].
pub fn run_study(
    protocol: &Protocol,
    plant: &PlantParams,
    configs: &[ControllerConfig],
    vibration_hz: f64,
    vibration_rad_s: f64,
    lowpass_hz: f64,
) -> Result<Vec<HoldStats>, ProtocolError> {
    let d = protocol.duration_s;
    // The last sample is one period before the end.
    let end = d - protocol.period_s();
    let checkpoints: Vec<f64> = [d / 3.0, 2.0 * d / 3.0, end].to_vec();
    let off = GyroFilterParams { ..protocol.gyro_filter };
    let notch = GyroFilterParams { notch_hz: [vibration_hz; 3], notch_q: 2.0, ..off };
    let lowpass = GyroFilterParams { lowpass_hz: [lowpass_hz; 3], ..off };
    let mut out = Vec::new();
    for c in configs {
        for (case, hz, amp, f) in [
            ("no vibration", 0.0, 0.0, off),
            ("vibration, no filter", vibration_hz, vibration_rad_s, off),
            ("vibration, notch", vibration_hz, vibration_rad_s, notch),
            ("vibration, low-pass", vibration_hz, vibration_rad_s, lowpass),
        ] {
            out.push(run_hold(protocol, plant, c, case, hz, amp, f, &checkpoints)?);
        }
    }
    Ok(out)
}

/// The study as a table: RMS (worst axis) and its ratio to the run without
/// vibration, effort RMS, and the FSMC gains at the checkpoints.
#[must_use]
pub fn format_table(rows: &[HoldStats]) -> String {
    use std::fmt::Write;
    let mut s = String::from(
        "controller  case                    payload RMS x/y/z deg/s    ratio  effort RMS az/roll/pitch N·m   max|f| N·m at checkpoints   max sigma\n",
    );
    for r in rows {
        let base = rows
            .iter()
            .find(|b| b.controller == r.controller && b.case == "no vibration")
            .map_or(f64::NAN, HoldStats::worst_rms_rad_s);
        let w = r.payload_rms_rad_s.map(f64::to_degrees);
        let fl: Vec<String> = r.f_max_abs_nm.iter().map(|x| format!("{x:.3}")).collect();
        let sg: Vec<String> = r.sigma_max.iter().map(|x| format!("{x:.3}")).collect();
        let _ = writeln!(
            s,
            "{:<11} {:<22} {:>7.4} {:>7.4} {:>7.4}  {:>6.2}  {:>7.4} {:>7.4} {:>7.4}      {:<26} {}",
            r.controller.as_str(),
            r.case,
            w[0],
            w[1],
            w[2],
            r.worst_rms_rad_s() / base,
            r.effort_rms_nm[0],
            r.effort_rms_nm[1],
            r.effort_rms_nm[2],
            fl.join(" "),
            sg.join(" ")
        );
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use gimbal_core::control::ControllerKind;

    #[test]
    fn a_notch_brings_the_vibrating_hold_back_to_the_quiet_one() {
        let protocol = Protocol { duration_s: 4.0, ..Protocol::default() };
        let c = ControllerConfig { kind: ControllerKind::Fsmc, ..ControllerConfig::default() };
        let rows = run_study(&protocol, &PlantParams::default(), &[c], 120.0, 0.5_f64.to_radians(), 40.0).unwrap();
        let by = |case: &str| rows.iter().find(|r| r.case == case).unwrap();
        let quiet = by("no vibration").worst_rms_rad_s();
        let notch = by("vibration, notch").worst_rms_rad_s();
        assert!(notch <= 1.2 * quiet, "notch {notch} vs quiet {quiet}");
        // Without the filter the gains are pumped by the vibration.
        let raw = by("vibration, no filter");
        assert!(raw.f_max_abs_nm.last() > by("vibration, notch").f_max_abs_nm.last(), "{raw:?}");
        assert!(format_table(&rows).contains("vibration, notch"));
    }
}
