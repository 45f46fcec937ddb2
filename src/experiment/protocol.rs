//! The protocol of the paper's section 4, run in one process.

use std::fmt;
use std::str::FromStr;

use super::metrics::{Accumulator, ExperimentResult, RunResult};
use crate::control::{AnyController, ControlInput, Controller, ControllerConfig, Reference, axes};
use crate::model::{
    BaseMotion, Plant, PlantError, PlantParams, SensorParams, Sensors, Signal, Simulator, SimulatorError,
};
use crate::params::ParamError;

/// The frame that tracks the command in one experiment.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Axis {
    /// Azimuth frame: payload z.
    Azimuth,
    /// Pitch frame: payload y.
    Pitch,
    /// Roll frame: payload x.
    Roll,
}

impl Axis {
    /// The paper's order (Tables 1 and 2).
    pub const ALL: [Axis; 3] = [Axis::Azimuth, Axis::Pitch, Axis::Roll];

    /// Payload axis index: x = 0 (roll), y = 1 (pitch), z = 2 (azimuth).
    #[must_use]
    pub fn payload_index(self) -> usize {
        match self {
            Axis::Roll => 0,
            Axis::Pitch => 1,
            Axis::Azimuth => 2,
        }
    }

    /// The two other axes, in the paper's column order.
    #[must_use]
    pub fn coupled(self) -> [Axis; 2] {
        match self {
            Axis::Azimuth => [Axis::Pitch, Axis::Roll],
            Axis::Pitch => [Axis::Azimuth, Axis::Roll],
            Axis::Roll => [Axis::Azimuth, Axis::Pitch],
        }
    }

    /// Lower-case name.
    #[must_use]
    pub fn as_str(self) -> &'static str {
        match self {
            Axis::Azimuth => "azimuth",
            Axis::Pitch => "pitch",
            Axis::Roll => "roll",
        }
    }
}

