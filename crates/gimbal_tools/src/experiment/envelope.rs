//! Holding the payload across the pointing envelope, and the attitude-hold
//! studies (gyro bias drift, a vehicle turn in the two yaw modes).
//!
//! A hold run starts the payload at a pose (the vehicle level, the joints
//! where that pose puts them, the payload inertially still) and holds it
//! under the protocol's base disturbance, either as a zero rate command
//! (the paper's notion of stabilization) or as an angle setpoint of that
//! pose. The figure of merit is the RMS of the payload's true inertial rate
//! after a settling second, per payload axis, in °/s.

use nalgebra::UnitQuaternion;

use crate::experiment::protocol::{Protocol, ProtocolError, Setpoint, run_pair};
use gimbal_core::Axis;
use gimbal_core::control::{ControllerConfig, ControllerKind};
use gimbal_core::geometry::{attitude, kinematics};
use gimbal_plant::runtime::SimSample;
use gimbal_plant::{PlantError, PlantParams};
use gimbal_runtime::controller::Kinematics;

/// Samples before this time are not in the RMS (start-up transient), s.
pub const SETTLE_S: f64 = 1.0;
/// A hold whose payload rate exceeds this, °/s, or whose roll or pitch joint
/// travels more than [`DIVERGED_TRAVEL_DEG`] from the start, has lost the payload.
pub const DIVERGED_RATE_DPS: f64 = 100.0;
/// See [`DIVERGED_RATE_DPS`], °.
pub const DIVERGED_TRAVEL_DEG: f64 = 180.0;

/// The envelope grid, REP-103 (roll, pitch, yaw) in degrees: pitch −90…+30
/// in 15° steps × roll −30, 0, +30 (yaw 0), then three yaws at nadir.
#[must_use]
pub fn grid() -> Vec<[f64; 3]> {
    let mut g = Vec::new();
    for roll in [-30.0, 0.0, 30.0] {
        for k in 0..9 {
            g.push([roll, -90.0 + 15.0 * f64::from(k), 0.0]);
        }
    }
    for yaw in [45.0, 90.0, 180.0] {
        g.push([0.0, -90.0, yaw]);
    }
    g
}

/// The joint angles (azimuth, roll, pitch), rad, that give the payload the
/// REP-103 attitude `pose_deg` with the vehicle level and at yaw 0.
#[must_use]
pub fn joint_angles_for_pose(pose_deg: [f64; 3]) -> [f64; 3] {
    let q = attitude::from_euler(pose_deg[0].to_radians(), pose_deg[1].to_radians(), pose_deg[2].to_radians());
    let j = kinematics::joint_angles_for(&q);
    [j[0], j[1], j[2]]
}

/// How a hold run commands the payload.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum HoldCommand {
    /// Zero inertial rate (`setpoint/rate`).
    Rate,
    /// The start pose as an angle setpoint (`setpoint/angle`).
    Angle,
}

/// What a hold run measured.
#[derive(Debug, Clone, PartialEq)]
pub struct HoldResult {
    /// The controller.
    pub controller: ControllerKind,
    /// The mapping.
    pub kinematics: Kinematics,
    /// The pose held, REP-103 (roll, pitch, yaw), °.
    pub pose_deg: [f64; 3],
    /// RMS of the true payload rate (x, y, z) after [`SETTLE_S`], °/s.
    pub rate_rms_dps: [f64; 3],
    /// The payload was lost (see [`DIVERGED_RATE_DPS`]) or the plant diverged.
    pub diverged: bool,
    /// Simulated time reached, s.
    pub t_end_s: f64,
    /// True attitude error at the end, rotation vector of
    /// (start pose)⁻¹ ⊗ (payload) split as REP-103 roll, pitch, yaw
    /// differences, °.
    pub final_error_rpy_deg: [f64; 3],
    /// True heading error at the end: the rotation about the earth
    /// vertical from the start pose to the payload ([`attitude::heading_error`]),
    /// °. Unlike the Euler yaw difference it is defined at nadir.
    pub final_heading_error_deg: f64,
    /// True tilt error at the end: the angle between the payload's "up"
    /// and the start pose's, °.
    pub final_tilt_error_deg: f64,
    /// (t, payload yaw, vehicle yaw), °, sampled every 0.1 s: for the yaw studies.
    pub yaw_trace_deg: Vec<(f64, f64, f64)>,
    /// (t, payload-rate RMS x, y, z over the 0.1 s up to t), °/s.
    pub rate_trace_dps: Vec<(f64, [f64; 3])>,
    /// (t, true attitude error as in `final_error_rpy_deg`), °, every 0.1 s.
    pub error_trace_deg: Vec<(f64, [f64; 3])>,
}

