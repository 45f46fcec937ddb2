//! The gain rule: from the identified inertias J_i (and the measured gyro
//! noise and vibration) to the FSMC, PI and gyro-filter settings.
//! docs/tuning.md derives it; in short, with T the control period:
//!
//! - crossover ω_c = 2π·0.02/T (2 % of the control rate: 20 Hz at 1 kHz;
//!   a period of delay costs ω_c·T = 7.2° of phase there, two periods of a
//!   real-time loop 14°);
//! - FSMC: a_i = J_i ω_c (the linear part −a s alone crosses over at ω_c on
//!   every axis), c_i = ω_c/2π (the surface's corner 2π below crossover,
//!   9° of phase; 20/s at 1 kHz), η_i = 16 s/rad² · a_i and γ_ij = Γ_ij · a_i with the paper's
//!   ratios (Γ = 10 on the diagonal, 1 off it, 1/s·rad⁻¹ per N·m·s/rad), so the
//!   normalized adaptation σ/J, f/J runs alike on every axis and plant;
//!   φ = max(0.5 °/s, 4 σ_noise) (the fuzzy partition above the gyro noise);
//!   bounded-law limits f_max = J_min φ/T (half the chatter threshold
//!   2Jφ/T of the lightest axis) and σ_max = min a_i;
//! - PI: kp_i = J_i ω_pi, ω_pi = 2π/(16 T) (the stiffest rate loop one
//!   period of delay allows with 45° of margin: 22° of delay phase at
//!   crossover), ki_i = kp_i · ω_pi/100 (integral corner two decades below);
//! - gyro filter: a notch at each vibration line above 3 ω_c/2π (Q = 2, wide
//!   enough for a rotor speed that wanders ±25 %); none otherwise.

use std::f64::consts::PI;

use crate::tune::JointModel;
use gimbal_core::control::feedforward::FrictionFeedforward;
use gimbal_core::control::filter::GyroFilterParams;
use gimbal_core::control::{FsmcParams, PiParams};

pub use crate::tune::identify::VibrationPeak;

/// Crossover as a fraction of the control rate (FSMC). docs/tuning.md
/// records why 2 % and not 1 %: at 1 % the doubled-inertia gimbal's
/// azimuth coupling ISE stayed above PI's.
pub const CROSSOVER_FRACTION: f64 = 0.02;
/// PI crossover as a fraction of the control rate.
pub const PI_CROSSOVER_FRACTION: f64 = 1.0 / 16.0;
/// PI integral corner below its crossover, ratio.
pub const PI_INTEGRAL_RATIO: f64 = 100.0;
/// η / a, s/rad² (the paper's section 4: η = 16 with a = 1).
pub const ETA_PER_A: f64 = 16.0;
/// γ / a pattern (the paper's section 4 with a = 1), row-major.
pub const GAMMA_PER_A: [[f64; 3]; 3] = [[10.0, 1.0, 1.0], [1.0, 10.0, 1.0], [1.0, 1.0, 10.0]];
/// Smallest fuzzy half-width, rad/s (0.5 °/s, the paper's).
pub const PHI_MIN_RAD_S: f64 = 0.008_726_646_259_971_648;
/// φ is kept this many gyro-noise RMS wide.
pub const PHI_NOISE_FACTOR: f64 = 4.0;
/// Notch quality factor suggested against a vibration line.
pub const NOTCH_Q: f64 = 2.0;

/// What the rule needs.
#[derive(Debug, Clone, PartialEq)]
pub struct RuleInputs {
    /// Identified joints (azimuth, roll, pitch).
    pub models: [JointModel; 3],
    /// Control rate, Hz.
    pub rate_hz: f64,
    /// Gyro noise RMS per gyro axis (x, y, z), rad/s.
    pub gyro_noise_rad_s: [f64; 3],
    /// Vibration line per gyro axis (x, y, z), if seen.
    pub vibration: [Option<VibrationPeak>; 3],
}

/// The tuned settings.
#[derive(Debug, Clone, PartialEq)]
pub struct TunedGains {
    /// FSMC gains (starting from the given parameters, the rule's fields replaced).
    pub fsmc: FsmcParams,
    /// PI gains.
    pub pi: PiParams,
    /// Gyro filter suggestion.
    pub gyro_filter: GyroFilterParams,
    /// The FSMC design crossover, Hz.
    pub crossover_hz: f64,
    /// Friction feed-forward from the identified friction, on.
    pub friction: FrictionFeedforward,
}

