//! Typed parameters: values, errors, the [`Parameters`] trait every component
//! table implements, flattened [`ParamSet`]s, and the ROS 2 parameter YAML
//! reader ([`yaml`]).
//!
//! This is pure core: no `ros2_client`, no clock. Only [`load_ros_params_file`]
//! and [`ParamsDocument::load`] touch the filesystem (to read a file the user
//! named).
//!
//! Names are dotted (`fsmc.c`, `plant.inertia_pitch_kg_m2`), exactly as
//! `ros2 param list` shows them and as nested YAML maps flatten.
//!
//! ```
//! use gimbal_core::params::{ParamSet, ParamValue, as_f64, as_f64_array};
//!
//! let mut set = ParamSet::new();
//! // ROS users type `500` for 500.0: an integer is accepted for a double.
//! set.insert("rate_hz", ParamValue::Integer(500));
//! set.insert("fsmc.c", ParamValue::DoubleArray(vec![10.0, 10.0, 10.0]));
//! assert_eq!(as_f64("rate_hz", set.get("rate_hz").unwrap()).unwrap(), 500.0);
//! let c: [f64; 3] = as_f64_array("fsmc.c", set.get("fsmc.c").unwrap()).unwrap();
//! assert_eq!(c, [10.0; 3]);
//! ```

#[allow(unused_imports)]
use crate::prelude::*;

pub mod table;
#[cfg(feature = "std")]
pub mod yaml;

pub use table::{Field, Meta, NamedIndex, Rule, Slot, Table, UnknownVariant, markdown, splice};

#[cfg(feature = "std")]
pub use yaml::{
    ParamFileError, ParamsDocument, list_nodes_in_params_yaml, load_ros_params_file, load_ros_params_files,
    node_pattern_matches, parse_param_literal, parse_ros_params_yaml,
};

use alloc::collections::BTreeMap;
use alloc::collections::btree_map;
use core::fmt::{self, Display};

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

/// One parameter as listed/declared: name (dotted), current value, and what
/// its table says about it ([`Meta`]: unit, rule, read-only, description).
#[derive(Debug, Clone, PartialEq)]
pub struct ParamDescriptor {
    /// Dotted name, e.g. `fsmc.eta`.
    pub name: String,
    /// Current value (its type is the parameter's declared type).
    pub value: ParamValue,
    /// Unit, rule, read-only flag and description.
    pub meta: Meta,
}

impl ParamDescriptor {
    /// Settable only at start-up (file or `-p`), not by `ros2 param set`.
    #[must_use]
    pub fn read_only(&self) -> bool {
        self.meta.read_only
    }

    /// One line for humans: description, unit and rule
    /// (`"switching gain; N·m; > 0"`).
    #[must_use]
    pub fn summary(&self) -> String {
        let mut s = self.meta.description.to_owned();
        for part in [self.meta.unit.to_owned(), self.meta.rule.text()] {
            if !part.is_empty() {
                s.push_str("; ");
                s.push_str(&part);
            }
        }
        s
    }
}

/// A typed parameter table (`PlantParams`, `FsmcParams`, …): every
/// [`Table`] is one.
///
/// `set_one` only checks the type and stores; `validate` checks ranges and
/// consistency of the whole table; `with` combines both all-or-nothing, which
/// is what the ROS parameter service and the start-up path use.
pub trait Parameters: Clone {
    /// Every parameter with its current value.
    fn describe(&self) -> Vec<ParamDescriptor>;

    /// Sets one parameter by dotted name (type conversion only, no range
    /// check).
    ///
    /// # Errors
    /// [`ParamError::Unknown`] if `name` is not in this table,
    /// [`ParamError::WrongType`]/[`ParamError::WrongLength`] for a bad value.
    fn set_one(&mut self, name: &str, value: &ParamValue) -> Result<(), ParamError>;

    /// Checks the whole table.
    ///
    /// # Errors
    /// The first violated rule, naming the parameter and its value.
    fn validate(&self) -> Result<(), ParamError>;

    /// Applies all of `set` to a copy, validates, and returns the copy: all or
    /// nothing (`self` is never modified).
    ///
    /// # Errors
    /// The first error from [`Parameters::set_one`] (in name order) or from
    /// [`Parameters::validate`].
    fn with(&self, set: &ParamSet) -> Result<Self, ParamError> {
        let mut copy = self.clone();
        for (name, value) in set.iter() {
            copy.set_one(name, value)?;
        }
        copy.validate()?;
        Ok(copy)
    }

