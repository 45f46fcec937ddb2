//! Gyro filters: discrete biquads (second-order low-pass and notch, the
//! RBJ "audio EQ cookbook" designs, bilinear transform with pre-warping) in
//! a chain per axis, as a gimbal's rate loop puts them between the gyro and
//! the controller against the frame vibration of a UAV's rotors.
//!
//! Pure code: no clock, no allocation in a step. The sample rate is a
//! design argument (the controller's fixed rate), the filter runs once per
//! control step.

#[allow(unused_imports)]
use crate::prelude::*;

use core::f64::consts::PI;

use crate::params::Rule;

/// Why a filter could not be designed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FilterError {
    /// A frequency or quality factor is out of range.
    #[error("{field} = {value}: {reason}")]
    Invalid {
        /// Which setting.
        field: &'static str,
        /// The value as given.
        value: f64,
        /// What is wrong.
        reason: &'static str,
    },
}

/// Highest design frequency as a fraction of the sample rate (below
/// Nyquist with room: the bilinear warp is steep near fs/2).
pub const MAX_FRACTION_OF_SAMPLE_RATE: f64 = 0.45;

/// Coefficients of one biquad, normalized so that a0 = 1:
/// y = b0 x + b1 x₋₁ + b2 x₋₂ − a1 y₋₁ − a2 y₋₂.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Biquad {
    /// Feed-forward coefficients b0, b1, b2.
    pub b: [f64; 3],
    /// Feedback coefficients a1, a2.
    pub a: [f64; 2],
}

fn check_design(field: &'static str, f_hz: f64, q: f64, q_field: &'static str, fs_hz: f64) -> Result<(), FilterError> {
    if !(fs_hz.is_finite() && fs_hz > 0.0) {
        return Err(FilterError::Invalid { field: "sample_rate_hz", value: fs_hz, reason: "must be finite and > 0" });
    }
    if !(f_hz.is_finite() && f_hz > 0.0 && f_hz <= MAX_FRACTION_OF_SAMPLE_RATE * fs_hz) {
        return Err(FilterError::Invalid { field, value: f_hz, reason: "must be in (0, 0.45 x the control rate]" });
    }
    if !(q.is_finite() && q > 0.05 && q <= 100.0) {
        return Err(FilterError::Invalid { field: q_field, value: q, reason: "must be in (0.05, 100]" });
    }
    Ok(())
}

impl Biquad {
    /// The pass-through filter (y = x).
    pub const IDENTITY: Biquad = Biquad { b: [1.0, 0.0, 0.0], a: [0.0, 0.0] };

    /// Second-order low-pass at `cutoff_hz` (−3 dB for q = 1/√2, Butterworth)
    /// with quality factor `q`, sampled at `sample_rate_hz`. DC gain 1.
    ///
    /// # Errors
    /// [`FilterError`] unless 0 < cutoff ≤ 0.45 fs and 0.05 < q ≤ 100.
    pub fn lowpass(cutoff_hz: f64, q: f64, sample_rate_hz: f64) -> Result<Self, FilterError> {
        check_design("lowpass_hz", cutoff_hz, q, "lowpass_q", sample_rate_hz)?;
        let w0 = 2.0 * PI * cutoff_hz / sample_rate_hz;
        let (sn, cs) = w0.sin_cos();
        let alpha = sn / (2.0 * q);
        let a0 = 1.0 + alpha;
        let k = (1.0 - cs) / 2.0 / a0;
        Ok(Self { b: [k, 2.0 * k, k], a: [-2.0 * cs / a0, (1.0 - alpha) / a0] })
    }