impl HoldResult {
    /// The largest axis's rate RMS, °/s (∞ when diverged).
    #[must_use]
    pub fn worst_rms_dps(&self) -> f64 {
        if self.diverged { f64::INFINITY } else { self.rate_rms_dps.iter().copied().fold(0.0, f64::max) }
    }
}

/// One hold run of `config` at `pose_deg` with `kinematics`, the protocol's
/// disturbance, sensors, duration and attitude source.
///
/// # Errors
/// [`ProtocolError`] for invalid settings or a refused input; a diverging
/// plant is a result (`diverged`), not an error.
pub fn run_hold(
    protocol: &Protocol,
    plant: &PlantParams,
    config: &ControllerConfig,
    kinematics: Kinematics,
    pose_deg: [f64; 3],
    command: HoldCommand,
) -> Result<HoldResult, ProtocolError> {
    let mut plant = plant.clone();
    let q0 = joint_angles_for_pose(pose_deg);
    plant.initial_joint_angles_rad = q0;
    let mut sim_params = protocol.sim_params(&plant, Axis::Pitch);
    sim_params.scenario.command_axis = None;
    let mut cparams = protocol.controller_params(config);
    cparams.kinematics = kinematics;
    let rad = pose_deg.map(f64::to_radians);
    let target = attitude::from_euler(rad[0], rad[1], rad[2]);
    let setpoint = move |_: &SimSample| match command {
        HoldCommand::Rate => Setpoint::Rate([0.0; 3]),
        HoldCommand::Angle => Setpoint::Angle(rad),
    };
    let mut sum_sq = [0.0; 3];
    let mut n = 0u64;
    let mut diverged = false;
    let mut t_end_s = 0.0;
    let mut last_q = target;
    let mut trace = Vec::new();
    let mut next_trace = 0.0;
    let mut rate_trace = Vec::new();
    let mut error_trace = Vec::new();
    let (mut window_sq, mut window_n, mut next_window) = ([0.0; 3], 0u32, 0.1);
    let result = run_pair(&sim_params, cparams, Axis::Pitch, &setpoint, &mut |s, _, _| {
        let t = s.truth.t_s;
        t_end_s = t;
        last_q = s.truth.payload_attitude;
        if t >= next_trace - 1e-9 {
            trace.push((t, yaw_deg(&s.truth.payload_attitude), yaw_deg(&s.truth.base_attitude)));
            error_trace.push((t, error_rpy_deg(&s.truth.payload_attitude, pose_deg)));
            next_trace += 0.1;
        }
        let w = s.truth.payload_rate_rad_s.map(f64::to_degrees);
        // Roll and pitch joints only: the azimuth joint may turn for ever
        // (slip ring), as it does when a locked yaw drifts with a gyro bias.
        let travel = (1..3).map(|i| (s.truth.joint_position_rad[i] - q0[i]).abs().to_degrees()).fold(0.0, f64::max);
        if w.iter().any(|x| !x.is_finite() || x.abs() > DIVERGED_RATE_DPS) || travel > DIVERGED_TRAVEL_DEG {
            diverged = true;
            return false;
        }
        if t >= SETTLE_S {
            for i in 0..3 {
                sum_sq[i] += w[i] * w[i];
            }
            n += 1;
        }
        for i in 0..3 {
            window_sq[i] += w[i] * w[i];
        }
        window_n += 1;
        if t >= next_window - 1e-9 {
            rate_trace.push((t, window_sq.map(|x| (x / f64::from(window_n)).sqrt())));
            (window_sq, window_n) = ([0.0; 3], 0);
            next_window += 0.1;
        }
        true
    });
    match result {
        Ok(_) => {}
        Err(ProtocolError::Plant { source: PlantError::Diverged { .. }, .. }) => diverged = true,
        Err(e) => return Err(e),
    }
    let rate_rms_dps = if n == 0 { [f64::NAN; 3] } else { sum_sq.map(|x| (x / n as f64).sqrt()) };
    let final_error_rpy_deg = error_rpy_deg(&last_q, pose_deg);
    let final_heading_error_deg = attitude::heading_error(&last_q, &target).to_degrees();
    let up = |q: &UnitQuaternion<f64>| q.inverse_transform_vector(&nalgebra::Vector3::z());
    let final_tilt_error_deg = up(&last_q).angle(&up(&target)).to_degrees();
    Ok(HoldResult {
        controller: config.kind,
        kinematics,
        pose_deg,
        rate_rms_dps,
        diverged,
        t_end_s,
        final_error_rpy_deg,
        final_heading_error_deg,
        final_tilt_error_deg,
        yaw_trace_deg: trace,
        rate_trace_dps: rate_trace,
        error_trace_deg: error_trace,
    })
}

