#[allow(unused_imports)]
use crate::prelude::*;

use super::*;
use crate::control::Reference;
use crate::params::{ParamValue, Parameters};

const DT: f64 = 1e-3;

fn input(rate: [f64; 3]) -> ControlInput {
    ControlInput { rate_rad_s: rate, ..ControlInput::default() }
}

#[test]
fn first_step_matches_the_paper_equations_by_hand() {
    let mut c = Fsmc::new(FsmcParams::default(), [1.0; 3]);
    let w = [0.02, -0.01, 0.005];
    let r = *c.step(&input(w), DT).unwrap();
    for i in 0..3 {
        let e = DT * w[i];
        let s = w[i] + 10.0 * e;
        assert!((r.s[i] - s).abs() < 1e-15);
        // f = σ = 0 at start: T = −a s.
        assert!((r.effort_nm[i] + s).abs() < 1e-15);
    }
}

#[test]
fn positive_rate_error_gives_negative_torque() {
    let mut c = Fsmc::new(FsmcParams::default(), [1.0; 3]);
    let r = *c.step(&input([0.1, 0.1, 0.1]), DT).unwrap();
    assert!(r.effort_nm.iter().all(|&t| t < 0.0));
}

#[test]
fn sigma_grows_by_eta_s_squared() {
    let mut c = Fsmc::new(FsmcParams::default(), [1.0; 3]);
    let r = *c.step(&input([0.1, 0.0, 0.0]), DT).unwrap();
    assert!((c.sigma()[0] - DT * 16.0 * r.s[0] * r.s[0]).abs() < 1e-15);
    assert_eq!(c.sigma()[1], 0.0);
}

#[test]
fn f_adapts_with_gamma_s_i_uf_j() {
    let mut c = Fsmc::new(FsmcParams::default(), [1.0; 3]);
    let r = *c.step(&input([0.1, -0.1, 0.0]), DT).unwrap();
    let f = c.f();
    // s_0 > 0, u_f0 > 0: f_00 grows; s_0 > 0, u_f1 < 0: f_01 shrinks.
    assert!((f[0][0] - DT * 10.0 * r.s[0] * r.u_f[0]).abs() < 1e-15 && f[0][0] > 0.0);
    assert!((f[0][1] - DT * 1.0 * r.s[0] * r.u_f[1]).abs() < 1e-15 && f[0][1] < 0.0);
    assert!(f[1][1] > 0.0);
}

#[test]
fn coupling_term_is_f_times_fuzzy_output() {
    let mut c = Fsmc::new(FsmcParams::default(), [1.0; 3]);
    c.step(&input([0.1, -0.2, 0.3]), DT).unwrap();
    let r = *c.step(&input([0.1, -0.2, 0.3]), DT).unwrap();
    for i in 0..3 {
        let uc: f64 = (0..3).map(|j| r.f[i][j] * r.u_f[j]).sum();
        assert!((r.u_c[i] - uc).abs() < 1e-15);
        assert!((r.effort_unsaturated_nm[i] + (1.0 + r.sigma[i]) * r.s[i] + uc).abs() < 1e-15);
    }
}

#[test]
fn effort_is_clamped_and_flagged() {
    let mut c = Fsmc::new(FsmcParams::default(), [0.5, 1.0, 1.0]);
    let r = *c.step(&input([2.0, 0.0, 0.0]), DT).unwrap();
    assert_eq!(r.effort_nm[0], -0.5);
    assert_eq!(r.saturated, [true, false, false]);
}

#[test]
fn zero_dt_repeats_the_last_output_without_advancing() {
    let mut c = Fsmc::new(FsmcParams::default(), [1.0; 3]);
    let a = *c.step(&input([0.1, 0.0, 0.0]), DT).unwrap();
    let f = c.f();
    let b = *c.step(&input([0.5, 0.5, 0.5]), 0.0).unwrap();
    assert_eq!(a, b);
    assert_eq!(f, c.f());
}

#[test]
fn non_finite_input_is_refused_and_state_kept() {
    let mut c = Fsmc::new(FsmcParams::default(), [1.0; 3]);
    c.step(&input([0.1, 0.0, 0.0]), DT).unwrap();
    let before = (c.f(), c.sigma());
    let err = c.step(&input([0.1, f64::NAN, 0.0]), DT).unwrap_err();
    assert!(matches!(err, ControlError::NonFinite { index: 1, .. }));
    assert!(c.step(&input([0.0; 3]), -1e-3).is_err());
    assert_eq!(before, (c.f(), c.sigma()));
}

