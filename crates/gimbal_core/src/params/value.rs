//! Parameter values: the ROS 2 types this package uses and reading a
//! value as the type a component stores.

#[allow(unused_imports)]
use crate::prelude::*;

use core::fmt::{self, Display};

use crate::params::ParamError;

/// One parameter value, with the eight ROS 2 parameter types this package uses
/// (`rcl_interfaces/msg/ParameterType` minus byte arrays and "not set").
#[derive(Debug, Clone, PartialEq)]
pub enum ParamValue {
    /// `PARAMETER_BOOL`.
    Bool(bool),
    /// `PARAMETER_INTEGER` (64-bit signed).
    Integer(i64),
    /// `PARAMETER_DOUBLE`; may be non-finite (validators reject that, not
    /// extraction).
    Double(f64),
    /// `PARAMETER_STRING`.
    String(String),
    /// `PARAMETER_BOOL_ARRAY`.
    BoolArray(Vec<bool>),
    /// `PARAMETER_INTEGER_ARRAY`.
    IntegerArray(Vec<i64>),
    /// `PARAMETER_DOUBLE_ARRAY`.
    DoubleArray(Vec<f64>),
    /// `PARAMETER_STRING_ARRAY`.
    StringArray(Vec<String>),
}

impl ParamValue {
    /// The type's name as used in error messages: `"bool"`, `"integer"`,
    /// `"double"`, `"string"`, `"bool array"`, `"integer array"`,
    /// `"double array"`, `"string array"`.
    #[must_use]
    pub fn type_name(&self) -> &'static str {
        match self {
            Self::Bool(_) => "bool",
            Self::Integer(_) => "integer",
            Self::Double(_) => "double",
            Self::String(_) => "string",
            Self::BoolArray(_) => "bool array",
            Self::IntegerArray(_) => "integer array",
            Self::DoubleArray(_) => "double array",
            Self::StringArray(_) => "string array",
        }
    }

    /// `true` for the four array types.
    #[must_use]
    pub fn is_array(&self) -> bool {
        matches!(self, Self::BoolArray(_) | Self::IntegerArray(_) | Self::DoubleArray(_) | Self::StringArray(_))
    }

    /// `"<type> <value>"`, e.g. `string "fast"`: what a `WrongType` error
    /// reports as `got`.
    #[must_use]
    pub fn describe_for_error(&self) -> String {
        format!("{} {}", self.type_name(), self)
    }
}

/// Writes a double so that it always reads as a double (`1.0`, `0.5`, `NaN`,
/// `inf`).
fn fmt_f64(f: &mut fmt::Formatter<'_>, x: f64) -> fmt::Result {
    write!(f, "{x:?}")
}

fn fmt_list<T>(
    f: &mut fmt::Formatter<'_>,
    items: &[T],
    mut one: impl FnMut(&mut fmt::Formatter<'_>, &T) -> fmt::Result,
) -> fmt::Result {
    f.write_str("[")?;
    for (i, item) in items.iter().enumerate() {
        if i > 0 {
            f.write_str(", ")?;
        }
        one(f, item)?;
    }
    f.write_str("]")
}

impl Display for ParamValue {
    /// `true`, `500`, `1.5`, `"text"`, `[1.0, 2.0]`, `["a", "b"]`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Bool(b) => write!(f, "{b}"),
            Self::Integer(i) => write!(f, "{i}"),
            Self::Double(x) => fmt_f64(f, *x),
            Self::String(s) => write!(f, "{s:?}"),
            Self::BoolArray(v) => fmt_list(f, v, |f, b| write!(f, "{b}")),
            Self::IntegerArray(v) => fmt_list(f, v, |f, i| write!(f, "{i}")),
            Self::DoubleArray(v) => fmt_list(f, v, |f, x| fmt_f64(f, *x)),
            Self::StringArray(v) => fmt_list(f, v, |f, s| write!(f, "{s:?}")),
        }
    }
}

impl From<bool> for ParamValue {
    fn from(v: bool) -> Self {
        Self::Bool(v)
    }
}
impl From<i64> for ParamValue {
    fn from(v: i64) -> Self {
        Self::Integer(v)
    }
}
impl From<f64> for ParamValue {
    fn from(v: f64) -> Self {
        Self::Double(v)
    }
}
impl From<&str> for ParamValue {
    fn from(v: &str) -> Self {
        Self::String(v.to_owned())
    }
}
impl From<String> for ParamValue {
    fn from(v: String) -> Self {
        Self::String(v)
    }
}
impl From<Vec<bool>> for ParamValue {
    fn from(v: Vec<bool>) -> Self {
        Self::BoolArray(v)
    }
}
impl From<Vec<i64>> for ParamValue {
    fn from(v: Vec<i64>) -> Self {
        Self::IntegerArray(v)
    }
}
impl From<Vec<f64>> for ParamValue {
    fn from(v: Vec<f64>) -> Self {
        Self::DoubleArray(v)
    }
}
impl<const N: usize> From<[f64; N]> for ParamValue {
    fn from(v: [f64; N]) -> Self {
        Self::DoubleArray(v.to_vec())
    }
}
impl From<Vec<String>> for ParamValue {
    fn from(v: Vec<String>) -> Self {
        Self::StringArray(v)
    }
}

