//! Declarative parameter tables: one entry per parameter, from which come
//! the type conversion, the validation (file, `-p` and live set share it),
//! the ROS 2 descriptors, the README tables and `--list-parameters`.
//!
//! A component lists its parameters once, with
//! [`param_table!`](crate::param_table): for each, the place in the struct,
//! the default, the dotted name, the unit, the [`Rule`] its value obeys, a
//! description and whether it is start-up only; the macro writes the
//! component's `Default` and its [`Table::fields`]. Rules that relate
//! several parameters go in [`Table::check`]. Every [`Table`] is a
//! [`Parameters`]. A hand-written [`Table`] looks like this:
//!
//! ```
//! use gimbal_core::params::{Field, ParamSet, ParamValue, Parameters, Rule, Table};
//!
//! #[derive(Debug, Clone, PartialEq)]
//! struct Motor { limit_nm: f64, poles: i64 }
//!
//! impl Table for Motor {
//!     fn fields(&mut self) -> Vec<Field<'_>> {
//!         vec![
//!             Field::new("limit_nm", &mut self.limit_nm, "N·m", Rule::Positive, "torque limit"),
//!             Field::new("poles", &mut self.poles, "", Rule::Int(2, 64), "pole count").read_only(),
//!         ]
//!     }
//! }
//!
//! let m = Motor { limit_nm: 1.0, poles: 14 };
//! let mut set = ParamSet::new();
//! set.insert("limit_nm", ParamValue::Integer(2)); // an integer for a double
//! assert_eq!(m.with(&set).unwrap().limit_nm, 2.0);
//! set.insert("limit_nm", ParamValue::Double(-1.0));
//! let e = m.with(&set).unwrap_err().to_string();
//! assert_eq!(e, "parameter 'limit_nm' = -1.0: must be finite and > 0");
//! ```

#[allow(unused_imports)]
use crate::prelude::*;

use core::fmt::Write as _;

use crate::params::{ParamError, ParamValue, Parameters, Slot};

/// The rule a parameter's value obeys; for arrays, every element obeys it
/// (errors name the element, `fsmc.c[1]`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Rule {
    /// No value rule (bools; choices, whose spelling is checked when set).
    None,
    /// Finite.
    Finite,
    /// Finite and > 0.
    Positive,
    /// Finite and ≥ 0.
    NonNegative,
    /// Finite and within [lo, hi].
    Within(f64, f64),
    /// Finite and within (lo, hi].
    AboveUpTo(f64, f64),
    /// An integer within lo..=hi.
    Int(i64, i64),
    /// Strings: each non-empty, no two equal.
    Names,
}

fn fmt_num(x: f64) -> String {
    if x == x.trunc() && x.abs() < 1e15 { format!("{x:.0}") } else { format!("{x}") }
}

impl Rule {
    /// The rule as text (`"> 0"`, `"in (0, 20000]"`), empty for
    /// [`Rule::None`].
    #[must_use]
    pub fn text(&self) -> String {
        match *self {
            Rule::None => String::new(),
            Rule::Finite => "finite".into(),
            Rule::Positive => "> 0".into(),
            Rule::NonNegative => ">= 0".into(),
            Rule::Within(lo, hi) => format!("in [{}, {}]", fmt_num(lo), fmt_num(hi)),
            Rule::AboveUpTo(lo, hi) => format!("in ({}, {}]", fmt_num(lo), fmt_num(hi)),
            Rule::Int(lo, hi) => format!("in {lo}..={hi}"),
            Rule::Names => "non-empty, unique".into(),
        }
    }

    /// The closed range rcl's `FloatingPointRange` can state (step 0), if
    /// the rule has one: `> 0` and `>= 0` give [0, f64::MAX] (the open end
    /// is in the constraints text).
    #[must_use]
    pub fn float_range(&self) -> Option<(f64, f64)> {
        match *self {
            Rule::Positive | Rule::NonNegative => Some((0.0, f64::MAX)),
            Rule::Within(lo, hi) | Rule::AboveUpTo(lo, hi) => Some((lo, hi)),
            _ => None,
        }
    }

    /// The range rcl's `IntegerRange` states (step 0), if any.
    #[must_use]
    pub fn integer_range(&self) -> Option<(i64, i64)> {
        match *self {
            Rule::Int(lo, hi) => Some((lo, hi)),
            _ => None,
        }
    }

