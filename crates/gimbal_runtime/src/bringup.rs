//! The bring-up check: small torque pulses on each joint, one at a time,
//! and what the encoders, the gyro and the accelerometer make of them,
//! turned into the controller's edge parameters (`imu.mounting_rpy_deg`,
//! `joints.direction`, `joints.zero_offset_rad`).
//!
//! No I/O: [`Sequencer`] is fed the samples (IMU in its own axes, joint
//! states in the drivers' sense) and answers the efforts to send; the
//! runners (in process against the simulator, [`run_sim`], and over ROS 2 in
//! `gimbal_tools::bringup_client`) only move data.
//!
//! What can be told apart (see `docs/bringup.md`): a pulse on joint j
//! turns the payload about d_j·a_j (its axis a_j in payload axes, d_j its
//! driver's sense); the IMU sees Rᵀ d_j a_j. Gravity fixes the IMU's up.
//! Flipping the sense of two joints at once is the same as turning the base
//! by 180° about the third joint's axis (Rot(a, q) = Rot(−a, −q)): for
//! azimuth + pitch and azimuth + roll that turns the world upside down,
//! which gravity rules out; for roll + pitch it is a gimbal mounted facing
//! backwards, which no sensor on the gimbal can see. That one ambiguity is
//! resolved by `forward`, the IMU axis that points roughly where the camera
//! looks; without it the check reports both and refuses to choose.

use std::fmt;
use std::str::FromStr;

use nalgebra::{Matrix3, Rotation3, Vector3};

use gimbal_core::edges::{CalibrationParams, GyroCalibration, rpy_deg_of};
use gimbal_core::geometry::kinematics;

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

/// One joint's measured response to its push.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Response {
    /// Encoder change of the pulsed joint during the push (driver's sense), rad.
    pub encoder_rad: f64,
    /// Gyro integral during the push, bias removed (IMU axes), rad.
    pub gyro_rad: [f64; 3],
    /// Accelerometer mean change between before and after the push
    /// (IMU axes), m/s², if there is an accelerometer.
    pub accel_change_m_s2: Option<[f64; 3]>,
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Phase {
    Still,
    Push { joint: usize, since_s: f64 },
    Brake { joint: usize, since_s: f64, push_s: f64 },
    Settle { joint: usize, since_s: f64 },
    Done,
}

/// One input sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Input {
    /// Time, s (any origin; increasing).
    pub t_s: f64,
    /// Gyro, IMU axes, rad/s.
    pub gyro_rad_s: [f64; 3],
    /// Accelerometer, IMU axes, m/s², if any.
    pub accel_m_s2: Option<[f64; 3]>,
    /// Encoder angles, drivers' sense (azimuth, roll, pitch), rad.
    pub joint_position_rad: [f64; 3],
}

/// The pulse sequence as a state machine.
#[derive(Debug, Clone)]
pub struct Sequencer {
    params: BringUpParams,
    phase: Phase,
    start_s: Option<f64>,
    last_t_s: Option<f64>,
    still: GyroCalibration,
    bias: [f64; 3],
    accel_sum: [f64; 3],
    accel_n: u32,
    q0: [f64; 3],
    q_push_start: [f64; 3],
    gyro_int: [f64; 3],
    responses: [Option<Response>; 3],
    accel_before: Option<[f64; 3]>,
    gravity_imu: Option<[f64; 3]>,
    failed: Option<BringUpError>,
}

/// The joints in pulse order (azimuth, roll, pitch).
const ORDER: [usize; 3] = [0, 1, 2];

impl Sequencer {
    /// A check about to start.
    ///
    /// # Errors
    /// [`BringUpError::Params`].
    pub fn new(params: BringUpParams) -> Result<Self, BringUpError> {
        params.validate()?;
        let still = GyroCalibration::new(CalibrationParams {
            gyro_bias_s: params.still_s,
            still_rate_rad_s: params.still_rate_rad_s,
            max_bias_rad_s: 0.1,
        });
        Ok(Self {
            params,
            phase: Phase::Still,
            start_s: None,
            last_t_s: None,
            still,
            bias: [0.0; 3],
            accel_sum: [0.0; 3],
            accel_n: 0,
            q0: [0.0; 3],
            q_push_start: [0.0; 3],
            gyro_int: [0.0; 3],
            responses: [None; 3],
            accel_before: None,
            gravity_imu: None,
            failed: None,
        })
    }

    /// Whether the sequence is over (done or failed).
    #[must_use]
    pub fn finished(&self) -> bool {
        self.phase == Phase::Done || self.failed.is_some()
    }

    fn fail(&mut self, e: BringUpError) -> [f64; 3] {
        self.failed.get_or_insert(e);
        self.phase = Phase::Done;
        [0.0; 3]
    }