impl fmt::Display for Axis {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

impl FromStr for Axis {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "azimuth" => Ok(Axis::Azimuth),
            "pitch" => Ok(Axis::Pitch),
            "roll" => Ok(Axis::Roll),
            o => Err(format!("unknown axis '{o}' (valid: azimuth, pitch, roll)")),
        }
    }
}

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
    /// Simulator set-up failed.
    #[error(transparent)]
    Simulator(#[from] SimulatorError),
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

/// The experiment protocol. Defaults are DESIGN.md's default simulation.
#[derive(Debug, Clone, PartialEq)]
pub struct Protocol {
    /// Length of each experiment, s, > 0. Default 10.
    pub duration_s: f64,
    /// Control rate, Hz, > 0. Default 1000.
    pub control_rate_hz: f64,
    /// RK4 substeps per control period, ≥ 1. Default 10 (10 kHz physics).
    pub physics_substeps: u32,
    /// Tracking command amplitude, rad/s. Default 10 °/s.
    pub command_amplitude_rad_s: f64,
    /// Tracking command frequency, Hz. Default 0.5.
    pub command_frequency_hz: f64,
    /// Base disturbance. Default the paper's 2π·cos(2πt) °/s on each axis.
    pub base_motion: BaseMotion,
    /// Gyro noise and encoder model.
    pub sensors: SensorParams,
    /// Window for the per-window tracking IAE, s. Default 10.
    pub window_s: f64,
    /// Which experiments to run. Default all three in the paper's order.
    pub axes: Vec<Axis>,
    /// Keep the time series.
    pub record: bool,
}

impl Default for Protocol {
    fn default() -> Self {
        Self {
            duration_s: 10.0,
            control_rate_hz: 1000.0,
            physics_substeps: 10,
            command_amplitude_rad_s: 10.0_f64.to_radians(),
            command_frequency_hz: 0.5,
            base_motion: BaseMotion::paper(),
            sensors: SensorParams::default(),
            window_s: 10.0,
            axes: Axis::ALL.to_vec(),
            record: false,
        }
    }
}

impl Protocol {
    /// Checks every field.
    ///
    /// # Errors
    /// [`ProtocolError::Invalid`] naming the field and value.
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
        if self.physics_substeps == 0 {
            return Err(ProtocolError::Invalid {
                field: "physics_substeps",
                value: "0".into(),
                reason: "must be >= 1",
            });
        }
        if !self.command_amplitude_rad_s.is_finite() {
            return Err(ProtocolError::Invalid {
                field: "command_amplitude_rad_s",
                value: self.command_amplitude_rad_s.to_string(),
                reason: "must be finite",
            });
        }
        if !(self.command_frequency_hz.is_finite() && self.command_frequency_hz >= 0.0) {
            return Err(ProtocolError::Invalid {
                field: "command_frequency_hz",
                value: self.command_frequency_hz.to_string(),
                reason: "must be finite and >= 0",
            });
        }
        let g = self.sensors.gyro_noise_rad_s;
        if !(g.is_finite() && g >= 0.0) {
            return Err(ProtocolError::Invalid {
                field: "gyro_noise_rad_s",
                value: g.to_string(),
                reason: "must be finite and >= 0",
            });
        }
        if let Err(e) = self.base_motion.validate("base_motion") {
            return Err(ProtocolError::Invalid {
                field: "base_motion",
                value: e.to_string(),
                reason: "invalid signal",
            });
        }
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

    /// The command profile of experiment `axis`, payload (x, y, z), as signals in rad/s.
    #[must_use]
    pub fn command(&self, axis: Axis) -> [Signal; 3] {
        let mut c = [Signal::ZERO, Signal::ZERO, Signal::ZERO];
        c[axis.payload_index()] = Signal::sine(self.command_amplitude_rad_s, self.command_frequency_hz);
        c
    }

    /// Sensor parameters of experiment `axis`: the same noise sequence for
    /// every controller on one axis, a different one per axis.
    #[must_use]
    pub fn sensors_for(&self, axis: Axis) -> SensorParams {
        SensorParams {
            seed: self.sensors.seed.wrapping_mul(3).wrapping_add(axis.payload_index() as u64),
            ..self.sensors.clone()
        }
    }
}

/// Value of the command signals at `t_s`.
#[must_use]
pub fn command_at(command: &[Signal; 3], t_s: f64) -> [f64; 3] {
    [command[0].value(t_s), command[1].value(t_s), command[2].value(t_s)]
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
    protocol.validate()?;
    let plant = Plant::new(plant_params.clone()).map_err(|e| match e {
        PlantError::Param(p) => ProtocolError::Param(p),
        other => ProtocolError::Plant { axis: Axis::Azimuth, source: other },
    })?;
    let mut experiments = Vec::with_capacity(protocol.axes.len());
    for &axis in &protocol.axes {
        experiments.push(run_experiment(protocol, &plant, config, axis, progress)?);
    }
    Ok(RunResult {
        controller: config.kind,
        transport: "inprocess".into(),
        duration_s: protocol.duration_s,
        experiments,
    })
}

fn run_experiment(
    protocol: &Protocol,
    plant: &Plant,
    config: &ControllerConfig,
    axis: Axis,
    progress: &mut dyn FnMut(Axis, f64),
) -> Result<ExperimentResult, ProtocolError> {
    let dt = protocol.period_s();
    let mut sim = Simulator::new(plant.clone(), protocol.base_motion.clone(), dt, protocol.physics_substeps)?;
    let mut sensors = Sensors::new(protocol.sensors_for(axis));
    let mut ctrl = AnyController::new(config)?;
    let command = protocol.command(axis);
    let mut acc = Accumulator::new(axis, dt, protocol.window_s, protocol.record);
    for k in 0..protocol.steps() {
        let sample = sim.sample();
        let t = sample.t_s;
        let meas = sensors.measure(&sample);
        let cmd = command_at(&command, t);
        let input = ControlInput {
            rate_rad_s: axes::payload_to_joint(meas.gyro_rad_s),
            reference: Reference { rate_rad_s: axes::payload_to_joint(cmd), angle_rad: None },
            freeze_adaptation: false,
        };
        let report =
            ctrl.step(&input, dt).map_err(|e| ProtocolError::Control { axis, t_s: t, message: e.to_string() })?;
        acc.push(t, cmd, sample.payload_rate_rad_s, report.effort_nm, report.saturated.iter().any(|&s| s));
        sim.advance(report.effort_nm).map_err(|source| ProtocolError::Plant { axis, source })?;
        if k % 1000 == 999 {
            progress(axis, sim.time_s());
        }
    }
    let (f, sigma) = match &ctrl {
        AnyController::Fsmc(c) => {
            let f = c.f();
            ([f[0][0], f[0][1], f[0][2], f[1][0], f[1][1], f[1][2], f[2][0], f[2][1], f[2][2]], c.sigma())
        }
        AnyController::Pi(_) => ([0.0; 9], [0.0; 3]),
    };
    Ok(acc.finish(f, sigma))
}