    /// Notch at `centre_hz` with quality factor `q` (−3 dB bandwidth
    /// centre/q), sampled at `sample_rate_hz`. DC gain 1, zero gain at the centre.
    ///
    /// # Errors
    /// [`FilterError`] unless 0 < centre ≤ 0.45 fs and 0.05 < q ≤ 100.
    pub fn notch(centre_hz: f64, q: f64, sample_rate_hz: f64) -> Result<Self, FilterError> {
        check_design("notch_hz", centre_hz, q, "notch_q", sample_rate_hz)?;
        let w0 = 2.0 * PI * centre_hz / sample_rate_hz;
        let (sn, cs) = w0.sin_cos();
        let alpha = sn / (2.0 * q);
        let a0 = 1.0 + alpha;
        Ok(Self { b: [1.0 / a0, -2.0 * cs / a0, 1.0 / a0], a: [-2.0 * cs / a0, (1.0 - alpha) / a0] })
    }

    /// Gain (linear) and phase (rad, negative = lag) at `freq_hz`.
    #[must_use]
    pub fn response(&self, freq_hz: f64, sample_rate_hz: f64) -> (f64, f64) {
        let w = 2.0 * PI * freq_hz / sample_rate_hz;
        // H(e^{jw}) = (b0 + b1 e^{-jw} + b2 e^{-2jw}) / (1 + a1 e^{-jw} + a2 e^{-2jw}).
        let (c1, s1) = (w.cos(), -w.sin());
        let (c2, s2) = ((2.0 * w).cos(), -(2.0 * w).sin());
        let num = (self.b[0] + self.b[1] * c1 + self.b[2] * c2, self.b[1] * s1 + self.b[2] * s2);
        let den = (1.0 + self.a[0] * c1 + self.a[1] * c2, self.a[0] * s1 + self.a[1] * s2);
        let gain = (num.0.hypot(num.1)) / den.0.hypot(den.1);
        let phase = num.1.atan2(num.0) - den.1.atan2(den.0);
        // Wrap to (−π, π]: a biquad's phase stays within ±2π, and the lag
        // we report is the principal value.
        // f64::rem_euclid (std only), as std computes it.
        let r = (phase + PI) % (2.0 * PI);
        let phase = if r < 0.0 { r + 2.0 * PI } else { r } - PI;
        (gain, phase)
    }

    /// DC gain Σb / (1 + Σa).
    #[must_use]
    pub fn dc_gain(&self) -> f64 {
        (self.b[0] + self.b[1] + self.b[2]) / (1.0 + self.a[0] + self.a[1])
    }
}

/// A biquad with its state (transposed direct form II).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BiquadFilter {
    coef: Biquad,
    s: [f64; 2],
    last_out: f64,
    primed: bool,
}

impl BiquadFilter {
    /// A filter with these coefficients; it starts in steady state at its first input.
    #[must_use]
    pub fn new(coef: Biquad) -> Self {
        Self { coef, s: [0.0; 2], last_out: 0.0, primed: false }
    }

    /// The coefficients in use.
    #[must_use]
    pub fn coefficients(&self) -> &Biquad {
        &self.coef
    }

    /// Sets the state to the steady state of a constant input `v` (output
    /// `v` for a unit DC gain).
    fn settle_at(&mut self, v: f64) {
        let (b, a) = (&self.coef.b, &self.coef.a);
        let y = self.coef.dc_gain() * v;
        self.s[1] = b[2] * v - a[1] * y;
        self.s[0] = b[1] * v - a[0] * y + self.s[1];
        self.last_out = y;
    }

    /// New coefficients without a jump: the state is re-seated at the
    /// steady state of the last output, so the next output continues from
    /// it (a filter whose DC gain is 1 keeps its level).
    pub fn retune(&mut self, coef: Biquad) {
        self.coef = coef;
        if self.primed {
            self.settle_at(self.last_out);
        }
    }

    /// One sample. A non-finite input passes through and resets the state
    /// (the controller never feeds one: inputs are validated on arrival).
    pub fn step(&mut self, x: f64) -> f64 {
        if !x.is_finite() {
            self.primed = false;
            return x;
        }
        if !self.primed {
            // Start in steady state at the first sample: no start-up transient.
            self.settle_at(x);
            self.primed = true;
        }
        let (b, a) = (&self.coef.b, &self.coef.a);
        let y = b[0] * x + self.s[0];
        self.s[0] = b[1] * x - a[0] * y + self.s[1];
        self.s[1] = b[2] * x - a[1] * y;
        self.last_out = y;
        y
    }

