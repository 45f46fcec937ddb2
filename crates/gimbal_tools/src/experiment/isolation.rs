//! Disturbance isolation over frequency, the figure inertially stabilized
//! platforms are specified by: the base rate is a sinusoid on every base
//! axis (the reference set: 2π °/s amplitude, level, rate hold), swept in
//! frequency; per payload axis the isolation degree is
//! 20·log10(RMS ω_E / RMS ω_B) in dB (more negative is better), with ω_E
//! the true payload rate after a settling time and ω_B the base rate over
//! the same samples.

use crate::experiment::protocol::{Protocol, ProtocolError, Setpoint, run_pair};
use gimbal_core::Axis;
use gimbal_core::control::{ControllerConfig, ControllerKind};
use gimbal_plant::PlantParams;
use gimbal_plant::runtime::{Scenario, SimNodeParams};

/// The swept frequencies and the base-rate amplitude.
#[derive(Debug, Clone, PartialEq)]
pub struct IsolationPlan {
    /// Base-rate frequencies, Hz, each > 0.
    pub freqs_hz: Vec<f64>,
    /// Base-rate amplitude on every base axis, rad/s, > 0. Default 2π °/s.
    pub amplitude_rad_s: f64,
}

impl Default for IsolationPlan {
    /// 16 frequencies log spaced over 0.1-50 Hz, the paper's 2π °/s amplitude.
    fn default() -> Self {
        Self { freqs_hz: log_spaced(0.1, 50.0, 16), amplitude_rad_s: std::f64::consts::TAU.to_radians() }
    }
}

/// `n` ≥ 2 frequencies from `lo` to `hi` (both included), log spaced, Hz.
#[must_use]
pub fn log_spaced(lo: f64, hi: f64, n: usize) -> Vec<f64> {
    let n = n.max(2);
    (0..n).map(|k| lo * (hi / lo).powf(k as f64 / (n - 1) as f64)).collect()
}

/// Settling time and measuring time at `freq_hz`, s: settle for at least
/// 1 s and one period (the slowest closed-loop mode, 1/c = 0.1 s, has
/// decayed ten-fold by then), then measure over a whole number of periods,
/// at least two and at least 1 s.
#[must_use]
pub fn point_timing_s(freq_hz: f64) -> (f64, f64) {
    let period = 1.0 / freq_hz;
    let settle = period.max(1.0);
    let n = (2.0_f64).max(freq_hz.ceil());
    (settle, n * period)
}

impl IsolationPlan {
    /// Checks the plan.
    ///
    /// # Errors
    /// [`ProtocolError::Invalid`] naming the field and value.
    pub fn validate(&self, control_rate_hz: f64) -> Result<(), ProtocolError> {
        if self.freqs_hz.is_empty() {
            return Err(ProtocolError::Invalid { field: "freqs_hz", value: "[]".into(), reason: "at least one" });
        }
        for f in &self.freqs_hz {
            if !(f.is_finite() && *f > 0.0 && *f < 0.25 * control_rate_hz) {
                return Err(ProtocolError::Invalid {
                    field: "freqs_hz",
                    value: f.to_string(),
                    reason: "must be in (0, rate/4)",
                });
            }
        }
        if !(self.amplitude_rad_s.is_finite() && self.amplitude_rad_s > 0.0) {
            return Err(ProtocolError::Invalid {
                field: "amplitude_rad_s",
                value: self.amplitude_rad_s.to_string(),
                reason: "must be finite and > 0",
            });
        }
        Ok(())
    }

    /// Total simulated time of one controller's sweep, s.
    #[must_use]
    pub fn simulated_s(&self) -> f64 {
        self.freqs_hz.iter().map(|&f| point_timing_s(f)).map(|(a, b)| a + b).sum()
    }
}

/// The simulator's parameters for one frequency: the protocol's sensors and
/// plant, no command (rate hold at zero), the base sinusoid at `freq_hz` on
/// all three axes (other base-motion parts of the protocol's scenario,
/// e.g. vibration, are kept). The ROS transport sets exactly these.
#[must_use]
pub fn sim_params(protocol: &Protocol, plant: &PlantParams, plan: &IsolationPlan, freq_hz: f64) -> SimNodeParams {
    let (settle, measure) = point_timing_s(freq_hz);
    let mut p = protocol.sim_params(plant, Axis::Azimuth);
    p.scenario = Scenario {
        base_amplitude_rad_s: [plan.amplitude_rad_s; 3],
        base_frequency_hz: [freq_hz; 3],
        command_axis: None,
        duration_s: settle + measure,
        ..protocol.scenario.clone()
    };
    p.publish_setpoints = false;
    p
}

