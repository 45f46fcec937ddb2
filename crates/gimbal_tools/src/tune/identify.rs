//! Least-squares identification of one joint: inertia J, viscous friction
//! b and Coulomb friction c in
//!
//! J·ω̇_E + b·q̇ + c·sgn(q̇) = τ,
//!
//! with ω_E the payload's inertial rate about the joint's axis (the gyro;
//! at zero joint angles with the other joints held, every frame inboard of
//! the joint turns with the payload about that axis) and q̇ the joint rate
//! (the encoders; friction acts on the relative motion). Integrated over a
//! window [t_a, t_b] it needs no differentiation of noisy signals:
//!
//! J·(ω_E(t_b) − ω_E(t_a)) + b·(q(t_b) − q(t_a)) + c·∫sgn(q̇)dt = ∫τ dt,
//!
//! exact for a torque held over each sample period; one row per window.

use crate::tune::{JOINT_NAMES, Phase, TuneError};

/// One sample of the tuning run: the measurements at `t_s` and the torque
/// applied from then until the next sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Record {
    /// Time, s.
    pub t_s: f64,
    /// Joint angles (encoders), rad.
    pub q_rad: [f64; 3],
    /// Joint rates, rad/s.
    pub qd_rad_s: [f64; 3],
    /// Gyro in joint order (azimuth ↔ z, roll ↔ x, pitch ↔ y), rad/s.
    pub gyro_joint_rad_s: [f64; 3],
    /// Torque applied until the next sample, N·m.
    pub tau_nm: [f64; 3],
    /// The run's phase at `t_s`.
    pub phase: Phase,
}

/// Windows in which the joint rate drops below this anywhere are left
/// out, rad/s (about 1 °/s).
pub const MIN_SLIDING_RAD_S: f64 = 0.02;

/// An identified joint.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
pub struct JointModel {
    /// Inertia about the joint axis, kg·m².
    pub inertia_kg_m2: f64,
    /// Viscous friction, N·m·s/rad.
    pub viscous_nm_s_per_rad: f64,
    /// Coulomb friction, N·m.
    pub coulomb_nm: f64,
    /// RMS of the fit's residual torque, N·m.
    pub residual_rms_nm: f64,
    /// Windows used.
    pub windows: usize,
    /// The loop latency the fit found, samples (torque applied this many
    /// periods after its sample).
    pub delay_samples: usize,
}

/// Fits joint `joint`'s model to its excitation in `records` (consecutive
/// samples `dt_s` apart nominally; the actual spacing is used), in windows
/// of `window` samples.
///
/// # Errors
/// [`TuneError::Identification`] when too few windows, the regressors are
/// degenerate (no motion, no reversal) or a parameter comes out negative.
pub fn identify_joint(records: &[Record], joint: usize, dt_s: f64, window: usize) -> Result<JointModel, TuneError> {
    // The loop's latency (a real-time loop applies each torque a period or
    // two late) biases the fit; the shift with the smallest residual is
    // the latency, estimated in whole samples.
    let mut best: Option<JointModel> = None;
    let mut first_err = None;
    for delay in 0..=MAX_DELAY_SAMPLES {
        match fit_joint(records, joint, dt_s, window, delay) {
            Ok(m) => {
                if best.is_none_or(|b| m.residual_rms_nm < b.residual_rms_nm) {
                    best = Some(m);
                }
            }
            Err(e) => {
                first_err.get_or_insert(e);
            }
        }
    }
    match (best, first_err) {
        (Some(m), _) => Ok(m),
        (None, Some(e)) => Err(e),
        (None, None) => Err(TuneError::Identification { joint: JOINT_NAMES[joint], reason: "no fit".into() }),
    }
}

/// Latencies tried by [`identify_joint`], samples.
pub const MAX_DELAY_SAMPLES: usize = 4;

