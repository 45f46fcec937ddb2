//! What `gimbal_controller` does, without ROS: input validation and
//! bookkeeping, the reference, staleness, enable/reset, and the step.
//!
//! - `params`: the parameters and their enumerated choices;
//! - `inputs`: IMU samples and joint states, validated;
//! - `setpoints`: the commands and when they come in force;
//! - `attitude`: the attitude estimate and the yaw handling;
//! - `vehicle`: the vehicle's attitude, for heading and horizon;
//! - `step`: freshness, the triggers, the control law, the soft limits;
//! - `status`: what a step reports, and the counters.

use gimbal_core::control::estimator::AttitudeEstimator;
use gimbal_core::control::filter::GyroFilter;
use gimbal_core::control::{AnyController, Controller};
use gimbal_core::edges::{CalibrationState, EnableRefused, GyroCalibration, Mounting};
use gimbal_core::params::{ParamError, Parameters};

mod attitude;
mod follow;
mod inputs;
mod manual;
mod params;
mod pointing;
mod setpoints;
mod status;
mod step;
mod vehicle;

#[cfg(test)]
mod tests;

pub use follow::FollowParams;
pub use inputs::{ImuExtras, InputError, match_joint_state};
pub use manual::ManualParams;
use params::filter_param_error;
pub use params::{AxisMode, ControllerParams, Kinematics, Trigger, YawMode};
pub use pointing::PointRefused;
pub use status::{Command, Counters, Status, StepOutput};

#[derive(Debug, Clone, Copy)]
struct Stamped<T> {
    stamp_ns: i64,
    received_ns: i64,
    value: T,
}

const SETPOINT_QUEUE: usize = 16;

/// The controller node's logic.
#[derive(Debug, Clone)]
pub struct ControllerRuntime {
    params: ControllerParams,
    controller: AnyController,
    enabled: bool,
    imu: Option<Stamped<[f64; 3]>>,
    joints: Option<Stamped<([f64; 3], [f64; 3])>>,
    /// Setpoints not yet in force, oldest first (sample trigger with sync).
    pending: [(i64, Command); SETPOINT_QUEUE],
    pending_len: usize,
    newest_setpoint_ns: Option<i64>,
    reference: Command,
    imu_extras: ImuExtras,
    estimator: AttitudeEstimator,
    /// Stamp of the IMU sample the estimator last took in, ns (None: none
    /// since start, reset or the IMU's clock restarting).
    attitude_stamp_ns: Option<i64>,
    /// The attitude command's targets per axis (None: not yet / another command).
    targets: follow::AxisTargets,
    /// The joystick.
    manual: manual::ManualTrack,
    /// Follow mode: the vehicle's heading, low-passed, rad.
    vehicle_yaw_lpf_rad: Option<f64>,
    last_sample_ns: Option<i64>,
    counters: Counters,
    status: Status,
    /// Whether the controller has run since start or reset (the first start
    /// is not ramped: it starts from zero state anyway).
    has_run: bool,
    /// Freeze adaptation in the next step (its sample is late).
    freeze_next: bool,
    /// Time step of the next `run`, s: the control period (timer trigger)
    /// or the bounded spacing of the samples (sample trigger).
    dt_s: f64,
    /// Mean spacing of the accepted IMU stamps (exponential average over
    /// about [`SPACING_AVERAGE_SAMPLES`] samples), s; `None` until two samples.
    imu_spacing_s: Option<f64>,
    ramp_left: u32,
    ramp_total: u32,
    /// IMU → payload (`imu.mounting_rpy_deg`).
    mounting: Mounting,
    /// The start-up gyro calibration.
    calibration: GyroCalibration,
    /// The gyro filter chain (joint order).
    gyro_filter: GyroFilter,
    /// The vehicle's attitude and what the estimate does with it.
    vehicle: vehicle::VehicleTrack,
    /// The vehicle's position and the pointing command.
    pointing: pointing::PointTrack,
}

/// Averaging length of the measured IMU spacing, samples.
const SPACING_AVERAGE_SAMPLES: f64 = 100.0;

/// The measured sample rate may differ from `rate_hz` by this fraction
/// before the diagnostics warn (sample trigger).
pub const SAMPLE_RATE_TOLERANCE: f64 = 0.1;

/// Age at `now_ns` of something received at `received_ns`, s.
fn age_s(now_ns: i64, received_ns: i64) -> f64 {
    gimbal_core::time::ns_to_s(now_ns - received_ns)
}

impl ControllerRuntime {
    /// Builds the runtime.
    ///
    /// # Errors
    /// [`ParamError`] if `params` do not validate.
    pub fn new(params: ControllerParams) -> Result<Self, ParamError> {
        params.validate()?;
        let dt_s = params.period_s();
        let gyro_filter = GyroFilter::new(&params.gyro_filter, params.rate_hz).map_err(|e| filter_param_error(&e))?;
        Ok(Self {
            gyro_filter,
            controller: AnyController::new(&params.control)?,
            mounting: params.edges.mounting(),
            calibration: GyroCalibration::new(params.edges.calibration),
            enabled: params.edges.start_enabled,
            params,
            imu: None,
            joints: None,
            pending: [(0, Command::default()); SETPOINT_QUEUE],
            pending_len: 0,
            newest_setpoint_ns: None,
            reference: Command::default(),
            imu_extras: ImuExtras::default(),
            estimator: AttitudeEstimator::default(),
            attitude_stamp_ns: None,
            targets: follow::AxisTargets::default(),
            manual: manual::ManualTrack::default(),
            vehicle_yaw_lpf_rad: None,
            last_sample_ns: None,
            counters: Counters::default(),
            status: Status::Stale,
            has_run: false,
            freeze_next: false,
            dt_s,
            imu_spacing_s: None,
            ramp_left: 0,
            ramp_total: 0,
            vehicle: vehicle::VehicleTrack::default(),
            pointing: pointing::PointTrack::default(),
        })
    }