    /// The efforts to send after `input` (drivers' sense, N·m; zero once finished).
    pub fn on_sample(&mut self, input: &Input) -> [f64; 3] {
        if self.finished() {
            return [0.0; 3];
        }
        let finite = input.gyro_rad_s.iter().chain(&input.joint_position_rad).all(|x| x.is_finite())
            && input.accel_m_s2.is_none_or(|a| a.iter().all(|x| x.is_finite()));
        if !finite || !input.t_s.is_finite() {
            return self.fail(BringUpError::Input(format!("a non-finite sample at t = {} s", input.t_s)));
        }
        let dt = match self.last_t_s {
            Some(t) if input.t_s <= t => return [0.0; 3],
            Some(t) => input.t_s - t,
            None => 0.0,
        };
        if dt > 0.1 {
            return self.fail(BringUpError::Input(format!("no sample for {dt:.3} s")));
        }
        self.last_t_s = Some(input.t_s);
        let t0 = *self.start_s.get_or_insert(input.t_s);
        let p = self.params.clone();
        // The budget holds in every phase after the still check.
        if self.phase != Phase::Still {
            for j in 0..3 {
                let moved = (input.joint_position_rad[j] - self.q0[j]).abs();
                if moved > p.max_angle_rad {
                    return self.fail(BringUpError::Budget {
                        joint: p.joints[j].clone(),
                        angle_rad: moved,
                        budget_rad: p.max_angle_rad,
                    });
                }
            }
        }
        let g: [f64; 3] = std::array::from_fn(|i| input.gyro_rad_s[i] - self.bias[i]);
        match self.phase {
            Phase::Still => {
                self.still.on_sample(gimbal_core::time::s_to_ns(input.t_s), input.gyro_rad_s, 0.1);
                if let Some(a) = input.accel_m_s2 {
                    for i in 0..3 {
                        self.accel_sum[i] += a[i];
                    }
                    self.accel_n += 1;
                }
                if self.still.ready() {
                    self.bias = self.still.bias();
                    self.q0 = input.joint_position_rad;
                    let n = f64::from(self.accel_n.max(1));
                    self.gravity_imu = (self.accel_n > 0).then(|| self.accel_sum.map(|s| s / n));
                    self.begin_push(ORDER[0], input);
                } else if input.t_s - t0 > p.still_s + 0.15 {
                    let why =
                        self.still.motion().map_or_else(|| "the payload is not still".to_owned(), |m| m.to_string());
                    return self.fail(BringUpError::NotStill(format!(
                        "{why} (limit {} rad/s over {} s)",
                        p.still_rate_rad_s, p.still_s
                    )));
                }
                [0.0; 3]
            }
            Phase::Push { joint, since_s } => {
                for i in 0..3 {
                    self.gyro_int[i] += g[i] * dt;
                }
                let moved = input.joint_position_rad[joint] - self.q_push_start[joint];
                let push_s = input.t_s - since_s;
                if push_s >= p.pulse_s || moved.abs() >= 0.5 * p.max_angle_rad {
                    self.responses[joint] =
                        Some(Response { encoder_rad: moved, gyro_rad: self.gyro_int, accel_change_m_s2: None });
                    self.phase = Phase::Brake { joint, since_s: input.t_s, push_s };
                    return effort(joint, -p.torque_nm);
                }
                effort(joint, p.torque_nm)
            }
            Phase::Brake { joint, since_s, push_s } => {
                if input.t_s - since_s >= push_s {
                    self.phase = Phase::Settle { joint, since_s: input.t_s };
                    return [0.0; 3];
                }
                effort(joint, -p.torque_nm)
            }
            Phase::Settle { joint, since_s } => {
                if input.t_s - since_s >= p.settle_s {
                    let r = self.responses[joint].as_ref().map(|r| r.encoder_rad).unwrap_or(0.0);
                    if r.abs() < 1e-3 {
                        return self.fail(BringUpError::NoMotion {
                            joint: p.joints[joint].clone(),
                            torque_nm: p.torque_nm,
                            angle_rad: r,
                        });
                    }
                    match ORDER.iter().position(|&j| j == joint).and_then(|k| ORDER.get(k + 1)) {
                        Some(&next) => self.begin_push(next, input),
                        None => self.phase = Phase::Done,
                    }
                }
                [0.0; 3]
            }
            Phase::Done => [0.0; 3],
        }
    }

    fn begin_push(&mut self, joint: usize, input: &Input) {
        self.q_push_start = input.joint_position_rad;
        self.gyro_int = [0.0; 3];
        self.accel_before = input.accel_m_s2;
        self.phase = Phase::Push { joint, since_s: input.t_s };
    }

