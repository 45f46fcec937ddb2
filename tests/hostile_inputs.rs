//! Property tests: hostile messages and parameter sets never panic the
//! controller's input handling, never produce a non-finite or out-of-limit
//! effort, and a rejected parameter set changes nothing.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use gimbal_core::control::ControllerKind;
use gimbal_core::params::{ParamValue, Parameters};
use gimbal_runtime::controller::Trigger;
use gimbal_runtime::{ControllerParams, ControllerRuntime};
use proptest::prelude::*;

#[path = "common/hostile_values.rs"]
mod hostile_values;
use hostile_values::{hostile_f64, name};

fn stamp() -> impl Strategy<Value = i64> {
    prop_oneof![Just(i64::MIN), Just(i64::MAX), Just(0i64), -10_000_000_000i64..10_000_000_000i64]
}

#[derive(Debug, Clone)]
enum Msg {
    Imu(i64, [f64; 3]),
    Joints(i64, Vec<String>, Vec<f64>, Vec<f64>),
    Rate(i64, [f64; 3]),
    Angle(i64, [f64; 3]),
    Enable(bool),
    Reset,
    StepTimer(i64),
    StepSample,
}

fn msg() -> impl Strategy<Value = Msg> {
    let v3 = || [hostile_f64(), hostile_f64(), hostile_f64()];
    prop_oneof![
        (stamp(), v3()).prop_map(|(s, v)| Msg::Imu(s, v)),
        (
            stamp(),
            prop::collection::vec(name(), 0..6),
            prop::collection::vec(hostile_f64(), 0..6),
            prop::collection::vec(hostile_f64(), 0..6)
        )
            .prop_map(|(s, n, p, v)| Msg::Joints(s, n, p, v)),
        (stamp(), v3()).prop_map(|(s, v)| Msg::Rate(s, v)),
        (stamp(), v3()).prop_map(|(s, v)| Msg::Angle(s, v)),
        any::<bool>().prop_map(Msg::Enable),
        Just(Msg::Reset),
        stamp().prop_map(Msg::StepTimer),
        Just(Msg::StepSample),
    ]
}

fn check_effort(e: [f64; 3], limit: [f64; 3]) -> Result<(), TestCaseError> {
    for i in 0..3 {
        prop_assert!(e[i].is_finite(), "effort[{i}] = {}", e[i]);
        prop_assert!(e[i].abs() <= limit[i], "effort[{i}] = {} beyond {}", e[i], limit[i]);
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    #[test]
    fn hostile_messages_never_panic_and_effort_stays_finite_and_bounded(
        msgs in prop::collection::vec(msg(), 1..200),
        sample in any::<bool>(),
        pi in any::<bool>(),
        limits in prop::collection::vec(0.01..2.0f64, 3),
    ) {
        let mut p = ControllerParams {
            trigger: if sample { Trigger::Sample } else { Trigger::Timer },
            setpoint_sync: sample,
            joint_lower_rad: [-0.5; 3],
            joint_upper_rad: [0.5; 3],
            ..ControllerParams::default()
        };
        p.control.kind = if pi { ControllerKind::Pi } else { ControllerKind::Fsmc };
        p.control.effort_limit_nm = [limits[0], limits[1], limits[2]];
        let limit = p.control.effort_limit_nm;
        let mut rt = ControllerRuntime::new(p).unwrap();
        let mut now = 0i64;
        for m in msgs {
            now = now.saturating_add(1_000_000);
            match m {
                Msg::Imu(s, v) => { let _ = rt.on_imu(s, v, now); }
                Msg::Joints(s, n, pos, vel) => { let _ = rt.on_joint_state(s, &n, &pos, &vel, now); }
                Msg::Rate(s, v) => { let _ = rt.on_rate_setpoint(s, v, now); }
                Msg::Angle(s, v) => { let _ = rt.on_angle_setpoint(s, v, now); }
                Msg::Enable(b) => { let _ = rt.set_enabled(b, now); }
                Msg::Reset => rt.reset(),
                Msg::StepTimer(t) => check_effort(rt.step_timer(t).effort_nm, limit)?,
                Msg::StepSample => {
                    if let Some(o) = rt.step_sample() {
                        check_effort(o.effort_nm, limit)?;
                    }
                }
            }
            // Whatever arrived, a step right now is safe too.
            check_effort(rt.step_timer(now).effort_nm, limit)?;
        }
    }

    #[test]
    fn a_rejected_parameter_set_changes_nothing(
        picks in prop::collection::vec((0usize..200, 0usize..8, hostile_f64(), any::<i64>(), "\\PC{0,10}"), 1..6),
    ) {
        let base = ControllerParams::default();
        let names: Vec<String> = base.describe().into_iter().map(|d| d.name).collect();
        let mut set = gimbal_core::params::ParamSet::new();
        for (n, kind, x, i, s) in picks {
            let value = match kind {
                0 => ParamValue::Double(x),
                1 => ParamValue::Integer(i),
                2 => ParamValue::String(s),
                3 => ParamValue::Bool(i % 2 == 0),
                4 => ParamValue::DoubleArray(vec![x; (i.unsigned_abs() % 12) as usize]),
                5 => ParamValue::IntegerArray(vec![i; 3]),
                6 => ParamValue::StringArray(vec![s; 3]),
                _ => ParamValue::DoubleArray(vec![x, 1.0, 2.0]),
            };
            set.insert(names[n % names.len()].clone(), value);
        }
        let mut rt = ControllerRuntime::new(base.clone()).unwrap();
        match base.with(&set) {
            Ok(next) => {
                prop_assert!(next.validate().is_ok());
                // The runtime accepts what the table accepted.
                prop_assert!(rt.retune(next.clone()).is_ok());
                prop_assert_eq!(rt.params(), &next);
            }
            Err(e) => {
                prop_assert!(!e.to_string().is_empty());
                // Build the invalid table by hand and hand it to the runtime: refused, nothing changed.
                let mut broken = base.clone();
                let mut any_applied = false;
                for (n, v) in set.iter() {
                    any_applied |= broken.set_one(n, v).is_ok();
                }
                if any_applied && broken.validate().is_err() {
                    prop_assert!(rt.retune(broken).is_err());
                }
                prop_assert_eq!(rt.params(), &base);
            }
        }
    }
}
