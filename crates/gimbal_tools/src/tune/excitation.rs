//! The excitation: first a quiet hold (gyro noise and vibration), then on
//! each joint in turn a torque chirp within a torque and angle budget,
//! every joint held near its start angle by a weak spring and damper.
//!
//! The hold needs no knowledge of the plant: a spring k and damper d on
//! an inertia J give ω_n = √(k/J) and ζ = d/(2√(kJ)); the defaults
//! (k = 2.5 N·m/rad, d = 0.25 N·m·s/rad) keep ζ between 0.25 and 1 for
//! J from 0.008 to 0.11 kg·m² (the reference gimbal's axes at ×0.5 to ×2),
//! and d·T/J ≪ 1 at 1 kHz, so the hold is stable on any plausible axis.

use std::f64::consts::PI;

use crate::tune::TuneError;

/// Where the run is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Phase {
    /// All joints held still: the gyro's noise and vibration are measured.
    Quiet,
    /// Joint `0` (0 azimuth, 1 roll, 2 pitch) is excited.
    Excite(usize),
    /// Between two joints: everything held, the excited joint settles.
    Rest(usize),
    /// Over.
    Done,
}

/// The excitation plan and its budget.
#[derive(Debug, Clone, PartialEq)]
pub struct ExcitationPlan {
    /// Quiet hold at the start, s, ≥ 0.5. Default 2.
    pub quiet_s: f64,
    /// Chirp per joint, s, > 0. Default 6.
    pub chirp_s: f64,
    /// Rest after each joint, s, ≥ 0. Default 0.5.
    pub rest_s: f64,
    /// Chirp start frequency, Hz, > 0. Default 0.5.
    pub chirp_start_hz: f64,
    /// Chirp end frequency, Hz, > start. Default 12.
    pub chirp_end_hz: f64,
    /// Largest |torque| on any joint, N·m, > 0. Default 0.3 (30 % of the
    /// reference motors' limit).
    pub torque_budget_nm: f64,
    /// Largest excursion of any joint from its start angle, rad, > 0; beyond
    /// it the run stops with zero torque. Default 10°.
    pub angle_budget_rad: f64,
    /// Hold spring, N·m/rad, ≥ 0. Default 2.5.
    pub hold_stiffness_nm_per_rad: f64,
    /// Hold damper, N·m·s/rad, ≥ 0. Default 0.25.
    pub hold_damping_nm_s_per_rad: f64,
    /// Identification window, samples, ≥ 5. Default 20 (20 ms at 1 kHz).
    pub window_samples: usize,
}

impl Default for ExcitationPlan {
    fn default() -> Self {
        Self {
            quiet_s: 2.0,
            chirp_s: 6.0,
            rest_s: 0.5,
            chirp_start_hz: 0.5,
            chirp_end_hz: 12.0,
            torque_budget_nm: 0.3,
            angle_budget_rad: 10.0_f64.to_radians(),
            hold_stiffness_nm_per_rad: 2.5,
            hold_damping_nm_s_per_rad: 0.25,
            window_samples: 20,
        }
    }
}

/// Share of the torque budget given to the chirp; the rest is the hold's.
const CHIRP_SHARE: f64 = 0.7;
/// The chirp's amplitude ramps in and out over this long, s (no torque step).
const TAPER_S: f64 = 0.25;

impl ExcitationPlan {
    /// Checks every field.
    ///
    /// # Errors
    /// [`TuneError::Invalid`] naming the field and value.
    pub fn validate(&self) -> Result<(), TuneError> {
        let bad = |field, value: f64, reason| Err(TuneError::Invalid { field, value: value.to_string(), reason });
        let fin = |x: f64| x.is_finite();
        if !(fin(self.quiet_s) && self.quiet_s >= 0.5) {
            return bad("quiet_s", self.quiet_s, "must be finite and >= 0.5");
        }
        if !(fin(self.chirp_s) && self.chirp_s > 2.0 * TAPER_S) {
            return bad("chirp_s", self.chirp_s, "must be finite and > 0.5");
        }
        if !(fin(self.rest_s) && self.rest_s >= 0.0) {
            return bad("rest_s", self.rest_s, "must be finite and >= 0");
        }
        if !(fin(self.chirp_start_hz) && self.chirp_start_hz > 0.0) {
            return bad("chirp_start_hz", self.chirp_start_hz, "must be finite and > 0");
        }
        if !(fin(self.chirp_end_hz) && self.chirp_end_hz > self.chirp_start_hz) {
            return bad("chirp_end_hz", self.chirp_end_hz, "must be finite and > chirp_start_hz");
        }
        if !(fin(self.torque_budget_nm) && self.torque_budget_nm > 0.0) {
            return bad("torque_budget_nm", self.torque_budget_nm, "must be finite and > 0");
        }
        if !(fin(self.angle_budget_rad) && self.angle_budget_rad > 0.0) {
            return bad("angle_budget_rad", self.angle_budget_rad, "must be finite and > 0");
        }
        if !(fin(self.hold_stiffness_nm_per_rad) && self.hold_stiffness_nm_per_rad >= 0.0) {
            return bad("hold_stiffness_nm_per_rad", self.hold_stiffness_nm_per_rad, "must be finite and >= 0");
        }
        if !(fin(self.hold_damping_nm_s_per_rad) && self.hold_damping_nm_s_per_rad >= 0.0) {
            return bad("hold_damping_nm_s_per_rad", self.hold_damping_nm_s_per_rad, "must be finite and >= 0");
        }
        if self.window_samples < 5 {
            return bad("window_samples", self.window_samples as f64, "must be >= 5");
        }
        Ok(())
    }

    /// Length of the whole run, s.
    #[must_use]
    pub fn total_s(&self) -> f64 {
        self.quiet_s + 3.0 * (self.chirp_s + self.rest_s)
    }

