//! The controller's edges to the hardware: how the IMU is mounted on the
//! payload, which way each motor driver counts, where its encoder's zero
//! is, and the start-up gyro calibration that gates enabling.
//!
//! Everything here is applied where the data enters or leaves the
//! controller runtime, so the controller itself only ever sees the payload
//! frame (REP-103, x along the camera's optical axis, z up when level) and
//! our joint convention (positive joint angle = positive rotation about the
//! joint's axis of `docs/design.md`, zero at the mechanical zero).

#[allow(unused_imports)]
use crate::prelude::*;

use nalgebra::{Rotation3, UnitQuaternion, Vector3};

use crate::params::{self, ParamError};

use crate::time::ns_to_s;

/// The edge parameters of `gimbal_controller`.
#[derive(Debug, Clone, PartialEq)]
pub struct EdgeParams {
    /// Whether the effort output is enabled at start (else zero effort until
    /// `~/enable`). `start_enabled`, default true (false in
    /// `params/hardware.yaml`).
    pub start_enabled: bool,
    /// The IMU's attitude relative to the payload frame as REP-103 roll,
    /// pitch, yaw (R = Rz(yaw) Ry(pitch) Rx(roll), IMU → payload), degrees,
    /// each in [−360, 360]. Rates and accelerations are rotated by R, the
    /// orientation by R⁻¹ on the right. `imu.mounting_rpy_deg`, default 0.
    pub imu_mounting_rpy_deg: [f64; 3],
    /// Sense of each motor driver (azimuth, roll, pitch): +1 if its positive
    /// torque and encoder count turn/measure positively about our joint
    /// axis, −1 if reversed; exactly ±1. `joints.direction`, default 1.
    pub joint_direction: [f64; 3],
    /// The driver's encoder reading at our zero of each joint (in the
    /// driver's sense), rad, finite, |x| ≤ 2π. `joints.zero_offset_rad`, default 0.
    pub joint_zero_offset_rad: [f64; 3],
    /// Start-up gyro calibration (`calibration.*`).
    pub calibration: CalibrationParams,
}

impl Default for EdgeParams {
    fn default() -> Self {
        Self {
            start_enabled: true,
            imu_mounting_rpy_deg: [0.0; 3],
            joint_direction: [1.0; 3],
            joint_zero_offset_rad: [0.0; 3],
            calibration: CalibrationParams::default(),
        }
    }
}

impl EdgeParams {
    /// Checks every field.
    ///
    /// # Errors
    /// [`ParamError`] naming the first bad field and its value.
    pub fn validate(&self) -> Result<(), ParamError> {
        for (i, &a) in self.imu_mounting_rpy_deg.iter().enumerate() {
            let name = format!("imu.mounting_rpy_deg[{i}]");
            params::require_finite(&name, a)?;
            if a.abs() > 360.0 {
                return Err(ParamError::invalid(&name, a, "must be within [-360, 360] degrees"));
            }
        }
        for (i, &d) in self.joint_direction.iter().enumerate() {
            if d != 1.0 && d != -1.0 {
                return Err(ParamError::invalid(&format!("joints.direction[{i}]"), d, "must be 1 or -1"));
            }
        }
        for (i, &o) in self.joint_zero_offset_rad.iter().enumerate() {
            let name = format!("joints.zero_offset_rad[{i}]");
            params::require_finite(&name, o)?;
            if o.abs() > core::f64::consts::TAU {
                return Err(ParamError::invalid(&name, o, "must be within [-2 pi, 2 pi] rad"));
            }
        }
        self.calibration.validate()
    }

    /// The IMU → payload rotation.
    #[must_use]
    pub fn mounting(&self) -> Mounting {
        Mounting::from_rpy_deg(self.imu_mounting_rpy_deg)
    }

