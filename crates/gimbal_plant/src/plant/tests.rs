use super::*;
use crate::signal::{BaseMotion, Signal};
use gimbal_core::params::{ParamValue, Parameters};

/// Deterministic uniform numbers in [-1, 1) for test states.
struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1_442_695_040_888_963_407);
        ((self.0 >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    }
    fn vec(&mut self, scale: f64) -> Vector3<f64> {
        Vector3::new(self.next() * scale, self.next() * scale, self.next() * scale)
    }
}

fn plant() -> Plant {
    Plant::new(PlantParams::default()).unwrap()
}

fn lively_base() -> BaseMotion {
    BaseMotion {
        axes: [
            Signal::Sinusoid { amplitude: 0.8, frequency_hz: 1.3, phase_rad: 0.2, offset: 0.1 },
            Signal::Sinusoid { amplitude: -0.5, frequency_hz: 0.7, phase_rad: 1.0, offset: 0.0 },
            Signal::Sinusoid { amplitude: 0.6, frequency_hz: 2.1, phase_rad: -0.4, offset: -0.2 },
        ],
        lateral_m_s2: Signal::ZERO,
    }
}

#[test]
fn mass_matrix_at_zero_angles_is_the_design_diagonal() {
    let m = plant().mass_matrix(&Vector3::zeros());
    let expected = Matrix3::from_diagonal(&Vector3::new(0.018 + 0.014 + 0.022, 0.012 + 0.020, 0.016));
    assert!((m - expected).norm() < 1e-15, "{m}");
}

#[test]
fn newton_euler_and_jacobian_mass_matrices_agree() {
    let p = plant();
    let mut rng = Lcg(1);
    for _ in 0..50 {
        let (q, qd, wb, wbd) = (rng.vec(3.0), rng.vec(2.0), rng.vec(1.0), rng.vec(1.0));
        let h = p.inverse_dynamics(&q, &qd, &Vector3::zeros(), &wb, &wbd);
        let m = p.mass_matrix(&q);
        for i in 0..3 {
            let col = p.inverse_dynamics(&q, &qd, &Vector3::ith(i, 1.0), &wb, &wbd) - h;
            assert!((col - m.column(i)).norm() < 1e-14, "column {i} at q = {q}");
        }
        assert!(m.cholesky().is_some(), "M positive definite at q = {q}");
    }
}

/// Generalized momentum ∂T/∂q̇ by central differences of the kinetic energy.
fn momentum(p: &Plant, q: &Vector3<f64>, qd: &Vector3<f64>, base: &BaseMotion, t: f64) -> Vector3<f64> {
    let eps = 1e-6;
    let wb = base.rate_and_acceleration(t).0;
    Vector3::from_fn(|i, _| {
        let d = Vector3::ith(i, eps);
        let e = |v: Vector3<f64>| p.kinetic_energy(&PlantState { q: *q, qd: v }, &wb);
        (e(qd + d) - e(qd - d)) / (2.0 * eps)
    })
}

#[test]
fn newton_euler_satisfies_lagrange_equations_on_a_moving_base() {
    // d/dt ∂T/∂q̇ − ∂T/∂q = τ, with T(q, q̇, t) the kinetic energy of the
    // three frames on the prescribed base motion.
    let p = plant();
    let base = lively_base();
    let mut rng = Lcg(7);
    let mut worst: f64 = 0.0;
    for _ in 0..30 {
        let (q, qd, qdd) = (rng.vec(3.0), rng.vec(1.5), rng.vec(5.0));
        let t = 0.5 * (rng.next() + 1.0);
        let (wb, wbd) = base.rate_and_acceleration(t);
        let tau = p.inverse_dynamics(&q, &qd, &qdd, &wb, &wbd);
        let h = 1e-4;
        let fwd = momentum(&p, &(q + qd * h + qdd * (0.5 * h * h)), &(qd + qdd * h), &base, t + h);
        let bwd = momentum(&p, &(q - qd * h + qdd * (0.5 * h * h)), &(qd - qdd * h), &base, t - h);
        let dp_dt = (fwd - bwd) / (2.0 * h);
        let eps = 1e-6;
        let dt_dq = Vector3::from_fn(|i, _| {
            let d = Vector3::ith(i, eps);
            let e = |v: Vector3<f64>| p.kinetic_energy(&PlantState { q: v, qd }, &wb);
            (e(q + d) - e(q - d)) / (2.0 * eps)
        });
        let residual = dp_dt - dt_dq - tau;
        worst = worst.max(residual.norm() / tau.norm().max(1e-3));
    }
    assert!(worst < 1e-5, "worst relative Lagrange residual {worst:e}");
}

