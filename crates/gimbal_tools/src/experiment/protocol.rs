//! The protocol of the paper's section 4, run in one process.

use crate::experiment::metrics::{Accumulator, ExperimentResult, RunResult};
use gimbal_core::Axis;
use gimbal_core::control::estimator::AttitudeSource;
use gimbal_core::control::{ControllerConfig, StepReport, row_major};
use gimbal_core::params::{ParamError, Parameters};
use gimbal_plant::SimRuntime;
use gimbal_plant::runtime::SimSample;
use gimbal_plant::runtime::{Scenario, SimMode, SimNodeParams};
use gimbal_plant::{PlantError, PlantParams, SensorParams};
use gimbal_runtime::ControllerRuntime;
use gimbal_runtime::controller::{ControllerParams, ImuExtras, InputError, Kinematics, StepOutput, Trigger, YawMode};

/// Why a protocol could not run.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ProtocolError {
    /// A protocol field is out of range.
    #[error("{field} = {value}: {reason}")]
    Invalid {
        /// Field name.
        field: &'static str,
        /// The value as given.
        value: String,
        /// What is wrong.
        reason: &'static str,
    },
    /// A plant or controller parameter is invalid.
    #[error(transparent)]
    Param(#[from] ParamError),
    /// The simulation diverged or got a bad torque.
    #[error("experiment {axis}: {source}")]
    Plant {
        /// The experiment.
        axis: Axis,
        /// What happened.
        source: PlantError,
    },
    /// A step was refused by the controller.
    #[error("experiment {axis} at t = {t_s} s: controller refused a step: {message}")]
    Control {
        /// The experiment.
        axis: Axis,
        /// Time, s.
        t_s: f64,
        /// The controller's error.
        message: String,
    },
}

/// The experiment protocol. Defaults are docs/design.md's default simulation.
#[derive(Debug, Clone, PartialEq)]
pub struct Protocol {
    /// Length of each experiment, s, > 0. Default 10.
    pub duration_s: f64,
    /// Control rate, Hz, > 0. Default 1000.
    pub control_rate_hz: f64,
    /// RK4 substeps per control period, ≥ 1. Default 10 (10 kHz physics).
    pub physics_substeps: u32,
    /// Base disturbance and command profile (its `command_axis` and
    /// `duration_s` are set per experiment). Default the paper's
    /// 2π·cos(2πt) °/s on each base axis and a 10·sin(πt) °/s command.
    pub scenario: Scenario,
    /// Gyro noise and encoder model; the seed is varied per experiment.
    pub sensors: SensorParams,
    /// Window for the per-window tracking IAE, s. Default 10.
    pub window_s: f64,
    /// Which experiments to run. Default all three in the paper's order.
    pub axes: Vec<Axis>,
    /// Keep the time series.
    pub record: bool,
    /// Actuation delay modelled by the simulator, s (0: the ideal
    /// zero-order hold of docs/design.md; a real-time loop on one host adds one
    /// to two periods).
    pub actuation_delay_s: f64,
    /// Bias of the frame IMU's rate (`vehicle.gyro_bias_rad_s`), rad/s.
    pub frame_gyro_bias_rad_s: [f64; 3],
    /// The controller's torque mapping. Default `paper` (the paper's
    /// pairing, so the default run reproduces its tables exactly).
    pub kinematics: Kinematics,
    /// The controller's attitude source. Default `gyro` (the paper's
    /// rate-integrating controller; the accelerometer plays no part).
    pub attitude_source: AttitudeSource,
    /// The controller's yaw mode (attitude holds). Default `follow`.
    pub yaw_mode: YawMode,
    /// What holds the controller's heading. Default `none`; with `vehicle`
    /// the controller is given the simulator's true base attitude (an
    /// autopilot's estimate) at every sample.
    pub heading_source: gimbal_core::control::estimator::HeadingSource,
    /// The controller's gyro filter chain. Default off.
    pub gyro_filter: gimbal_core::control::filter::GyroFilterParams,
    /// The controller's feed-forward. Default off (the paper's runs).
    pub feedforward: gimbal_core::control::feedforward::FeedforwardParams,
}

impl Default for Protocol {
    fn default() -> Self {
        Self {
            duration_s: 10.0,
            control_rate_hz: 1000.0,
            physics_substeps: 10,
            scenario: Scenario::default(),
            sensors: SensorParams::default(),
            window_s: 10.0,
            axes: Axis::ALL.to_vec(),
            record: false,
            actuation_delay_s: 0.0,
            frame_gyro_bias_rad_s: [0.0; 3],
            kinematics: Kinematics::Paper,
            attitude_source: AttitudeSource::Gyro,
            yaw_mode: YawMode::Follow,
            heading_source: gimbal_core::control::estimator::HeadingSource::None,
            gyro_filter: gimbal_core::control::filter::GyroFilterParams::default(),
            feedforward: gimbal_core::control::feedforward::FeedforwardParams::default(),
        }
    }
}

