//! Values a hostile peer sends, shared by the property tests
//! (`tests/hostile_inputs.rs`, `tests/hostile_bytes.rs`).

use proptest::prelude::*;

/// NaN, infinities, extremes, signed zero and ordinary values.
pub fn hostile_f64() -> impl Strategy<Value = f64> {
    prop_oneof![
        Just(f64::NAN),
        Just(f64::INFINITY),
        Just(f64::NEG_INFINITY),
        Just(f64::MAX),
        Just(-f64::MAX),
        Just(f64::MIN_POSITIVE),
        Just(0.0),
        Just(-0.0),
        -1e3..1e3f64,
        -0.5..0.5f64,
    ]
}

/// Joint names, empty and arbitrary (also non-ASCII) strings.
pub fn name() -> impl Strategy<Value = String> {
    prop_oneof![
        Just("azimuth_joint".to_owned()),
        Just("roll_joint".to_owned()),
        Just("pitch_joint".to_owned()),
        Just(String::new()),
        "[a-z_/]{0,16}",
        "\\PC{0,12}",
    ]
}