    fn check_f64(&self, name: &str, x: f64) -> Result<(), ParamError> {
        let ok = match *self {
            Rule::None | Rule::Int(..) | Rule::Names => return Ok(()),
            Rule::Finite => x.is_finite(),
            Rule::Positive => x.is_finite() && x > 0.0,
            Rule::NonNegative => x.is_finite() && x >= 0.0,
            Rule::Within(lo, hi) => x.is_finite() && (lo..=hi).contains(&x),
            Rule::AboveUpTo(lo, hi) => x.is_finite() && x > lo && x <= hi,
        };
        if ok { Ok(()) } else { Err(ParamError::invalid(name, ParamValue::Double(x), self.reason())) }
    }

    fn reason(&self) -> String {
        match self {
            Rule::Finite => "must be finite".into(),
            Rule::Positive | Rule::NonNegative => format!("must be finite and {}", self.text()),
            Rule::Within(..) | Rule::AboveUpTo(..) => format!("must be finite and {}", self.text()),
            _ => format!("must be {}", self.text()),
        }
    }

    /// Checks `value` (the parameter `name`) against the rule.
    ///
    /// # Errors
    /// [`ParamError::Invalid`] naming the parameter (and element) and value.
    pub fn check(&self, name: &str, value: &ParamValue) -> Result<(), ParamError> {
        let at = |i: usize| format!("{name}[{i}]");
        match value {
            ParamValue::Double(x) => self.check_f64(name, *x),
            ParamValue::DoubleArray(xs) => xs.iter().enumerate().try_for_each(|(i, &x)| self.check_f64(&at(i), x)),
            ParamValue::Integer(i) => self.check_i64(name, *i),
            ParamValue::IntegerArray(v) => v.iter().enumerate().try_for_each(|(i, &x)| self.check_i64(&at(i), x)),
            ParamValue::StringArray(v) if *self == Rule::Names => {
                for (i, s) in v.iter().enumerate() {
                    if s.is_empty() {
                        return Err(ParamError::invalid(&at(i), "\"\"", "must not be empty"));
                    }
                    if v[..i].contains(s) {
                        return Err(ParamError::invalid(&at(i), s, "duplicate name"));
                    }
                }
                Ok(())
            }
            _ => Ok(()),
        }
    }

    fn check_i64(&self, name: &str, x: i64) -> Result<(), ParamError> {
        match *self {
            Rule::Int(lo, hi) if !(lo..=hi).contains(&x) => Err(ParamError::invalid(name, x, self.reason())),
            _ => Ok(()),
        }
    }
}

/// What the table says about one parameter, besides its value.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Meta {
    /// Dotted name, e.g. `fsmc.c`.
    pub name: &'static str,
    /// SI unit (`"N·m"`, `"rad/s"`), `"1"` for a dimensionless number,
    /// empty for bools, strings and choices.
    pub unit: &'static str,
    /// The rule its value obeys.
    pub rule: Rule,
    /// Settable only at start-up (file or `-p`).
    pub read_only: bool,
    /// One line saying what it is (without unit and range: those are
    /// [`Meta::unit`] and [`Meta::rule`]).
    pub description: &'static str,
}

/// One parameter of a table: what it is ([`Meta`]) and where it lives.
pub struct Field<'a> {
    /// Name, unit, rule, read-only flag, description.
    pub meta: Meta,
    /// The value's place in the component.
    pub slot: Box<dyn Slot + 'a>,
}

impl<'a> Field<'a> {
    /// A live parameter stored in `slot`.
    #[must_use]
    pub fn new(
        name: &'static str,
        slot: impl Slot + 'a,
        unit: &'static str,
        rule: Rule,
        description: &'static str,
    ) -> Self {
        Self { meta: Meta { name, unit, rule, read_only: false, description }, slot: Box::new(slot) }
    }

    /// Marks the parameter start-up only.
    #[must_use]
    pub fn read_only(mut self) -> Self {
        self.meta.read_only = true;
        self
    }
}

/// A component's parameters, declared once.
pub trait Table: Clone {
    /// Every parameter: its [`Meta`] and its place in `self`. Sub-tables
    /// are included by extending with their fields.
    fn fields(&mut self) -> Vec<Field<'_>>;

