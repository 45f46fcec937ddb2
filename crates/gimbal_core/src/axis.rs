//! The three frames of the gimbal, named as the paper's experiment names
//! them.

#[allow(unused_imports)]
use crate::prelude::*;

use crate::params::{self, ParamError, ParamValue, Slot};

crate::spelled_enum! {
/// The frame that tracks the command in one experiment.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Axis("axis") {
    /// Azimuth frame: payload z.
    Azimuth => "azimuth",
    /// Pitch frame: payload y.
    Pitch => "pitch",
    /// Roll frame: payload x.
    Roll => "roll",
}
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
}

/// An optional axis is spelled `none` or an axis name.
impl Slot for Option<Axis> {
    fn get(&self) -> ParamValue {
        ParamValue::String(self.map_or("none", Axis::as_str).into())
    }
    fn set(&mut self, name: &str, v: &ParamValue) -> Result<(), ParamError> {
        let t = params::as_string(name, v)?;
        *self =
            if t == "none" {
                None
            } else {
                Some(t.parse().map_err(|r: crate::params::UnknownVariant| {
                    ParamError::invalid(name, &t, format!("{r} or none"))
                })?)
            };
        Ok(())
    }
}
