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

mod error;
mod slot;
mod spelled;
pub mod table;
mod value;
#[cfg(feature = "std")]
pub mod yaml;

pub use error::{
    ParamError, require_finite, require_non_negative, require_non_negative_all, require_positive, require_positive_all,
};
pub use slot::{NamedIndex, Slot};
pub use spelled::UnknownVariant;
pub use table::{Field, Meta, Rule, Table, markdown, splice};
pub use value::{
    ParamValue, as_bool, as_f64, as_f64_array, as_f64_vec, as_i64, as_i64_array, as_string, as_string_array,
};

#[cfg(feature = "std")]
pub use yaml::{
    ParamFileError, ParamsDocument, list_nodes_in_params_yaml, load_ros_params_file, load_ros_params_files,
    node_pattern_matches, parse_param_literal, parse_ros_params_yaml,
};

use alloc::collections::BTreeMap;
use alloc::collections::btree_map;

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
mod tests;