    /// Rules across parameters, checked after every parameter's own
    /// [`Rule`]; a table that includes sub-tables calls theirs.
    ///
    /// # Errors
    /// The first violated rule, naming the parameter and its value.
    fn check(&self) -> Result<(), ParamError> {
        Ok(())
    }
}

impl<T: Table> Parameters for T {
    fn describe(&self) -> Vec<crate::params::ParamDescriptor> {
        self.clone()
            .fields()
            .into_iter()
            .map(|f| crate::params::ParamDescriptor { value: f.slot.get(), meta: f.meta, name: f.meta.name.to_owned() })
            .collect()
    }

    fn set_one(&mut self, name: &str, value: &ParamValue) -> Result<(), ParamError> {
        match self.fields().into_iter().find(|f| f.meta.name == name) {
            Some(mut f) => f.slot.set(name, value),
            None => Err(ParamError::Unknown { name: name.to_owned() }),
        }
    }

    fn validate(&self) -> Result<(), ParamError> {
        for f in self.clone().fields() {
            f.meta.rule.check(f.meta.name, &f.slot.get())?;
        }
        self.check()
    }

    fn get(&self, name: &str) -> Option<ParamValue> {
        self.clone().fields().into_iter().find(|f| f.meta.name == name).map(|f| f.slot.get())
    }

    fn is_read_only(&self, name: &str) -> bool {
        self.clone().fields().iter().any(|f| f.meta.name == name && f.meta.read_only)
    }
}

fn md_cell(s: &str) -> String {
    s.replace('|', "\\|")
}

/// The table as Markdown (what README's parameter tables are): one row per
/// parameter with type, default (the values of `defaults`), unit, rule,
/// whether it is live, and the description.
#[must_use]
pub fn markdown<T: Parameters>(defaults: &T) -> String {
    let mut out = String::from(
        "| parameter | type | default | unit | range | set | description |\n| --- | --- | --- | --- | --- | --- | --- |\n",
    );
    for d in defaults.describe() {
        let unit = if d.meta.unit.is_empty() { "–" } else { d.meta.unit };
        let rule = d.meta.rule.text();
        let rule = if rule.is_empty() { "–".to_owned() } else { rule };
        let set = if d.meta.read_only { "start-up" } else { "live" };
        let _ = writeln!(
            out,
            "| `{}` | {} | `{}` | {} | {} | {} | {} |",
            d.name,
            d.value.type_name(),
            md_cell(&d.value.to_string()),
            md_cell(unit),
            md_cell(&rule),
            set,
            md_cell(d.meta.description)
        );
    }
    out
}

/// Replaces the text between `<!-- begin {marker} -->` and
/// `<!-- end {marker} -->` in `doc` with `body` (for regenerating README).
/// `None` if the markers are missing.
#[must_use]
pub fn splice(doc: &str, marker: &str, body: &str) -> Option<String> {
    let (begin, end) = (format!("<!-- begin {marker} -->\n"), format!("<!-- end {marker} -->"));
    let b = doc.find(&begin)? + begin.len();
    let e = b + doc[b..].find(&end)?;
    Some(format!("{}{}{}", &doc[..b], body, &doc[e..]))
}

