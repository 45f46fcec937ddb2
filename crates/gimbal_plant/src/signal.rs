//! Small typed signal generators: base-motion disturbances and command profiles.

use std::f64::consts::TAU;

use nalgebra::Vector3;

use gimbal_core::geometry::trig;

/// Why a signal definition was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SignalError {
    /// A number is not finite or out of range.
    #[error("{field} = {value}: {reason}")]
    Invalid {
        /// Which field.
        field: String,
        /// The value as given.
        value: String,
        /// What is wrong.
        reason: &'static str,
    },
}

/// A scalar function of time with its derivative, in the caller's unit.
#[derive(Debug, Clone, PartialEq)]
pub enum Signal {
    /// A constant `value`.
    Constant {
        /// The value.
        value: f64,
    },
    /// `offset + amplitude · sin(2π · frequency_hz · t + phase_rad)`.
    Sinusoid {
        /// Peak amplitude.
        amplitude: f64,
        /// Frequency, Hz, ≥ 0.
        frequency_hz: f64,
        /// Phase at t = 0, rad (π/2 for a cosine).
        phase_rad: f64,
        /// Constant offset.
        offset: f64,
    },
    /// Piecewise constant: 0 before `times_s[0]`, then `values[i]` from `times_s[i]` on.
    Steps {
        /// Strictly increasing switch times, s.
        times_s: Vec<f64>,
        /// One value per switch time.
        values: Vec<f64>,
    },
    /// A smooth pulse: 0 before `start_s`, rising to `value` along a
    /// raised cosine over `rise_s`, held for `hold_s`, falling back the same
    /// way (finite derivative everywhere: a vehicle's turn).
    Pulse {
        /// Start of the rise, s.
        start_s: f64,
        /// Length of the rise and of the fall, s, > 0.
        rise_s: f64,
        /// Time at `value` between them, s, ≥ 0.
        hold_s: f64,
        /// Height of the pulse.
        value: f64,
    },
    /// The rate of a rocking motion swept in frequency, up and back down:
    /// the angle `A(f) sin θ` (approximately: the rate is exact) with
    /// `f` sweeping from `f_start_hz` to `f_end_hz` exponentially over
    /// `sweep_s`, back over the next `sweep_s`, and so on, and `A` going
    /// from `angle_start` to `angle_end` as a power of `f`; the value is the
    /// rate `2π f A(f) cos(θ + phase_rad)` (a vehicle rocking harder at
    /// low frequency than at high, at a similar peak rate).
    Sweep {
        /// Angle amplitude at `f_start_hz`.
        angle_start: f64,
        /// Angle amplitude at `f_end_hz`.
        angle_end: f64,
        /// Frequency at t = 0, Hz, > 0.
        f_start_hz: f64,
        /// Frequency at t = `sweep_s`, Hz, > 0.
        f_end_hz: f64,
        /// Length of one sweep, s, > 0.
        sweep_s: f64,
        /// Phase at t = 0, rad.
        phase_rad: f64,
    },
    /// The sum of several signals (e.g. a sinusoid plus a step).
    Sum(Vec<Signal>),
}

impl Signal {
    /// The zero signal.
    pub const ZERO: Signal = Signal::Constant { value: 0.0 };

    /// `amplitude · sin(2π f t)`.
    #[must_use]
    pub fn sine(amplitude: f64, frequency_hz: f64) -> Self {
        Signal::Sinusoid { amplitude, frequency_hz, phase_rad: 0.0, offset: 0.0 }
    }

    /// `amplitude · cos(2π f t)`.
    #[must_use]
    pub fn cosine(amplitude: f64, frequency_hz: f64) -> Self {
        Signal::Sinusoid { amplitude, frequency_hz, phase_rad: std::f64::consts::FRAC_PI_2, offset: 0.0 }
    }

