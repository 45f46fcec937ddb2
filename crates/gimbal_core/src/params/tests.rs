#[allow(unused_imports)]
use crate::prelude::*;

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
    assert!(matches!(as_i64("seed", &ParamValue::Double(1.0)), Err(ParamError::WrongType { expected: "integer", .. })));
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
