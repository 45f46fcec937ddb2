//! The pulse sequence: still, then push, brake and settle on each joint,
//! measuring what the encoders, the gyro and the accelerometer see.

use gimbal_core::edges::{CalibrationParams, GyroCalibration};

use super::{BringUpError, BringUpParams, Report, analyze};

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
