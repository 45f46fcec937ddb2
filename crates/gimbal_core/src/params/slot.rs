//! Where a parameter's value lives: [`Slot`], its impls for the stored
//! types (numbers, arrays, a 3×3 matrix, strings) and [`NamedIndex`].

#[allow(unused_imports)]
use crate::prelude::*;

use crate::params::{ParamError, ParamValue};

/// A value a parameter can live in: converts to and from [`ParamValue`].
pub trait Slot {
    /// The current value.
    fn get(&self) -> ParamValue;
    /// Stores `v` (type conversion only; ranges are the [`Rule`](crate::params::Rule)'s).
    ///
    /// # Errors
    /// [`ParamError::WrongType`], [`ParamError::WrongLength`], or
    /// [`ParamError::Invalid`] for a choice that does not exist.
    fn set(&mut self, name: &str, v: &ParamValue) -> Result<(), ParamError>;
}

impl<T: Slot + ?Sized> Slot for &mut T {
    fn get(&self) -> ParamValue {
        (**self).get()
    }
    fn set(&mut self, name: &str, v: &ParamValue) -> Result<(), ParamError> {
        (**self).set(name, v)
    }
}

impl Slot for f64 {
    fn get(&self) -> ParamValue {
        ParamValue::Double(*self)
    }
    fn set(&mut self, name: &str, v: &ParamValue) -> Result<(), ParamError> {
        *self = crate::params::as_f64(name, v)?;
        Ok(())
    }
}

impl<const N: usize> Slot for [f64; N] {
    fn get(&self) -> ParamValue {
        ParamValue::DoubleArray(self.to_vec())
    }
    fn set(&mut self, name: &str, v: &ParamValue) -> Result<(), ParamError> {
        *self = crate::params::as_f64_array(name, v)?;
        Ok(())
    }
}

/// A 3×3 matrix is 9 values, row-major.
impl Slot for [[f64; 3]; 3] {
    fn get(&self) -> ParamValue {
        ParamValue::DoubleArray(self.iter().flatten().copied().collect())
    }
    fn set(&mut self, name: &str, v: &ParamValue) -> Result<(), ParamError> {
        let a: [f64; 9] = crate::params::as_f64_array(name, v)?;
        *self = [[a[0], a[1], a[2]], [a[3], a[4], a[5]], [a[6], a[7], a[8]]];
        Ok(())
    }
}

impl Slot for i64 {
    fn get(&self) -> ParamValue {
        ParamValue::Integer(*self)
    }
    fn set(&mut self, name: &str, v: &ParamValue) -> Result<(), ParamError> {
        *self = crate::params::as_i64(name, v)?;
        Ok(())
    }
}

impl<const N: usize> Slot for [i64; N] {
    fn get(&self) -> ParamValue {
        ParamValue::IntegerArray(self.to_vec())
    }
    fn set(&mut self, name: &str, v: &ParamValue) -> Result<(), ParamError> {
        *self = crate::params::as_i64_array(name, v)?;
        Ok(())
    }
}

impl Slot for u32 {
    fn get(&self) -> ParamValue {
        ParamValue::Integer(i64::from(*self))
    }
    fn set(&mut self, name: &str, v: &ParamValue) -> Result<(), ParamError> {
        let i = crate::params::as_i64(name, v)?;
        *self = u32::try_from(i).map_err(|_| ParamError::invalid(name, i, "must be in 0..=4294967295"))?;
        Ok(())
    }
}

impl Slot for bool {
    fn get(&self) -> ParamValue {
        ParamValue::Bool(*self)
    }
    fn set(&mut self, name: &str, v: &ParamValue) -> Result<(), ParamError> {
        *self = crate::params::as_bool(name, v)?;
        Ok(())
    }
}

impl Slot for String {
    fn get(&self) -> ParamValue {
        ParamValue::String(self.clone())
    }
    fn set(&mut self, name: &str, v: &ParamValue) -> Result<(), ParamError> {
        *self = crate::params::as_string(name, v)?;
        Ok(())
    }
}

impl<const N: usize> Slot for [String; N] {
    fn get(&self) -> ParamValue {
        ParamValue::StringArray(self.to_vec())
    }
    fn set(&mut self, name: &str, v: &ParamValue) -> Result<(), ParamError> {
        let got = crate::params::as_string_array(name, v)?;
        let len = got.len();
        *self = <[String; N]>::try_from(got).map_err(|_| ParamError::WrongLength {
            name: name.to_owned(),
            expected: N,
            got: len,
        })?;
        Ok(())
    }
}

/// An optional index spelled by name: `none` or one of `names` (e.g. a
/// joint: `none | azimuth | roll | pitch`).
#[derive(Debug)]
pub struct NamedIndex<'a> {
    /// The index, `None` for `none`.
    pub index: &'a mut Option<usize>,
    /// The spelling of each index.
    pub names: &'static [&'static str],
}

impl Slot for NamedIndex<'_> {
    fn get(&self) -> ParamValue {
        ParamValue::String(self.index.and_then(|i| self.names.get(i)).copied().unwrap_or("none").into())
    }
    fn set(&mut self, name: &str, v: &ParamValue) -> Result<(), ParamError> {
        let s = crate::params::as_string(name, v)?;
        *self.index = match s.as_str() {
            "none" => None,
            other => Some(
                self.names
                    .iter()
                    .position(|n| *n == other)
                    .ok_or_else(|| ParamError::invalid(name, &s, format!("valid: none, {}", self.names.join(", "))))?,
            ),
        };
        Ok(())
    }
}