    /// Driver joint angles → ours: d (q_driver − zero_offset), rad.
    #[must_use]
    pub fn joint_position_in(&self, driver_rad: [f64; 3]) -> [f64; 3] {
        if self.joint_direction == [1.0; 3] && self.joint_zero_offset_rad == [0.0; 3] {
            // Bit for bit the driver's values in the default set-up.
            return driver_rad;
        }
        core::array::from_fn(|i| self.joint_direction[i] * (driver_rad[i] - self.joint_zero_offset_rad[i]))
    }

    /// Driver joint rates → ours, rad/s.
    #[must_use]
    pub fn joint_velocity_in(&self, driver_rad_s: [f64; 3]) -> [f64; 3] {
        flip(&self.joint_direction, driver_rad_s)
    }

    /// Our joint torques → the drivers' sense, N·m.
    #[must_use]
    pub fn effort_out(&self, ours_nm: [f64; 3]) -> [f64; 3] {
        flip(&self.joint_direction, ours_nm)
    }
}

fn flip(direction: &[f64; 3], v: [f64; 3]) -> [f64; 3] {
    if *direction == [1.0; 3] { v } else { core::array::from_fn(|i| direction[i] * v[i]) }
}

/// How the IMU sits on the payload: the rotation R, IMU → payload.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Mounting {
    q: UnitQuaternion<f64>,
    identity: bool,
}

impl Mounting {
    /// From REP-103 roll, pitch, yaw in degrees.
    #[must_use]
    pub fn from_rpy_deg(rpy_deg: [f64; 3]) -> Self {
        let [r, p, y] = rpy_deg.map(f64::to_radians);
        Self { q: crate::geometry::attitude::from_euler(r, p, y), identity: rpy_deg == [0.0; 3] }
    }

    /// The rotation (IMU → payload, active).
    #[must_use]
    pub fn rotation(&self) -> UnitQuaternion<f64> {
        self.q
    }

    /// A vector in IMU axes (a rate, an acceleration) → payload axes.
    #[must_use]
    pub fn to_payload(&self, imu: [f64; 3]) -> [f64; 3] {
        if self.identity {
            return imu;
        }
        (self.q * Vector3::from(imu)).into()
    }

    /// A vector in payload axes → what the mounted IMU reads.
    #[must_use]
    pub fn to_imu(&self, payload: [f64; 3]) -> [f64; 3] {
        if self.identity {
            return payload;
        }
        self.q.inverse_transform_vector(&Vector3::from(payload)).into()
    }

    /// The IMU's orientation (IMU → reference, x, y, z, w) → the payload's:
    /// q_payload = q_imu R⁻¹.
    #[must_use]
    pub fn orientation_to_payload(&self, imu_xyzw: [f64; 4]) -> [f64; 4] {
        if self.identity {
            return imu_xyzw;
        }
        let q = nalgebra::Quaternion::new(imu_xyzw[3], imu_xyzw[0], imu_xyzw[1], imu_xyzw[2]);
        let p = UnitQuaternion::new_normalize(q) * self.q.inverse();
        [p.i, p.j, p.k, p.w]
    }

    /// The payload's orientation → the mounted IMU's: q_imu = q_payload R.
    #[must_use]
    pub fn orientation_to_imu(&self, payload: &UnitQuaternion<f64>) -> UnitQuaternion<f64> {
        if self.identity { *payload } else { payload * self.q }
    }
}

/// REP-103 roll, pitch, yaw (degrees) of a rotation matrix.
#[must_use]
pub fn rpy_deg_of(r: &Rotation3<f64>) -> [f64; 3] {
    crate::geometry::attitude::to_euler(&UnitQuaternion::from_rotation_matrix(r)).map(f64::to_degrees)
}

/// The start-up gyro calibration's parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CalibrationParams {
    /// Average the gyro over this long while the payload is still; the mean
    /// is the bias removed from every sample from then on, s, in [0, 60];
    /// 0 = no calibration (no bias removed, enabling not gated on
    /// stillness). `calibration.gyro_bias_s`, default 0 (2 in
    /// `params/hardware.yaml`).
    pub gyro_bias_s: f64,
    /// The payload counts as still while the 50 ms means of the gyro stay
    /// within this of each other (before calibration) or of the bias (after),
    /// on every axis, rad/s, > 0. `calibration.still_rate_rad_s`, default
    /// 0.01 (0.57 °/s).
    pub still_rate_rad_s: f64,
    /// A mean rate beyond this is a turning payload, not a bias, rad/s, > 0.
    /// `calibration.max_bias_rad_s`, default 0.1 (5.7 °/s).
    pub max_bias_rad_s: f64,
}