/// Declares a component's parameters once: for each field its default and
/// its [`Meta`] (name, unit, [`Rule`], description, `read_only`), or
/// `table` for a field that is itself a [`Table`] (its default is the
/// given expression, else its `Default`). From that one list come the
/// component's `Default` and its [`Table`] impl, whose parameters are in
/// the order listed; `check = path` names the cross-parameter rules
/// ([`Table::check`]), which call the sub-tables' own.
///
/// A field stored in another shape than its parameter's value (an
/// `Option<usize>` spelled by name, say) ends its entry with
/// `slot = f`, `f` turning `&mut` the field into its [`Slot`].
///
/// ```
/// use gimbal_core::params::{NamedIndex, ParamSet, ParamValue, Parameters, Rule, Table};
///
/// #[derive(Debug, Clone, PartialEq)]
/// struct Motor {
///     /// Torque limit, N·m.
///     limit_nm: f64,
///     /// Pole count.
///     poles: i64,
/// }
///
/// gimbal_core::param_table! {
///     Motor {
///         limit_nm = 1.0 => ("limit_nm", "N·m", Rule::Positive, "torque limit"),
///         poles = 14 => ("poles", "", Rule::Int(2, 64), "pole count", read_only),
///     }
/// }
///
/// assert_eq!(Motor::default(), Motor { limit_nm: 1.0, poles: 14 });
/// let mut set = ParamSet::new();
/// set.insert("limit_nm", ParamValue::Double(-1.0));
/// let e = Motor::default().with(&set).unwrap_err().to_string();
/// assert_eq!(e, "parameter 'limit_nm' = -1.0: must be finite and > 0");
/// assert!(Motor::default().is_read_only("poles"));
///
/// /// Two motors and which of them is off.
/// #[derive(Debug, Clone, PartialEq)]
/// struct Drive {
///     /// The motors' settings.
///     motor: Motor,
///     /// The motor switched off (0 left, 1 right), if any.
///     off: Option<usize>,
/// }
///
/// fn off_slot(i: &mut Option<usize>) -> NamedIndex<'_> {
///     NamedIndex { index: i, names: &["left", "right"] }
/// }
///
/// gimbal_core::param_table! {
///     Drive {
///         motor = Motor { poles: 12, ..Motor::default() } => table,
///         off = None => ("off", "", Rule::None, "motor off: none | left | right", slot = off_slot),
///     }
///     check = Drive::check_rules;
/// }
///
/// impl Drive {
///     fn check_rules(&self) -> Result<(), gimbal_core::params::ParamError> {
///         Table::check(&self.motor)
///     }
/// }
///
/// let d = Drive::default();
/// assert_eq!(d.motor.poles, 12);
/// let names: Vec<_> = d.describe().into_iter().map(|p| p.name).collect();
/// assert_eq!(names, ["limit_nm", "poles", "off"]);
/// assert_eq!(d.get("off"), Some(ParamValue::String("none".into())));
/// let mut set = ParamSet::new();
/// set.insert("off", ParamValue::String("right".into()));
/// assert_eq!(d.with(&set).unwrap().off, Some(1));
/// ```
#[macro_export]
macro_rules! param_table {
    (
        $ty:ident {
            $( $field:ident $(= $default:expr)? => $what:tt ),* $(,)?
        }
        $(check = $check:path;)?
    ) => {
        impl ::core::default::Default for $ty {
            fn default() -> Self {
                Self { $( $field: $crate::__param_default!($($default)?), )* }
            }
        }

        impl $crate::params::Table for $ty {
            #[allow(clippy::vec_init_then_push)]
            fn fields(&mut self) -> $crate::alloc::vec::Vec<$crate::params::Field<'_>> {
                let mut v = $crate::alloc::vec::Vec::new();
                $( $crate::__param_field!(v, self.$field, $what); )*
                v
            }
            $(
                fn check(&self) -> ::core::result::Result<(), $crate::params::ParamError> {
                    $check(self)
                }
            )?
        }
    };
}

#[doc(hidden)]
#[macro_export]
macro_rules! __param_default {
    () => {
        ::core::default::Default::default()
    };
    ($e:expr) => {
        $e
    };
}

#[doc(hidden)]
#[macro_export]
macro_rules! __param_field {
    ($v:ident, $slot:expr, table) => {
        $v.extend($crate::params::Table::fields(&mut $slot))
    };
    ($v:ident, $slot:expr, ($name:literal, $unit:literal, $rule:expr, $desc:literal)) => {
        $v.push($crate::params::Field::new($name, &mut $slot, $unit, $rule, $desc))
    };
    ($v:ident, $slot:expr, ($name:literal, $unit:literal, $rule:expr, $desc:literal, read_only)) => {
        $v.push($crate::params::Field::new($name, &mut $slot, $unit, $rule, $desc).read_only())
    };
    ($v:ident, $slot:expr, ($name:literal, $unit:literal, $rule:expr, $desc:literal, slot = $mk:expr)) => {
        $v.push($crate::params::Field::new($name, $mk(&mut $slot), $unit, $rule, $desc))
    };
    ($v:ident, $slot:expr, ($name:literal, $unit:literal, $rule:expr, $desc:literal, slot = $mk:expr, read_only)) => {
        $v.push($crate::params::Field::new($name, $mk(&mut $slot), $unit, $rule, $desc).read_only())
    };
}