fn free_run(p: &Plant, dt: f64, duration: f64) -> (PlantState, f64, f64) {
    let mut s = PlantState { q: Vector3::new(0.3, -0.7, 1.1), qd: Vector3::new(2.0, -3.0, 4.0) };
    let still = BaseMotion::still();
    let e0 = p.kinetic_energy(&s, &Vector3::zeros());
    let n = (duration / dt).round() as usize;
    for k in 0..n {
        p.step_rk4(&mut s, k as f64 * dt, dt, &Vector3::zeros(), &still).unwrap();
    }
    let e1 = p.kinetic_energy(&s, &Vector3::zeros());
    (s, e0, e1)
}

#[test]
fn kinetic_energy_is_conserved_without_friction_torque_or_base_motion() {
    let p = Plant::new(PlantParams::default().frictionless()).unwrap();
    let (s, e0, e1) = free_run(&p, 1e-4, 10.0);
    let drift = (e1 - e0).abs() / e0;
    eprintln!("energy relative drift over 10 s at 0.1 ms: {drift:e} (joint travel {:.1} rad)", s.q.norm());
    assert!(drift < 1e-11, "relative drift {drift:e}");
    assert!(s.q.norm() > 10.0, "large-motion run");
}

#[test]
fn rk4_converges_with_fourth_order() {
    let p = Plant::new(PlantParams::default().frictionless()).unwrap();
    let (reference, ..) = free_run(&p, 1e-4 / 8.0, 1.0);
    let err = |dt| {
        let (s, ..) = free_run(&p, dt, 1.0);
        (s.q - reference.q).norm() + (s.qd - reference.qd).norm()
    };
    let (e1, e2) = (err(4e-3), err(2e-3));
    let order = (e1 / e2).log2();
    eprintln!("RK4 error at 4 ms {e1:e}, at 2 ms {e2:e}: order {order:.3}");
    assert!((3.7..4.4).contains(&order), "order {order}");
}

#[test]
fn small_motion_matches_the_linearization() {
    // At q = 0 with no base motion and no Coulomb friction, each joint is
    // J θ̈ = T − K θ̇: θ̇(t) = T/K (1 − exp(−K t / J)).
    let params = PlantParams { coulomb_friction_nm: [0.0; 3], ..PlantParams::default() };
    let p = Plant::new(params.clone()).unwrap();
    let m = p.mass_matrix(&Vector3::zeros());
    let torque = Vector3::new(1e-4, -2e-4, 1.5e-4);
    let mut s = PlantState::default();
    let dt = 1e-4;
    for k in 0..5000 {
        p.step_rk4(&mut s, f64::from(k) * dt, dt, &torque, &BaseMotion::still()).unwrap();
    }
    for i in 0..3 {
        let (j, kf) = (m[(i, i)], params.viscous_friction_nm_s_per_rad[i]);
        let expected = torque[i] / kf * (1.0 - (-kf * 0.5 / j).exp());
        assert!((s.qd[i] - expected).abs() < 1e-3 * expected.abs(), "joint {i}: {} vs {expected}", s.qd[i]);
    }
}

#[test]
fn still_payload_rates_cancel_the_base_rate() {
    let p = plant();
    let q = Vector3::new(0.4, -0.3, 0.2);
    let wb = Vector3::new(0.1, -0.2, 0.3);
    let qd = p.still_payload_rates(&q, &wb);
    assert!(p.payload_rate(&PlantState { q, qd }, &wb).norm() < 1e-15);
}

