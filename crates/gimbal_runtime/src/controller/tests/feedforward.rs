//! The friction feed-forward in the step: added at the joint rates,
//! bounded and counted, ramped in after an outage, zero without joints.

use super::*;
use gimbal_core::control::feedforward::{FeedforwardParams, FrictionFeedforward};

fn with_friction(viscous: f64, max_nm: f64) -> ControllerRuntime {
    let feedforward = FeedforwardParams {
        friction: FrictionFeedforward {
            enabled: true,
            viscous_nm_s_per_rad: [viscous; 3],
            coulomb_nm: [0.0; 3],
            ..FrictionFeedforward::default()
        },
        max_nm: [max_nm; 3],
    };
    ControllerRuntime::new(ControllerParams { trigger: Trigger::Timer, feedforward, ..paper() }).unwrap()
}

#[test]
fn the_joint_rates_friction_is_added_to_a_still_payloads_effort() {
    let mut r = with_friction(0.03, 0.2);
    r.on_imu(0, [0.0; 3], 0).unwrap();
    // No joint state yet: no feed-forward.
    let out = r.step_timer(0);
    assert_eq!((out.feedforward_nm, out.effort_nm), ([0.0; 3], [0.0; 3]));
    r.on_joint_arrays(0, [0.0; 3], [1.0, -2.0, 0.5], 0).unwrap();
    let out = r.step_timer(MS / 2);
    assert_eq!(out.feedforward_nm, [0.03, -0.06, 0.015]);
    // The payload is still and the reference zero: the effort is the feed-forward.
    assert_eq!(out.effort_nm, out.feedforward_nm);
    assert_eq!((r.counters().feedforward_steps, r.counters().feedforward_limited_steps), (1, 0));
}

#[test]
fn the_bound_cuts_and_counts() {
    let mut r = with_friction(0.03, 0.05);
    r.on_imu(0, [0.0; 3], 0).unwrap();
    r.on_joint_arrays(0, [0.0; 3], [1.0, -2.0, 0.5], 0).unwrap();
    let out = r.step_timer(0);
    assert_eq!(out.feedforward_nm, [0.03, -0.05, 0.015]);
    assert!(out.feedforward_limited);
    assert_eq!(r.counters().feedforward_limited_steps, 1);
}

#[test]
fn after_an_outage_the_feedforward_ramps_in_with_the_effort() {
    let mut r = with_friction(0.03, 0.2);
    r.on_imu(0, [0.0; 3], 0).unwrap();
    r.on_joint_arrays(0, [0.0; 3], [1.0, 0.0, 0.0], 0).unwrap();
    assert_eq!(r.step_timer(0).effort_nm[0], 0.03);
    // Stale: zero effort.
    assert_eq!(r.step_timer(100 * MS).effort_nm, [0.0; 3]);
    r.on_imu(101 * MS, [0.0; 3], 101 * MS).unwrap();
    r.on_joint_arrays(101 * MS, [0.0; 3], [1.0, 0.0, 0.0], 101 * MS).unwrap();
    let first = r.step_timer(101 * MS).effort_nm[0];
    assert!(first.abs() < 1e-12, "the ramp starts at zero: {first}");
    let later = r.step_timer(102 * MS).effort_nm[0];
    assert!(later > 0.0 && later < 0.03, "{later}");
}