/// Applies the rule; fields the rule does not set (adaptation law,
/// leakage, dead zone, f(0), σ(0)) are taken from `start_fsmc` and
/// `start_pi`.
#[must_use]
pub fn derive_gains(inputs: &RuleInputs, start_fsmc: &FsmcParams, start_pi: &PiParams) -> TunedGains {
    let t = 1.0 / inputs.rate_hz;
    let wc = 2.0 * PI * CROSSOVER_FRACTION * inputs.rate_hz;
    let wpi = 2.0 * PI * PI_CROSSOVER_FRACTION * inputs.rate_hz;
    let j: [f64; 3] = std::array::from_fn(|i| inputs.models[i].inertia_kg_m2);
    let a: [f64; 3] = j.map(|x| x * wc);
    let noise = inputs.gyro_noise_rad_s.iter().fold(0.0_f64, |m, x| m.max(*x));
    let phi = PHI_MIN_RAD_S.max(PHI_NOISE_FACTOR * noise);
    let j_min = j.iter().fold(f64::INFINITY, |m, x| m.min(*x));
    let fsmc = FsmcParams {
        c: [wc / (2.0 * PI); 3],
        a,
        eta: a.map(|x| ETA_PER_A * x),
        gamma: std::array::from_fn(|r| std::array::from_fn(|col| GAMMA_PER_A[r][col] * a[r])),
        fuzzy_phi_rad_s: phi,
        f_max_nm: j_min * phi / t,
        sigma_max: a.iter().fold(f64::INFINITY, |m, x| m.min(*x)),
        ..start_fsmc.clone()
    };
    let kp = j.map(|x| x * wpi);
    let pi = PiParams { kp, ki: kp.map(|k| k * wpi / PI_INTEGRAL_RATIO), ..start_pi.clone() };
    // Joint order: azimuth ↔ gyro z, roll ↔ x, pitch ↔ y.
    let mut notch_hz = [0.0; 3];
    for (ji, gyro_axis) in [2usize, 0, 1].into_iter().enumerate() {
        if let Some(p) = inputs.vibration[gyro_axis]
            && p.freq_hz > 3.0 * wc / (2.0 * PI)
            && p.freq_hz <= gimbal_core::control::filter::MAX_FRACTION_OF_SAMPLE_RATE * inputs.rate_hz
        {
            notch_hz[ji] = p.freq_hz;
        }
    }
    let gyro_filter =
        GyroFilterParams { notch_hz, notch_q: NOTCH_Q, crossover_hz: wc / (2.0 * PI), ..GyroFilterParams::default() };
    let friction = FrictionFeedforward {
        enabled: true,
        viscous_nm_s_per_rad: inputs.models.map(|m| m.viscous_nm_s_per_rad),
        coulomb_nm: inputs.models.map(|m| m.coulomb_nm),
        ..FrictionFeedforward::default()
    };
    TunedGains { fsmc, pi, gyro_filter, crossover_hz: wc / (2.0 * PI), friction }
}

fn arr(a: &[f64]) -> String {
    let v: Vec<String> = a.iter().map(|x| format!("{x:.6}")).collect();
    format!("[{}]", v.join(", "))
}

