//! A small single-input fuzzy inference system: triangular input sets,
//! singleton outputs, weighted-average defuzzification (paper Eq. 26).

#[allow(unused_imports)]
use crate::prelude::*;

/// An input membership function.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum MembershipFn {
    /// 0 at `left` and `right`, 1 at `peak`.
    Triangle {
        /// Left foot.
        left: f64,
        /// Apex.
        peak: f64,
        /// Right foot.
        right: f64,
    },
    /// 1 up to `peak`, falling to 0 at `right` (the outer negative set).
    LeftShoulder {
        /// End of the plateau.
        peak: f64,
        /// Foot.
        right: f64,
    },
    /// 0 at `left`, rising to 1 at `peak` and beyond (the outer positive set).
    RightShoulder {
        /// Foot.
        left: f64,
        /// Start of the plateau.
        peak: f64,
    },
}

impl MembershipFn {
    /// Degree of membership of `x`, in [0, 1].
    #[must_use]
    pub fn degree(&self, x: f64) -> f64 {
        match *self {
            MembershipFn::Triangle { left, peak, right } => {
                if x <= left || x >= right {
                    0.0
                } else if x <= peak {
                    (x - left) / (peak - left)
                } else {
                    (right - x) / (right - peak)
                }
            }
            MembershipFn::LeftShoulder { peak, right } => {
                if x <= peak {
                    1.0
                } else if x >= right {
                    0.0
                } else {
                    (right - x) / (right - peak)
                }
            }
            MembershipFn::RightShoulder { left, peak } => {
                if x >= peak {
                    1.0
                } else if x <= left {
                    0.0
                } else {
                    (x - left) / (peak - left)
                }
            }
        }
    }
}

/// N rules "if x is A_R then u is φ_R", with singleton outputs φ_R.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SingletonFis<const N: usize> {
    /// Input sets, one per rule.
    pub sets: [MembershipFn; N],
    /// Singleton output of each rule.
    pub outputs: [f64; N],
}

/// The paper's five linguistic terms, NB NM ZE PM PB.
pub type FiveTermFis = SingletonFis<5>;

impl SingletonFis<5> {
    /// The paper's partition (Figure 3): NB NM ZE PM PB centred at
    /// (−1, −½, 0, ½, 1)·`phi`, outer sets shoulders, singleton outputs
    /// (−1, −½, 0, ½, 1). With this uniform partition the map equals
    /// sat(x/φ). `phi` must be finite and > 0 (checked by the caller's
    /// parameter validation).
    #[must_use]
    pub fn uniform(phi: f64) -> Self {
        let h = 0.5 * phi;
        Self {
            sets: [
                MembershipFn::LeftShoulder { peak: -phi, right: -h },
                MembershipFn::Triangle { left: -phi, peak: -h, right: 0.0 },
                MembershipFn::Triangle { left: -h, peak: 0.0, right: h },
                MembershipFn::Triangle { left: 0.0, peak: h, right: phi },
                MembershipFn::RightShoulder { left: h, peak: phi },
            ],
            outputs: [-1.0, -0.5, 0.0, 0.5, 1.0],
        }
    }
}

impl<const N: usize> SingletonFis<N> {
    /// Normalized firing strengths Y_R = μ_R(x) / Σ μ (paper Eq. 27).
    /// All zero if no rule fires (or `x` is NaN).
    #[must_use]
    pub fn firing(&self, x: f64) -> [f64; N] {
        let mut mu = self.sets.map(|s| s.degree(x));
        let total: f64 = mu.iter().sum();
        if total > 0.0 {
            for m in &mut mu {
                *m /= total;
            }
        } else {
            mu = [0.0; N];
        }
        mu
    }

    /// Weighted-average output u = Σ φ_R μ_R / Σ μ_R (paper Eq. 26); 0 when no rule fires.
    #[must_use]
    pub fn infer(&self, x: f64) -> f64 {
        self.firing(x).iter().zip(&self.outputs).map(|(y, o)| y * o).sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn uniform_partition_equals_saturation() {
        let phi = 0.5_f64.to_radians();
        let fis = FiveTermFis::uniform(phi);
        for i in -400..=400 {
            let x = f64::from(i) * phi / 100.0;
            let sat = (x / phi).clamp(-1.0, 1.0);
            assert!((fis.infer(x) - sat).abs() < 1e-12, "x = {x}");
        }
    }

    #[test]
    fn output_is_monotone_non_decreasing() {
        let fis = FiveTermFis::uniform(1.0);
        let mut last = f64::NEG_INFINITY;
        for i in -3000..=3000 {
            let u = fis.infer(f64::from(i) * 1e-3);
            assert!(u >= last - 1e-15);
            last = u;
        }
    }

    #[test]
    fn firing_strengths_sum_to_one() {
        let fis = FiveTermFis::uniform(2.0);
        for x in [-5.0, -1.3, -0.2, 0.0, 0.7, 1.9, 3.0] {
            assert!((fis.firing(x).iter().sum::<f64>() - 1.0).abs() < 1e-12);
        }
    }

    #[test]
    fn nan_input_fires_nothing() {
        assert_eq!(FiveTermFis::uniform(1.0).infer(f64::NAN), 0.0);
    }

    #[test]
    fn nonuniform_outputs_are_weighted_by_firing() {
        // Halfway between ZE (output 0) and PM (output 0.8): 0.4.
        let mut fis = FiveTermFis::uniform(1.0);
        fis.outputs[3] = 0.8;
        assert!((fis.infer(0.25) - 0.4).abs() < 1e-12);
    }
}