#[test]
fn frozen_adaptation_holds_the_gains() {
    let mut c = Fsmc::new(FsmcParams::default(), [1.0; 3]);
    let inp = ControlInput { freeze_adaptation: true, ..input([0.1, 0.1, 0.1]) };
    c.step(&inp, DT).unwrap();
    assert_eq!(c.f(), [[0.0; 3]; 3]);
    assert_eq!(c.sigma(), [0.0; 3]);
}

#[test]
fn bounded_law_projects_onto_its_bounds() {
    let p = FsmcParams {
        adaptation: AdaptationLaw::Bounded,
        f_max_nm: 0.01,
        sigma_max: 0.02,
        freeze_on_saturation: false,
        ..FsmcParams::default()
    };
    let mut c = Fsmc::new(p, [1.0; 3]);
    for _ in 0..2000 {
        c.step(&input([0.5, -0.5, 0.5]), DT).unwrap();
    }
    assert!(c.f().iter().all(|row| row.iter().map(|x| x.abs()).sum::<f64>() <= 0.01 + 1e-15), "{:?}", c.f());
    assert!(c.sigma().iter().all(|&x| (0.0..=0.02).contains(&x)));
    assert!((c.f()[0][0] - 0.01).abs() < 1e-12, "the bound is reached by the diagonal: {:?}", c.f());
}

#[test]
fn l1_projection_shrinks_every_entry_alike_onto_the_ball() {
    let mut v = [0.3, 0.2, -0.1];
    project_l1(&mut v, 0.3);
    assert!(v.iter().zip([0.2, 0.1, 0.0]).all(|(a, b)| (a - b).abs() < 1e-15), "{v:?}");
    let mut v = [-0.4, 0.1, 0.1];
    project_l1(&mut v, 0.3);
    assert!(v.iter().zip([-0.3, 0.0, 0.0]).all(|(a, b)| (a - b).abs() < 1e-15), "{v:?}");
    let mut inside = [0.1, -0.1, 0.05];
    project_l1(&mut inside, 0.3);
    assert_eq!(inside, [0.1, -0.1, 0.05]);
}

#[test]
fn surfaces_moving_together_do_not_add_up_the_fuzzy_torque() {
    // All three surfaces of one sign (a common disturbance): every f_ij
    // grows; per entry they would all reach f_max and each axis would
    // see 3 f_max of fuzzy torque. The row bound keeps |u_c,i| <= f_max.
    let p = FsmcParams { adaptation: AdaptationLaw::Bounded, freeze_on_saturation: false, ..FsmcParams::default() };
    let mut c = Fsmc::new(p, [10.0; 3]);
    let mut last = StepReport::default();
    for _ in 0..20_000 {
        last = *c.step(&input([0.05, 0.05, 0.05]), DT).unwrap();
    }
    for (i, row) in c.f().iter().enumerate() {
        let l1: f64 = row.iter().map(|x| x.abs()).sum();
        assert!(l1 <= 0.15 + 1e-12 && l1 > 0.149, "row {i}: {row:?}");
        assert!(row[i] > 0.1, "the diagonal keeps most of the bound: {row:?}");
        assert!(last.u_c[i].abs() <= 0.15 + 1e-12, "u_c {:?}", last.u_c);
    }
}

#[test]
fn an_initial_f_row_over_the_bound_is_refused_by_row() {
    let p = FsmcParams {
        adaptation: AdaptationLaw::Bounded,
        f_initial: [[0.0; 3], [0.1, 0.1, 0.0], [0.0; 3]],
        ..FsmcParams::default()
    };
    let msg = p.validate().unwrap_err().to_string();
    assert!(msg.contains("fsmc.f_initial[3..6]") && msg.contains("0.2") && msg.contains("0.15"), "{msg}");
    let p = FsmcParams { f_initial: [[0.0; 3], [0.1, 0.1, 0.0], [0.0; 3]], ..FsmcParams::default() };
    assert!(p.validate().is_ok(), "the paper's law has no bound");
}

#[test]
fn bounded_law_leaks_back_towards_initial_gains() {
    let p = FsmcParams { adaptation: AdaptationLaw::Bounded, leakage_per_s: 1.0, ..FsmcParams::default() };
    let mut c = Fsmc::new(p, [1.0; 3]);
    for _ in 0..200 {
        c.step(&input([0.05, 0.0, 0.0]), DT).unwrap();
    }
    let grown = c.f()[0][0];
    // Hold e at zero and ė at zero: s = 0, only leakage acts.
    c.reset();
    c.f[0][0] = grown;
    for _ in 0..1000 {
        c.step(&input([0.0; 3]), DT).unwrap();
    }
    assert!(c.f()[0][0] < 0.4 * grown, "{} vs {grown}", c.f()[0][0]);
}

