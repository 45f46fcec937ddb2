//! Why a parameter was refused, and the range requirements components
//! check their values with.

#[allow(unused_imports)]
use crate::prelude::*;

use core::fmt::Display;

use crate::params::ParamValue;

/// Why a parameter (or a set of them) was refused. Every message names the
/// parameter; type and range errors also name the value.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ParamError {
    /// The value has the wrong type (`got` is type and value, e.g.
    /// `string "abc"`).
    #[error("parameter '{name}': expected {expected}, got {got}")]
    WrongType {
        /// Dotted parameter name.
        name: String,
        /// Expected type, e.g. `"double"`.
        expected: &'static str,
        /// Actual type and value.
        got: String,
    },
    /// An array has the wrong number of elements.
    #[error("parameter '{name}': expected {expected} values, got {got}")]
    WrongLength {
        /// Dotted parameter name.
        name: String,
        /// Required number of elements.
        expected: usize,
        /// Actual number of elements.
        got: usize,
    },
    /// The value has the right type but is out of range or inconsistent.
    #[error("parameter '{name}' = {value}: {reason}")]
    Invalid {
        /// Dotted parameter name, with an element index where one applies
        /// (`fsmc.c[1]`).
        name: String,
        /// The offending value as text.
        value: String,
        /// What is required, e.g. `"must be finite and > 0"`.
        reason: String,
    },
    /// No parameter of this name exists in the table.
    #[error("unknown parameter '{name}'")]
    Unknown {
        /// Dotted parameter name.
        name: String,
    },
    /// The parameter can only be given at start-up.
    #[error("parameter '{name}' is read-only")]
    ReadOnly {
        /// Dotted parameter name.
        name: String,
    },
}

impl ParamError {
    /// Builds [`ParamError::Invalid`] from any displayable value.
    #[must_use]
    pub fn invalid(name: &str, value: impl Display, reason: impl Into<String>) -> Self {
        Self::Invalid { name: name.to_owned(), value: value.to_string(), reason: reason.into() }
    }

    /// The parameter name the error is about.
    #[must_use]
    pub fn name(&self) -> &str {
        match self {
            Self::WrongType { name, .. }
            | Self::WrongLength { name, .. }
            | Self::Invalid { name, .. }
            | Self::Unknown { name }
            | Self::ReadOnly { name } => name,
        }
    }

    /// Prepends `prefix.` to the parameter name, for a table that delegates a
    /// sub-table (`"c"` from `FsmcParams` becomes `"fsmc.c"`).
    #[must_use]
    pub fn with_prefix(mut self, prefix: &str) -> Self {
        let name = match &mut self {
            Self::WrongType { name, .. }
            | Self::WrongLength { name, .. }
            | Self::Invalid { name, .. }
            | Self::Unknown { name }
            | Self::ReadOnly { name } => name,
        };
        if !prefix.is_empty() {
            *name = format!("{prefix}.{name}");
        }
        self
    }
}

/// Requires `x` to be finite.
///
/// # Errors
/// [`ParamError::Invalid`] naming `name` and `x`.
pub fn require_finite(name: &str, x: f64) -> Result<(), ParamError> {
    if x.is_finite() { Ok(()) } else { Err(ParamError::invalid(name, ParamValue::Double(x), "must be finite")) }
}

/// Requires `x` to be finite and `> 0`.
///
/// # Errors
/// [`ParamError::Invalid`] naming `name` and `x`.
pub fn require_positive(name: &str, x: f64) -> Result<(), ParamError> {
    if x.is_finite() && x > 0.0 {
        Ok(())
    } else {
        Err(ParamError::invalid(name, ParamValue::Double(x), "must be finite and > 0"))
    }
}

/// Requires `x` to be finite and `>= 0`.
///
/// # Errors
/// [`ParamError::Invalid`] naming `name` and `x`.
pub fn require_non_negative(name: &str, x: f64) -> Result<(), ParamError> {
    if x.is_finite() && x >= 0.0 {
        Ok(())
    } else {
        Err(ParamError::invalid(name, ParamValue::Double(x), "must be finite and >= 0"))
    }
}

/// [`require_positive`] for every element; the error names the element
/// (`fsmc.c[1]`).
///
/// # Errors
/// [`ParamError::Invalid`] for the first offending element.
pub fn require_positive_all(name: &str, xs: &[f64]) -> Result<(), ParamError> {
    xs.iter().enumerate().try_for_each(|(i, &x)| require_positive(&format!("{name}[{i}]"), x))
}

/// [`require_non_negative`] for every element; the error names the element
/// (`fsmc.gamma[4]`).
///
/// # Errors
/// [`ParamError::Invalid`] for the first offending element.
pub fn require_non_negative_all(name: &str, xs: &[f64]) -> Result<(), ParamError> {
    xs.iter().enumerate().try_for_each(|(i, &x)| require_non_negative(&format!("{name}[{i}]"), x))
}