/// One frequency of one controller.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct IsolationPoint {
    /// The controller.
    pub controller: ControllerKind,
    /// Base-rate frequency, Hz.
    pub freq_hz: f64,
    /// Isolation degree per payload axis (x, y, z), dB.
    pub isolation_db: [f64; 3],
    /// RMS payload rate per axis over the measuring window, rad/s.
    pub payload_rms_rad_s: [f64; 3],
    /// RMS base rate per axis over the same samples, rad/s.
    pub base_rms_rad_s: [f64; 3],
}

/// Sums of squares after the settling time; what both transports feed.
#[derive(Debug, Clone, Default)]
pub struct IsolationAccumulator {
    settle_s: f64,
    n: u64,
    payload: [f64; 3],
    base: [f64; 3],
}

impl IsolationAccumulator {
    /// Accumulates samples from `settle_s` on.
    #[must_use]
    pub fn new(settle_s: f64) -> Self {
        Self { settle_s, ..Self::default() }
    }

    /// One sample at `t_s` (payload and base rate, x, y, z, rad/s).
    pub fn push(&mut self, t_s: f64, payload_rad_s: [f64; 3], base_rad_s: [f64; 3]) {
        // Half a period of tolerance against the sample grid.
        if t_s + 1e-9 < self.settle_s {
            return;
        }
        self.n += 1;
        for i in 0..3 {
            self.payload[i] += payload_rad_s[i] * payload_rad_s[i];
            self.base[i] += base_rad_s[i] * base_rad_s[i];
        }
    }

    /// Number of samples measured.
    #[must_use]
    pub fn samples(&self) -> u64 {
        self.n
    }

    /// The point.
    #[must_use]
    pub fn finish(&self, controller: ControllerKind, freq_hz: f64) -> IsolationPoint {
        let n = self.n.max(1) as f64;
        let payload = self.payload.map(|s| (s / n).sqrt());
        let base = self.base.map(|s| (s / n).sqrt());
        let isolation_db = std::array::from_fn(|i| 20.0 * (payload[i] / base[i]).log10());
        IsolationPoint { controller, freq_hz, isolation_db, payload_rms_rad_s: payload, base_rms_rad_s: base }
    }
}

/// Runs the sweep in-process for each controller, the two node runtimes
/// back to back as in lockstep. `progress` sees each point.
///
/// # Errors
/// [`ProtocolError`] for an invalid plan or protocol, or a diverging run.
pub fn run_isolation(
    protocol: &Protocol,
    plant: &PlantParams,
    configs: &[ControllerConfig],
    plan: &IsolationPlan,
    progress: &mut dyn FnMut(&IsolationPoint),
) -> Result<Vec<IsolationPoint>, ProtocolError> {
    protocol.validate()?;
    plan.validate(protocol.control_rate_hz)?;
    let mut out = Vec::with_capacity(configs.len() * plan.freqs_hz.len());
    for config in configs {
        for &f in &plan.freqs_hz {
            let sp = sim_params(protocol, plant, plan, f);
            let base = sp.scenario.base_motion();
            let mut acc = IsolationAccumulator::new(point_timing_s(f).0);
            let zero = |_: &gimbal_plant::runtime::SimSample| Setpoint::Rate([0.0; 3]);
            run_pair(&sp, protocol.controller_params(config), Axis::Azimuth, &zero, &mut |s, _, _| {
                let (wb, _) = base.rate_and_acceleration(s.truth.t_s);
                acc.push(s.truth.t_s, s.truth.payload_rate_rad_s, [wb[0], wb[1], wb[2]]);
                true
            })?;
            let p = acc.finish(config.kind, f);
            progress(&p);
            out.push(p);
        }
    }
    Ok(out)
}