    /// Checks every number; `field` names the signal in the error.
    ///
    /// # Errors
    /// [`SignalError::Invalid`] naming the field and the value.
    pub fn validate(&self, field: &str) -> Result<(), SignalError> {
        let bad = |name: &str, value: String, reason| SignalError::Invalid {
            field: format!("{field}.{name}"),
            value,
            reason,
        };
        let finite =
            |name: &str, x: f64| if x.is_finite() { Ok(()) } else { Err(bad(name, x.to_string(), "must be finite")) };
        match self {
            Signal::Constant { value } => finite("value", *value),
            Signal::Sinusoid { amplitude, frequency_hz, phase_rad, offset } => {
                finite("amplitude", *amplitude)?;
                finite("frequency_hz", *frequency_hz)?;
                finite("phase_rad", *phase_rad)?;
                finite("offset", *offset)?;
                if *frequency_hz < 0.0 {
                    return Err(bad("frequency_hz", frequency_hz.to_string(), "must be >= 0"));
                }
                Ok(())
            }
            Signal::Steps { times_s, values } => {
                if times_s.len() != values.len() {
                    return Err(bad("values", format!("{values:?}"), "must have as many entries as times_s"));
                }
                for (i, t) in times_s.iter().enumerate() {
                    finite(&format!("times_s[{i}]"), *t)?;
                    if i > 0 && *t <= times_s[i - 1] {
                        return Err(bad(&format!("times_s[{i}]"), t.to_string(), "must be strictly increasing"));
                    }
                }
                for (i, v) in values.iter().enumerate() {
                    finite(&format!("values[{i}]"), *v)?;
                }
                Ok(())
            }
            Signal::Pulse { start_s, rise_s, hold_s, value } => {
                finite("start_s", *start_s)?;
                finite("value", *value)?;
                if !(rise_s.is_finite() && *rise_s > 0.0) {
                    return Err(bad("rise_s", rise_s.to_string(), "must be finite and > 0"));
                }
                if !(hold_s.is_finite() && *hold_s >= 0.0) {
                    return Err(bad("hold_s", hold_s.to_string(), "must be finite and >= 0"));
                }
                Ok(())
            }
            Signal::Sweep { angle_start, angle_end, f_start_hz, f_end_hz, sweep_s, phase_rad } => {
                finite("phase_rad", *phase_rad)?;
                for (name, x) in [
                    ("angle_start", angle_start),
                    ("angle_end", angle_end),
                    ("f_start_hz", f_start_hz),
                    ("f_end_hz", f_end_hz),
                    ("sweep_s", sweep_s),
                ] {
                    if !(x.is_finite() && *x > 0.0) {
                        return Err(bad(name, x.to_string(), "must be finite and > 0"));
                    }
                }
                Ok(())
            }
            Signal::Sum(parts) => {
                for (i, p) in parts.iter().enumerate() {
                    p.validate(&format!("{field}[{i}]"))?;
                }
                Ok(())
            }
        }
    }

    /// Value at time `t_s`.
    #[must_use]
    pub fn value(&self, t_s: f64) -> f64 {
        match self {
            Signal::Constant { value } => *value,
            Signal::Sinusoid { amplitude, frequency_hz, phase_rad, offset } => {
                offset + amplitude * (TAU * frequency_hz * t_s + phase_rad).sin()
            }
            Signal::Steps { times_s, values } => {
                let n = times_s.partition_point(|&ts| ts <= t_s);
                if n == 0 { 0.0 } else { values[n - 1] }
            }
            Signal::Pulse { .. } | Signal::Sweep { .. } => self.value_and_derivative(t_s).0,
            Signal::Sum(parts) => parts.iter().map(|p| p.value(t_s)).sum(),
        }
    }

    /// Value and derivative at `t_s`, with one `sin_cos` for a sinusoid.
    #[must_use]
    pub fn value_and_derivative(&self, t_s: f64) -> (f64, f64) {
        match self {
            Signal::Sinusoid { amplitude, frequency_hz, phase_rad, offset } => {
                let w = TAU * frequency_hz;
                let (s, c) = (w * t_s + phase_rad).sin_cos();
                (offset + amplitude * s, amplitude * w * c)
            }
            Signal::Sum(parts) => parts.iter().fold((0.0, 0.0), |(v, d), p| {
                let (pv, pd) = p.value_and_derivative(t_s);
                (v + pv, d + pd)
            }),
            Signal::Pulse { start_s, rise_s, hold_s, value } => pulse(t_s - start_s, *rise_s, *hold_s, *value),
            Signal::Sweep { angle_start, angle_end, f_start_hz, f_end_hz, sweep_s, phase_rad } => {
                sweep(t_s, [*angle_start, *angle_end], [*f_start_hz, *f_end_hz], *sweep_s, *phase_rad)
            }
            Signal::Constant { .. } | Signal::Steps { .. } => (self.value(t_s), 0.0),
        }
    }

