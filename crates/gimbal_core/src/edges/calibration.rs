//! The start-up gyro calibration: the payload's stillness, the gyro bias
//! measured while it is still, and why enabling is refused meanwhile.

#[allow(unused_imports)]
use crate::prelude::*;

use crate::params::{self, ParamError, Rule};
use crate::time::ns_to_s;

/// The start-up gyro calibration's parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CalibrationParams {
    /// Average the gyro this long while still and remove the mean as the bias (0 = off), s.
    pub gyro_bias_s: f64,
    /// Still while the 50 ms gyro means stay within this of each other (or of the bias), rad/s.
    pub still_rate_rad_s: f64,
    /// A mean rate beyond this is a turning payload, not a bias, rad/s.
    pub max_bias_rad_s: f64,
}

crate::param_table! {
    CalibrationParams {
        // `params/hardware.yaml` calibrates for 2 s. With 0, no bias is
        // removed and enabling is not gated on stillness.
        gyro_bias_s = 0.0 => (
            "calibration.gyro_bias_s", "s", Rule::Within(0.0, 60.0),
            "start-up gyro calibration: average this long while still, then remove the bias; enabling waits for it; 0: off",
            read_only
        ),
        // 0.57 °/s, on every axis.
        still_rate_rad_s = 0.01 => (
            "calibration.still_rate_rad_s", "rad/s", Rule::Positive,
            "still = 50 ms gyro means within this of each other (or of the bias, once calibrated)", read_only
        ),
        // 5.7 °/s.
        max_bias_rad_s = 0.1 => (
            "calibration.max_bias_rad_s", "rad/s", Rule::Positive,
            "a steady rate beyond this is a turn, not a bias", read_only
        ),
    }
    check = CalibrationParams::validate;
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
