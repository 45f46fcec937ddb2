#[allow(unused_imports)]
use crate::prelude::*;

use super::scalar::parse_c_integer;
use super::*;
use crate::params::ParamValue;

fn p() -> &'static Path {
    Path::new("test.yaml")
}

fn parse(text: &str, node: &str) -> ParamSet {
    match parse_ros_params_yaml(text, p(), node) {
        Ok(set) => set,
        Err(e) => panic!("unexpected error: {e}"),
    }
}

fn err(text: &str) -> String {
    match ParamsDocument::parse(text, p()) {
        Ok(doc) => panic!("expected an error, got {doc:?}"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn nested_maps_flatten_to_dotted_names() {
    let set = parse(
        "gimbal_controller:\n  ros__parameters:\n    rate_hz: 1000.0\n    fsmc:\n      \
             c: [10.0, 10.0, 10.0]\n      fuzzy:\n        phi: 0.5\n",
        "/gimbal_controller",
    );
    assert_eq!(set.get("rate_hz"), Some(&ParamValue::Double(1000.0)));
    assert_eq!(set.get("fsmc.c"), Some(&ParamValue::DoubleArray(vec![10.0; 3])));
    assert_eq!(set.get("fsmc.fuzzy.phi"), Some(&ParamValue::Double(0.5)));
    assert_eq!(set.len(), 3);
}

#[test]
fn wildcard_applies_to_every_node() {
    let text = "/**:\n  ros__parameters:\n    use_sim_time: true\n";
    for node in ["/gimbal_controller", "/a/b/gimbal_sim", "gimbal_sim"] {
        assert_eq!(parse(text, node).get("use_sim_time"), Some(&ParamValue::Bool(true)), "{node}");
    }
}

#[test]
fn leading_slash_and_bare_node_names_both_match() {
    let text = "/gimbal_controller:\n  ros__parameters: {a: 1}\n\
                    gimbal_controller2:\n  ros__parameters: {b: 2}\n";
    assert_eq!(parse(text, "/gimbal_controller").len(), 1);
    assert_eq!(parse(text, "/gimbal_controller2").get("b"), Some(&ParamValue::Integer(2)));
}

#[test]
fn namespace_qualified_node_matches_only_in_that_namespace() {
    let text = "/robot/gimbal_controller:\n  ros__parameters: {a: 1}\n";
    assert_eq!(parse(text, "/robot/gimbal_controller").len(), 1);
    assert!(parse(text, "/gimbal_controller").is_empty());
    assert!(parse(text, "/other/gimbal_controller").is_empty());
}

#[test]
fn nested_node_keys_form_the_namespace() {
    let text = "robot:\n  gimbal_sim:\n    ros__parameters: {seed: 7}\n";
    assert_eq!(parse(text, "/robot/gimbal_sim").get("seed"), Some(&ParamValue::Integer(7)));
    assert!(parse(text, "/gimbal_sim").is_empty());
    assert_eq!(list_nodes_in_params_yaml(text, p()).ok(), Some(vec!["robot/gimbal_sim".to_owned()]));
}

#[test]
fn namespace_wildcards_match() {
    let text = "/ns/*:\n  ros__parameters: {one: 1}\n\
                    /ns/**:\n  ros__parameters: {many: 2}\n\
                    /**/gimbal_sim:\n  ros__parameters: {sim: 3}\n";
    let direct = parse(text, "/ns/gimbal_sim");
    assert_eq!(direct.len(), 3);
    let deep = parse(text, "/ns/deep/gimbal_sim");
    assert!(!deep.contains("one"));
    assert!(deep.contains("many") && deep.contains("sim"));
    let other = parse(text, "/gimbal_sim");
    assert_eq!(other.names().collect::<Vec<_>>(), vec!["sim"]);
}

#[test]
fn non_matching_node_is_ignored() {
    let text = "gimbal_sim:\n  ros__parameters:\n    seed: 1\n";
    assert!(parse(text, "/gimbal_controller").is_empty());
}

#[test]
fn sections_apply_in_file_order_later_wins() {
    let specific_last = "/**:\n  ros__parameters: {x: 1}\n\
                             gimbal_controller:\n  ros__parameters: {x: 2}\n";
    assert_eq!(parse(specific_last, "/gimbal_controller").get("x"), Some(&ParamValue::Integer(2)));
    let wildcard_last = "gimbal_controller:\n  ros__parameters: {x: 2}\n\
                             /**:\n  ros__parameters: {x: 1}\n";
    assert_eq!(parse(wildcard_last, "/gimbal_controller").get("x"), Some(&ParamValue::Integer(1)));
}

#[test]
fn later_file_updates_the_first_section_of_a_node_key() {
    let mut doc =
        ParamsDocument::parse("/**:\n  ros__parameters: {x: 1}\ngimbal_controller:\n  ros__parameters: {x: 2}\n", p())
            .unwrap_or_default();
    let later = ParamsDocument::parse("/**:\n  ros__parameters: {x: 3, y: 4}\n", p()).unwrap_or_default();
    doc.merge(later);
    let set = doc.for_node("/gimbal_controller");
    // As rcl: `/**` keeps its first position, so the node section still wins.
    assert_eq!(set.get("x"), Some(&ParamValue::Integer(2)));
    assert_eq!(set.get("y"), Some(&ParamValue::Integer(4)));
}

#[test]
fn both_nodes_listed_from_one_file() {
    let text = "gimbal_controller:\n  ros__parameters: {a: 1}\n\
                    gimbal_sim:\n  ros__parameters: {b: 2}\n";
    assert_eq!(
        list_nodes_in_params_yaml(text, p()).ok(),
        Some(vec!["gimbal_controller".to_owned(), "gimbal_sim".to_owned()])
    );
}

#[test]
fn scalar_types_follow_rcl() {
    let set = parse(
        "n:\n  ros__parameters:\n    i: 500\n    d: 0.5\n    e: 1e-3\n    b: true\n    \
             y: yes\n    off: off\n    s: hello\n    q: '500'\n    h: 0x10\n    o: 010\n    \
             neg: -3\n    inf: .inf\n    nan: .nan\n",
        "/n",
    );
    assert_eq!(set.get("i"), Some(&ParamValue::Integer(500)));
    assert_eq!(set.get("d"), Some(&ParamValue::Double(0.5)));
    assert_eq!(set.get("e"), Some(&ParamValue::Double(1e-3)));
    assert_eq!(set.get("b"), Some(&ParamValue::Bool(true)));
    assert_eq!(set.get("y"), Some(&ParamValue::Bool(true)));
    assert_eq!(set.get("off"), Some(&ParamValue::Bool(false)));
    assert_eq!(set.get("s"), Some(&ParamValue::String("hello".into())));
    assert_eq!(set.get("q"), Some(&ParamValue::String("500".into())));
    assert_eq!(set.get("h"), Some(&ParamValue::Integer(16)));
    assert_eq!(set.get("o"), Some(&ParamValue::Integer(8)));
    assert_eq!(set.get("neg"), Some(&ParamValue::Integer(-3)));
    assert_eq!(set.get("inf"), Some(&ParamValue::Double(f64::INFINITY)));
    assert!(matches!(set.get("nan"), Some(ParamValue::Double(x)) if x.is_nan()));
}

#[test]
fn sequences_become_typed_arrays() {
    let set = parse(
        "n:\n  ros__parameters:\n    ints: [1, 2]\n    mixed: [1, 2.5]\n    \
             names: [azimuth_joint, roll_joint]\n    flags: [true, false]\n    \
             block:\n      - 1.0\n      - 2.0\n",
        "/n",
    );
    assert_eq!(set.get("ints"), Some(&ParamValue::IntegerArray(vec![1, 2])));
    assert_eq!(set.get("mixed"), Some(&ParamValue::DoubleArray(vec![1.0, 2.5])));
    assert_eq!(set.get("names"), Some(&ParamValue::StringArray(vec!["azimuth_joint".into(), "roll_joint".into()])));
    assert_eq!(set.get("flags"), Some(&ParamValue::BoolArray(vec![true, false])));
    assert_eq!(set.get("block"), Some(&ParamValue::DoubleArray(vec![1.0, 2.0])));
}

#[test]
fn empty_sequence_is_an_error_naming_the_key() {
    let e = err("n:\n  ros__parameters:\n    fsmc:\n      c: []\n");
    assert!(e.contains("test.yaml") && e.contains("'fsmc.c'") && e.contains("empty"), "{e}");
    assert!(e.contains("line 4"), "{e}");
}

#[test]
fn mixed_string_and_number_sequence_is_an_error() {
    let e = err("n:\n  ros__parameters:\n    joints: [a, 2]\n");
    assert!(e.contains("'joints'") && e.contains("integer and string"), "{e}");
}

#[test]
fn sequence_of_maps_is_a_layout_error_naming_the_key() {
    let e = err("n:\n  ros__parameters:\n    gains:\n      - {kp: 1}\n");
    assert!(e.contains("'gains'") && e.contains("map"), "{e}");
    let e = err("n:\n  ros__parameters:\n    m: [[1, 2], [3]]\n");
    assert!(e.contains("'m'") && e.contains("sequence"), "{e}");
}

#[test]
fn null_value_is_an_error_naming_the_key() {
    let e = err("n:\n  ros__parameters:\n    rate_hz:\n    x: 1\n");
    assert!(e.contains("'rate_hz'") && e.contains("no value"), "{e}");
}

#[test]
fn malformed_yaml_error_has_file_and_line() {
    let e = err("n:\n  ros__parameters:\n    c: [1, 2\n    d: 3\n  e: : :\n");
    assert!(e.starts_with("test.yaml: invalid YAML:"), "{e}");
    assert!(e.contains("line "), "{e}");
    let bad_indent = err("n:\n  ros__parameters:\n    a: 1\n   b: 2\n");
    assert!(bad_indent.contains("line 4"), "{bad_indent}");
}

#[test]
fn value_outside_ros_parameters_is_a_layout_error() {
    let e = err("gimbal_controller:\n  rate_hz: 5\n");
    assert!(e.contains("'rate_hz'") && e.contains("line 2"), "{e}");
    let e = err("ros__parameters:\n  a: 1\n");
    assert!(e.contains("node name"), "{e}");
    let e = err("- a\n- b\n");
    assert!(e.contains("top level"), "{e}");
}

#[test]
fn duplicate_keys_are_errors() {
    let e = err("n:\n  ros__parameters:\n    a: 1\n    a: 2\n");
    assert!(e.contains("'a'") && e.contains("line 4"), "{e}");
    let e = err("n:\n  ros__parameters: {a: 1}\nn:\n  ros__parameters: {b: 1}\n");
    assert!(e.contains("duplicate key 'n'"), "{e}");
}

#[test]
fn invalid_node_key_is_rejected() {
    let e = err("9lives:\n  ros__parameters: {a: 1}\n");
    assert!(e.contains("'9lives'"), "{e}");
}

#[test]
fn aliases_are_rejected() {
    let e = err("n:\n  ros__parameters:\n    a: &x 1\n    b: *x\n");
    assert!(e.contains("'b'") && e.contains("alias"), "{e}");
}

#[test]
fn empty_file_and_empty_section_are_fine() {
    assert!(parse("", "/n").is_empty());
    assert!(parse("# only a comment\n", "/n").is_empty());
    assert!(parse("n:\n  ros__parameters: {}\n", "/n").is_empty());
    assert!(parse("n:\n  ros__parameters:\n", "/n").is_empty());
}

#[test]
fn missing_file_is_an_io_error_naming_it() {
    let e = load_ros_params_file(Path::new("/nonexistent/dir/params.yaml"), "/n");
    match e {
        Err(ParamFileError::Io { path, .. }) => {
            assert_eq!(path, Path::new("/nonexistent/dir/params.yaml"));
        }
        other => panic!("expected Io error, got {other:?}"),
    }
}

#[test]
fn shipped_default_params_file_parses_for_both_nodes() {
    let path = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../../params/default.yaml"));
    let doc = match ParamsDocument::load(path) {
        Ok(doc) => doc,
        Err(e) => panic!("{e}"),
    };
    let nodes = doc.node_names();
    // Keyed to match the nodes in any namespace.
    assert!(nodes.iter().any(|n| n == "/**/gimbal_controller"), "{nodes:?}");
    assert!(nodes.iter().any(|n| n == "/**/gimbal_sim"), "{nodes:?}");
    assert!(!doc.for_node("/gimbal_controller").is_empty());
    assert!(!doc.for_node("/gimbal_sim").is_empty());
    assert_eq!(doc.for_node("/uav1/gimbal/gimbal_controller"), doc.for_node("/gimbal_controller"));
}

#[test]
fn literal_parsing_matches_rcl() {
    assert_eq!(parse_param_literal("500"), Ok(ParamValue::Integer(500)));
    assert_eq!(parse_param_literal("0.5"), Ok(ParamValue::Double(0.5)));
    assert_eq!(parse_param_literal("true"), Ok(ParamValue::Bool(true)));
    assert_eq!(parse_param_literal("[1, 2.5]"), Ok(ParamValue::DoubleArray(vec![1.0, 2.5])));
    assert_eq!(parse_param_literal("[a, b]"), Ok(ParamValue::StringArray(vec!["a".into(), "b".into()])));
    assert_eq!(parse_param_literal("'500'"), Ok(ParamValue::String("500".into())));
    assert_eq!(parse_param_literal("fsmc"), Ok(ParamValue::String("fsmc".into())));
    assert_eq!(parse_param_literal("''"), Ok(ParamValue::String(String::new())));
    assert_eq!(parse_param_literal("hello world"), Ok(ParamValue::String("hello world".into())));
    assert_eq!(parse_param_literal("-1e3"), Ok(ParamValue::Double(-1000.0)));
}

#[test]
fn literal_errors() {
    assert!(parse_param_literal("").is_err());
    assert!(parse_param_literal("{a: 1}").is_err());
    assert!(parse_param_literal("[]").is_err());
    assert!(parse_param_literal("[1, a]").is_err());
    assert!(parse_param_literal("[1, [2]]").is_err());
    assert!(parse_param_literal("[1, 2").is_err());
}

#[test]
fn c_integer_rules() {
    assert_eq!(parse_c_integer("0"), Some(0));
    assert_eq!(parse_c_integer("-0x1F"), Some(-31));
    assert_eq!(parse_c_integer("+7"), Some(7));
    assert_eq!(parse_c_integer("-9223372036854775808"), Some(i64::MIN));
    assert_eq!(parse_c_integer("9223372036854775808"), None);
    assert_eq!(parse_c_integer("08"), None);
    assert_eq!(parse_c_integer("1.0"), None);
    assert_eq!(parse_c_integer("-"), None);
    assert_eq!(parse_c_integer("0x"), None);
}

#[test]
fn pattern_matching() {
    assert!(node_pattern_matches("/**", "/a"));
    assert!(node_pattern_matches("/**", "/a/b/c"));
    assert!(node_pattern_matches("a", "/a"));
    assert!(node_pattern_matches("/a", "a"));
    assert!(!node_pattern_matches("/a", "/ns/a"));
    assert!(node_pattern_matches("/ns/*", "/ns/a"));
    assert!(!node_pattern_matches("/ns/*", "/ns/x/a"));
    assert!(node_pattern_matches("/**/a", "/a"));
    assert!(node_pattern_matches("/**/a", "/x/y/a"));
    assert!(!node_pattern_matches("/**/a", "/x/y/b"));
    assert!(node_pattern_matches("/**/*", "/b"));
}