    /// The phase at `t_s` (time since the run started).
    #[must_use]
    pub fn phase_at(&self, t_s: f64) -> Phase {
        if t_s < self.quiet_s {
            return Phase::Quiet;
        }
        let per = self.chirp_s + self.rest_s;
        let k = ((t_s - self.quiet_s) / per).floor();
        if k >= 3.0 {
            return Phase::Done;
        }
        let joint = k as usize;
        let t_in = t_s - self.quiet_s - k * per;
        if t_in < self.chirp_s { Phase::Excite(joint) } else { Phase::Rest(joint) }
    }

    /// The chirp torque at `t_in` into a joint's excitation, N·m:
    /// an exponential sweep from `chirp_start_hz` to `chirp_end_hz`,
    /// tapered in and out.
    #[must_use]
    pub fn chirp_nm(&self, t_in: f64) -> f64 {
        if !(0.0..self.chirp_s).contains(&t_in) {
            return 0.0;
        }
        let (f0, f1, t) = (self.chirp_start_hz, self.chirp_end_hz, self.chirp_s);
        let k = (f1 / f0).ln();
        let phase = 2.0 * PI * f0 * t / k * ((k * t_in / t).exp() - 1.0);
        let taper = (t_in / TAPER_S).min((t - t_in) / TAPER_S).clamp(0.0, 1.0);
        CHIRP_SHARE * self.torque_budget_nm * taper * phase.sin()
    }

    /// The effort at `t_s` from the joint angles `q`, start angles `q0` and
    /// rates `qd` (joint order), N·m, each within ±`torque_budget_nm`.
    #[must_use]
    pub fn effort(&self, t_s: f64, q: &[f64; 3], q0: &[f64; 3], qd: &[f64; 3]) -> [f64; 3] {
        let phase = self.phase_at(t_s);
        if phase == Phase::Done {
            return [0.0; 3];
        }
        let b = self.torque_budget_nm;
        std::array::from_fn(|i| {
            let hold = -self.hold_stiffness_nm_per_rad * (q[i] - q0[i]) - self.hold_damping_nm_s_per_rad * qd[i];
            let chirp = match phase {
                Phase::Excite(j) if j == i => {
                    self.chirp_nm(t_s - self.quiet_s - j as f64 * (self.chirp_s + self.rest_s))
                }
                _ => 0.0,
            };
            (hold + chirp).clamp(-b, b)
        })
    }

    /// A human-readable plan and budget (`gimbal_tune --dry-run`).
    #[must_use]
    pub fn describe(&self) -> String {
        let mut s = String::new();
        s.push_str(&format!(
            "  0.0 - {:.1} s: quiet hold (all joints: spring {} N·m/rad, damper {} N·m·s/rad); gyro noise and vibration measured\n",
            self.quiet_s, self.hold_stiffness_nm_per_rad, self.hold_damping_nm_s_per_rad
        ));
        for (j, name) in crate::tune::JOINT_NAMES.iter().enumerate() {
            let t0 = self.quiet_s + j as f64 * (self.chirp_s + self.rest_s);
            s.push_str(&format!(
                "  {:.1} - {:.1} s: {name}: torque chirp {:.2} -> {:.2} Hz, amplitude {:.3} N·m, then {:.1} s rest\n",
                t0,
                t0 + self.chirp_s,
                self.chirp_start_hz,
                self.chirp_end_hz,
                CHIRP_SHARE * self.torque_budget_nm,
                self.rest_s
            ));
        }
        s.push_str(&format!(
            "  budget: |torque| <= {:.3} N·m on every joint; |joint - start| <= {:.2} deg (beyond: stop, zero torque)\n",
            self.torque_budget_nm,
            self.angle_budget_rad.to_degrees()
        ));
        s.push_str(&format!("  total {:.1} s\n", self.total_s()));
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn phases_follow_the_plan() {
        let p = ExcitationPlan::default();
        assert_eq!(p.phase_at(0.0), Phase::Quiet);
        assert_eq!(p.phase_at(2.1), Phase::Excite(0));
        assert_eq!(p.phase_at(8.2), Phase::Rest(0));
        assert_eq!(p.phase_at(8.6), Phase::Excite(1));
        assert_eq!(p.phase_at(21.4), Phase::Rest(2));
        assert_eq!(p.phase_at(21.6), Phase::Done);
        assert!((p.total_s() - 21.5).abs() < 1e-12);
    }

    #[test]
    fn effort_stays_in_the_torque_budget_and_only_the_excited_joint_chirps() {
        let p = ExcitationPlan::default();
        let mut peak = 0.0_f64;
        for k in 0..6000 {
            let t = 2.0 + k as f64 * 1e-3;
            let e = p.effort(t, &[0.5, 0.0, 0.0], &[0.0; 3], &[3.0, 0.0, 0.0]);
            peak = peak.max(e[0].abs());
            assert!(e.iter().all(|x| x.abs() <= p.torque_budget_nm + 1e-12));
            assert_eq!(e[1], 0.0);
        }
        assert!(peak > 0.29, "{peak}");
        // No torque step at the start of a chirp.
        assert!(p.chirp_nm(1e-3).abs() < 0.01);
    }

    #[test]
    fn validation_names_the_field() {
        let p = ExcitationPlan { chirp_end_hz: 0.1, ..ExcitationPlan::default() };
        let e = p.validate().unwrap_err().to_string();
        assert!(e.contains("chirp_end_hz") && e.contains("0.1"), "{e}");
        let p = ExcitationPlan { torque_budget_nm: f64::NAN, ..ExcitationPlan::default() };
        assert!(p.validate().unwrap_err().to_string().contains("torque_budget_nm"));
    }
}