    /// The outcome, once [`Self::finished`].
    ///
    /// # Errors
    /// Whatever stopped the check, or [`BringUpError::NoFit`].
    pub fn report(&self) -> Result<Report, BringUpError> {
        if let Some(e) = &self.failed {
            return Err(e.clone());
        }
        let responses = match self.responses {
            [Some(a), Some(b), Some(c)] => [a, b, c],
            _ => return Err(BringUpError::Input("the check did not finish".into())),
        };
        let q0 = if self.params.zero_here {
            [0.0; 3]
        } else {
            std::array::from_fn(|i| self.q0[i] - self.params.zero_offset_rad[i])
        };
        let zero_offset_rad = if self.params.zero_here { self.q0 } else { self.params.zero_offset_rad };
        analyze(&responses, self.gravity_imu, q0, zero_offset_rad, &self.params)
    }
}

fn effort(joint: usize, nm: f64) -> [f64; 3] {
    let mut e = [0.0; 3];
    e[joint] = nm;
    e
}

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

/// Kabsch: the proper rotation R minimising Σ |R b_k − a_k|², and the RMS residual.
fn fit_rotation(b: &[Vector3<f64>; 3], a: &[Vector3<f64>; 3]) -> (Rotation3<f64>, f64) {
    let mut h = Matrix3::zeros();
    for k in 0..3 {
        h += b[k] * a[k].transpose();
    }
    let svd = h.svd(true, true);
    let (Some(u), Some(v_t)) = (svd.u, svd.v_t) else {
        return (Rotation3::identity(), f64::INFINITY);
    };
    let v = v_t.transpose();
    let d = (v * u.transpose()).determinant().signum();
    let r = v * Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, d)) * u.transpose();
    let rot = Rotation3::from_matrix_unchecked(r);
    let res = ((0..3).map(|k| (rot * b[k] - a[k]).norm_squared()).sum::<f64>() / 3.0).sqrt();
    (rot, res)
}

/// The axis-aligned rotation nearest to `r` if within 5°, else `r`.
fn snap(r: &Rotation3<f64>) -> Rotation3<f64> {
    let m = r.matrix();
    let mut s = Matrix3::zeros();
    for c in 0..3 {
        let (row, v) =
            (0..3).map(|i| (i, m[(i, c)])).max_by(|x, y| x.1.abs().total_cmp(&y.1.abs())).unwrap_or((c, 1.0));
        s[(row, c)] = v.signum();
    }
    let snapped = Rotation3::from_matrix_unchecked(s);
    if s.determinant() > 0.5 && snapped.angle_to(r) < 5f64.to_radians() { snapped } else { *r }
}

fn clean_deg(x: f64) -> f64 {
    let r = (x * 1e6).round() / 1e6;
    if r == 0.0 { 0.0 } else { r }
}

/// Every assembly (directions × mounting) fitted to the responses, best first.
fn candidates(responses: &[Response; 3], gravity_imu: Option<[f64; 3]>, q0: [f64; 3]) -> Vec<Candidate> {
    let mut out = Vec::new();
    for bits in 0..8u8 {
        let d: [f64; 3] = std::array::from_fn(|j| if bits & (1 << j) != 0 { -1.0 } else { 1.0 });
        let q_true = Vector3::from(std::array::from_fn::<f64, 3, _>(|j| d[j] * q0[j]));
        let jac = kinematics::jacobian(&q_true);
        // The payload turns about d_j a_j per unit of encoder count.
        let a: [Vector3<f64>; 3] = std::array::from_fn(|j| jac.column(j) * d[j]);
        let b: [Vector3<f64>; 3] = std::array::from_fn(|j| {
            let r = &responses[j];
            let w = Vector3::from(r.gyro_rad) / r.encoder_rad;
            w.try_normalize(1e-12).unwrap_or_else(Vector3::zeros)
        });
        let (rot, _) = fit_rotation(&b, &a);
        let rot = snap(&rot);
        let residual = ((0..3).map(|k| (rot * b[k] - a[k]).norm_squared()).sum::<f64>() / 3.0).sqrt();
        let up_error_rad = gravity_imu.and_then(|g| {
            let up = (rot * Vector3::from(g)).try_normalize(1e-9)?;
            let expected = kinematics::payload_in_base(&q_true).inverse_transform_vector(&Vector3::z());
            Some(up.dot(&expected).clamp(-1.0, 1.0).acos())
        });
        out.push(Candidate {
            direction: d,
            mounting_rpy_deg: rpy_deg_of(&rot).map(clean_deg),
            mounting: rot,
            residual,
            up_error_rad,
        });
    }
    out.sort_by(|x, y| x.residual.total_cmp(&y.residual));
    out
}