    /// Forgets the state (the next sample starts it afresh).
    pub fn reset(&mut self) {
        self.primed = false;
        self.s = [0.0; 2];
    }
}

/// Gyro filter settings, joint order (azimuth, roll, pitch: the gyro axes
/// z, x, y). A frequency of 0 switches that stage off; a stage's frequency
/// is at most 0.45 × the sample rate ([`GyroFilterParams::design`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GyroFilterParams {
    /// Low-pass (2nd order) cutoff per axis, 0 = off, Hz.
    pub lowpass_hz: [f64; 3],
    /// Low-pass quality factor (0.7071: Butterworth), 1.
    pub lowpass_q: f64,
    /// Notch centre per axis, 0 = off, Hz.
    pub notch_hz: [f64; 3],
    /// Notch quality factor (centre / −3 dB bandwidth), 1.
    pub notch_q: f64,
    /// Frequency at which the chain's phase lag is reported (the loop's crossover), Hz.
    pub crossover_hz: f64,
}

crate::param_table! {
    GyroFilterParams {
        lowpass_hz = [0.0; 3] => (
            "gyro_filter.lowpass_hz", "Hz", Rule::NonNegative,
            "gyro low-pass (2nd order) cutoff per axis (azimuth, roll, pitch = gyro z, x, y); 0: off, else <= 0.45 x rate_hz"
        ),
        lowpass_q = core::f64::consts::FRAC_1_SQRT_2 => (
            "gyro_filter.lowpass_q", "", Rule::AboveUpTo(0.05, 100.0),
            "gyro low-pass quality factor (0.7071: Butterworth)"
        ),
        notch_hz = [0.0; 3] => (
            "gyro_filter.notch_hz", "Hz", Rule::NonNegative,
            "gyro notch centre per axis (azimuth, roll, pitch); 0: off, else <= 0.45 x rate_hz"
        ),
        notch_q = 2.0 => (
            "gyro_filter.notch_q", "", Rule::AboveUpTo(0.05, 100.0),
            "gyro notch quality factor (centre / -3 dB bandwidth)"
        ),
        // `gimbal_tune` writes the crossover it designed for.
        crossover_hz = 10.0 => (
            "gyro_filter.crossover_hz", "Hz", Rule::Positive,
            "frequency at which the filter chain's phase lag is reported (the loop's crossover)"
        ),
    }
}

impl GyroFilterParams {
    /// Whether any stage is on.
    #[must_use]
    pub fn is_active(&self) -> bool {
        self.lowpass_hz.iter().chain(&self.notch_hz).any(|&f| f != 0.0)
    }

    /// The chain's coefficients per axis: [low-pass, notch] (identity when off).
    ///
    /// # Errors
    /// [`FilterError`] naming the stage and value.
    pub fn design(&self, sample_rate_hz: f64) -> Result<[[Biquad; 2]; 3], FilterError> {
        if !(self.crossover_hz.is_finite() && self.crossover_hz > 0.0) {
            return Err(FilterError::Invalid {
                field: "crossover_hz",
                value: self.crossover_hz,
                reason: "must be finite and > 0",
            });
        }
        let mut out = [[Biquad::IDENTITY; 2]; 3];
        for i in 0..3 {
            if self.lowpass_hz[i] != 0.0 {
                out[i][0] = Biquad::lowpass(self.lowpass_hz[i], self.lowpass_q, sample_rate_hz)?;
            }
            if self.notch_hz[i] != 0.0 {
                out[i][1] = Biquad::notch(self.notch_hz[i], self.notch_q, sample_rate_hz)?;
            }
        }
        Ok(out)
    }
}