#[test]
fn carried_sin_cos_gives_the_fresh_steps_to_rounding() {
    let p = plant();
    let base = lively_base();
    let drive = Vector3::new(0.3, -0.2, 0.1);
    let start = PlantState { q: Vector3::new(0.3, -0.5, 1.2), qd: Vector3::new(20.0, -15.0, 30.0) };
    let (mut a, mut b) = (start, start);
    let (mut att_a, mut att_b) = (UnitQuaternion::identity(), UnitQuaternion::identity());
    let mut sc = JointSinCos::of(&b);
    let h = 1e-4;
    for k in 0..10 {
        let t = f64::from(k) * h;
        p.step_rk4_with_attitude(&mut a, &mut att_a, t, h, &drive, &base).unwrap();
        p.step_rk4_carrying(&mut b, &mut att_b, &mut sc, t, h, &drive, &base).unwrap();
    }
    assert!((a.q - b.q).norm() < 1e-14 && (a.qd - b.qd).norm() < 1e-11, "{:?} vs {:?}", a, b);
    assert!(att_a.angle_to(&att_b) < 1e-15);
    for i in 0..3 {
        let (s, c) = b.q[i].sin_cos();
        assert!((sc.0[i].0 - s).abs() < 1e-15 && (sc.0[i].1 - c).abs() < 1e-15, "joint {i}");
    }
}

#[test]
fn drive_torque_is_clamped_to_the_limit() {
    let p = plant();
    let s = PlantState::default();
    let a = p.acceleration(&s, &Vector3::new(5.0, 0.0, 0.0), &Vector3::zeros(), &Vector3::zeros());
    let b = p.acceleration(&s, &Vector3::new(1.0, 0.0, 0.0), &Vector3::zeros(), &Vector3::zeros());
    assert_eq!(a, b);
}

#[test]
fn coulomb_friction_opposes_motion() {
    let p = plant();
    let f = p.friction(&Vector3::new(1.0, -1.0, 0.0));
    assert!(f[0] > 0.05 && f[1] < -0.04 && f[2] == 0.0);
}

#[test]
fn invalid_parameters_are_rejected_with_field_and_value() {
    let mut params = PlantParams::default();
    params.inertia_roll_kg_m2[2] = -0.01;
    let msg = Plant::new(params).unwrap_err().to_string();
    assert!(msg.contains("plant.inertia_roll_kg_m2[2]") && msg.contains("-0.01"), "{msg}");
    let mut params = PlantParams::default();
    params.viscous_friction_nm_s_per_rad[0] = f64::NAN;
    assert!(Plant::new(params).unwrap_err().to_string().contains("plant.viscous_friction_nm_s_per_rad[0]"));
    let mut params = PlantParams::default();
    let err = params.set_one("plant.torque_limit_nm", &ParamValue::DoubleArray(vec![1.0, 1.0])).unwrap_err();
    assert!(err.to_string().contains("plant.torque_limit_nm"), "{err}");
}

#[test]
fn bad_step_and_torque_are_refused_without_touching_the_state() {
    let p = plant();
    let mut s = PlantState { q: Vector3::new(0.1, 0.2, 0.3), qd: Vector3::zeros() };
    let before = s;
    let still = BaseMotion::still();
    assert!(matches!(p.step_rk4(&mut s, 0.0, 0.0, &Vector3::zeros(), &still), Err(PlantError::InvalidStep { .. })));
    assert!(matches!(
        p.step_rk4(&mut s, 0.0, f64::NAN, &Vector3::zeros(), &still),
        Err(PlantError::InvalidStep { .. })
    ));
    let bad = Vector3::new(0.0, f64::INFINITY, 0.0);
    assert!(matches!(p.step_rk4(&mut s, 0.0, 1e-4, &bad, &still), Err(PlantError::NonFiniteTorque { index: 1, .. })));
    assert_eq!(s, before);
}

fn unbalanced() -> PlantParams {
    PlantParams {
        mass_kg: [0.3, 0.4, 0.5],
        cg_offset_m: [0.01, -0.02, 0.005, 0.0, 0.015, -0.01, 0.02, 0.004, -0.012],
        ..PlantParams::default()
    }
}