impl Protocol {
    /// Checks every field.
    ///
    /// # Errors
    /// [`ProtocolError`] naming the field and value.
    pub fn validate(&self) -> Result<(), ProtocolError> {
        let pos = |field, x: f64| {
            if x.is_finite() && x > 0.0 {
                Ok(())
            } else {
                Err(ProtocolError::Invalid { field, value: x.to_string(), reason: "must be finite and > 0" })
            }
        };
        pos("duration_s", self.duration_s)?;
        pos("control_rate_hz", self.control_rate_hz)?;
        pos("window_s", self.window_s)?;
        self.sim_params(&PlantParams::default(), Axis::Azimuth).validate()?;
        Ok(())
    }

    /// Control period, s.
    #[must_use]
    pub fn period_s(&self) -> f64 {
        1.0 / self.control_rate_hz
    }

    /// Number of control samples in one experiment.
    #[must_use]
    pub fn steps(&self) -> u64 {
        (self.duration_s * self.control_rate_hz).round() as u64
    }

    /// Seed of experiment `axis`: the same noise for every controller on one
    /// axis, a different sequence per axis.
    #[must_use]
    pub fn seed_for(&self, axis: Axis) -> i64 {
        self.sensors.seed.wrapping_mul(3).wrapping_add(axis.payload_index() as u64) as i64
    }

    /// The simulator's parameters for experiment `axis` (lockstep, publishing
    /// the command with every sample). The ROS transport sets exactly these
    /// on `gimbal_sim`.
    #[must_use]
    pub fn sim_params(&self, plant: &PlantParams, axis: Axis) -> SimNodeParams {
        SimNodeParams {
            plant: plant.clone(),
            mode: SimMode::Lockstep,
            rate_hz: self.control_rate_hz,
            physics_substeps: self.physics_substeps,
            gyro_noise_rad_s: self.sensors.gyro_noise_rad_s,
            encoder_resolution_rad: self.sensors.encoder_resolution_rad,
            gyro_bias_rad_s: self.sensors.gyro_bias_rad_s,
            accel_noise_m_s2: self.sensors.accel_noise_m_s2,
            accel_bias_m_s2: self.sensors.accel_bias_m_s2,
            seed: self.seed_for(axis),
            scenario: Scenario { command_axis: Some(axis), duration_s: self.duration_s, ..self.scenario.clone() },
            publish_setpoints: true,
            autostart: false,
            actuation_delay_s: self.actuation_delay_s,
            vehicle_gyro_bias_rad_s: self.frame_gyro_bias_rad_s,
            // The frame-motion feed-forward reads a frame IMU at the loop rate.
            vehicle_rate_hz: if self.feedforward.frame.enabled {
                self.control_rate_hz
            } else {
                SimNodeParams::default().vehicle_rate_hz
            },
            ..SimNodeParams::default()
        }
    }

    /// The controller node's parameters for the protocol: sample trigger
    /// with setpoint and joint-state sync, so each step uses exactly its
    /// sample's command and joint angles.
    #[must_use]
    pub fn controller_params(&self, config: &ControllerConfig) -> ControllerParams {
        let mut p = ControllerParams {
            rate_hz: self.control_rate_hz,
            trigger: Trigger::Sample,
            setpoint_sync: true,
            joint_state_sync: true,
            kinematics: self.kinematics,
            control: config.clone(),
            ..ControllerParams::default()
        };
        p.attitude.source = self.attitude_source;
        p.attitude.heading_source = self.heading_source;
        p.yaw_mode = self.yaw_mode;
        p.gyro_filter = self.gyro_filter;
        p.feedforward = self.feedforward.clone();
        p
    }

    /// The controller parameters besides the gains that the protocol sets
    /// on a running `gimbal_controller` (ROS transport).
    #[must_use]
    pub fn controller_node_settings(&self) -> Vec<(String, gimbal_core::params::ParamValue)> {
        use gimbal_core::params::ParamValue;
        vec![
            ("setpoint_sync".into(), ParamValue::Bool(true)),
            ("joint_state_sync".into(), ParamValue::Bool(true)),
            ("kinematics".into(), ParamValue::String(self.kinematics.as_str().into())),
            ("attitude.source".into(), ParamValue::String(self.attitude_source.as_str().into())),
            ("attitude.heading_source".into(), ParamValue::String(self.heading_source.as_str().into())),
            ("gyro_filter.lowpass_hz".into(), ParamValue::DoubleArray(self.gyro_filter.lowpass_hz.to_vec())),
            ("gyro_filter.lowpass_q".into(), ParamValue::Double(self.gyro_filter.lowpass_q)),
            ("gyro_filter.notch_hz".into(), ParamValue::DoubleArray(self.gyro_filter.notch_hz.to_vec())),
            ("gyro_filter.notch_q".into(), ParamValue::Double(self.gyro_filter.notch_q)),
            ("gyro_filter.crossover_hz".into(), ParamValue::Double(self.gyro_filter.crossover_hz)),
        ]
        .into_iter()
        .chain(
            self.feedforward
                .describe()
                .into_iter()
                .filter_map(|d| Some((d.name.clone(), self.feedforward.get(&d.name)?))),
        )
        .collect()
    }
}