/// REP-103 roll, pitch, yaw of `q` minus `pose_deg`, wrapped, °.
fn error_rpy_deg(q: &nalgebra::UnitQuaternion<f64>, pose_deg: [f64; 3]) -> [f64; 3] {
    let e = attitude::to_euler(q);
    let wrap = |a: f64| (a + 180.0).rem_euclid(360.0) - 180.0;
    std::array::from_fn(|i| wrap(e[i].to_degrees() - pose_deg[i]))
}

/// Heading of an attitude, °: the REP-103 yaw.
fn yaw_deg(q: &UnitQuaternion<f64>) -> f64 {
    attitude::to_euler(q)[2].to_degrees()
}

/// The envelope: every pose of [`grid`] for every controller of `configs`
/// and both mappings, as rate holds.
///
/// # Errors
/// [`ProtocolError`] as [`run_hold`].
pub fn run_envelope(
    protocol: &Protocol,
    plant: &PlantParams,
    configs: &[ControllerConfig],
    progress: &mut dyn FnMut(&HoldResult),
) -> Result<Vec<HoldResult>, ProtocolError> {
    let mut out = Vec::new();
    for config in configs {
        for kinematics in [Kinematics::Jacobian, Kinematics::Paper] {
            for pose in grid() {
                let r = run_hold(protocol, plant, config, kinematics, pose, HoldCommand::Rate)?;
                progress(&r);
                out.push(r);
            }
        }
    }
    Ok(out)
}

/// The level (0, 0, 0) result of `controller` with `kinematics` in `results`.
#[must_use]
pub fn level(results: &[HoldResult], controller: ControllerKind, kinematics: Kinematics) -> Option<&HoldResult> {
    results.iter().find(|r| r.controller == controller && r.kinematics == kinematics && r.pose_deg == [0.0; 3])
}

/// The envelope as a text table: per pose, the worst-axis rate RMS of each
/// controller and mapping and its ratio to the level figure.
#[must_use]
pub fn format_table(results: &[HoldResult]) -> String {
    use std::fmt::Write;
    let cols = [
        (ControllerKind::Fsmc, Kinematics::Jacobian),
        (ControllerKind::Pi, Kinematics::Jacobian),
        (ControllerKind::Fsmc, Kinematics::Paper),
        (ControllerKind::Pi, Kinematics::Paper),
    ];
    let mut s = String::new();
    let _ = writeln!(
        s,
        "Envelope: payload-rate RMS (worst axis, °/s, t >= {SETTLE_S} s) holding each pose; (x) = ratio to level"
    );
    let _ = write!(s, "{:<22}", "pose (roll,pitch,yaw)");
    for (c, k) in cols {
        let _ = write!(s, "{:>20}", format!("{c} {k}"));
    }
    let _ = writeln!(s);
    for pose in grid() {
        let _ = write!(s, "{:<22}", format!("{:>4} {:>4} {:>4}", pose[0], pose[1], pose[2]));
        for (c, k) in cols {
            let cell = match results.iter().find(|r| r.controller == c && r.kinematics == k && r.pose_deg == pose) {
                None => "-".to_owned(),
                Some(r) if r.diverged => format!("diverged @{:.1}s", r.t_end_s),
                Some(r) => {
                    let lv = level(results, c, k).map_or(f64::NAN, HoldResult::worst_rms_dps);
                    format!("{:.3} ({:.2})", r.worst_rms_dps(), r.worst_rms_dps() / lv)
                }
            };
            let _ = write!(s, "{cell:>20}");
        }
        let _ = writeln!(s);
    }
    s
}

/// The envelope as JSON records: `{"controller", "kinematics", "pose_deg",
/// "rate_rms_dps", "diverged"}`.
#[must_use]
pub fn to_json(results: &[HoldResult]) -> serde_json::Value {
    serde_json::Value::Array(
        results
            .iter()
            .map(|r| {
                serde_json::json!({
                    "controller": r.controller.as_str(),
                    "kinematics": r.kinematics.as_str(),
                    "pose_deg": r.pose_deg,
                    "rate_rms_dps": r.rate_rms_dps.map(|x| if x.is_finite() { serde_json::json!(x) } else { serde_json::Value::Null }),
                    "diverged": r.diverged,
                })
            })
            .collect(),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grid_has_the_issue_poses() {
        let g = grid();
        assert_eq!(g.len(), 30);
        assert!(g.contains(&[0.0, -90.0, 0.0]) && g.contains(&[30.0, 30.0, 0.0]) && g.contains(&[0.0, -90.0, 180.0]));
    }

    #[test]
    fn pose_joint_angles_give_the_pose() {
        for pose in grid() {
            let j = joint_angles_for_pose(pose);
            let q = kinematics::payload_in_base(&nalgebra::Vector3::from(j));
            let want = attitude::from_euler(pose[0].to_radians(), pose[1].to_radians(), pose[2].to_radians());
            assert!(q.angle_to(&want) < 1e-9, "{pose:?}");
        }
    }
}