    /// The current value of one parameter, if it exists.
    fn get(&self, name: &str) -> Option<ParamValue> {
        self.describe().into_iter().find(|d| d.name == name).map(|d| d.value)
    }

    /// Whether `name` is a start-up-only parameter of this table.
    fn is_read_only(&self, name: &str) -> bool {
        self.describe().iter().any(|d| d.name == name && d.meta.read_only)
    }

    /// All current values as a [`ParamSet`].
    fn to_param_set(&self) -> ParamSet {
        self.describe().into_iter().map(|d| (d.name, d.value)).collect()
    }
}

/// Flattened parameters (dotted names → values), ordered by name; later
/// inserts win.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ParamSet {
    values: BTreeMap<String, ParamValue>,
}

impl ParamSet {
    /// An empty set.
    #[must_use]
    pub fn new() -> Self {
        Self::default()
    }

    /// Inserts or replaces; returns the previous value.
    pub fn insert(&mut self, name: impl Into<String>, value: ParamValue) -> Option<ParamValue> {
        self.values.insert(name.into(), value)
    }

    /// The value of `name`, if present.
    #[must_use]
    pub fn get(&self, name: &str) -> Option<&ParamValue> {
        self.values.get(name)
    }

    /// `true` if `name` is present.
    #[must_use]
    pub fn contains(&self, name: &str) -> bool {
        self.values.contains_key(name)
    }

    /// Removes and returns the value of `name`.
    pub fn remove(&mut self, name: &str) -> Option<ParamValue> {
        self.values.remove(name)
    }

    /// Entries in name order.
    pub fn iter(&self) -> impl Iterator<Item = (&str, &ParamValue)> {
        self.values.iter().map(|(k, v)| (k.as_str(), v))
    }

    /// Names in order.
    pub fn names(&self) -> impl Iterator<Item = &str> {
        self.values.keys().map(String::as_str)
    }

    /// Number of entries.
    #[must_use]
    pub fn len(&self) -> usize {
        self.values.len()
    }

    /// `true` if there are no entries.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.values.is_empty()
    }

    /// Inserts every entry of `other`; `other` wins on equal names.
    pub fn merge(&mut self, other: ParamSet) {
        self.values.extend(other.values);
    }

    /// Entries whose name starts with `prefix.`, with the prefix stripped
    /// (prefix `"plant"`: `plant.inertia_pitch_kg_m2` → `inertia_a_kg_m2`).
    #[must_use]
    pub fn with_prefix(&self, prefix: &str) -> ParamSet {
        let dotted = format!("{prefix}.");
        self.values
            .iter()
            .filter_map(|(k, v)| {
                k.strip_prefix(&dotted).filter(|rest| !rest.is_empty()).map(|rest| (rest.to_owned(), v.clone()))
            })
            .collect()
    }

    /// Every entry with `prefix.` prepended (the inverse of
    /// [`ParamSet::with_prefix`]).
    #[must_use]
    pub fn prefixed(&self, prefix: &str) -> ParamSet {
        self.values.iter().map(|(k, v)| (format!("{prefix}.{k}"), v.clone())).collect()
    }
}

impl FromIterator<(String, ParamValue)> for ParamSet {
    fn from_iter<T: IntoIterator<Item = (String, ParamValue)>>(iter: T) -> Self {
        Self { values: iter.into_iter().collect() }
    }
}

impl Extend<(String, ParamValue)> for ParamSet {
    fn extend<T: IntoIterator<Item = (String, ParamValue)>>(&mut self, iter: T) {
        self.values.extend(iter);
    }
}

impl IntoIterator for ParamSet {
    type Item = (String, ParamValue);
    type IntoIter = btree_map::IntoIter<String, ParamValue>;
    fn into_iter(self) -> Self::IntoIter {
        self.values.into_iter()
    }
}

impl<'a> IntoIterator for &'a ParamSet {
    type Item = (&'a String, &'a ParamValue);
    type IntoIter = btree_map::Iter<'a, String, ParamValue>;
    fn into_iter(self) -> Self::IntoIter {
        self.values.iter()
    }
}