impl Default for CalibrationParams {
    fn default() -> Self {
        Self { gyro_bias_s: 0.0, still_rate_rad_s: 0.01, max_bias_rad_s: 0.1 }
    }
}

impl CalibrationParams {
    /// Checks every field.
    ///
    /// # Errors
    /// [`ParamError`] naming the bad field and its value.
    pub fn validate(&self) -> Result<(), ParamError> {
        params::require_non_negative("calibration.gyro_bias_s", self.gyro_bias_s)?;
        if self.gyro_bias_s > 60.0 {
            return Err(ParamError::invalid("calibration.gyro_bias_s", self.gyro_bias_s, "must be <= 60"));
        }
        params::require_positive("calibration.still_rate_rad_s", self.still_rate_rad_s)?;
        params::require_positive("calibration.max_bias_rad_s", self.max_bias_rad_s)
    }
}

/// Length of the blocks whose mean rates are compared, s: long enough to
/// average gyro noise down, short enough to see a swing.
pub const BLOCK_S: f64 = 0.05;

/// Motion seen this recently (s of still time since) still refuses enabling
/// as motion, not as calibration in progress.
const RECENT_MOTION_S: f64 = 1.0;

/// Why the payload is not still.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Motion {
    /// The 50 ms mean rates spread by `spread_rad_s` on `axis` (x, y, z).
    Spread {
        /// Payload axis 0..3.
        axis: usize,
        /// Largest minus smallest block mean, rad/s.
        spread_rad_s: f64,
    },
    /// A steady rate of `rate_rad_s` on `axis`: too large for a bias
    /// (before calibration) or a turn beyond the bias (after).
    Rate {
        /// Payload axis 0..3.
        axis: usize,
        /// The rate (block mean, minus the bias once calibrated), rad/s.
        rate_rad_s: f64,
    },
}

impl core::fmt::Display for Motion {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        let name = |a: usize| ["x", "y", "z"][a.min(2)];
        match *self {
            Motion::Spread { axis, spread_rad_s } => write!(
                f,
                "the payload is moving: its {} rate varies by {spread_rad_s:.4} rad/s ({:.2} deg/s)",
                name(axis),
                spread_rad_s.to_degrees()
            ),
            Motion::Rate { axis, rate_rad_s } => write!(
                f,
                "the payload is turning: {} rate {rate_rad_s:.4} rad/s ({:.2} deg/s)",
                name(axis),
                rate_rad_s.to_degrees()
            ),
        }
    }
}

/// Why `~/enable` was refused. The controller stays disabled.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EnableRefused {
    /// No IMU sample, or the last is older than `imu_timeout_s`.
    #[error("no fresh IMU data (last sample {age}; imu_timeout_s = {timeout_s} s)")]
    ImuStale {
        /// "never" or "0.3 s ago".
        age: String,
        /// The timeout, s.
        timeout_s: f64,
    },
    /// Joint states are required and missing or stale.
    #[error("no fresh joint_states (last {age}; timeout {timeout_s} s): the controller needs the joint angles")]
    JointStatesStale {
        /// "never" or "0.3 s ago".
        age: String,
        /// The timeout in force, s.
        timeout_s: f64,
    },
    /// The start-up calibration is still collecting.
    #[error(
        "gyro calibration in progress: {still_s:.2} of calibration.gyro_bias_s = {needed_s} s still so far; keep the payload still"
    )]
    Calibrating {
        /// Still time collected, s.
        still_s: f64,
        /// Needed, s.
        needed_s: f64,
    },
    /// The payload moves (before or after calibration).
    #[error(
        "{motion} (limit calibration.still_rate_rad_s = {limit_rad_s} rad/s, max_bias_rad_s = {max_bias_rad_s}); {what}"
    )]
    Moving {
        /// What was seen.
        motion: Motion,
        /// The stillness limit, rad/s.
        limit_rad_s: f64,
        /// The bias limit, rad/s.
        max_bias_rad_s: f64,
        /// What it blocks.
        what: &'static str,
    },
    /// The control thread stopped before answering (node shutting down).
    #[error("the control thread stopped")]
    Stopped,
}