/// The printed table: one row per frequency, per controller x / y / z dB.
#[must_use]
pub fn format_table(points: &[IsolationPoint]) -> String {
    use std::fmt::Write;
    let mut kinds: Vec<ControllerKind> = Vec::new();
    let mut freqs: Vec<f64> = Vec::new();
    for p in points {
        if !kinds.contains(&p.controller) {
            kinds.push(p.controller);
        }
        if !freqs.iter().any(|f| (f - p.freq_hz).abs() < 1e-12) {
            freqs.push(p.freq_hz);
        }
    }
    let mut s = String::from("Isolation degree 20 log10(RMS w_E / RMS w_B), dB, payload x / y / z\n");
    let _ = write!(s, "{:>10}", "freq Hz");
    for k in &kinds {
        let _ = write!(s, " | {:^23}", k.as_str().to_uppercase());
    }
    s.push('\n');
    for f in freqs {
        let _ = write!(s, "{f:>10.3}");
        for k in &kinds {
            match points.iter().find(|p| p.controller == *k && (p.freq_hz - f).abs() < 1e-12) {
                Some(p) => {
                    let d = p.isolation_db;
                    let _ = write!(s, " | {:>7.2} {:>7.2} {:>7.2}", d[0], d[1], d[2]);
                }
                None => {
                    let _ = write!(s, " | {:^23}", "-");
                }
            }
        }
        s.push('\n');
    }
    s
}

/// The JSON rows `{"controller", "axis", "freq_hz", "isolation_db"}`, one per axis.
#[must_use]
pub fn to_json(points: &[IsolationPoint]) -> serde_json::Value {
    let rows: Vec<serde_json::Value> = points
        .iter()
        .flat_map(|p| {
            ["x", "y", "z"].into_iter().enumerate().map(move |(i, axis)| {
                serde_json::json!({
                    "controller": p.controller.as_str(),
                    "axis": axis,
                    "freq_hz": p.freq_hz,
                    "isolation_db": p.isolation_db[i],
                    "payload_rms_rad_s": p.payload_rms_rad_s[i],
                    "base_rms_rad_s": p.base_rms_rad_s[i],
                })
            })
        })
        .collect();
    serde_json::Value::Array(rows)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn log_spacing_covers_the_range() {
        let f = log_spaced(0.1, 50.0, 16);
        assert_eq!(f.len(), 16);
        assert!((f[0] - 0.1).abs() < 1e-12 && (f[15] - 50.0).abs() < 1e-9);
        assert!(f.windows(2).all(|w| (w[1] / w[0] - f[1] / f[0]).abs() < 1e-9));
    }

    #[test]
    fn timing_settles_and_measures_whole_periods() {
        for f in [0.1, 0.37, 1.0, 7.3, 50.0] {
            let (settle, measure) = point_timing_s(f);
            assert!(settle >= 1.0 && settle * f >= 1.0 - 1e-12);
            let periods = measure * f;
            assert!((periods - periods.round()).abs() < 1e-9 && periods >= 2.0 && measure >= 1.0, "{f}");
        }
    }

    #[test]
    fn accumulator_gives_zero_db_for_equal_signals_and_skips_the_settling() {
        let mut acc = IsolationAccumulator::new(1.0);
        acc.push(0.5, [100.0; 3], [1.0; 3]);
        for k in 0..1000 {
            let t = 1.0 + k as f64 * 1e-3;
            let w = (std::f64::consts::TAU * 2.0 * t).sin();
            acc.push(t, [w, 0.1 * w, 0.01 * w], [w; 3]);
        }
        let p = acc.finish(ControllerKind::Pi, 2.0);
        assert_eq!(acc.samples(), 1000);
        assert!(p.isolation_db[0].abs() < 1e-9);
        assert!((p.isolation_db[1] + 20.0).abs() < 1e-9 && (p.isolation_db[2] + 40.0).abs() < 1e-9);
    }

    #[test]
    fn both_controllers_isolate_the_base_rate_at_1_hz() {
        // One frequency, short: a fast check that the sweep measures what it should.
        let plan = IsolationPlan { freqs_hz: vec![1.0], ..IsolationPlan::default() };
        let protocol = Protocol::default();
        let configs: Vec<ControllerConfig> =
            ControllerKind::ALL.iter().map(|&kind| ControllerConfig { kind, ..ControllerConfig::default() }).collect();
        let pts = run_isolation(&protocol, &PlantParams::default(), &configs, &plan, &mut |_| {}).unwrap();
        assert_eq!(pts.len(), 2);
        for p in &pts {
            for d in p.isolation_db {
                assert!(d < -15.0, "{p:?}");
            }
        }
        let rows = to_json(&pts);
        assert_eq!(rows.as_array().map(Vec::len), Some(6));
        assert!(format_table(&pts).contains("FSMC"));
    }
}
