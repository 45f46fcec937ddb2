//! The check's settings, the IMU axis named by `forward`, and its errors.

use std::fmt;
use std::str::FromStr;

use nalgebra::Vector3;

/// An IMU axis with a sign (`+x` … `-z`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SignedAxis {
    /// 0 = x, 1 = y, 2 = z.
    pub axis: usize,
    /// +1 or −1.
    pub sign: i8,
}

impl SignedAxis {
    /// As a unit vector.
    #[must_use]
    pub fn vector(self) -> Vector3<f64> {
        let mut v = Vector3::zeros();
        v[self.axis] = f64::from(self.sign);
        v
    }
}

impl fmt::Display for SignedAxis {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}{}", if self.sign > 0 { "+" } else { "-" }, ["x", "y", "z"][self.axis])
    }
}

impl FromStr for SignedAxis {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let (sign, rest) = match s.as_bytes().first() {
            Some(b'+') => (1, &s[1..]),
            Some(b'-') => (-1, &s[1..]),
            _ => (1, s),
        };
        let axis = match rest {
            "x" => 0,
            "y" => 1,
            "z" => 2,
            _ => return Err(format!("unknown axis '{s}' (valid: +x, -x, +y, -y, +z, -z)")),
        };
        Ok(Self { axis, sign })
    }
}

/// Settings of the check.
#[derive(Debug, Clone, PartialEq)]
pub struct BringUpParams {
    /// Pulse torque, N·m, > 0: above the joints' static friction, well
    /// below the motors' limit. Default 0.15.
    pub torque_nm: f64,
    /// Length of the push (then as long a brake the other way), s, > 0. Default 0.15.
    pub pulse_s: f64,
    /// Angle budget per joint: the push ends early at half of it, and any
    /// joint beyond it stops the check with zero torque, rad, > 0. Default 0.2.
    pub max_angle_rad: f64,
    /// Zero torque between pulses, s, ≥ 0. Default 0.4.
    pub settle_s: f64,
    /// Stillness is checked over this long first, s, > 0. Default 0.5.
    pub still_s: f64,
    /// Still = 50 ms gyro means within this of each other, rad/s. Default 0.01.
    pub still_rate_rad_s: f64,
    /// The IMU axis that points roughly along the camera's view (resolves
    /// the roll + pitch vs. facing-backwards ambiguity). Default none.
    pub forward: Option<SignedAxis>,
    /// The encoder offsets in force (driver readings at our zero), rad;
    /// `zero_here` replaces them by the readings at the start.
    pub zero_offset_rad: [f64; 3],
    /// Report the encoder readings at the start as `joints.zero_offset_rad`
    /// (the gimbal placed at its mechanical zero first).
    pub zero_here: bool,
    /// Joint names (azimuth, roll, pitch), for the report.
    pub joints: [String; 3],
}

impl Default for BringUpParams {
    fn default() -> Self {
        Self {
            torque_nm: 0.15,
            pulse_s: 0.15,
            max_angle_rad: 0.2,
            settle_s: 0.4,
            still_s: 0.5,
            still_rate_rad_s: 0.01,
            forward: None,
            zero_offset_rad: [0.0; 3],
            zero_here: false,
            joints: ["azimuth_joint".into(), "roll_joint".into(), "pitch_joint".into()],
        }
    }
}

impl BringUpParams {
    /// Checks every field.
    ///
    /// # Errors
    /// [`BringUpError::Params`] naming the field and value.
    pub fn validate(&self) -> Result<(), BringUpError> {
        let bad = |field: &str, value: f64, rule: &str| Err(BringUpError::Params(format!("{field} = {value}: {rule}")));
        for (field, v) in [
            ("torque_nm", self.torque_nm),
            ("pulse_s", self.pulse_s),
            ("max_angle_rad", self.max_angle_rad),
            ("still_s", self.still_s),
            ("still_rate_rad_s", self.still_rate_rad_s),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return bad(field, v, "must be finite and > 0");
            }
        }
        if !(self.settle_s.is_finite() && self.settle_s >= 0.0) {
            return bad("settle_s", self.settle_s, "must be finite and >= 0");
        }
        if self.max_angle_rad > 0.6 {
            return bad("max_angle_rad", self.max_angle_rad, "must be <= 0.6 (a bring-up moves the joints a little)");
        }
        for (i, o) in self.zero_offset_rad.iter().enumerate() {
            if !o.is_finite() {
                return bad(&format!("zero_offset_rad[{i}]"), *o, "must be finite");
            }
        }
        Ok(())
    }
}

/// Why the check stopped.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum BringUpError {
    /// Bad settings.
    #[error("bad settings: {0}")]
    Params(String),
    /// The payload was not still at the start.
    #[error("refused: {0}; the check needs the vehicle on the ground and the payload still")]
    NotStill(String),
    /// A joint left the angle budget.
    #[error("stopped: {joint} moved {angle_rad:.3} rad, beyond the budget {budget_rad} rad; torque zeroed")]
    Budget {
        /// The joint.
        joint: String,
        /// How far it moved, rad.
        angle_rad: f64,
        /// The budget, rad.
        budget_rad: f64,
    },
    /// A joint did not move.
    #[error(
        "{joint} did not move under {torque_nm} N·m (encoder change {angle_rad:.2e} rad): raise the torque, or check the motor"
    )]
    NoMotion {
        /// The joint.
        joint: String,
        /// The pulse torque, N·m.
        torque_nm: f64,
        /// The encoder change, rad.
        angle_rad: f64,
    },
    /// The inputs stopped or came back invalid.
    #[error("input: {0}")]
    Input(String),
    /// The responses fit no assembly.
    #[error("the responses fit no mounting and directions (best residual {residual:.3}); {detail}")]
    NoFit {
        /// The best fit's residual (unit vectors).
        residual: f64,
        /// More.
        detail: String,
    },
}