#[test]
fn a_resting_offset_pitch_frame_needs_m_g_cross_r_on_the_pitch_joint() {
    // Payload 0.5 kg, centre of mass 5 mm forward on the pitch frame.
    let (m, d) = (0.5, 0.005);
    let params = PlantParams {
        mass_kg: [0.0, 0.0, m],
        cg_offset_m: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, d, 0.0, 0.0],
        ..PlantParams::default()
    };
    let p = Plant::new(params).unwrap();
    let level = UnitQuaternion::identity();
    let zero = Vector3::zeros();
    for theta in [0.0, 0.4, -1.2, 1.55] {
        let s = PlantState { q: Vector3::new(0.0, 0.0, theta), qd: zero };
        // By hand: g in the pitch frame is g (sin θ, 0, −cos θ), so the
        // torque m r × g about y is m g d cos θ (nose-down, +y), and the
        // motor must hold −m g d cos θ.
        let hold = -m * GRAVITY_M_S2 * d * theta.cos();
        let tau = p.gravity_torque(&s.q, &level);
        assert!((tau - Vector3::new(0.0, 0.0, -hold)).norm() < 1e-15, "θ = {theta}: {tau}");
        let at_rest = p.acceleration_with_attitude(&s, &Vector3::new(0.0, 0.0, hold), &zero, &zero, &level);
        assert!(at_rest.norm() < 1e-12, "θ = {theta}: q̈ = {at_rest}");
        if theta.cos() > 0.1 {
            let falls = p.acceleration_with_attitude(&s, &zero, &zero, &zero, &level);
            assert!(falls[2] > 0.0, "unheld, the nose drops: {falls}");
        }
    }
    // A general pose on a tilted base: the hold torque is Jᵀ (m g_E × r),
    // from the kinematics module's Jacobian (virtual work).
    let q = Vector3::new(0.7, -0.4, 0.9);
    let base = gimbal_core::geometry::attitude::from_euler(0.2, -0.3, 1.1);
    let g_e = (base * gimbal_core::geometry::kinematics::payload_in_base(&q)).inverse_transform_vector(&Vector3::new(
        0.0,
        0.0,
        -GRAVITY_M_S2,
    ));
    let hold =
        gimbal_core::geometry::kinematics::jacobian(&q).transpose() * (g_e * m).cross(&Vector3::new(d, 0.0, 0.0));
    let s = PlantState { q, qd: zero };
    let at_rest = p.acceleration_with_attitude(&s, &hold, &zero, &zero, &base);
    assert!(at_rest.norm() < 1e-12, "q̈ = {at_rest}");
}

#[test]
fn gravity_torque_is_minus_the_gradient_of_the_potential() {
    let p = Plant::new(unbalanced()).unwrap();
    let mut rng = Lcg(11);
    for _ in 0..20 {
        let q = rng.vec(3.0);
        let base = gimbal_core::geometry::attitude::exp(&rng.vec(1.0));
        let eps = 1e-6;
        let grad = Vector3::from_fn(|i, _| {
            let d = Vector3::ith(i, eps);
            (p.potential_energy(&(q + d), &base) - p.potential_energy(&(q - d), &base)) / (2.0 * eps)
        });
        let tau = p.gravity_torque(&q, &base);
        assert!((tau + grad).norm() < 1e-8, "q = {q}: {tau} vs {}", -grad);
    }
}

#[test]
fn parallel_axis_plant_satisfies_newton_euler_mass_matrix_and_lagrange() {
    let p = Plant::new(unbalanced()).unwrap();
    let base = lively_base();
    let mut rng = Lcg(5);
    let mut worst: f64 = 0.0;
    for _ in 0..30 {
        let (q, qd, qdd) = (rng.vec(3.0), rng.vec(1.5), rng.vec(5.0));
        let t = 0.5 * (rng.next() + 1.0);
        let (wb, wbd) = base.rate_and_acceleration(t);
        let h = p.inverse_dynamics(&q, &qd, &Vector3::zeros(), &wb, &wbd);
        let m = p.mass_matrix(&q);
        for i in 0..3 {
            let col = p.inverse_dynamics(&q, &qd, &Vector3::ith(i, 1.0), &wb, &wbd) - h;
            assert!((col - m.column(i)).norm() < 1e-14, "column {i} at q = {q}");
        }
        let tau = p.inverse_dynamics(&q, &qd, &qdd, &wb, &wbd);
        let dt = 1e-4;
        let fwd = momentum(&p, &(q + qd * dt + qdd * (0.5 * dt * dt)), &(qd + qdd * dt), &base, t + dt);
        let bwd = momentum(&p, &(q - qd * dt + qdd * (0.5 * dt * dt)), &(qd - qdd * dt), &base, t - dt);
        let eps = 1e-6;
        let dt_dq = Vector3::from_fn(|i, _| {
            let d = Vector3::ith(i, eps);
            let e = |v: Vector3<f64>| p.kinetic_energy(&PlantState { q: v, qd }, &wb);
            (e(q + d) - e(q - d)) / (2.0 * eps)
        });
        let residual = (fwd - bwd) / (2.0 * dt) - dt_dq - tau;
        worst = worst.max(residual.norm() / tau.norm().max(1e-3));
    }
    assert!(worst < 1e-5, "worst relative Lagrange residual {worst:e}");
    // The parallel-axis term is in: the pitch inertia about y grew by m (x² + z²).
    let m0 = p.mass_matrix(&Vector3::zeros());
    let expected = 0.016 + 0.5 * (0.02_f64.powi(2) + 0.012_f64.powi(2));
    assert!((m0[(2, 2)] - expected).abs() < 1e-15, "{}", m0[(2, 2)]);
}