/// The gyro filter chain of the three axes (low-pass, then notch), joint order.
#[derive(Debug, Clone, PartialEq)]
pub struct GyroFilter {
    stages: [[BiquadFilter; 2]; 3],
    active: bool,
    sample_rate_hz: f64,
    crossover_hz: f64,
}

impl GyroFilter {
    /// A chain designed for `sample_rate_hz`.
    ///
    /// # Errors
    /// [`FilterError`] for a stage out of range.
    pub fn new(params: &GyroFilterParams, sample_rate_hz: f64) -> Result<Self, FilterError> {
        let c = params.design(sample_rate_hz)?;
        Ok(Self {
            stages: c.map(|axis| axis.map(BiquadFilter::new)),
            active: params.is_active(),
            sample_rate_hz,
            crossover_hz: params.crossover_hz,
        })
    }

    /// New settings without a jump in the output ([`BiquadFilter::retune`]).
    ///
    /// # Errors
    /// [`FilterError`]; the chain is unchanged then.
    pub fn retune(&mut self, params: &GyroFilterParams, sample_rate_hz: f64) -> Result<(), FilterError> {
        let c = params.design(sample_rate_hz)?;
        for (axis, coefs) in self.stages.iter_mut().zip(c) {
            for (stage, coef) in axis.iter_mut().zip(coefs) {
                stage.retune(coef);
            }
        }
        self.active = params.is_active();
        self.sample_rate_hz = sample_rate_hz;
        self.crossover_hz = params.crossover_hz;
        Ok(())
    }

    /// Filters one gyro sample (joint order), rad/s.
    pub fn step(&mut self, x: [f64; 3]) -> [f64; 3] {
        if !self.active {
            return x;
        }
        core::array::from_fn(|i| {
            let y = self.stages[i][0].step(x[i]);
            self.stages[i][1].step(y)
        })
    }

    /// Forgets the state.
    pub fn reset(&mut self) {
        for s in self.stages.iter_mut().flatten() {
            s.reset();
        }
    }

    /// Gain (linear) and phase lag (rad, positive = lag) of each axis'
    /// chain at `freq_hz`.
    #[must_use]
    pub fn response(&self, freq_hz: f64) -> [(f64, f64); 3] {
        core::array::from_fn(|i| {
            self.stages[i].iter().fold((1.0, 0.0), |(g, lag), s| {
                let (gs, ps) = s.coefficients().response(freq_hz, self.sample_rate_hz);
                (g * gs, lag - ps)
            })
        })
    }

    /// Phase lag of each axis' chain at the configured crossover, rad (positive = lag).
    #[must_use]
    pub fn phase_lag_at_crossover_rad(&self) -> [f64; 3] {
        self.response(self.crossover_hz).map(|(_, lag)| lag)
    }