    /// Time derivative at `t_s` (zero for constants and between steps).
    #[must_use]
    pub fn derivative(&self, t_s: f64) -> f64 {
        match self {
            Signal::Sinusoid { amplitude, frequency_hz, phase_rad, .. } => {
                let w = TAU * frequency_hz;
                amplitude * w * (w * t_s + phase_rad).cos()
            }
            Signal::Sum(parts) => parts.iter().map(|p| p.derivative(t_s)).sum(),
            Signal::Pulse { .. } | Signal::Sweep { .. } => self.value_and_derivative(t_s).1,
            Signal::Constant { .. } | Signal::Steps { .. } => 0.0,
        }
    }
}

/// A raised-cosine pulse at time `t` after its start: value and derivative.
fn pulse(t: f64, rise: f64, hold: f64, value: f64) -> (f64, f64) {
    use std::f64::consts::PI;
    // The rise as a function of the time into it: (1 - cos(π τ/rise))/2.
    let edge = |tau: f64| {
        let (s, c) = (PI * tau / rise).sin_cos();
        (0.5 * (1.0 - c), 0.5 * PI / rise * s)
    };
    if t <= 0.0 || t >= 2.0 * rise + hold {
        (0.0, 0.0)
    } else if t < rise {
        let (v, d) = edge(t);
        (value * v, value * d)
    } else if t <= rise + hold {
        (value, 0.0)
    } else {
        let (v, d) = edge(2.0 * rise + hold - t);
        (value * v, -value * d)
    }
}

/// The swept rocking rate (see [`Signal::Sweep`]) at `t`: value and derivative.
fn sweep(t: f64, angle: [f64; 2], f_hz: [f64; 2], sweep_s: f64, phase: f64) -> (f64, f64) {
    let k = f_hz[1] / f_hz[0];
    let ln_k = k.ln();
    // ∫ 2π f over a sweep of log-linear f.
    let sweep_phase = |tau: f64| {
        if ln_k.abs() < 1e-12 {
            TAU * f_hz[0] * tau
        } else {
            TAU * f_hz[0] * sweep_s / ln_k * (k.powf(tau / sweep_s) - 1.0)
        }
    };
    let full = sweep_phase(sweep_s);
    let period = 2.0 * sweep_s;
    let n = (t / period).floor();
    let tau = t - n * period;
    // Up over the first half, mirrored down over the second.
    let (x, theta, dlnf) = if tau <= sweep_s {
        (tau / sweep_s, sweep_phase(tau), ln_k / sweep_s)
    } else {
        let back = period - tau;
        ((back) / sweep_s, 2.0 * full - sweep_phase(back), -ln_k / sweep_s)
    };
    let theta = 2.0 * full * n + theta + phase;
    let f = f_hz[0] * k.powf(x);
    let beta = if ln_k.abs() < 1e-12 { 0.0 } else { (angle[1] / angle[0]).ln() / ln_k };
    let a = angle[0] * (f / f_hz[0]).powf(beta);
    let r = TAU * f * a;
    let (s, c) = theta.sin_cos();
    (r * c, r * (1.0 + beta) * dlnf * c - r * TAU * f * s)
}

/// Prescribed angular motion of the base (the UAV): ω_B about the base's
/// x, y, z axes, rad/s, and its derivative.
#[derive(Debug, Clone, PartialEq)]
pub struct BaseMotion {
    /// ω_Bx(t), ω_By(t), ω_Bz(t), rad/s.
    pub axes: [Signal; 3],
    /// The vehicle's horizontal acceleration to its left (the heading
    /// frame's +y: the centripetal acceleration of a left turn), m/s². It
    /// reaches the payload through the accelerometer only: the rotation
    /// point is where the vehicle's acceleration acts, and balanced frames
    /// (the default, `plant.mass_kg` 0) feel no torque from it.
    pub lateral_m_s2: Signal,
}

impl BaseMotion {
    /// No base motion.
    #[must_use]
    pub fn still() -> Self {
        Self { axes: [Signal::ZERO, Signal::ZERO, Signal::ZERO], lateral_m_s2: Signal::ZERO }
    }

    /// The paper's disturbance: ω_Bx = ω_By = ω_Bz = 2π·cos(2πt) °/s.
    #[must_use]
    pub fn paper() -> Self {
        let s = Signal::cosine(TAU.to_radians(), 1.0);
        Self { axes: [s.clone(), s.clone(), s], lateral_m_s2: Signal::ZERO }
    }

    /// ω_B and ω̇_B at `t_s`.
    #[must_use]
    pub fn rate_and_acceleration(&self, t_s: f64) -> (Vector3<f64>, Vector3<f64>) {
        let mut w = Vector3::zeros();
        let mut wd = Vector3::zeros();
        for i in 0..3 {
            (w[i], wd[i]) = self.axes[i].value_and_derivative(t_s);
        }
        (w, wd)
    }