#[test]
fn energy_is_conserved_with_gravity() {
    // Frictionless, no torque, no base motion: kinetic + potential constant.
    let p = Plant::new(unbalanced().frictionless()).unwrap();
    let mut s = PlantState { q: Vector3::new(0.3, -0.7, 1.1), qd: Vector3::new(2.0, -3.0, 4.0) };
    let mut att = gimbal_core::geometry::attitude::from_euler(0.3, -0.2, 0.5);
    let att0 = att;
    let still = BaseMotion::still();
    let energy = |s: &PlantState, att: &UnitQuaternion<f64>| {
        p.kinetic_energy(s, &Vector3::zeros()) + p.potential_energy(&s.q, att)
    };
    let (e0, v0) = (energy(&s, &att), p.potential_energy(&s.q, &att));
    let dt = 1e-4;
    let mut v_range: (f64, f64) = (v0, v0);
    for k in 0..100_000 {
        p.step_rk4_with_attitude(&mut s, &mut att, f64::from(k) * dt, dt, &Vector3::zeros(), &still).unwrap();
        let v = p.potential_energy(&s.q, &att);
        v_range = (v_range.0.min(v), v_range.1.max(v));
    }
    let drift = (energy(&s, &att) - e0).abs() / e0;
    eprintln!(
        "energy with gravity: relative drift over 10 s at 0.1 ms {drift:e}, potential swing {:.4} J of {e0:.4} J",
        v_range.1 - v_range.0
    );
    assert!(drift < 1e-10, "relative drift {drift:e}");
    assert!(v_range.1 - v_range.0 > 0.05 * e0, "gravity does work in this run");
    assert_eq!(att, att0, "a still base keeps its attitude");
}

#[test]
fn base_attitude_follows_a_constant_rate_exactly_and_a_sinusoid_to_fourth_order() {
    let p = plant();
    let w = Vector3::new(0.3, -0.2, 0.5);
    let constant = BaseMotion {
        axes: [Signal::Constant { value: w.x }, Signal::Constant { value: w.y }, Signal::Constant { value: w.z }],
        lateral_m_s2: Signal::ZERO,
    };
    let mut s = PlantState::default();
    let mut att = UnitQuaternion::identity();
    for k in 0..10_000 {
        p.step_rk4_with_attitude(&mut s, &mut att, f64::from(k) * 1e-3, 1e-3, &Vector3::zeros(), &constant).unwrap();
    }
    let exact = UnitQuaternion::from_scaled_axis(w * 10.0);
    assert!(att.angle_to(&exact) < 1e-11, "{:e}", att.angle_to(&exact));
    // A varying rate: errors at h and h/2 against a fine run fall by ~16.
    let base = lively_base();
    let run = |h: f64| {
        let mut s = PlantState::default();
        let mut att = UnitQuaternion::identity();
        let n = (1.0 / h).round() as u32;
        for k in 0..n {
            p.step_rk4_with_attitude(&mut s, &mut att, f64::from(k) * h, h, &Vector3::zeros(), &base).unwrap();
        }
        att
    };
    let reference = run(1e-4);
    let (e1, e2) = (run(0.02).angle_to(&reference), run(0.01).angle_to(&reference));
    let order = (e1 / e2).log2();
    assert!((3.6..4.5).contains(&order), "order {order} ({e1:e}, {e2:e})");
}