/// Where the calibration is.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum CalibrationState {
    /// `calibration.gyro_bias_s` = 0: no bias removed.
    Off,
    /// Collecting still time.
    Collecting {
        /// Still time so far, s.
        still_s: f64,
    },
    /// Done: this bias (payload x, y, z), rad/s, is removed.
    Done {
        /// The bias, rad/s.
        bias_rad_s: [f64; 3],
    },
}

#[derive(Debug, Clone, Copy, Default)]
struct Block {
    start_ns: i64,
    sum: [f64; 3],
    n: u32,
}

/// The start-up gyro calibration: block means of the gyro (payload axes);
/// a run of still blocks `gyro_bias_s` long gives the bias; afterwards the
/// blocks still tell whether the payload moves (to gate enabling).
#[derive(Debug, Clone)]
pub struct GyroCalibration {
    params: CalibrationParams,
    bias: Option<[f64; 3]>,
    block: Option<Block>,
    last_stamp_ns: Option<i64>,
    /// The still window: first block start, sum and count of samples, and
    /// the extremes of its block means.
    window_start_ns: Option<i64>,
    window_sum: [f64; 3],
    window_n: u64,
    window_min: [f64; 3],
    window_max: [f64; 3],
    window_s: f64,
    /// The verdict of the last complete block (None: still, or no block yet).
    motion: Option<Motion>,
    /// The last motion seen before calibration finished (the window starts
    /// after it).
    last_motion: Option<Motion>,
    blocks_seen: u64,
}

impl GyroCalibration {
    /// A calibration that starts collecting with the first sample.
    #[must_use]
    pub fn new(params: CalibrationParams) -> Self {
        Self {
            bias: (params.gyro_bias_s == 0.0).then_some([0.0; 3]),
            params,
            block: None,
            last_stamp_ns: None,
            window_start_ns: None,
            window_sum: [0.0; 3],
            window_n: 0,
            window_min: [f64::INFINITY; 3],
            window_max: [f64::NEG_INFINITY; 3],
            window_s: 0.0,
            motion: None,
            last_motion: None,
            blocks_seen: 0,
        }
    }

    /// New parameters: a changed duration or limit starts over (the node
    /// keeps `calibration.*` read-only, so this happens only in process).
    pub fn retune(&mut self, params: CalibrationParams) {
        if params != self.params {
            *self = Self::new(params);
        }
    }

    /// The state.
    #[must_use]
    pub fn state(&self) -> CalibrationState {
        match self.bias {
            Some(b) if self.params.gyro_bias_s > 0.0 => CalibrationState::Done { bias_rad_s: b },
            Some(_) => CalibrationState::Off,
            None => CalibrationState::Collecting { still_s: self.window_s },
        }
    }

    /// The bias to remove (zero while collecting or off), rad/s.
    #[must_use]
    pub fn bias(&self) -> [f64; 3] {
        self.bias.unwrap_or([0.0; 3])
    }

    /// Whether the controller may run (calibrated or no calibration asked).
    #[must_use]
    pub fn ready(&self) -> bool {
        self.bias.is_some()
    }

    /// The motion seen in the last complete block, if any.
    #[must_use]
    pub fn motion(&self) -> Option<Motion> {
        self.motion
    }

    /// Whether at least one block has been judged since the start (or the
    /// last gap).
    #[must_use]
    pub fn has_verdict(&self) -> bool {
        self.blocks_seen > 0
    }