/// Other values worth trying for a parameter currently at `v`, for tests
/// that walk every parameter: scaled, shifted and typical values of the
/// same type, arrays changed as a whole and in their first element,
/// strings from `words`. Which of them are valid is for the table's
/// `validate` to say.
#[doc(hidden)]
#[must_use]
pub fn candidate_values(v: &ParamValue, words: &[&str]) -> Vec<ParamValue> {
    let scalars = |x: f64| -> Vec<f64> {
        let mut c = vec![x * 0.5, x * 2.0, x + 0.3, x - 0.3, 0.3, 0.15, 1.0, 0.05, 0.02, -0.3, 3.0];
        if x.abs() >= 1e8 {
            c.extend([0.3_f64.copysign(x), 0.5_f64.copysign(x)]);
        }
        c.retain(|y| y != &x);
        c
    };
    match v {
        ParamValue::Bool(b) => vec![ParamValue::Bool(!b)],
        ParamValue::Integer(i) => {
            [i + 1, i - 1, i * 2, 0, 1, 2, -1].into_iter().filter(|j| j != i).map(ParamValue::Integer).collect()
        }
        ParamValue::Double(x) => scalars(*x).into_iter().map(ParamValue::Double).collect(),
        ParamValue::String(s) => words.iter().filter(|w| *w != s).map(|w| ParamValue::String((*w).into())).collect(),
        ParamValue::DoubleArray(a) => {
            let mut out = Vec::new();
            for k in 0..11 {
                let whole: Vec<f64> = a.iter().map(|x| scalars(*x).get(k).copied().unwrap_or(*x)).collect();
                out.push(ParamValue::DoubleArray(whole));
                let mut first = a.clone();
                if let (Some(f), Some(c)) = (first.first_mut(), a.first().and_then(|x| scalars(*x).get(k).copied())) {
                    *f = c;
                }
                out.push(ParamValue::DoubleArray(first));
            }
            out
        }
        ParamValue::IntegerArray(a) => vec![ParamValue::IntegerArray(a.iter().map(|i| i + 1).collect())],
        ParamValue::BoolArray(a) => vec![ParamValue::BoolArray(a.iter().map(|b| !b).collect())],
        ParamValue::StringArray(a) => vec![ParamValue::StringArray(a.iter().rev().cloned().collect())],
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn integer_is_accepted_for_double() {
        assert_eq!(as_f64("rate_hz", &ParamValue::Integer(500)), Ok(500.0));
    }

    #[test]
    fn integer_array_is_accepted_for_double_array() {
        let v = ParamValue::IntegerArray(vec![1, 2, 3]);
        assert_eq!(as_f64_array::<3>("fsmc.c", &v), Ok([1.0, 2.0, 3.0]));
        assert_eq!(as_f64_vec("fsmc.c", &v), Ok(vec![1.0, 2.0, 3.0]));
    }

    #[test]
    fn wrong_type_names_parameter_and_value() {
        let err = as_f64("rate_hz", &ParamValue::String("fast".into())).unwrap_err();
        assert_eq!(err.to_string(), "parameter 'rate_hz': expected double, got string \"fast\"");
    }

    #[test]
    fn wrong_length_names_parameter_and_lengths() {
        let err = as_f64_array::<3>("fsmc.c", &ParamValue::DoubleArray(vec![1.0, 2.0])).unwrap_err();
        assert_eq!(err, ParamError::WrongLength { name: "fsmc.c".into(), expected: 3, got: 2 });
        assert_eq!(err.to_string(), "parameter 'fsmc.c': expected 3 values, got 2");
    }

    #[test]
    fn double_is_not_accepted_for_integer() {
        assert!(matches!(
            as_i64("seed", &ParamValue::Double(1.0)),
            Err(ParamError::WrongType { expected: "integer", .. })
        ));
    }

    #[test]
    fn scalar_extractors_check_type() {
        assert_eq!(as_bool("b", &ParamValue::Bool(true)), Ok(true));
        assert!(as_bool("b", &ParamValue::Integer(1)).is_err());
        assert_eq!(as_string("s", &ParamValue::from("x")), Ok("x".to_owned()));
        assert!(as_string("s", &ParamValue::StringArray(vec![])).is_err());
        assert_eq!(as_string_array("j", &ParamValue::StringArray(vec!["a".into()])), Ok(vec!["a".to_owned()]));
        assert!(as_string_array("j", &ParamValue::from("a")).is_err());
    }

    #[test]
    fn nan_passes_extraction_but_require_finite_fails_with_name() {
        let x = as_f64("fsmc.eta", &ParamValue::Double(f64::NAN)).unwrap();
        assert!(x.is_nan());
        let err = require_finite("fsmc.eta", x).unwrap_err();
        assert_eq!(err.to_string(), "parameter 'fsmc.eta' = NaN: must be finite");
    }

    #[test]
    fn require_positive_rejects_zero_and_infinity() {
        assert!(require_positive("a", 1e-9).is_ok());
        assert!(require_positive("a", 0.0).is_err());
        assert!(require_positive("a", f64::INFINITY).is_err());
        assert!(require_non_negative("a", 0.0).is_ok());
        assert!(require_non_negative("a", -1e-9).is_err());
        assert!(require_non_negative("a", f64::NAN).is_err());
    }

    #[test]
    fn array_checks_name_the_element() {
        let err = require_positive_all("fsmc.c", &[10.0, -1.0, 10.0]).unwrap_err();
        assert_eq!(err.name(), "fsmc.c[1]");
        assert_eq!(err.to_string(), "parameter 'fsmc.c[1]' = -1.0: must be finite and > 0");
        let err = require_non_negative_all("g", &[0.0, 0.0, f64::NAN]).unwrap_err();
        assert_eq!(err.name(), "g[2]");
    }

    #[test]
    fn display_formats_values() {
        assert_eq!(ParamValue::Double(1.5).to_string(), "1.5");
        assert_eq!(ParamValue::Double(2.0).to_string(), "2.0");
        assert_eq!(ParamValue::DoubleArray(vec![1.0, 2.0]).to_string(), "[1.0, 2.0]");
        assert_eq!(ParamValue::from("text").to_string(), "\"text\"");
        assert_eq!(ParamValue::StringArray(vec!["a".into(), "b".into()]).to_string(), "[\"a\", \"b\"]");
        assert_eq!(ParamValue::BoolArray(vec![true]).to_string(), "[true]");
        assert_eq!(ParamValue::IntegerArray(vec![]).to_string(), "[]");
    }

    #[test]
    fn type_names() {
        assert_eq!(ParamValue::Bool(true).type_name(), "bool");
        assert_eq!(ParamValue::IntegerArray(vec![]).type_name(), "integer array");
        assert_eq!(ParamValue::StringArray(vec![]).type_name(), "string array");
    }

    #[test]
    fn error_with_prefix_rewrites_name() {
        let e = ParamError::Unknown { name: "c".into() }.with_prefix("fsmc");
        assert_eq!(e.to_string(), "unknown parameter 'fsmc.c'");
    }

    #[test]
    fn set_with_prefix_strips_and_filters() {
        let mut set = ParamSet::new();
        set.insert("plant.j_a", ParamValue::Double(1.0));
        set.insert("plantx.j", ParamValue::Double(2.0));
        set.insert("plant", ParamValue::Double(3.0));
        set.insert("rate_hz", ParamValue::Double(4.0));
        let sub = set.with_prefix("plant");
        assert_eq!(sub.len(), 1);
        assert_eq!(sub.get("j_a"), Some(&ParamValue::Double(1.0)));
        assert_eq!(sub.prefixed("plant").get("plant.j_a"), Some(&ParamValue::Double(1.0)));
    }

    #[test]
    fn merge_other_wins() {
        let mut a: ParamSet = [("x".to_owned(), ParamValue::Integer(1))].into_iter().collect();
        let b: ParamSet =
            [("x".to_owned(), ParamValue::Integer(2)), ("y".to_owned(), ParamValue::Integer(3))].into_iter().collect();
        a.merge(b);
        assert_eq!(a.get("x"), Some(&ParamValue::Integer(2)));
        assert_eq!(a.len(), 2);
        assert_eq!(a.remove("y"), Some(ParamValue::Integer(3)));
        assert!(!a.contains("y"));
    }

    /// A two-parameter table: `gain` (> 0) and `limit` (>= gain).
    #[derive(Debug, Clone, PartialEq)]
    struct Toy {
        gain: f64,
        limit: f64,
    }

    impl Table for Toy {
        fn fields(&mut self) -> Vec<Field<'_>> {
            vec![
                Field::new("gain", &mut self.gain, "1", Rule::Positive, "gain"),
                Field::new("limit", &mut self.limit, "N·m", Rule::Finite, "limit, >= gain").read_only(),
            ]
        }
        fn check(&self) -> Result<(), ParamError> {
            if self.limit < self.gain {
                return Err(ParamError::invalid("limit", self.limit, "must be >= gain"));
            }
            Ok(())
        }
    }

    #[test]
    fn with_applies_all_and_validates() {
        let toy = Toy { gain: 1.0, limit: 2.0 };
        let mut set = ParamSet::new();
        set.insert("gain", ParamValue::Integer(3));
        set.insert("limit", ParamValue::Double(4.0));
        let new = toy.with(&set).unwrap();
        assert_eq!(new, Toy { gain: 3.0, limit: 4.0 });
    }

    #[test]
    fn with_is_all_or_nothing() {
        let toy = Toy { gain: 1.0, limit: 2.0 };
        // `gain` alone would be fine, but together with an unknown name the
        // whole set is refused and the original is untouched.
        let mut set = ParamSet::new();
        set.insert("gain", ParamValue::Double(1.5));
        set.insert("zzz", ParamValue::Double(1.0));
        assert_eq!(toy.with(&set), Err(ParamError::Unknown { name: "zzz".into() }));
        // Each value typed correctly, but the combination fails validation.
        let mut set = ParamSet::new();
        set.insert("gain", ParamValue::Double(5.0));
        assert!(matches!(toy.with(&set), Err(ParamError::Invalid { .. })));
        assert_eq!(toy, Toy { gain: 1.0, limit: 2.0 });
    }

    #[test]
    fn trait_defaults_get_and_to_param_set() {
        let toy = Toy { gain: 1.0, limit: 2.0 };
        assert_eq!(toy.get("limit"), Some(ParamValue::Double(2.0)));
        assert_eq!(toy.get("nope"), None);
        assert_eq!(toy.to_param_set().len(), 2);
    }

    #[test]
    fn descriptors_carry_the_table() {
        let d = Toy { gain: 1.0, limit: 2.0 }.describe();
        assert_eq!(d[1].name, "limit");
        assert!(d[1].read_only() && !d[0].read_only());
        assert_eq!(d[0].summary(), "gain; 1; > 0");
        assert!(Toy { gain: 1.0, limit: 2.0 }.is_read_only("limit"));
        let md = markdown(&Toy { gain: 1.0, limit: 2.0 });
        assert!(md.contains("| `gain` | double | `1.0` | 1 | > 0 | live | gain |"), "{md}");
        let doc = "a\n<!-- begin t -->\nold\n<!-- end t -->\nb";
        assert_eq!(splice(doc, "t", "new\n").unwrap(), "a\n<!-- begin t -->\nnew\n<!-- end t -->\nb");
        assert_eq!(splice(doc, "u", ""), None);
    }

    #[test]
    fn rules_name_the_element_and_value() {
        let e = Rule::Positive.check("c", &ParamValue::DoubleArray(vec![1.0, 0.0])).unwrap_err();
        assert_eq!(e.to_string(), "parameter 'c[1]' = 0.0: must be finite and > 0");
        let e = Rule::AboveUpTo(0.0, 20000.0).check("rate_hz", &ParamValue::Double(2e4 + 1.0)).unwrap_err();
        assert_eq!(e.to_string(), "parameter 'rate_hz' = 20001.0: must be finite and in (0, 20000]");
        assert!(Rule::Int(1, 99).check("p", &ParamValue::Integer(0)).is_err());
        assert!(Rule::Int(1, 99).check("p", &ParamValue::Integer(99)).is_ok());
        let names = ParamValue::StringArray(vec!["a".into(), "a".into()]);
        assert_eq!(Rule::Names.check("joints", &names).unwrap_err().name(), "joints[1]");
        assert_eq!(Rule::Positive.float_range(), Some((0.0, f64::MAX)));
        assert_eq!(Rule::Int(1, 5).integer_range(), Some((1, 5)));
    }
}
