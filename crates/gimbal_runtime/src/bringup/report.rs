//! The check's result: the candidate edge parameters, as YAML and as a summary.

use nalgebra::Rotation3;

use super::Response;

/// One assembly that explains the responses.
#[derive(Debug, Clone, PartialEq)]
pub struct Candidate {
    /// `joints.direction`.
    pub direction: [f64; 3],
    /// IMU → payload rotation.
    pub mounting: Rotation3<f64>,
    /// `imu.mounting_rpy_deg`.
    pub mounting_rpy_deg: [f64; 3],
    /// RMS misfit of the response directions (unit vectors; 0 = exact).
    pub residual: f64,
    /// Angle between the gravity-derived up and the payload's up expected
    /// at the encoder pose on a level vehicle, rad (None: no accelerometer).
    pub up_error_rad: Option<f64>,
}

/// What the check found.
#[derive(Debug, Clone, PartialEq)]
pub struct Report {
    /// The chosen assembly.
    pub chosen: Candidate,
    /// The one no sensor on the gimbal can tell from it (roll and pitch
    /// senses both flipped and the IMU turned 180° about z), if `forward`
    /// did not settle it.
    pub alternative: Option<Candidate>,
    /// Whether `forward` (or the fit) decided between the two.
    pub resolved: bool,
    /// `joints.zero_offset_rad` to set.
    pub zero_offset_rad: [f64; 3],
    /// Per joint (azimuth, roll, pitch): |gyro angle| / |encoder angle|
    /// (≈ 1 when both are in radians).
    pub gyro_to_encoder_ratio: [f64; 3],
    /// Per joint: the encoder moved against the pushed torque (the
    /// driver's encoder and torque disagree: not fixable by `joints.direction`).
    pub encoder_against_torque: [bool; 3],
    /// Warnings for the user.
    pub warnings: Vec<String>,
    /// The raw responses.
    pub responses: [Response; 3],
    /// Joint names.
    pub joints: [String; 3],
}

fn yaml_array(v: &[f64; 3]) -> String {
    let f = |x: f64| {
        let s = format!("{x}");
        if s.contains('.') || s.contains('e') || s.contains("inf") || s.contains("NaN") { s } else { format!("{s}.0") }
    };
    format!("[{}, {}, {}]", f(v[0]), f(v[1]), f(v[2]))
}

impl Report {
    /// The parameters to set, as a ROS 2 params file for the controller.
    #[must_use]
    pub fn params_yaml(&self) -> String {
        let c = &self.chosen;
        let mut s = String::new();
        s.push_str("# gimbal_bringup: the edge parameters for this gimbal (merge into your params file)\n");
        if !self.resolved {
            s.push_str("# AMBIGUOUS: see the alternative below; rerun with --forward\n");
        }
        s.push_str("/**/gimbal_controller:\n  ros__parameters:\n");
        s.push_str(&format!("    imu.mounting_rpy_deg: {}\n", yaml_array(&c.mounting_rpy_deg)));
        s.push_str(&format!("    joints.direction: {}\n", yaml_array(&c.direction)));
        s.push_str(&format!("    joints.zero_offset_rad: {}\n", yaml_array(&self.zero_offset_rad)));
        s
    }

    /// A human-readable summary.
    #[must_use]
    pub fn summary(&self) -> String {
        let mut s = String::new();
        let c = &self.chosen;
        for j in 0..3 {
            let r = &self.responses[j];
            s.push_str(&format!(
                "{}: encoder {:+.4} rad, gyro (IMU x, y, z) [{:+.4}, {:+.4}, {:+.4}] rad, ratio {:.2}, direction {:+}\n",
                self.joints[j],
                r.encoder_rad,
                r.gyro_rad[0],
                r.gyro_rad[1],
                r.gyro_rad[2],
                self.gyro_to_encoder_ratio[j],
                c.direction[j]
            ));
        }
        s.push_str(&format!(
            "IMU mounting (roll, pitch, yaw) {:?} deg, fit residual {:.4}{}\n",
            c.mounting_rpy_deg,
            c.residual,
            c.up_error_rad.map_or(String::new(), |e| format!(", gravity {:.1} deg from level", e.to_degrees()))
        ));
        if let Some(a) = &self.alternative {
            s.push_str(&format!(
                "alternative{}: joints.direction {:?} with imu.mounting_rpy_deg {:?}\n",
                if self.resolved { " (ruled out by --forward)" } else { " (equally consistent)" },
                a.direction,
                a.mounting_rpy_deg
            ));
        }
        for w in &self.warnings {
            s.push_str(&format!("warning: {w}\n"));
        }
        s
    }
}