    fn restart_window(&mut self) {
        self.window_start_ns = None;
        self.window_sum = [0.0; 3];
        self.window_n = 0;
        self.window_min = [f64::INFINITY; 3];
        self.window_max = [f64::NEG_INFINITY; 3];
        self.window_s = 0.0;
    }

    /// One gyro sample (payload axes, before bias removal), rad/s, stamped
    /// `stamp_ns`. A gap longer than `gap_s` since the previous sample
    /// starts the block and the window over.
    pub fn on_sample(&mut self, stamp_ns: i64, gyro_rad_s: [f64; 3], gap_s: f64) {
        if self.last_stamp_ns.is_some_and(|t| ns_to_s(stamp_ns - t) > gap_s || stamp_ns < t) {
            self.block = None;
            self.restart_window();
            self.motion = None;
            self.blocks_seen = 0;
        }
        self.last_stamp_ns = Some(stamp_ns);
        let b = self.block.get_or_insert(Block { start_ns: stamp_ns, ..Block::default() });
        for (s, g) in b.sum.iter_mut().zip(gyro_rad_s) {
            *s += g;
        }
        b.n += 1;
        if ns_to_s(stamp_ns - b.start_ns) + 1e-9 < BLOCK_S {
            return;
        }
        let b = *b;
        self.block = None;
        self.blocks_seen += 1;
        let n = f64::from(b.n);
        let mean = b.sum.map(|s| s / n);
        let p = self.params;
        if let Some(bias) = self.bias {
            // Calibrated (or off): still = no rate beyond the bias.
            self.motion = (0..3)
                .map(|i| (i, mean[i] - bias[i]))
                .find(|(_, r)| r.abs() > p.still_rate_rad_s)
                .map(|(axis, rate_rad_s)| Motion::Rate { axis, rate_rad_s });
            return;
        }
        let mut min = self.window_min;
        let mut max = self.window_max;
        for i in 0..3 {
            min[i] = min[i].min(mean[i]);
            max[i] = max[i].max(mean[i]);
        }
        let spread = (0..3).map(|i| (i, max[i] - min[i])).find(|(_, s)| *s > p.still_rate_rad_s);
        let turning = (0..3).map(|i| (i, mean[i])).find(|(_, m)| m.abs() > p.max_bias_rad_s);
        self.motion = match (spread, turning) {
            (Some((axis, spread_rad_s)), _) => Some(Motion::Spread { axis, spread_rad_s }),
            (None, Some((axis, rate_rad_s))) => Some(Motion::Rate { axis, rate_rad_s }),
            (None, None) => None,
        };
        if self.motion.is_some() {
            self.last_motion = self.motion;
            // Start over from this block on: it may be the first still one.
            self.restart_window();
            if turning.is_some() {
                return;
            }
            min = mean;
            max = mean;
        }
        self.window_start_ns.get_or_insert(b.start_ns);
        self.window_min = min;
        self.window_max = max;
        for i in 0..3 {
            self.window_sum[i] += b.sum[i];
        }
        self.window_n += u64::from(b.n);
        self.window_s = ns_to_s(stamp_ns - self.window_start_ns.unwrap_or(b.start_ns));
        if self.window_s + 1e-9 >= p.gyro_bias_s {
            let n = self.window_n as f64;
            self.bias = Some(self.window_sum.map(|s| s / n));
            self.motion = None;
        }
    }