/// The tuned settings as a ROS 2 parameter file for `gimbal_controller`
/// (`--params-file`) under the node key `node` (`/**/gimbal_controller`
/// reaches the node in any namespace); `header` lines are written as
/// comments on top.
#[must_use]
pub fn to_params_yaml(g: &TunedGains, node: &str, header: &[String]) -> String {
    let mut s = String::new();
    for h in header {
        s.push_str(&format!("# {h}\n"));
    }
    let f = &g.fsmc;
    let gamma: Vec<f64> = f.gamma.iter().flatten().copied().collect();
    s.push_str(&format!("{node}:\n  ros__parameters:\n"));
    s.push_str("    fsmc:\n");
    s.push_str(&format!("      c: {}\n", arr(&f.c)));
    s.push_str(&format!("      a: {}\n", arr(&f.a)));
    s.push_str(&format!("      eta: {}\n", arr(&f.eta)));
    s.push_str(&format!("      gamma: {}\n", arr(&gamma)));
    s.push_str(&format!(
        "      fuzzy_phi_rad_s: {:.9}   # {:.3} deg/s\n",
        f.fuzzy_phi_rad_s,
        f.fuzzy_phi_rad_s.to_degrees()
    ));
    s.push_str(&format!("      f_max_nm: {:.6}\n", f.f_max_nm));
    s.push_str(&format!("      sigma_max: {:.6}\n", f.sigma_max));
    s.push_str("    pi:\n");
    s.push_str(&format!("      kp: {}\n", arr(&g.pi.kp)));
    s.push_str(&format!("      ki: {}\n", arr(&g.pi.ki)));
    s.push_str("    gyro_filter:\n");
    s.push_str(&format!("      lowpass_hz: {}\n", arr(&g.gyro_filter.lowpass_hz)));
    s.push_str(&format!("      lowpass_q: {:.6}\n", g.gyro_filter.lowpass_q));
    s.push_str(&format!("      notch_hz: {}\n", arr(&g.gyro_filter.notch_hz)));
    s.push_str(&format!("      notch_q: {:.6}\n", g.gyro_filter.notch_q));
    s.push_str(&format!("      crossover_hz: {:.6}\n", g.gyro_filter.crossover_hz));
    let fr = &g.friction;
    s.push_str("    feedforward:\n      friction:\n");
    s.push_str(&format!("        enabled: {}\n", fr.enabled));
    s.push_str(&format!("        viscous_nm_s_per_rad: {}\n", arr(&fr.viscous_nm_s_per_rad)));
    s.push_str(&format!("        coulomb_nm: {}\n", arr(&fr.coulomb_nm)));
    s.push_str(&format!("        smoothing_rad_s: {:.6}\n", fr.smoothing_rad_s));
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn inputs(j: [f64; 3]) -> RuleInputs {
        RuleInputs {
            models: j.map(|x| JointModel { inertia_kg_m2: x, ..JointModel::default() }),
            rate_hz: 1000.0,
            gyro_noise_rad_s: [0.0; 3],
            vibration: [None; 3],
        }
    }

    #[test]
    fn gains_scale_with_inertia() {
        let g = derive_gains(&inputs([0.054, 0.032, 0.016]), &FsmcParams::default(), &PiParams::default());
        // a = J ω_c with ω_c = 2π·20 rad/s at 1 kHz: 2.01 N·m·s/rad on the 0.016 kg·m² pitch axis.
        assert!((g.fsmc.a[2] - 0.016 * 2.0 * PI * 20.0).abs() < 1e-9, "{:?}", g.fsmc.a);
        assert!((g.fsmc.c[0] - 20.0).abs() < 1e-9);
        assert!((g.pi.kp[0] - 0.054 * 2.0 * PI * 62.5).abs() < 1e-9, "{:?}", g.pi.kp);
        assert!((g.fsmc.eta[2] / g.fsmc.a[2] - 16.0).abs() < 1e-9);
        let g2 = derive_gains(&inputs([0.108, 0.064, 0.032]), &FsmcParams::default(), &PiParams::default());
        for i in 0..3 {
            assert!((g2.fsmc.a[i] / g.fsmc.a[i] - 2.0).abs() < 1e-9);
            assert!((g2.pi.kp[i] / g.pi.kp[i] - 2.0).abs() < 1e-9);
        }
        assert_eq!(g.gyro_filter.notch_hz, [0.0; 3]);
    }

    #[test]
    fn noise_widens_phi_and_vibration_gets_a_notch() {
        let mut i = inputs([0.054, 0.032, 0.016]);
        i.gyro_noise_rad_s = [0.01; 3];
        i.vibration[0] = Some(VibrationPeak { freq_hz: 120.0, amplitude_rad_s: 0.01 });
        let g = derive_gains(&i, &FsmcParams::default(), &PiParams::default());
        assert!((g.fsmc.fuzzy_phi_rad_s - 0.04).abs() < 1e-12);
        // Gyro x is the roll joint's axis.
        assert_eq!(g.gyro_filter.notch_hz, [0.0, 120.0, 0.0]);
        let y = to_params_yaml(&g, "gimbal_controller", &["test".into()]);
        assert!(y.contains("notch_hz: [0.000000, 120.000000, 0.000000]") && y.starts_with("# test"), "{y}");
    }
}