#[test]
fn bounded_law_freezes_a_saturated_axis_only() {
    let p = FsmcParams { adaptation: AdaptationLaw::Bounded, ..FsmcParams::default() };
    let mut c = Fsmc::new(p, [0.1, 1.0, 1.0]);
    let r = *c.step(&input([0.5, 0.05, 0.0]), DT).unwrap();
    assert_eq!(r.saturated, [true, false, false]);
    assert_eq!(c.f()[0], [0.0; 3]);
    assert_eq!(c.sigma()[0], 0.0);
    assert!(c.f()[1][1] > 0.0);
}

#[test]
fn bounded_law_dead_zone_ignores_small_surfaces() {
    let p = FsmcParams {
        adaptation: AdaptationLaw::Bounded,
        dead_zone_rad_s: 0.01,
        leakage_per_s: 0.0,
        ..FsmcParams::default()
    };
    let mut c = Fsmc::new(p, [1.0; 3]);
    c.step(&input([0.001, 0.0, 0.0]), DT).unwrap();
    assert_eq!(c.f()[0][0], 0.0);
}

#[test]
fn angle_reference_uses_the_given_attitude_error() {
    let mut c = Fsmc::new(FsmcParams::default(), [1.0; 3]);
    let inp = ControlInput {
        rate_rad_s: [0.0; 3],
        reference: Reference { rate_rad_s: [0.0; 3], angle_error_rad: Some([-0.1, 0.0, 0.0]) },
        ..ControlInput::default()
    };
    let r = *c.step(&inp, DT).unwrap();
    assert!((r.e[0] + 0.1).abs() < 1e-15);
    assert!(r.effort_nm[0] > 0.0, "drives towards the commanded angle");
}

#[test]
fn reset_restores_initial_gains() {
    let mut c = Fsmc::new(FsmcParams::default(), [1.0; 3]);
    for _ in 0..10 {
        c.step(&input([0.3, 0.2, 0.1]), DT).unwrap();
    }
    c.reset();
    assert_eq!(c.f(), [[0.0; 3]; 3]);
    assert_eq!(c.sigma(), [0.0; 3]);
    let r = *c.step(&input([0.02, 0.0, 0.0]), DT).unwrap();
    assert!((r.e[0] - DT * 0.02).abs() < 1e-15);
}

#[test]
fn validation_names_the_field_and_value() {
    let p = FsmcParams { c: [10.0, -1.0, 10.0], ..FsmcParams::default() };
    let msg = p.validate().unwrap_err().to_string();
    assert!(msg.contains("fsmc.c[1]") && msg.contains("-1"), "{msg}");
    let p = FsmcParams { fuzzy_phi_rad_s: f64::NAN, ..FsmcParams::default() };
    assert!(p.validate().unwrap_err().to_string().contains("fsmc.fuzzy_phi_rad_s"));
}

#[test]
fn gamma_of_wrong_length_is_rejected() {
    let mut p = FsmcParams::default();
    let err = p.set_one("fsmc.gamma", &ParamValue::DoubleArray(vec![1.0; 8])).unwrap_err();
    assert!(matches!(err, ParamError::WrongLength { expected: 9, got: 8, .. }));
}

#[test]
fn every_gain_and_the_state_message_state_their_units() {
    // σ adds to a in u_o = (a + σ) s: N·m·s/rad; σ̇ = η s²: η in
    // N·m·s²/rad³; ḟ = γ s u_f with f in N·m: γ in N·m/rad.
    let want = [
        ("fsmc.a", "N·m·s/rad"),
        ("fsmc.eta", "N·m·s²/rad³"),
        ("fsmc.gamma", "N·m/rad"),
        ("fsmc.sigma_initial", "N·m·s/rad"),
        ("fsmc.sigma_max", "N·m·s/rad"),
        ("fsmc.f_initial", "N·m"),
    ];
    let d = FsmcParams::default().describe();
    for (name, unit) in want {
        let p = d.iter().find(|p| p.name == name).unwrap();
        assert_eq!(p.meta.unit, unit, "{name}");
    }
    let msg = include_str!("../../../../../msg/ControllerState.msg");
    for (field, unit) in [("float64[3] sigma ", "N·m·s/rad"), ("float64[9] f ", "N·m")] {
        let line = msg.lines().find(|l| l.starts_with(field)).unwrap();
        assert!(line.contains(unit), "msg/ControllerState.msg: {line:?} should name {unit}");
    }
}