    /// ω_B and ω̇_B at the RK4 stage times t, t + h/2 and t + h
    /// (`t_s`, `dt_s` = h): the same values as three calls of
    /// [`BaseMotion::rate_and_acceleration`] to rounding, with one `sin_cos`
    /// per distinct (frequency, phase) among the sinusoids (one for the
    /// paper's disturbance, where the three axes share both); the half and
    /// full step follow by angle addition.
    #[must_use]
    pub fn rk4_samples(&self, t_s: f64, dt_s: f64) -> [(Vector3<f64>, Vector3<f64>); 3] {
        self.rk4_samples_carrying(t_s, dt_s, &mut None)
    }

    /// [`BaseMotion::rk4_samples`] for consecutive substeps: `carry` holds
    /// the shared phasor at the end of the previous call's step (its time
    /// and (sin, cos)); when this call starts there (to 4 ulp of `t_s`)
    /// that value is taken instead of a `sin_cos` — the same angle addition
    /// chain the half and full step use — and `carry` is left at this
    /// step's end. `None` (or another time) computes it afresh. Only the
    /// paper's case, one phasor for all three axes, is carried; the others
    /// compute afresh and leave `carry` empty.
    #[must_use]
    pub fn rk4_samples_carrying(
        &self,
        t_s: f64,
        dt_s: f64,
        carry: &mut Option<(f64, (f64, f64))>,
    ) -> [(Vector3<f64>, Vector3<f64>); 3] {
        if let [
            Signal::Sinusoid { amplitude: a0, frequency_hz: f, phase_rad: p, offset: o0 },
            Signal::Sinusoid { amplitude: a1, frequency_hz: f1, phase_rad: p1, offset: o1 },
            Signal::Sinusoid { amplitude: a2, frequency_hz: f2, phase_rad: p2, offset: o2 },
        ] = &self.axes
            && f == f1
            && f == f2
            && p == p1
            && p == p2
        {
            // The paper's case: one phasor for the three axes.
            let w = TAU * f;
            let (amp, off) = (Vector3::new(*a0, *a1, *a2), Vector3::new(*o0, *o1, *o2));
            let at_t = match *carry {
                Some((tc, v)) if (tc - t_s).abs() <= 4.0 * f64::EPSILON * t_s.abs().max(dt_s) => v,
                _ => (w * t_s + p).sin_cos(),
            };
            let ph = phasor_rk4_from(at_t, w, dt_s);
            *carry = Some((t_s + dt_s, ph[2]));
            return ph.map(|(sn, cs)| (off + amp * sn, amp * (w * cs)));
        }
        *carry = None;
        let mut phasors = Phasors::default();
        let mut out = [(Vector3::zeros(), Vector3::zeros()); 3];
        for i in 0..3 {
            let v = eval_rk4(&self.axes[i], t_s, dt_s, &mut phasors);
            for k in 0..3 {
                (out[k].0[i], out[k].1[i]) = v[k];
            }
        }
        out
    }

    /// Checks the three signals.
    ///
    /// # Errors
    /// [`SignalError`] naming the axis and field.
    pub fn validate(&self, field: &str) -> Result<(), SignalError> {
        for (axis, s) in ["x", "y", "z"].iter().zip(&self.axes) {
            s.validate(&format!("{field}.{axis}"))?;
        }
        self.lateral_m_s2.validate(&format!("{field}.lateral_m_s2"))
    }
}

/// Most distinct (ω, φ) pairs [`Phasors`] remembers within one call.
const PHASOR_SLOTS: usize = 4;

/// sin/cos of ω t + φ at t, t + h/2, t + h, per distinct (ω, φ), for one
/// [`BaseMotion::rk4_samples`] call.
#[derive(Default)]
struct Phasors {
    len: usize,
    keys: [(f64, f64); PHASOR_SLOTS],
    values: [[(f64, f64); 3]; PHASOR_SLOTS],
}

impl Phasors {
    fn get(&mut self, w: f64, phase: f64, t_s: f64, dt_s: f64) -> [(f64, f64); 3] {
        if let Some(i) = self.keys[..self.len].iter().position(|k| *k == (w, phase)) {
            return self.values[i];
        }
        let v = phasor_rk4(w, phase, t_s, dt_s);
        if self.len < PHASOR_SLOTS {
            self.keys[self.len] = (w, phase);
            self.values[self.len] = v;
            self.len += 1;
        }
        v
    }
}