    /// The frequency the lag is reported at, Hz.
    #[must_use]
    pub fn crossover_hz(&self) -> f64 {
        self.crossover_hz
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const FS: f64 = 1000.0;

    /// RMS of the filter's steady-state output for a unit sine at `f_hz`.
    fn measured_gain(coef: Biquad, f_hz: f64) -> f64 {
        let mut f = BiquadFilter::new(coef);
        let n = 20_000;
        let mut acc = 0.0;
        for k in 0..n {
            let y = f.step((2.0 * PI * f_hz * k as f64 / FS).sin());
            if k >= n / 2 {
                acc += y * y;
            }
        }
        (acc / (n / 2) as f64).sqrt() * core::f64::consts::SQRT_2
    }

    #[test]
    fn lowpass_has_unit_dc_gain_and_minus_3_db_at_cutoff() {
        let c = Biquad::lowpass(50.0, core::f64::consts::FRAC_1_SQRT_2, FS).unwrap();
        assert!((c.dc_gain() - 1.0).abs() < 1e-12);
        let (g, _) = c.response(50.0, FS);
        assert!((20.0 * g.log10() + 3.01).abs() < 0.05, "gain at cutoff {g}");
        assert!((measured_gain(c, 50.0) - g).abs() < 0.01);
        assert!(measured_gain(c, 300.0) < 0.05);
    }

    #[test]
    fn notch_removes_its_centre_and_passes_far_frequencies() {
        let c = Biquad::notch(120.0, 2.0, FS).unwrap();
        assert!(c.response(120.0, FS).0 < 1e-9);
        assert!(measured_gain(c, 120.0) < 0.01);
        assert!((c.response(5.0, FS).0 - 1.0).abs() < 0.01);
        // −3 dB edges at centre·(√(1+1/4q²) ± 1/2q).
        let q: f64 = 2.0;
        let hi = 120.0 * ((1.0 + 1.0 / (4.0 * q * q)).sqrt() + 1.0 / (2.0 * q));
        let (g, _) = c.response(hi, FS);
        assert!((g - core::f64::consts::FRAC_1_SQRT_2).abs() < 0.1, "gain at the upper edge {g}");
    }

    #[test]
    fn phase_lag_of_a_lowpass_is_positive_and_grows_with_frequency() {
        let p = GyroFilterParams { lowpass_hz: [100.0; 3], ..GyroFilterParams::default() };
        let f = GyroFilter::new(&p, FS).unwrap();
        let lag10 = f.response(10.0)[0].1;
        let lag50 = f.response(50.0)[0].1;
        assert!(lag10 > 0.0 && lag50 > lag10, "{lag10} {lag50}");
        // Second order, ζ = 1/√2: lag ≈ 2ζ f/fc rad well below fc.
        assert!((lag10 - 2.0 * core::f64::consts::FRAC_1_SQRT_2 * 0.1).abs() < 0.03, "{lag10}");
    }

    #[test]
    fn retune_has_no_jump() {
        let p = GyroFilterParams { lowpass_hz: [80.0; 3], ..GyroFilterParams::default() };
        let mut f = GyroFilter::new(&p, FS).unwrap();
        let mut last = [0.0; 3];
        for k in 0..500 {
            last = f.step([0.3 + 0.01 * (k as f64 * 0.01).sin(); 3]);
        }
        let p2 = GyroFilterParams { lowpass_hz: [20.0; 3], notch_hz: [120.0; 3], ..p };
        f.retune(&p2, FS).unwrap();
        let next = f.step([0.3 + 0.01 * (500.0_f64 * 0.01).sin(); 3]);
        assert!((next[0] - last[0]).abs() < 1e-3, "{} -> {}", last[0], next[0]);
    }

    #[test]
    fn off_is_pass_through_and_design_errors_name_the_field() {
        let mut f = GyroFilter::new(&GyroFilterParams::default(), FS).unwrap();
        assert_eq!(f.step([0.1, -0.2, 0.3]), [0.1, -0.2, 0.3]);
        let bad = GyroFilterParams { notch_hz: [0.0, 600.0, 0.0], ..GyroFilterParams::default() };
        let e = GyroFilter::new(&bad, FS).unwrap_err().to_string();
        assert!(e.contains("notch_hz") && e.contains("600"), "{e}");
        let bad_q = GyroFilterParams { lowpass_hz: [50.0; 3], lowpass_q: 0.0, ..GyroFilterParams::default() };
        assert!(GyroFilter::new(&bad_q, FS).unwrap_err().to_string().contains("lowpass_q"));
    }

    #[test]
    fn starts_in_steady_state() {
        let p = GyroFilterParams { lowpass_hz: [30.0; 3], notch_hz: [120.0; 3], ..GyroFilterParams::default() };
        let mut f = GyroFilter::new(&p, FS).unwrap();
        let y = f.step([0.5, -0.5, 0.25]);
        for (a, b) in y.iter().zip([0.5, -0.5, 0.25]) {
            assert!((a - b).abs() < 1e-12);
        }
    }
}