    /// Why enabling must wait, if it must: calibration not done, or the
    /// payload moving (only when a calibration is asked for).
    ///
    /// # Errors
    /// [`EnableRefused::Calibrating`] or [`EnableRefused::Moving`].
    pub fn check_enable(&self) -> Result<(), EnableRefused> {
        let p = self.params;
        if p.gyro_bias_s == 0.0 {
            return Ok(());
        }
        let moving = |motion, what| EnableRefused::Moving {
            motion,
            limit_rad_s: p.still_rate_rad_s,
            max_bias_rad_s: p.max_bias_rad_s,
            what,
        };
        // A payload that moved within the last second is moving, even if
        // the latest 50 ms happened to be calm (a swing's turning point).
        let recent = self.last_motion.filter(|_| self.window_s < RECENT_MOTION_S);
        match (self.bias, self.motion.or(recent)) {
            (None, Some(m)) => Err(moving(m, "the start-up gyro calibration needs it still")),
            (None, None) => Err(EnableRefused::Calibrating { still_s: self.window_s, needed_s: p.gyro_bias_s }),
            (Some(_), Some(m)) => Err(moving(m, "enable it while still")),
            (Some(_), None) => Ok(()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MS: i64 = 1_000_000;

    fn cal(s: f64) -> GyroCalibration {
        GyroCalibration::new(CalibrationParams { gyro_bias_s: s, ..CalibrationParams::default() })
    }

    #[test]
    fn a_still_gyro_gives_its_bias_after_the_duration() {
        let mut c = cal(1.0);
        let bias = [0.5_f64.to_radians(), -0.3_f64.to_radians(), 0.2_f64.to_radians()];
        let mut k = 0;
        while !c.ready() {
            // A little deterministic "noise" that averages out per block.
            let w = if k % 2 == 0 { 1e-3 } else { -1e-3 };
            c.on_sample(k * MS, [bias[0] + w, bias[1] - w, bias[2]], 0.05);
            if !c.ready() {
                assert!(matches!(c.check_enable(), Err(EnableRefused::Calibrating { .. })));
            }
            k += 1;
            assert!(k < 2000, "never calibrated");
        }
        assert!((1000..=1060).contains(&k), "calibrated after {k} samples");
        let b = c.bias();
        for i in 0..3 {
            assert!((b[i] - bias[i]).abs() < 1e-6, "{b:?}");
        }
        assert_eq!(c.check_enable(), Ok(()));
    }

    #[test]
    fn a_swinging_payload_is_never_calibrated_and_enabling_says_why() {
        let mut c = cal(0.5);
        for k in 0..3000 {
            let t = k as f64 * 1e-3;
            c.on_sample(k * MS, [0.0, 0.1 * (core::f64::consts::TAU * t).sin(), 0.0], 0.05);
        }
        assert!(!c.ready());
        let e = c.check_enable().unwrap_err();
        assert!(matches!(e, EnableRefused::Moving { motion: Motion::Spread { axis: 1, .. }, .. }), "{e}");
        assert!(e.to_string().contains("moving"), "{e}");
    }

    #[test]
    fn a_steady_turn_is_not_taken_for_a_bias() {
        let mut c = cal(0.5);
        for k in 0..2000 {
            c.on_sample(k * MS, [0.0, 0.0, 0.3], 0.05);
        }
        assert!(!c.ready());
        assert!(matches!(c.check_enable(), Err(EnableRefused::Moving { motion: Motion::Rate { axis: 2, .. }, .. })));
    }

    #[test]
    fn motion_restarts_the_window_and_a_gap_restarts_it_too() {
        let mut c = cal(0.5);
        for k in 0..400 {
            c.on_sample(k * MS, [0.0; 3], 0.05);
        }
        // A bump: the window starts over.
        for k in 400..520 {
            c.on_sample(k * MS, [0.05, 0.0, 0.0], 0.05);
        }
        assert!(matches!(c.state(), CalibrationState::Collecting { still_s } if still_s < 0.11), "{:?}", c.state());
        for k in 520..900 {
            c.on_sample(k * MS, [0.0; 3], 0.05);
        }
        assert!(!c.ready());
        // A gap of 0.2 s > 0.05: starts over too.
        for k in 1100..1400 {
            c.on_sample(k * MS, [0.0; 3], 0.05);
        }
        assert!(matches!(c.state(), CalibrationState::Collecting { still_s } if still_s < 0.31));
        for k in 1400..1700 {
            c.on_sample(k * MS, [0.0; 3], 0.05);
        }
        assert!(c.ready());
    }

    #[test]
    fn after_calibration_a_turn_beyond_the_bias_blocks_enabling() {
        let mut c = cal(0.2);
        for k in 0..300 {
            c.on_sample(k * MS, [0.01, 0.0, 0.0], 0.05);
        }
        assert!(c.ready());
        assert_eq!(c.check_enable(), Ok(()));
        for k in 300..400 {
            c.on_sample(k * MS, [0.01, 0.05, 0.0], 0.05);
        }
        assert!(matches!(c.check_enable(), Err(EnableRefused::Moving { motion: Motion::Rate { axis: 1, .. }, .. })));
        // Still again: allowed.
        for k in 400..500 {
            c.on_sample(k * MS, [0.01, 0.0, 0.0], 0.05);
        }
        assert_eq!(c.check_enable(), Ok(()));
    }

    #[test]
    fn off_means_no_bias_and_no_gate() {
        let mut c = cal(0.0);
        assert_eq!(c.state(), CalibrationState::Off);
        assert!(c.ready());
        c.on_sample(0, [1.0; 3], 0.05);
        assert_eq!(c.bias(), [0.0; 3]);
        assert_eq!(c.check_enable(), Ok(()));
    }

    #[test]
    fn mounting_round_trips_and_rotates_about_z() {
        let m = Mounting::from_rpy_deg([0.0, 0.0, 90.0]);
        // IMU x points along payload y.
        let p = m.to_payload([1.0, 0.0, 0.0]);
        assert!((p[0]).abs() < 1e-12 && (p[1] - 1.0).abs() < 1e-12, "{p:?}");
        let v = [0.3, -0.2, 0.9];
        let back = m.to_payload(m.to_imu(v));
        for i in 0..3 {
            assert!((back[i] - v[i]).abs() < 1e-12);
        }
        let q = crate::geometry::attitude::from_euler(0.1, -0.4, 1.0);
        let qi = m.orientation_to_imu(&q);
        let qp = m.orientation_to_payload([qi.i, qi.j, qi.k, qi.w]);
        let qp = UnitQuaternion::new_normalize(nalgebra::Quaternion::new(qp[3], qp[0], qp[1], qp[2]));
        assert!(qp.angle_to(&q) < 1e-12);
        // The default is the identity, bit for bit.
        assert_eq!(Mounting::from_rpy_deg([0.0; 3]).to_payload([-0.0, 1.0, 2.0]), [-0.0, 1.0, 2.0]);
    }

    #[test]
    fn joint_edges_apply_direction_and_offset() {
        let e = EdgeParams {
            joint_direction: [1.0, 1.0, -1.0],
            joint_zero_offset_rad: [0.0, 0.1, 0.2],
            ..EdgeParams::default()
        };
        assert_eq!(e.joint_position_in([0.5, 0.3, 0.2]), [0.5, 0.3 - 0.1, -0.0]);
        assert_eq!(e.joint_velocity_in([1.0, 2.0, 3.0]), [1.0, 2.0, -3.0]);
        assert_eq!(e.effort_out([0.1, 0.2, 0.3]), [0.1, 0.2, -0.3]);
    }

    #[test]
    fn validation_names_the_field_and_value() {
        let bad = EdgeParams { joint_direction: [1.0, 0.5, 1.0], ..EdgeParams::default() };
        let e = bad.validate().unwrap_err().to_string();
        assert!(e.contains("joints.direction[1]") && e.contains("0.5"), "{e}");
        let bad = EdgeParams { imu_mounting_rpy_deg: [0.0, f64::NAN, 0.0], ..EdgeParams::default() };
        assert!(bad.validate().unwrap_err().to_string().contains("imu.mounting_rpy_deg[1]"));
        let bad = EdgeParams {
            calibration: CalibrationParams { gyro_bias_s: -1.0, ..CalibrationParams::default() },
            ..EdgeParams::default()
        };
        assert!(bad.validate().unwrap_err().to_string().contains("calibration.gyro_bias_s"));
        assert_eq!(EdgeParams::default().validate(), Ok(()));
    }
}