fn fit_joint(
    records: &[Record],
    joint: usize,
    dt_s: f64,
    window: usize,
    delay: usize,
) -> Result<JointModel, TuneError> {
    let name = JOINT_NAMES[joint];
    let fail = |reason: String| TuneError::Identification { joint: name, reason };
    // Runs of consecutive records of this joint's excitation.
    let idx: Vec<usize> =
        (0..records.len().saturating_sub(1)).filter(|&k| records[k].phase == Phase::Excite(joint)).collect();
    let mut rows: Vec<([f64; 3], f64)> = Vec::new();
    let mut start = 0;
    while start + window < idx.len() {
        let (a, b) = (idx[start], idx[start + window]);
        // A gap (lost samples) breaks the window: skip ahead.
        if b - a != window || records[b].t_s - records[a].t_s > 1.5 * window as f64 * dt_s {
            start += 1;
            continue;
        }
        // Sliding windows only: near a reversal friction takes any value
        // within ±c (the joint sticks), which no sign term models.
        if (a..=b).any(|k| records[k].qd_rad_s[joint].abs() < MIN_SLIDING_RAD_S) {
            start += 1;
            continue;
        }
        let (mut tau, mut sgn) = (0.0, 0.0);
        for k in a..b {
            let h = records[k + 1].t_s - records[k].t_s;
            tau += records[k - delay].tau_nm[joint] * h;
            let v = 0.5 * (records[k].qd_rad_s[joint] + records[k + 1].qd_rad_s[joint]);
            sgn += v.signum() * h * f64::from(u8::from(v != 0.0));
        }
        let dw = records[b].gyro_joint_rad_s[joint] - records[a].gyro_joint_rad_s[joint];
        let dq = records[b].q_rad[joint] - records[a].q_rad[joint];
        rows.push(([dw, dq, sgn], tau));
        start += window;
    }
    if rows.len() < 20 {
        return Err(fail(format!("{} windows of excitation, need at least 20", rows.len())));
    }
    let mut ata = nalgebra::Matrix3::<f64>::zeros();
    let mut atb = nalgebra::Vector3::<f64>::zeros();
    for (x, y) in &rows {
        let v = nalgebra::Vector3::from(*x);
        ata += v * v.transpose();
        atb += v * *y;
    }
    // Scale the columns so the conditioning check means something.
    let d = nalgebra::Vector3::new(ata[(0, 0)].sqrt(), ata[(1, 1)].sqrt(), ata[(2, 2)].sqrt());
    if d.iter().any(|x| !(x.is_finite() && *x > 0.0)) {
        return Err(fail("the joint did not move (a regressor is zero)".into()));
    }
    let dinv = nalgebra::Matrix3::from_diagonal(&d.map(|x| 1.0 / x));
    let scaled = dinv * ata * dinv;
    let eig = scaled.symmetric_eigen().eigenvalues;
    let (lo, hi) = (eig.min(), eig.max());
    if lo.is_nan() || lo <= 1e-8 * hi {
        return Err(fail(format!("regressors nearly collinear (eigenvalues {lo:.3e} .. {hi:.3e})")));
    }
    let theta = dinv * scaled.cholesky().ok_or_else(|| fail("normal equations singular".into()))?.solve(&(dinv * atb));
    let (j, b, c) = (theta[0], theta[1], theta[2]);
    if !(j.is_finite() && j > 0.0) {
        return Err(fail(format!("inertia came out {j:.4e} kg·m²")));
    }
    let mut ss = 0.0;
    let w_s = window as f64 * dt_s;
    for (x, y) in &rows {
        let r = (y - (j * x[0] + b * x[1] + c * x[2])) / w_s;
        ss += r * r;
    }
    Ok(JointModel {
        inertia_kg_m2: j,
        viscous_nm_s_per_rad: b.max(0.0),
        coulomb_nm: c.max(0.0),
        residual_rms_nm: (ss / rows.len() as f64).sqrt(),
        windows: rows.len(),
        delay_samples: delay,
    })
}

/// A line in the gyro spectrum.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct VibrationPeak {
    /// Frequency, Hz.
    pub freq_hz: f64,
    /// Amplitude, rad/s.
    pub amplitude_rad_s: f64,
}

/// A line counts as vibration when its amplitude is this many times the
/// median of the spectrum between 20 Hz and 0.45·fs.
const PEAK_OVER_FLOOR: f64 = 8.0;
/// Lines below this amplitude are ignored, rad/s (0.05 °/s).
const MIN_VIBRATION_RAD_S: f64 = 8.7e-4;

