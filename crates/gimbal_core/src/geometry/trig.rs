//! The few elementary functions the plant's inner loop needs, in the forms
//! that are cheapest there (docs/performance.md, "Plant RK4 substep").
//!
//! - [`tanh`]: one `exp` instead of glibc's `tanh` (a long dependent chain
//!   through `expm1`), a series near 0 where `1 − e^(−2|x|)` would cancel.
//! - [`sin_cos_small`] and [`rotate`]: sin/cos of θ + δ from those of θ by
//!   angle addition, for the RK4 stages (δ = k·h is tiny) and the base
//!   motion's half and full substep (δ = ω·h/2).

#[allow(unused_imports)]
use crate::prelude::*;

/// Below this |x| [`tanh`] uses its Taylor series (error term ~ x⁹/46,
/// i.e. below 1e-18 relative here).
const TANH_SERIES_BELOW: f64 = 1e-2;

/// Above this |x| tanh(x) rounds to ±1 (1 − tanh x ≈ 2e^(−2x) < 2⁻⁵⁴).
const TANH_IS_ONE_ABOVE: f64 = 19.1;

/// Below this |δ| [`sin_cos_small`] uses the Taylor series (the first term
/// left out is below δ⁹/9! ≈ 3e-24, far under the rounding of the result).
const SIN_COS_SERIES_BELOW: f64 = 1e-2;

/// tanh(x) through one `exp`: sign(x)·(1 − e)/(1 + e) with e = exp(−2|x|);
/// the series x − x³/3 + 2x⁵/15 − 17x⁷/315 for |x| < 1e-2. Within a few
/// ulp of `f64::tanh` (relative error below 1e-14 everywhere); NaN in, NaN out.
#[must_use]
#[inline]
pub fn tanh(x: f64) -> f64 {
    let a = x.abs();
    if a < TANH_SERIES_BELOW {
        let x2 = x * x;
        return x * (1.0 + x2 * (-1.0 / 3.0 + x2 * (2.0 / 15.0 - x2 * (17.0 / 315.0))));
    }
    if a > TANH_IS_ONE_ABOVE {
        return 1.0_f64.copysign(x);
    }
    let e = (-2.0 * a).exp();
    ((1.0 - e) / (1.0 + e)).copysign(x)
}

/// (sin δ, cos δ): the Taylor series for |δ| < 1e-2 (exact to rounding),
/// `f64::sin_cos` beyond.
#[must_use]
#[inline]
pub fn sin_cos_small(d: f64) -> (f64, f64) {
    if d.abs() >= SIN_COS_SERIES_BELOW || d.is_nan() {
        return d.sin_cos();
    }
    let d2 = d * d;
    if d.abs() < 1e-4 {
        // Terms left out: δ⁵/120 (relative δ⁴/120 < 1e-18) and δ⁶/720.
        return (d * (1.0 - d2 / 6.0), 1.0 - d2 / 2.0 * (1.0 - d2 / 12.0));
    }
    let s = d * (1.0 - d2 / 6.0 * (1.0 - d2 / 20.0 * (1.0 - d2 / 42.0)));
    let c = 1.0 - d2 / 2.0 * (1.0 - d2 / 12.0 * (1.0 - d2 / 30.0 * (1.0 - d2 / 56.0)));
    (s, c)
}

/// (sin(θ + δ), cos(θ + δ)) from `(sin θ, cos θ)` and `(sin δ, cos δ)`.
#[must_use]
#[inline]
pub fn rotate(sc: (f64, f64), by: (f64, f64)) -> (f64, f64) {
    let ((s, c), (sd, cd)) = (sc, by);
    (s * cd + c * sd, c * cd - s * sd)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid() -> impl Iterator<Item = f64> {
        // Log-spaced magnitudes from 1e-12 to 40, both signs, plus the edges.
        (0..=2000).map(|k| 10f64.powf(-12.0 + 13.6 * f64::from(k) / 2000.0)).flat_map(|x| [x, -x]).chain([
            0.0,
            -0.0,
            TANH_SERIES_BELOW,
            -TANH_SERIES_BELOW,
            1e-2 * (1.0 - 1e-15),
            1e-4,
            1e-4 * (1.0 - 1e-15),
            19.1,
            19.0,
            20.0,
            1e3,
            -1e3,
        ])
    }

    #[test]
    fn tanh_matches_the_library_to_a_few_ulp() {
        let mut worst: f64 = 0.0;
        for x in grid() {
            let (a, b) = (tanh(x), x.tanh());
            let rel = if b == 0.0 { a.abs() } else { ((a - b) / b).abs() };
            worst = worst.max(rel);
        }
        assert!(worst < 1e-14, "worst relative error {worst:e}");
        assert!(tanh(f64::NAN).is_nan());
        assert_eq!(tanh(f64::INFINITY), 1.0);
        assert_eq!(tanh(f64::NEG_INFINITY), -1.0);
        assert!(tanh(-0.0).is_sign_negative());
    }

    #[test]
    fn angle_addition_matches_sin_cos_of_the_sum() {
        let mut worst: f64 = 0.0;
        for theta in [-3.1_f64, -1.0, -1e-9, 0.0, 0.4, 1.4, 2.9, 12.0] {
            for d in grid().filter(|d| d.abs() < 0.5) {
                let (s, c) = rotate(theta.sin_cos(), sin_cos_small(d));
                let (se, ce) = (theta + d).sin_cos();
                // The sum θ + δ itself is rounded: allow its rounding too.
                let slack = f64::EPSILON * (theta.abs() + d.abs());
                worst = worst.max(((s - se).abs() - slack).max((c - ce).abs() - slack));
            }
        }
        assert!(worst < 4.0 * f64::EPSILON, "worst error beyond the rounding of θ + δ: {worst:e}");
        let (s, c) = sin_cos_small(f64::NAN);
        assert!(s.is_nan() && c.is_nan());
    }
}
