//! Pointing at a place, in process: the controller with a `setpoint/point`
//! at a target, the simulator flying its scenario (e.g. `scenario: orbit`),
//! the camera axis (payload x) measured against the true line of sight.

use nalgebra::Vector3;

use gimbal_core::Axis;
use gimbal_core::control::estimator::HeadingSource;
use gimbal_plant::PlantError;
use gimbal_plant::PlantParams;

use super::protocol::{Protocol, ProtocolError, Setpoint, run_pair};
use gimbal_core::control::ControllerConfig;
use gimbal_runtime::controller::Kinematics;

/// Seconds after the start the pointing error is measured from (the payload
/// turns from its start pose to the target first).
pub const SETTLE_S: f64 = 2.0;

/// What a pointing run gives.
#[derive(Debug, Clone)]
pub struct PointResult {
    /// RMS of the angle between the camera axis and the line of sight from
    /// [`SETTLE_S`] on, °.
    pub rms_deg: f64,
    /// Its largest value from [`SETTLE_S`] on, °.
    pub max_deg: f64,
    /// The smallest angle between the line of sight and the vertical met, °
    /// (0: straight down through the target).
    pub min_from_vertical_deg: f64,
    /// The run stopped on a diverging plant.
    pub diverged: bool,
    /// (t, error) every 0.1 s, (s, °).
    pub trace: Vec<(f64, f64)>,
}

/// Runs `protocol`'s scenario for its duration with the controller pointing
/// at `target_m` (world frame) from the start (Jacobian mapping, vehicle
/// heading: what pointing needs).
///
/// # Errors
/// [`ProtocolError`] for a refused input.
pub fn run_point_at(
    protocol: &Protocol,
    plant: &PlantParams,
    config: &ControllerConfig,
    target_m: [f64; 3],
) -> Result<PointResult, ProtocolError> {
    let mut sim_params = protocol.sim_params(plant, Axis::Pitch);
    sim_params.scenario.command_axis = None;
    let mut cparams = protocol.controller_params(config);
    cparams.kinematics = Kinematics::Jacobian;
    cparams.attitude.heading_source = HeadingSource::Vehicle;
    let setpoint = move |_: &gimbal_plant::runtime::SimSample| Setpoint::Point(target_m);
    let (mut sum_sq, mut n, mut max_deg) = (0.0, 0u64, 0.0_f64);
    let mut min_from_vertical_deg = 180.0_f64;
    let mut trace = Vec::new();
    let mut next_trace = 0.0;
    let mut diverged = false;
    let result = run_pair(&sim_params, cparams, Axis::Pitch, &setpoint, &mut |s, _, _| {
        let t = s.truth.t_s;
        let los = Vector3::from(target_m) - Vector3::from(s.vehicle_position_m);
        let axis = s.truth.payload_attitude * Vector3::x();
        let e = axis.angle(&los).to_degrees();
        if !e.is_finite() || s.truth.payload_rate_rad_s.iter().any(|w| !w.is_finite() || w.abs() > 20.0) {
            diverged = true;
            return false;
        }
        min_from_vertical_deg = min_from_vertical_deg.min(los.angle(&-Vector3::z()).to_degrees());
        if t >= SETTLE_S {
            sum_sq += e * e;
            n += 1;
            max_deg = max_deg.max(e);
        }
        if t >= next_trace - 1e-9 {
            trace.push((t, e));
            next_trace += 0.1;
        }
        true
    });
    match result {
        Ok(_) => {}
        Err(ProtocolError::Plant { source: PlantError::Diverged { .. }, .. }) => diverged = true,
        Err(e) => return Err(e),
    }
    let rms_deg = if n == 0 { f64::NAN } else { (sum_sq / n as f64).sqrt() };
    Ok(PointResult { rms_deg, max_deg, min_from_vertical_deg, diverged, trace })
}