/// Runs the protocol in-process for one controller. `progress` is called
/// with (experiment, simulated time) about every 1000 steps.
///
/// # Errors
/// [`ProtocolError`] for invalid settings or a diverging simulation.
pub fn run_inprocess(
    protocol: &Protocol,
    plant_params: &PlantParams,
    config: &ControllerConfig,
    progress: &mut dyn FnMut(Axis, f64),
) -> Result<RunResult, ProtocolError> {
    run_inprocess_observed(protocol, plant_params, config, progress, &mut |_| {})
}

/// One step of an in-process run, as the two nodes would see it.
#[derive(Debug, Clone, Copy)]
pub struct StepView<'a> {
    /// The experiment.
    pub axis: Axis,
    /// The simulator's parameters.
    pub sim: &'a SimNodeParams,
    /// The sample the simulator published.
    pub sample: &'a SimSample,
    /// The torque applied over the period before the sample.
    pub applied_nm: [f64; 3],
    /// The controller's answer.
    pub output: &'a StepOutput,
    /// The controller kind.
    pub kind: gimbal_core::control::ControllerKind,
}

/// [`run_inprocess`], calling `observer` after every step (to record a run).
///
/// # Errors
/// [`ProtocolError`] for invalid settings or a diverging simulation.
pub fn run_inprocess_observed(
    protocol: &Protocol,
    plant_params: &PlantParams,
    config: &ControllerConfig,
    progress: &mut dyn FnMut(Axis, f64),
    observer: &mut dyn FnMut(StepView<'_>),
) -> Result<RunResult, ProtocolError> {
    protocol.validate()?;
    let mut experiments = Vec::with_capacity(protocol.axes.len());
    for &axis in &protocol.axes {
        experiments.push(run_experiment(protocol, plant_params, config, axis, progress, observer)?);
    }
    Ok(RunResult {
        controller: config.kind,
        transport: "inprocess".into(),
        duration_s: protocol.duration_s,
        experiments,
    })
}

/// What the experiment sends the controller with each sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Setpoint {
    /// `setpoint/rate` (payload x, y, z), rad/s.
    Rate([f64; 3]),
    /// `setpoint/angle`: REP-103 roll, pitch, yaw, rad.
    Angle([f64; 3]),
    /// `setpoint/point`: the place to look at (world frame), m.
    Point([f64; 3]),
}

/// The two node runtimes wired back to back, message for message as the
/// nodes exchange them in lockstep: per sample the setpoint, joint state and
/// IMU go to the controller, its effort comes back. `on_step` sees every
/// sample with the torque applied before it and the controller's answer,
/// and stops the run by returning false. Returns the last step's report.
///
/// # Errors
/// [`ProtocolError`] for a refused input or a diverging plant (labelled `axis`).
pub fn run_pair(
    sim_params: &SimNodeParams,
    cparams: ControllerParams,
    axis: Axis,
    setpoint: &dyn Fn(&SimSample) -> Setpoint,
    on_step: &mut dyn FnMut(&SimSample, [f64; 3], &StepOutput) -> bool,
) -> Result<StepReport, ProtocolError> {
    run_pair_with(sim_params, cparams, axis, &|s| Some(setpoint(s)), &mut |_, _| Ok(()), on_step)
}