    /// The parameters in force.
    #[must_use]
    pub fn params(&self) -> &ControllerParams {
        &self.params
    }

    /// The counters.
    #[must_use]
    pub fn counters(&self) -> &Counters {
        &self.counters
    }

    /// The controller (for its adaptive gains).
    #[must_use]
    pub fn controller(&self) -> &AnyController {
        &self.controller
    }

    /// The gyro filter chain (its response and phase lag at the crossover).
    #[must_use]
    pub fn gyro_filter(&self) -> &GyroFilter {
        &self.gyro_filter
    }

    /// Whether `~/enable` is on.
    #[must_use]
    pub fn enabled(&self) -> bool {
        self.enabled
    }

    /// The status of the last step.
    #[must_use]
    pub fn status(&self) -> Status {
        self.status
    }

    /// Stamp of the last IMU sample accepted, ns.
    #[must_use]
    pub fn last_imu_stamp_ns(&self) -> Option<i64> {
        self.imu.map(|s| s.stamp_ns)
    }

    /// Age of the last IMU sample at `now_ns` by its arrival time, s.
    #[must_use]
    pub fn imu_age_s(&self, now_ns: i64) -> Option<f64> {
        self.imu.map(|s| age_s(now_ns, s.received_ns))
    }

    /// IMU sample rate measured from the stamps (mean over about the last
    /// 100 samples; gaps longer than `imu_timeout_s` are left out), Hz.
    /// `None` until two samples have arrived.
    #[must_use]
    pub fn measured_sample_rate_hz(&self) -> Option<f64> {
        self.imu_spacing_s.map(|s| 1.0 / s)
    }

    /// Whether the measured sample rate differs from `rate_hz` by more than
    /// [`SAMPLE_RATE_TOLERANCE`]: with `trigger: sample` the gains are then
    /// discretized at another rate than configured (they are continuous-time
    /// gains, the step uses the measured spacing as dt, but `rate_hz` no
    /// longer describes the loop).
    #[must_use]
    pub fn sample_rate_mismatch(&self) -> bool {
        self.measured_sample_rate_hz()
            .is_some_and(|r| (r - self.params.rate_hz).abs() > SAMPLE_RATE_TOLERANCE * self.params.rate_hz)
    }

    /// New parameters, applied live: gains retune bumplessly; a change of
    /// controller kind starts the new controller from its initial state.
    /// Read-only parameters must be unchanged (the ROS layer refuses those).
    ///
    /// # Errors
    /// [`ParamError`] if `params` do not validate; nothing changes then.
    pub fn retune(&mut self, params: ControllerParams) -> Result<(), ParamError> {
        params.validate()?;
        if params.control.kind == self.controller.kind() {
            self.controller.retune(&params.control);
        } else {
            self.controller = AnyController::new(&params.control)?;
        }
        self.mounting = params.edges.mounting();
        self.calibration.retune(params.edges.calibration);
        // validate() designed it already; the chain keeps its output level.
        self.gyro_filter.retune(&params.gyro_filter, params.rate_hz).map_err(|e| filter_param_error(&e))?;
        self.params = params;
        Ok(())
    }

    /// `~/enable`: off means zero effort and frozen adaptation (always
    /// accepted). On is refused, and the controller stays disabled, while
    /// the IMU or required joint states are stale at `now_ns`, and, with a
    /// start-up calibration (`calibration.gyro_bias_s` > 0), until it has
    /// finished and while the payload moves.
    ///
    /// # Errors
    /// [`EnableRefused`] saying why.
    pub fn set_enabled(&mut self, on: bool, now_ns: i64) -> Result<(), EnableRefused> {
        if on {
            self.check_enable(now_ns)?;
        }
        self.enabled = on;
        Ok(())
    }

    fn check_enable(&self, now_ns: i64) -> Result<(), EnableRefused> {
        let age = |received_ns: Option<i64>| match received_ns {
            None => "never".to_owned(),
            Some(r) => format!("{:.3} s ago", age_s(now_ns, r)),
        };
        match self.freshness(now_ns) {
            Status::Stale => {
                return Err(EnableRefused::ImuStale {
                    age: age(self.imu.map(|s| s.received_ns)),
                    timeout_s: self.params.imu_timeout_s,
                });
            }
            Status::StaleJointStates => {
                return Err(EnableRefused::JointStatesStale {
                    age: age(self.joints.map(|s| s.received_ns)),
                    timeout_s: self.joint_state_timeout_s().unwrap_or(0.0),
                });
            }
            _ => {}
        }
        self.calibration.check_enable()
    }

    /// Where the start-up gyro calibration is.
    #[must_use]
    pub fn calibration(&self) -> CalibrationState {
        self.calibration.state()
    }

    /// `~/reset`: adaptive gains and integrators back to their initial
    /// values, and the input history (samples, pending setpoints, stamps)
    /// forgotten, so a source restarting its time at zero is accepted.
    pub fn reset(&mut self) {
        self.controller.reset();
        self.imu = None;
        self.joints = None;
        self.pending_len = 0;
        self.newest_setpoint_ns = None;
        self.reference = Command::default();
        self.imu_extras = ImuExtras::default();
        self.estimator.reset();
        self.attitude_stamp_ns = None;
        self.clear_attitude_targets();
        self.manual = manual::ManualTrack::default();
        self.pointing = pointing::PointTrack::default();
        self.last_sample_ns = None;
        self.has_run = false;
        self.ramp_left = 0;
        self.gyro_filter.reset();
        self.vehicle = vehicle::VehicleTrack::default();
    }
}