/// Largest fit residual accepted (unit vectors; ≈ 0.2 rad of misalignment).
const MAX_RESIDUAL: f64 = 0.2;
/// Largest tilt between gravity and the level-vehicle up, rad (30°).
const MAX_UP_ERROR_RAD: f64 = 0.52;

/// The assembly from the responses.
///
/// # Errors
/// [`BringUpError::NoFit`] when no assembly fits.
pub fn analyze(
    responses: &[Response; 3],
    gravity_imu: Option<[f64; 3]>,
    q0: [f64; 3],
    zero_offset_rad: [f64; 3],
    params: &BringUpParams,
) -> Result<Report, BringUpError> {
    let all = candidates(responses, gravity_imu, q0);
    let best_residual = all.first().map_or(f64::INFINITY, |c| c.residual);
    let fits: Vec<Candidate> = all
        .iter()
        .filter(|c| c.residual <= MAX_RESIDUAL && c.up_error_rad.is_none_or(|e| e <= MAX_UP_ERROR_RAD))
        .cloned()
        .collect();
    if fits.is_empty() {
        return Err(BringUpError::NoFit {
            residual: best_residual,
            detail: if gravity_imu.is_some() {
                "is the vehicle level and the payload upright? are the joint names in joints order?".into()
            } else {
                "are the joint names in joints order?".into()
            },
        });
    }
    let mut warnings = Vec::new();
    if gravity_imu.is_none() {
        warnings.push(
            "no accelerometer: up and down cannot be told apart, flips of two joints other than roll + pitch are \
             possible too"
                .to_owned(),
        );
    }
    // Order: the forward hint first, then fewer reversals, then the
    // smaller mounting rotation; ties (the symmetry) within 1e-6.
    let forward_score = |c: &Candidate| {
        params.forward.map_or(0.0, |f| {
            // The payload's x (the camera's view) in IMU axes.
            let x_in_imu = c.mounting.inverse() * Vector3::x();
            x_in_imu.dot(&f.vector())
        })
    };
    let reversals = |c: &Candidate| c.direction.iter().filter(|&&d| d < 0.0).count();
    let mut ranked = fits.clone();
    ranked.sort_by(|x, y| {
        forward_score(y)
            .total_cmp(&forward_score(x))
            .then(reversals(x).cmp(&reversals(y)))
            .then(x.mounting.angle().total_cmp(&y.mounting.angle()))
    });
    let chosen = ranked[0].clone();
    let partner = ranked.iter().skip(1).find(|c| {
        c.direction[0] == chosen.direction[0]
            && c.direction[1] == -chosen.direction[1]
            && c.direction[2] == -chosen.direction[2]
    });
    let tie = partner.is_some_and(|p| {
        (forward_score(p) - forward_score(&chosen)).abs() < 0.3
            && reversals(p) == reversals(&chosen)
            && (p.mounting.angle() - chosen.mounting.angle()).abs() < 1e-6
    });
    let resolved = partner.is_none() || (!tie && params.forward.is_some());
    if !resolved || partner.is_some() && params.forward.is_none() {
        warnings.push(
            "the roll and pitch senses could both be the other way with the IMU turned 180 deg about z (the \
             gimbal facing backwards): no sensor on the gimbal tells these apart; give the IMU axis that points \
             where the camera looks (--forward)"
                .to_owned(),
        );
    }
    let mut ratio = [0.0; 3];
    let mut against = [false; 3];
    for j in 0..3 {
        let r = &responses[j];
        ratio[j] = Vector3::from(r.gyro_rad).norm() / r.encoder_rad.abs().max(1e-12);
        against[j] = r.encoder_rad < 0.0;
        if !(0.5..=2.0).contains(&ratio[j]) {
            warnings.push(format!(
                "{}: the gyro turned {:.2}x the encoder angle (expected about 1): are both in radians?",
                params.joints[j], ratio[j]
            ));
        }
        if against[j] {
            warnings.push(format!(
                "{}: the encoder moved against the pushed torque: the driver's encoder and torque directions \
                 disagree (fix it in the driver; joints.direction flips both)",
                params.joints[j]
            ));
        }
    }
    if chosen.residual > 0.05 {
        warnings.push(format!(
            "the fit is loose (residual {:.3}): the mounting is not axis-aligned or the joints were far from zero",
            chosen.residual
        ));
    }
    Ok(Report {
        alternative: partner.filter(|_| !resolved || params.forward.is_none()).cloned(),
        chosen,
        resolved: resolved && !tie,
        zero_offset_rad,
        gyro_to_encoder_ratio: ratio,
        encoder_against_torque: against,
        warnings,
        responses: *responses,
        joints: params.joints.clone(),
    })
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