/// Gyro white-noise RMS (from second differences, which the slow base
/// motion does not reach) and the strongest spectral line above 20 Hz if
/// one stands out (Hann-windowed DFT), of a held gyro axis sampled at `fs_hz`.
#[must_use]
pub fn noise_and_vibration(g: &[f64], fs_hz: f64) -> (f64, Option<VibrationPeak>) {
    let n = g.len();
    if n < 64 {
        return (0.0, None);
    }
    let mean = g.iter().sum::<f64>() / n as f64;
    let w: Vec<f64> =
        (0..n).map(|k| 0.5 - 0.5 * (2.0 * std::f64::consts::PI * k as f64 / (n - 1) as f64).cos()).collect();
    let wsum: f64 = w.iter().sum();
    let df = fs_hz / n as f64;
    let (k0, k1) = ((20.0 / df).ceil() as usize, (0.45 * fs_hz / df).floor() as usize);
    let mut spec: Vec<(f64, f64)> = Vec::with_capacity(k1.saturating_sub(k0) + 1);
    for k in k0..=k1 {
        let f = k as f64 * df;
        let (mut re, mut im) = (0.0, 0.0);
        let step = 2.0 * std::f64::consts::PI * f / fs_hz;
        for (i, (x, wi)) in g.iter().zip(&w).enumerate() {
            let (s, c) = (step * i as f64).sin_cos();
            re += (x - mean) * wi * c;
            im -= (x - mean) * wi * s;
        }
        spec.push((f, 2.0 * re.hypot(im) / wsum));
    }
    let mut peak = None;
    let mut residual: Vec<f64> = g.to_vec();
    if let Some(&(f, a)) = spec.iter().max_by(|x, y| x.1.total_cmp(&y.1)) {
        let mut mags: Vec<f64> = spec.iter().map(|s| s.1).collect();
        mags.sort_by(f64::total_cmp);
        let median = mags[mags.len() / 2];
        if a > PEAK_OVER_FLOOR * median && a > MIN_VIBRATION_RAD_S {
            peak = Some(VibrationPeak { freq_hz: f, amplitude_rad_s: a });
            // Remove the line (least-squares sine and cosine) before the noise estimate.
            let om = 2.0 * std::f64::consts::PI * f / fs_hz;
            let (mut ss, mut cc, mut sc, mut ys, mut yc) = (0.0, 0.0, 0.0, 0.0, 0.0);
            for (i, x) in g.iter().enumerate() {
                let (s, c) = (om * i as f64).sin_cos();
                ss += s * s;
                cc += c * c;
                sc += s * c;
                ys += (x - mean) * s;
                yc += (x - mean) * c;
            }
            let det = ss * cc - sc * sc;
            if det.abs() > 1e-12 {
                let bs = (ys * cc - yc * sc) / det;
                let bc = (yc * ss - ys * sc) / det;
                for (i, r) in residual.iter_mut().enumerate() {
                    let (s, c) = (om * i as f64).sin_cos();
                    *r -= bs * s + bc * c;
                }
            }
        }
    }
    let d2: Vec<f64> = residual.windows(3).map(|x| x[2] - 2.0 * x[1] + x[0]).collect();
    let var = d2.iter().map(|x| x * x).sum::<f64>() / d2.len() as f64;
    ((var / 6.0).sqrt(), peak)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A single joint J ω̇ + b ω + c sgn ω = τ, integrated finely, driven by a chirp.
    fn synthetic(j: f64, b: f64, c: f64) -> Vec<Record> {
        let plan = crate::tune::ExcitationPlan::default();
        let dt = 1e-3;
        let (mut q, mut w) = (0.0_f64, 0.0_f64);
        let mut out = Vec::new();
        for k in 0..6000 {
            let t = k as f64 * dt;
            let tau = plan.chirp_nm(t) - 2.5 * q - 0.25 * w;
            out.push(Record {
                t_s: t,
                q_rad: [q; 3],
                qd_rad_s: [w; 3],
                gyro_joint_rad_s: [w; 3],
                tau_nm: [tau; 3],
                phase: Phase::Excite(1),
            });
            for _ in 0..20 {
                let h = dt / 20.0;
                let acc = (tau - b * w - c * (w / 1e-3).tanh()) / j;
                w += acc * h;
                q += w * h;
            }
        }
        out
    }

    #[test]
    fn recovers_a_known_joint() {
        let recs = synthetic(0.032, 0.02, 0.04);
        let m = identify_joint(&recs, 1, 1e-3, 20).unwrap();
        assert!((m.inertia_kg_m2 / 0.032 - 1.0).abs() < 0.02, "{m:?}");
        assert!((m.viscous_nm_s_per_rad / 0.02 - 1.0).abs() < 0.05, "{m:?}");
        assert!((m.coulomb_nm / 0.04 - 1.0).abs() < 0.05, "{m:?}");
    }

    #[test]
    fn no_excitation_is_an_error_naming_the_joint() {
        let recs = synthetic(0.032, 0.02, 0.04);
        let e = identify_joint(&recs, 2, 1e-3, 20).unwrap_err().to_string();
        assert!(e.contains("pitch") && e.contains("windows"), "{e}");
    }

    #[test]
    fn finds_a_vibration_line_and_the_noise_under_it() {
        let fs = 1000.0;
        let mut state = 12345u64;
        let mut gauss = || {
            // Box-Muller on a small LCG: deterministic, no dependency.
            let mut u = || {
                state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                ((state >> 11) as f64 + 0.5) / (1u64 << 53) as f64
            };
            let (a, b) = (u(), u());
            (-2.0 * a.ln()).sqrt() * (2.0 * std::f64::consts::PI * b).cos()
        };
        let sigma = 0.1_f64.to_radians();
        let g: Vec<f64> = (0..2000)
            .map(|k| {
                let t = k as f64 / fs;
                0.11 * (2.0 * std::f64::consts::PI * t).cos()
                    + 0.5_f64.to_radians() * (2.0 * std::f64::consts::PI * 120.0 * t).sin()
                    + sigma * gauss()
            })
            .collect();
        let (noise, peak) = noise_and_vibration(&g, fs);
        let p = peak.unwrap();
        assert!((p.freq_hz - 120.0).abs() <= 0.5, "{p:?}");
        assert!((p.amplitude_rad_s / 0.5_f64.to_radians() - 1.0).abs() < 0.1, "{p:?}");
        assert!((noise / sigma - 1.0).abs() < 0.1, "{noise}");
        let quiet: Vec<f64> = (0..2000).map(|k| 0.11 * (2.0 * std::f64::consts::PI * k as f64 / fs).cos()).collect();
        assert!(noise_and_vibration(&quiet, fs).1.is_none());
    }
}