/// sin/cos of ω t + φ at t, t + h/2, t + h: one `sin_cos`, then angle addition.
fn phasor_rk4(w: f64, phase: f64, t_s: f64, dt_s: f64) -> [(f64, f64); 3] {
    phasor_rk4_from((w * t_s + phase).sin_cos(), w, dt_s)
}

/// [`phasor_rk4`] from the phasor at t, `at_t`.
fn phasor_rk4_from(at_t: (f64, f64), w: f64, dt_s: f64) -> [(f64, f64); 3] {
    let half = trig::sin_cos_small(w * (0.5 * dt_s));
    let at_half = trig::rotate(at_t, half);
    [at_t, at_half, trig::rotate(at_half, half)]
}

/// (value, derivative) of `s` at t, t + h/2, t + h.
fn eval_rk4(s: &Signal, t_s: f64, dt_s: f64, phasors: &mut Phasors) -> [(f64, f64); 3] {
    match s {
        Signal::Sinusoid { amplitude, frequency_hz, phase_rad, offset } => {
            let w = TAU * frequency_hz;
            phasors.get(w, *phase_rad, t_s, dt_s).map(|(sn, cs)| (offset + amplitude * sn, amplitude * w * cs))
        }
        Signal::Sum(parts) => parts.iter().fold([(0.0, 0.0); 3], |mut acc, p| {
            let v = eval_rk4(p, t_s, dt_s, phasors);
            for k in 0..3 {
                acc[k] = (acc[k].0 + v[k].0, acc[k].1 + v[k].1);
            }
            acc
        }),
        Signal::Constant { .. } | Signal::Steps { .. } | Signal::Pulse { .. } | Signal::Sweep { .. } => {
            [t_s, t_s + 0.5 * dt_s, t_s + dt_s].map(|t| s.value_and_derivative(t))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn derivative_matches_finite_difference(s: &Signal, times: &[f64]) {
        let h = 1e-6;
        for &t in times {
            let fd = (s.value(t + h) - s.value(t - h)) / (2.0 * h);
            let d = s.derivative(t);
            assert!((fd - d).abs() < 1e-5 * (1.0 + d.abs()), "at {t}: {d} vs finite difference {fd}");
        }
    }

    #[test]
    fn pulse_rises_holds_and_falls_smoothly() {
        let p = Signal::Pulse { start_s: 1.0, rise_s: 0.5, hold_s: 2.0, value: 3.0 };
        assert_eq!((p.value(0.9), p.value(2.0), p.value(4.1)), (0.0, 3.0, 0.0));
        assert!((p.value(1.25) - 1.5).abs() < 1e-12);
        assert!((p.value(3.75) - 1.5).abs() < 1e-12);
        derivative_matches_finite_difference(&p, &[1.1, 1.4, 2.0, 3.6, 3.9]);
        assert!(p.validate("p").is_ok());
        let bad = Signal::Pulse { start_s: 0.0, rise_s: 0.0, hold_s: 1.0, value: 1.0 };
        assert!(bad.validate("p").unwrap_err().to_string().contains("p.rise_s"));
    }

    #[test]
    fn sweep_goes_up_and_down_at_a_similar_peak_rate() {
        let deg = 1.0_f64.to_radians();
        let s = Signal::Sweep {
            angle_start: 10.0 * deg,
            angle_end: 2.0 * deg,
            f_start_hz: 0.5,
            f_end_hz: 3.0,
            sweep_s: 20.0,
            phase_rad: 0.0,
        };
        // Peak rate 2π f A: 31.4 °/s at 0.5 Hz, 37.7 °/s at 3 Hz.
        let peak = |a: f64, b: f64| {
            (0..((b - a) * 1000.0) as usize).map(|k| s.value(a + k as f64 * 1e-3).abs()).fold(0.0, f64::max)
        };
        assert!((peak(0.0, 2.0) / deg - 31.4).abs() < 1.0, "{}", peak(0.0, 2.0) / deg);
        assert!((peak(19.0, 21.0) / deg - 37.7).abs() < 1.0, "{}", peak(19.0, 21.0) / deg);
        assert!((peak(39.0, 40.0) / deg - 31.4).abs() < 1.5, "back down: {}", peak(39.0, 40.0) / deg);
        derivative_matches_finite_difference(&s, &[0.3, 7.7, 19.99, 20.01, 33.3, 40.5, 61.0]);
        // The rate integrates to a bounded angle (no drift over several sweeps).
        let angle: f64 = (0..120_000).map(|k| s.value(k as f64 * 1e-3) * 1e-3).sum();
        assert!(angle.abs() < 10.0 * deg, "{}", angle / deg);
    }

    #[test]
    fn cosine_starts_at_its_amplitude() {
        assert!((Signal::cosine(2.0, 1.0).value(0.0) - 2.0).abs() < 1e-15);
    }

    #[test]
    fn sinusoid_derivative_matches_finite_difference() {
        let s = Signal::Sinusoid { amplitude: 1.3, frequency_hz: 0.7, phase_rad: 0.4, offset: 0.2 };
        let h = 1e-6;
        let fd = (s.value(0.9 + h) - s.value(0.9 - h)) / (2.0 * h);
        assert!((fd - s.derivative(0.9)).abs() < 1e-8);
    }

    #[test]
    fn value_and_derivative_agree_with_the_separate_calls() {
        let s = Signal::Sinusoid { amplitude: 1.3, frequency_hz: 0.7, phase_rad: 0.4, offset: 0.2 };
        let (v, d) = s.value_and_derivative(0.37);
        assert!((v - s.value(0.37)).abs() < 1e-15 && (d - s.derivative(0.37)).abs() < 1e-14);
    }

    #[test]
    fn steps_hold_each_value_from_its_time_on() {
        let s = Signal::Steps { times_s: vec![1.0, 2.0], values: vec![3.0, -1.0] };
        assert_eq!([s.value(0.5), s.value(1.0), s.value(1.5), s.value(2.5)], [0.0, 3.0, 3.0, -1.0]);
    }

    #[test]
    fn unsorted_steps_are_rejected_with_the_field_name() {
        let s = Signal::Steps { times_s: vec![2.0, 1.0], values: vec![0.0, 0.0] };
        let err = s.validate("command").unwrap_err().to_string();
        assert!(err.contains("command.times_s[1]") && err.contains('1'), "{err}");
    }

    #[test]
    fn nan_amplitude_is_rejected() {
        assert!(Signal::sine(f64::NAN, 1.0).validate("x").is_err());
    }

    #[test]
    fn rk4_samples_match_three_separate_evaluations() {
        let sum = Signal::Sum(vec![
            Signal::sine(0.4, 1.0),
            Signal::Steps { times_s: vec![0.30005], values: vec![0.2] },
            Signal::Sinusoid { amplitude: 0.1, frequency_hz: 3.0, phase_rad: 0.3, offset: 0.05 },
        ]);
        for base in [
            BaseMotion::paper(),
            BaseMotion::still(),
            BaseMotion { axes: [Signal::sine(0.3, 1.0), Signal::cosine(-0.2, 1.0), sum], lateral_m_s2: Signal::ZERO },
        ] {
            for (t, h) in [(0.0, 1e-4), (0.3, 1e-4), (0.29999, 1e-4), (123.456, 1e-4), (2.0, 0.05)] {
                let got = base.rk4_samples(t, h);
                for (k, tk) in [t, t + 0.5 * h, t + h].into_iter().enumerate() {
                    let (w, wd) = base.rate_and_acceleration(tk);
                    let err = (got[k].0 - w).norm() + (got[k].1 - wd).norm();
                    assert!(err < 1e-12 * (1.0 + wd.norm()), "t = {t}, h = {h}, stage {k}: {err:e}");
                }
            }
        }
    }

    #[test]
    fn carried_rk4_samples_match_the_fresh_ones_over_a_period_and_restart_elsewhere() {
        for base in [BaseMotion::paper(), BaseMotion::still()] {
            let (t0, h) = (12.345, 1e-4);
            let mut carry = None;
            for i in 0..10 {
                let t = t0 + f64::from(i) * h;
                let (got, want) = (base.rk4_samples_carrying(t, h, &mut carry), base.rk4_samples(t, h));
                for k in 0..3 {
                    let err = (got[k].0 - want[k].0).norm() + (got[k].1 - want[k].1).norm();
                    assert!(err < 1e-13, "substep {i}, stage {k}: {err:e}");
                }
            }
            // A jump in time starts afresh: bit for bit the stateless value.
            let jumped = base.rk4_samples_carrying(3.0, h, &mut carry);
            assert_eq!(jumped, base.rk4_samples(3.0, h));
        }
    }

    #[test]
    fn paper_base_motion_peaks_at_two_pi_degrees_per_second() {
        let (w, _) = BaseMotion::paper().rate_and_acceleration(0.0);
        assert!((w[0].to_degrees() - TAU).abs() < 1e-12);
    }
}