fn wrong_type(name: &str, expected: &'static str, v: &ParamValue) -> ParamError {
    ParamError::WrongType { name: name.to_owned(), expected, got: v.describe_for_error() }
}

/// A double; an `Integer` is accepted and converted (ROS users type `500` for
/// `500.0`). Non-finite values are returned: range checks are the caller's.
///
/// # Errors
/// [`ParamError::WrongType`] for any other type.
pub fn as_f64(name: &str, v: &ParamValue) -> Result<f64, ParamError> {
    match v {
        ParamValue::Double(x) => Ok(*x),
        // Precision loss only above 2^53, far outside any physical parameter.
        #[allow(clippy::cast_precision_loss)]
        ParamValue::Integer(i) => Ok(*i as f64),
        _ => Err(wrong_type(name, "double", v)),
    }
}

/// A double array of any length; an `IntegerArray` is accepted.
///
/// # Errors
/// [`ParamError::WrongType`] for any other type.
pub fn as_f64_vec(name: &str, v: &ParamValue) -> Result<Vec<f64>, ParamError> {
    match v {
        ParamValue::DoubleArray(xs) => Ok(xs.clone()),
        #[allow(clippy::cast_precision_loss)]
        ParamValue::IntegerArray(xs) => Ok(xs.iter().map(|&i| i as f64).collect()),
        _ => Err(wrong_type(name, "double array", v)),
    }
}

/// A double array of exactly `N` elements; an `IntegerArray` is accepted.
///
/// # Errors
/// [`ParamError::WrongType`] for a non-numeric-array value,
/// [`ParamError::WrongLength`] if the length is not `N`.
pub fn as_f64_array<const N: usize>(name: &str, v: &ParamValue) -> Result<[f64; N], ParamError> {
    let xs = as_f64_vec(name, v)?;
    <[f64; N]>::try_from(xs.as_slice()).map_err(|_| ParamError::WrongLength {
        name: name.to_owned(),
        expected: N,
        got: xs.len(),
    })
}

/// An integer (a double is not accepted: ROS does not convert either way for
/// integers).
///
/// # Errors
/// [`ParamError::WrongType`] for any other type.
pub fn as_i64(name: &str, v: &ParamValue) -> Result<i64, ParamError> {
    match v {
        ParamValue::Integer(i) => Ok(*i),
        _ => Err(wrong_type(name, "integer", v)),
    }
}

/// An integer array of `N` (doubles are not accepted, as for [`as_i64`]).
///
/// # Errors
/// [`ParamError::WrongType`] for any other type, [`ParamError::WrongLength`].
pub fn as_i64_array<const N: usize>(name: &str, v: &ParamValue) -> Result<[i64; N], ParamError> {
    let ParamValue::IntegerArray(xs) = v else { return Err(wrong_type(name, "integer array", v)) };
    <[i64; N]>::try_from(xs.as_slice()).map_err(|_| ParamError::WrongLength {
        name: name.to_owned(),
        expected: N,
        got: xs.len(),
    })
}

/// A bool.
///
/// # Errors
/// [`ParamError::WrongType`] for any other type.
pub fn as_bool(name: &str, v: &ParamValue) -> Result<bool, ParamError> {
    match v {
        ParamValue::Bool(b) => Ok(*b),
        _ => Err(wrong_type(name, "bool", v)),
    }
}

/// A string.
///
/// # Errors
/// [`ParamError::WrongType`] for any other type.
pub fn as_string(name: &str, v: &ParamValue) -> Result<String, ParamError> {
    match v {
        ParamValue::String(s) => Ok(s.clone()),
        _ => Err(wrong_type(name, "string", v)),
    }
}

/// A string array.
///
/// # Errors
/// [`ParamError::WrongType`] for any other type.
pub fn as_string_array(name: &str, v: &ParamValue) -> Result<Vec<String>, ParamError> {
    match v {
        ParamValue::StringArray(s) => Ok(s.clone()),
        _ => Err(wrong_type(name, "string array", v)),
    }
}
