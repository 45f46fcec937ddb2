//! IAE and ISE of the tracking error and of the coupling outputs.

use crate::experiment::time_series::TimeSeries;
use gimbal_core::Axis;
use gimbal_core::control::ControllerKind;

/// Integral absolute and squared error, in the paper's units: IAE in °/s·s
/// (the paper writes °/s), ISE in (°/s)²·s (the paper writes (°/s)²).
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
pub struct Metrics {
    /// Σ |e| dt.
    pub iae: f64,
    /// Σ e² dt.
    pub ise: f64,
}

impl Metrics {
    fn add(&mut self, e_dps: f64, dt: f64) {
        self.iae += e_dps.abs() * dt;
        self.ise += e_dps * e_dps * dt;
    }
}

/// Results of one experiment (one tracking axis, one controller).
#[derive(Debug, Clone, PartialEq)]
pub struct ExperimentResult {
    /// The tracking axis.
    pub axis: Axis,
    /// Tracking error metrics.
    pub tracking: Metrics,
    /// Coupling outputs of the two other axes, in [`Axis::coupled`] order.
    pub coupling: [(Axis, Metrics); 2],
    /// Final coupling factors f, row-major, joint order (FSMC; zeros for PI).
    pub final_f: [f64; 9],
    /// Final σ, joint order (FSMC; zeros for PI).
    pub final_sigma: [f64; 3],
    /// Tracking IAE per window of [`Accumulator::window_s`] seconds.
    pub tracking_iae_windows: Vec<f64>,
    /// Number of control steps whose effort saturated on some joint.
    pub saturated_steps: u64,
    /// The time series, when recorded.
    pub series: Option<TimeSeries>,
}

/// One controller's three experiments.
#[derive(Debug, Clone, PartialEq)]
pub struct RunResult {
    /// Which controller.
    pub controller: ControllerKind,
    /// "inprocess" or "ros".
    pub transport: String,
    /// Length of each experiment, s.
    pub duration_s: f64,
    /// Azimuth, pitch, roll experiments (any that were run).
    pub experiments: Vec<ExperimentResult>,
}

/// Accumulates metrics from samples as a run progresses, so every
/// transport computes them the same way.
#[derive(Debug, Clone)]
pub struct Accumulator {
    axis: Axis,
    dt_s: f64,
    window_s: f64,
    tracking: Metrics,
    coupling: [Metrics; 2],
    windows: Vec<f64>,
    window_start_s: f64,
    saturated_steps: u64,
    series: Option<TimeSeries>,
}

impl Accumulator {
    /// Starts an experiment on `axis` with samples `dt_s` apart; the
    /// tracking IAE is also kept per `window_s` window.
    #[must_use]
    pub fn new(axis: Axis, dt_s: f64, window_s: f64, record: bool) -> Self {
        Self {
            axis,
            dt_s,
            window_s,
            tracking: Metrics::default(),
            coupling: [Metrics::default(); 2],
            windows: vec![0.0],
            window_start_s: 0.0,
            saturated_steps: 0,
            series: record.then(TimeSeries::default),
        }
    }

    /// The window length, s.
    #[must_use]
    pub fn window_s(&self) -> f64 {
        self.window_s
    }

    /// Adds the sample at `t_s`: commanded and true payload rates (x, y, z),
    /// rad/s, and the applied effort (joint order), N·m.
    pub fn push(
        &mut self,
        t_s: f64,
        command_rad_s: [f64; 3],
        rate_rad_s: [f64; 3],
        effort_nm: [f64; 3],
        saturated: bool,
    ) {
        let track = self.axis.payload_index();
        let e = (rate_rad_s[track] - command_rad_s[track]).to_degrees();
        self.tracking.add(e, self.dt_s);
        // Small tolerance: t is k·dt, windows are whole multiples of dt.
        if t_s >= self.window_start_s + self.window_s - 0.5 * self.dt_s {
            self.window_start_s += self.window_s;
            self.windows.push(0.0);
        }
        if let Some(w) = self.windows.last_mut() {
            *w += e.abs() * self.dt_s;
        }
        for (m, other) in self.coupling.iter_mut().zip(self.axis.coupled()) {
            let i = other.payload_index();
            m.add((rate_rad_s[i] - command_rad_s[i]).to_degrees(), self.dt_s);
        }
        self.saturated_steps += u64::from(saturated);
        if let Some(s) = &mut self.series {
            s.t_s.push(t_s);
            s.command_dps.push(command_rad_s.map(f64::to_degrees));
            s.rate_dps.push(rate_rad_s.map(f64::to_degrees));
            s.effort_nm.push(effort_nm);
        }
    }

    /// Finishes the experiment with the controller's final adaptive gains.
    #[must_use]
    pub fn finish(self, final_f: [f64; 9], final_sigma: [f64; 3]) -> ExperimentResult {
        let coupled = self.axis.coupled();
        ExperimentResult {
            axis: self.axis,
            tracking: self.tracking,
            coupling: [(coupled[0], self.coupling[0]), (coupled[1], self.coupling[1])],
            final_f,
            final_sigma,
            tracking_iae_windows: self.windows,
            saturated_steps: self.saturated_steps,
            series: self.series,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn constant_error_integrates_to_error_times_duration() {
        let mut a = Accumulator::new(Axis::Pitch, 0.01, 1.0, false);
        let one_dps = 1.0_f64.to_radians();
        for k in 0..200 {
            a.push(f64::from(k) * 0.01, [0.0; 3], [0.0, one_dps, 2.0 * one_dps], [0.0; 3], false);
        }
        let r = a.finish([0.0; 9], [0.0; 3]);
        assert!((r.tracking.iae - 2.0).abs() < 1e-12);
        assert!((r.tracking.ise - 2.0).abs() < 1e-12);
        // Pitch experiment couples into azimuth (z) and roll (x).
        assert_eq!(r.coupling[0].0, Axis::Azimuth);
        assert!((r.coupling[0].1.ise - 8.0).abs() < 1e-12);
        assert_eq!(r.coupling[1].1, Metrics::default());
        assert_eq!(r.tracking_iae_windows.len(), 2);
        assert!((r.tracking_iae_windows[1] - 1.0).abs() < 1e-12);
    }
}