#[test]
fn balanced_plant_ignores_the_base_attitude() {
    let p = plant();
    let s = PlantState { q: Vector3::new(0.2, 0.3, -0.4), qd: Vector3::new(0.1, 0.0, -0.2) };
    let (wb, wbd) = lively_base().rate_and_acceleration(0.3);
    let tilted = gimbal_core::geometry::attitude::from_euler(0.5, 0.4, -1.0);
    let drive = Vector3::new(0.1, -0.2, 0.05);
    assert_eq!(p.acceleration(&s, &drive, &wb, &wbd), p.acceleration_with_attitude(&s, &drive, &wb, &wbd, &tilted));
    assert_eq!(p.gravity_torque(&s.q, &tilted), Vector3::zeros());
}

#[test]
fn an_end_stop_bounds_the_angle() {
    let params =
        PlantParams { joint_upper_rad: [1e9, 1e9, 0.5], joint_lower_rad: [-1e9, -0.3, -1e9], ..PlantParams::default() };
    let p = Plant::new(params).unwrap();
    let still = BaseMotion::still();
    let mut s = PlantState::default();
    let dt = 1e-4;
    let mut max_pitch: f64 = 0.0;
    let mut min_roll: f64 = 0.0;
    // Full torque into the pitch stop and the roll lower stop for 3 s.
    let drive = Vector3::new(0.0, -1.0, 1.0);
    for k in 0..30_000 {
        p.step_rk4(&mut s, f64::from(k) * dt, dt, &drive, &still).unwrap();
        max_pitch = max_pitch.max(s.q[2]);
        min_roll = min_roll.min(s.q[1]);
    }
    eprintln!("pitch stop 0.5 rad: peak {max_pitch:.5}, rest {:.6}; roll stop -0.3: peak {min_roll:.5}", s.q[2]);
    assert!(max_pitch < 0.5 + 0.05, "pitch overshoot {max_pitch}");
    assert!(min_roll > -0.3 - 0.05, "roll overshoot {min_roll}");
    // At rest the spring carries the drive: penetration = 1 N·m / 1000 N·m/rad.
    assert!((s.q[2] - (0.5 + 1.0 / 1000.0)).abs() < 2e-5, "pitch rests at {}", s.q[2]);
    assert!((s.q[1] - (-0.3 - 1.0 / 1000.0)).abs() < 2e-5, "roll rests at {}", s.q[1]);
    assert!(s.qd.norm() < 1e-3, "{}", s.qd);
    // Inside the range: no stop torque; beyond: it pushes back, never pulls in.
    assert_eq!(p.end_stop_torque(&Vector3::new(0.0, 0.0, 0.49), &Vector3::new(0.0, 0.0, 5.0)), None);
    let out = p.end_stop_torque(&Vector3::new(0.0, 0.0, 0.501), &Vector3::new(0.0, 0.0, -10.0)).unwrap();
    assert_eq!(out[2], 0.0, "leaving the stop fast: the damper does not hold it back");
    let push = p.end_stop_torque(&Vector3::new(0.0, -0.31, 0.0), &Vector3::zeros()).unwrap();
    assert!((push[1] - 10.0).abs() < 1e-9 && push[2] == 0.0, "{push}");
}