/// [`run_pair`], with a setpoint only on the samples `setpoint` gives one
/// for (the controller then needs `setpoint_sync` off), and `before_step`
/// given each sample and the controller after its inputs and before its
/// step: more inputs (a joystick), a parameter change, a look at its state.
///
/// # Errors
/// As [`run_pair`]; an error of `before_step` stops the run as a refused input.
pub fn run_pair_with(
    sim_params: &SimNodeParams,
    cparams: ControllerParams,
    axis: Axis,
    setpoint: &dyn Fn(&SimSample) -> Option<Setpoint>,
    before_step: &mut dyn FnMut(&SimSample, &mut ControllerRuntime) -> Result<(), String>,
    on_step: &mut dyn FnMut(&SimSample, [f64; 3], &StepOutput) -> bool,
) -> Result<StepReport, ProtocolError> {
    let mut sim = SimRuntime::new(sim_params.clone())?;
    let mut applied = [0.0; 3];
    let joints = cparams.joints.clone();
    let vehicle = cparams.attitude.heading_source == gimbal_core::control::estimator::HeadingSource::Vehicle;
    let frame = cparams.feedforward.frame.enabled;
    let mut ctl = ControllerRuntime::new(cparams)?;
    let mut last = StepReport::default();
    let lim = sim_params.plant.torque_limit_nm;
    while !sim.done() {
        let s = *sim.sample();
        let t = s.truth.t_s;
        let bad = |e: InputError| ProtocolError::Control { axis, t_s: t, message: e.to_string() };
        match setpoint(&s) {
            Some(Setpoint::Rate(r)) => ctl.on_rate_setpoint(s.stamp_ns, r, s.stamp_ns),
            Some(Setpoint::Angle(a)) => ctl.on_angle_setpoint(s.stamp_ns, a, s.stamp_ns),
            Some(Setpoint::Point(p)) => ctl.on_point_setpoint(s.stamp_ns, p, s.stamp_ns),
            None => Ok(()),
        }
        .map_err(bad)?;
        ctl.on_joint_state(
            s.stamp_ns,
            &joints,
            &s.measurement.joint_position_rad,
            &s.measurement.joint_velocity_rad_s,
            s.stamp_ns,
        )
        .map_err(bad)?;
        // As gimbal_sim publishes vehicle/imu.
        if sim_params.publishes_vehicle(s.index) {
            if vehicle {
                let q = s.truth.base_attitude;
                ctl.on_vehicle_attitude(s.stamp_ns, [q.i, q.j, q.k, q.w], s.stamp_ns).map_err(bad)?;
            }
            if frame {
                ctl.on_vehicle_rate(s.stamp_ns, s.vehicle_gyro_rad_s, s.stamp_ns).map_err(bad)?;
            }
            // vehicle/odometry's pose position and velocity.
            ctl.on_vehicle_motion(s.stamp_ns, s.vehicle_position_m, Some(s.vehicle_velocity_m_s), s.stamp_ns)
                .map_err(bad)?;
        }
        let extras = ImuExtras {
            accel_m_s2: Some(s.measurement.accel_m_s2),
            orientation_xyzw: sim_params.publish_orientation.then(|| {
                let q = s.imu_attitude;
                [q.i, q.j, q.k, q.w]
            }),
        };
        ctl.on_imu_full(s.stamp_ns, s.measurement.gyro_rad_s, extras, s.stamp_ns).map_err(bad)?;
        before_step(&s, &mut ctl).map_err(|message| ProtocolError::Control { axis, t_s: t, message })?;
        let out = ctl.step_sample().ok_or_else(|| ProtocolError::Control {
            axis,
            t_s: t,
            message: "the controller did not step on a complete sample".into(),
        })?;
        last = out.report;
        if !on_step(&s, applied, &out) {
            break;
        }
        applied = std::array::from_fn(|i| out.effort_nm[i].clamp(-lim[i], lim[i]));
        sim.advance(out.effort_nm).map_err(|source| ProtocolError::Plant { axis, source })?;
    }
    Ok(last)
}

/// One tracking experiment of the paper's protocol through [`run_pair`].
fn run_experiment(
    protocol: &Protocol,
    plant: &PlantParams,
    config: &ControllerConfig,
    axis: Axis,
    progress: &mut dyn FnMut(Axis, f64),
    observer: &mut dyn FnMut(StepView<'_>),
) -> Result<ExperimentResult, ProtocolError> {
    let sim_params = protocol.sim_params(plant, axis);
    let mut acc = Accumulator::new(axis, protocol.period_s(), protocol.window_s, protocol.record);
    let mut k = 0u64;
    let command = |s: &SimSample| Setpoint::Rate(s.command_rad_s.unwrap_or([0.0; 3]));
    let last = run_pair(&sim_params, protocol.controller_params(config), axis, &command, &mut |s, applied, out| {
        let cmd = s.command_rad_s.unwrap_or([0.0; 3]);
        acc.push(s.truth.t_s, cmd, s.truth.payload_rate_rad_s, out.effort_nm, out.report.saturated.iter().any(|&x| x));
        observer(StepView { axis, sim: &sim_params, sample: s, applied_nm: applied, output: out, kind: config.kind });
        k += 1;
        if k.is_multiple_of(1000) {
            progress(axis, s.truth.t_s);
        }
        true
    })?;
    // "Final" = the gains in use at the last sample, as the last `~/state` reports them.
    Ok(acc.finish(row_major(&last.f), last.sigma))
}
