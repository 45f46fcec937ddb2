//! Experiment settings from a ROS 2 parameter file (the same files the
//! nodes read): plant from the `gimbal_sim` section, controller gains and
//! rate from the `gimbal_controller` section.

use std::path::Path;

use crate::experiment::protocol::Protocol;
use gimbal_core::control::ControllerConfig;
use gimbal_core::params::{self, ParamError, ParamFileError, ParamSet, Parameters};
use gimbal_plant::PlantParams;

/// Why a parameter file could not be used.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    /// Reading or parsing failed.
    #[error(transparent)]
    File(#[from] ParamFileError),
    /// A value was refused.
    #[error("{path}: {source}")]
    Param {
        /// The file.
        path: String,
        /// The refusal.
        source: ParamError,
    },
}

/// Everything the in-process experiment takes from files.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ExperimentConfig {
    /// The plant.
    pub plant: PlantParams,
    /// Controller choice and gains (the kind is overridden per run).
    pub controller: ControllerConfig,
    /// The protocol.
    pub protocol: Protocol,
}

fn pick(set: &ParamSet, prefixes: &[&str], exact: &[&str]) -> ParamSet {
    let mut out = ParamSet::default();
    for (name, value) in set.iter() {
        if exact.contains(&name) || prefixes.iter().any(|p| name.starts_with(p)) {
            out.insert(name, value.clone());
        }
    }
    out
}

impl ExperimentConfig {
    /// Applies the file's `gimbal_sim` and `gimbal_controller` sections on
    /// top of `self`: all or nothing. Node-only parameters (QoS, rates of
    /// topics, timeouts) are not the experiment's and are ignored; every
    /// `plant.*`, `fsmc.*`, `pi.*`, `feedforward.*` name must be known
    /// and valid.
    ///
    /// # Errors
    /// [`ConfigError`] naming the file, the parameter and the value.
    pub fn apply_file(&self, path: &Path) -> Result<Self, ConfigError> {
        let bad = |source| ConfigError::Param { path: path.display().to_string(), source };
        let sim = params::load_ros_params_file(path, "/gimbal_sim")?;
        let ctl = params::load_ros_params_file(path, "/gimbal_controller")?;
        let mut next = self.clone();
        next.plant = self.plant.with(&pick(&sim, &["plant."], &[])).map_err(bad)?;
        next.controller =
            self.controller.with(&pick(&ctl, &["fsmc.", "pi."], &["controller", "effort_limit_nm"])).map_err(bad)?;
        next.protocol.feedforward = self.protocol.feedforward.with(&pick(&ctl, &["feedforward."], &[])).map_err(bad)?;
        if let Some(v) = ctl.get("rate_hz") {
            let hz = params::as_f64("rate_hz", v).map_err(bad)?;
            params::require_positive("rate_hz", hz).map_err(bad)?;
            next.protocol.control_rate_hz = hz;
        }
        if let Some(v) = sim.get("physics_substeps") {
            let n = params::as_i64("physics_substeps", v).map_err(bad)?;
            next.protocol.physics_substeps = u32::try_from(n)
                .ok()
                .filter(|&n| n >= 1)
                .ok_or_else(|| bad(ParamError::invalid("physics_substeps", n, "must be an integer >= 1")))?;
        }
        Ok(next)
    }
}
