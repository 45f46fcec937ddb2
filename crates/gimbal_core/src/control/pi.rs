//! The per-axis PI baseline of the paper's section 4: e = ω_d − ω,
//! I_k = I_{k−1} + dt·e_k, T = Kp e + Ki I (note the signs differ from the
//! FSMC's, docs/design.md pitfall 2).

#[allow(unused_imports)]
use crate::prelude::*;

use crate::control::{ControlError, ControlInput, Controller, StepReport, check_step_input, map_and_saturate};
use crate::params::Rule;

/// PI gains per joint axis (azimuth, roll, pitch).
#[derive(Debug, Clone, PartialEq)]
pub struct PiParams {
    /// Proportional gain, N·m·s/rad.
    pub kp: [f64; 3],
    /// Integral gain, N·m/rad.
    pub ki: [f64; 3],
    /// Outer-loop gain k with an angle reference (rate command ω_d + k (ψ_d − ψ)), 1/s.
    pub angle_kp_per_s: [f64; 3],
}

crate::param_table! {
    PiParams {
        kp = [8.0, 6.0, 6.0] => (
            "pi.kp", "N·m·s/rad", Rule::NonNegative,
            "PI proportional gain per joint axis (azimuth, roll, pitch)"
        ),
        ki = [20.0, 20.0, 6.0] => ("pi.ki", "N·m/rad", Rule::NonNegative, "PI integral gain per joint axis"),
        // The FSMC's c, so both controllers pull angles back alike.
        angle_kp_per_s = [10.0; 3] => (
            "pi.angle_kp_per_s", "1/s", Rule::NonNegative,
            "PI outer angle-loop gain, used with angle and attitude setpoints"
        ),
    }
}

/// The PI rate controller.
#[derive(Debug, Clone)]
pub struct Pi {
    params: PiParams,
    effort_limit_nm: [f64; 3],
    integral: [f64; 3],
    last: StepReport,
}

impl Pi {
    /// A controller with zero integrators. `params` must be validated.
    #[must_use]
    pub fn new(params: PiParams, effort_limit_nm: [f64; 3]) -> Self {
        Self { params, effort_limit_nm, integral: [0.0; 3], last: StepReport::default() }
    }

    /// New gains, integrators kept.
    pub fn retune(&mut self, params: PiParams, effort_limit_nm: [f64; 3]) {
        self.params = params;
        self.effort_limit_nm = effort_limit_nm;
    }
}

impl Controller for Pi {
    fn step(&mut self, input: &ControlInput, dt_s: f64) -> Result<&StepReport, ControlError> {
        check_step_input(input, dt_s)?;
        if dt_s == 0.0 {
            return Ok(&self.last);
        }
        let p = &self.params;
        let w = &input.rate_rad_s;
        let r = &input.reference;
        let mut report = StepReport { adaptation_frozen: input.freeze_adaptation, ..StepReport::default() };
        let mut t = [0.0; 3];
        for i in 0..3 {
            let mut rate_cmd = r.rate_rad_s[i];
            if let Some(e) = &r.angle_error_rad {
                report.e[i] = e[i];
                rate_cmd -= p.angle_kp_per_s[i] * e[i];
            }
            let err = rate_cmd - w[i];
            self.integral[i] += dt_s * err;
            t[i] = p.kp[i] * err + p.ki[i] * self.integral[i];
            report.e_dot[i] = -err;
        }
        let (effort, unsaturated, saturated, axis_saturated) =
            map_and_saturate(t, input.torque_map.as_ref(), &input.joint_feedforward_nm, &self.effort_limit_nm);
        report.effort_nm = effort;
        report.demand_nm = t;
        report.effort_unsaturated_nm = unsaturated;
        report.saturated = saturated;
        report.axis_saturated = axis_saturated;
        report.pi_integral = self.integral;
        self.last = report;
        Ok(&self.last)
    }

    fn reset_integrators(&mut self) {
        self.integral = [0.0; 3];
    }

    fn reset(&mut self) {
        self.integral = [0.0; 3];
        self.last = StepReport::default();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn input(rate: [f64; 3], cmd: [f64; 3]) -> ControlInput {
        ControlInput {
            rate_rad_s: rate,
            reference: crate::control::Reference { rate_rad_s: cmd, angle_error_rad: None },
            ..ControlInput::default()
        }
    }

    #[test]
    fn step_is_kp_e_plus_ki_integral() {
        let mut c = Pi::new(PiParams::default(), [10.0; 3]);
        c.step(&input([0.0; 3], [0.1, 0.0, 0.0]), 1e-3).unwrap();
        let r = *c.step(&input([0.0; 3], [0.1, 0.0, 0.0]), 1e-3).unwrap();
        assert!((r.effort_nm[0] - (8.0 * 0.1 + 20.0 * 2e-4)).abs() < 1e-15);
        assert!((r.pi_integral[0] - 2e-4).abs() < 1e-18);
    }

    #[test]
    fn rate_below_command_gives_positive_torque() {
        let mut c = Pi::new(PiParams::default(), [1.0; 3]);
        let r = *c.step(&input([0.0; 3], [0.0, 0.05, 0.05]), 1e-3).unwrap();
        assert!(r.effort_nm[1] > 0.0 && r.effort_nm[2] > 0.0);
    }

    #[test]
    fn output_is_clamped_and_reset_clears_the_integrator() {
        let mut c = Pi::new(PiParams::default(), [0.1; 3]);
        let r = *c.step(&input([0.0; 3], [1.0, 0.0, 0.0]), 1e-3).unwrap();
        assert_eq!((r.effort_nm[0], r.saturated[0]), (0.1, true));
        c.reset();
        let r = *c.step(&input([0.0; 3], [0.0; 3]), 1e-3).unwrap();
        assert_eq!(r.effort_nm, [0.0; 3]);
    }

    #[test]
    fn negative_gain_is_rejected_by_name() {
        use crate::params::Parameters;
        let p = PiParams { ki: [20.0, -3.0, 6.0], ..PiParams::default() };
        assert!(p.validate().unwrap_err().to_string().contains("pi.ki[1]"));
    }
}