#[test]
fn new_plant_parameters_are_validated_by_name() {
    let check = |f: &dyn Fn(&mut PlantParams), field: &str| {
        let mut p = PlantParams::default();
        f(&mut p);
        let msg = p.validate().unwrap_err().to_string();
        assert!(msg.contains(field), "{field}: {msg}");
    };
    check(&|p| p.mass_kg[1] = -0.1, "plant.mass_kg[1]");
    check(&|p| p.mass_kg[2] = f64::NAN, "plant.mass_kg[2]");
    check(&|p| p.cg_offset_m[7] = f64::INFINITY, "plant.cg_offset_m[7]");
    check(&|p| p.end_stop_stiffness_nm_per_rad = -1.0, "plant.end_stop_stiffness_nm_per_rad");
    check(&|p| p.end_stop_damping_nm_s_per_rad = f64::NAN, "plant.end_stop_damping_nm_s_per_rad");
    check(&|p| p.joint_upper_rad[0] = -2e9, "plant.joint_upper_rad[0]");
    check(&|p| p.joint_lower_rad[1] = f64::NAN, "plant.joint_lower_rad[1]");
    check(&|p| p.initial_joint_angles_rad[2] = f64::NAN, "plant.initial_joint_angles_rad[2]");
    check(&|p| p.initial_joint_angles_rad[1] = std::f64::consts::FRAC_PI_2, "plant.initial_joint_angles_rad[1]");
    check(
        &|p| {
            p.joint_upper_rad[2] = 0.5;
            p.initial_joint_angles_rad[2] = 0.6;
        },
        "plant.initial_joint_angles_rad[2]",
    );
    let mut p = PlantParams::default();
    let e = p.set_one("plant.cg_offset_m", &ParamValue::DoubleArray(vec![0.0; 3])).unwrap_err();
    assert!(matches!(e, ParamError::WrongLength { expected: 9, got: 3, .. }), "{e}");
    let e = p.set_one("plant.mass_kg", &ParamValue::DoubleArray(vec![0.0; 2])).unwrap_err();
    assert!(e.to_string().contains("plant.mass_kg"), "{e}");
    p.set_one("plant.cg_offset_m", &ParamValue::DoubleArray((0..9).map(f64::from).collect())).unwrap();
    assert_eq!(p.cg_offset(1), Vector3::new(3.0, 4.0, 5.0));
    for name in [
        "plant.initial_joint_angles_rad",
        "plant.mass_kg",
        "plant.cg_offset_m",
        "plant.joint_lower_rad",
        "plant.joint_upper_rad",
        "plant.end_stop_stiffness_nm_per_rad",
        "plant.end_stop_damping_nm_s_per_rad",
    ] {
        assert!(PlantParams::default().describe().iter().any(|d| d.name == name), "{name} described");
    }
}

/// The controller's frame-motion feed-forward models the same chain on its
/// own (its inertias are parameters): with the plant's inertias its torque
/// is the plant's inverse dynamics at its demand, and the plant driven with
/// it (plus its friction) keeps the payload's inertial acceleration zero.
#[test]
fn the_frame_feedforward_model_is_the_plant_s_inverse_dynamics() {
    use gimbal_core::control::feedforward::{FrameFeedforward, VehicleMotion};
    use gimbal_core::geometry::kinematics::jacobian;
    let p = plant();
    let pp = p.params().clone();
    let f = FrameFeedforward {
        enabled: true,
        inertia_azimuth_kg_m2: pp.inertia_azimuth_kg_m2,
        inertia_roll_kg_m2: pp.inertia_roll_kg_m2,
        inertia_pitch_kg_m2: pp.inertia_pitch_kg_m2,
        ..FrameFeedforward::default()
    };
    let mut rng = Lcg(7);
    for _ in 0..200 {
        let q = rng.vec(1.2);
        let v = VehicleMotion { rate_rad_s: rng.vec(1.5).into(), accel_rad_s2: rng.vec(10.0).into() };
        let Some(d) = f.demand(q.into(), [0.0; 3], &v) else { continue };
        let (qd, qdd) = (Vector3::from(d.joint_rate_rad_s), Vector3::from(d.joint_accel_rad_s2));
        let (wb, wbd) = (Vector3::from(v.rate_rad_s), Vector3::from(v.accel_rad_s2));
        let tau = p.inverse_dynamics(&q, &qd, &qdd, &wb, &wbd);
        assert!((tau - Vector3::from(d.torque_nm)).norm() < 1e-12, "q {q:?}: plant {tau:?} model {:?}", d.torque_nm);
        // The payload's inertial acceleration with q̈_d: J q̈_d + (its rest) = 0,
        // from the plant's own inverse dynamics (the rest is where q̈ = 0).
        let m = p.mass_matrix(&q);
        let rest = m.try_inverse().unwrap() * (tau - p.inverse_dynamics(&q, &qd, &Vector3::zeros(), &wb, &wbd));
        assert!((rest - qdd).norm() < 1e-9 * (1.0 + qdd.norm()), "M⁻¹(τ − h) {rest:?} vs q̈_d {qdd:?}");
        assert!(jacobian(&q).determinant().abs() > 0.05);
    }
}
