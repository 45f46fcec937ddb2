//! Integration of the plant: classical RK4 with a zero-order-hold drive,
//! the base motion sampled at the stage times, optionally carrying the
//! joints' sin/cos from substep to substep.

use nalgebra::{Quaternion, UnitQuaternion, Vector3};

use super::{Plant, PlantError, PlantState, gravity_in_base};
use crate::signal::BaseMotion;
use gimbal_core::geometry::kinematics::Rotations;
use gimbal_core::geometry::trig;

impl Plant {
    /// One classical RK4 step of length `dt_s` from time `t_s`, with the drive
    /// torque held constant (zero-order hold) and the base motion evaluated
    /// at t, t + dt/2 and t + dt. The base counts as level at `t_s` (for the
    /// gravity torque of an unbalanced gimbal); [`Plant::step_rk4_with_attitude`]
    /// carries the base attitude along.
    ///
    /// # Errors
    /// As [`Plant::step_rk4_with_attitude`].
    pub fn step_rk4(
        &self,
        state: &mut PlantState,
        t_s: f64,
        dt_s: f64,
        drive_nm: &Vector3<f64>,
        base: &BaseMotion,
    ) -> Result<(), PlantError> {
        let mut level = UnitQuaternion::identity();
        self.step_rk4_with_attitude(state, &mut level, t_s, dt_s, drive_nm, base)
    }

    /// One classical RK4 step of the joints and of the base attitude
    /// together: `base_attitude` (active, base → reference frame) follows
    /// q̇_B = ½ q_B ⊗ ω_B through the same stages (4th order; renormalized
    /// at the end), and the gravity torque at each stage uses the stage's
    /// base attitude. The drive torque is held (zero-order hold).
    ///
    /// # Errors
    /// [`PlantError::InvalidStep`] for a non-finite or non-positive `dt_s`,
    /// [`PlantError::NonFiniteTorque`] for a non-finite drive torque,
    /// [`PlantError::Diverged`] if the new state is not finite. On error the
    /// state and the attitude are unchanged.
    pub fn step_rk4_with_attitude(
        &self,
        state: &mut PlantState,
        base_attitude: &mut UnitQuaternion<f64>,
        t_s: f64,
        dt_s: f64,
        drive_nm: &Vector3<f64>,
        base: &BaseMotion,
    ) -> Result<(), PlantError> {
        let mut sc = JointSinCos::of(state);
        self.step_rk4_carrying(state, base_attitude, &mut sc, t_s, dt_s, drive_nm, base)
    }

    /// [`Plant::step_rk4_with_attitude`] with the joint angles' sin/cos
    /// `sc` given (those of `state.q`) and carried to the new state by angle
    /// addition: consecutive substeps then need no `sin_cos` of the joints.
    /// The carried values drift from `sin_cos(q)` by about an ulp per step;
    /// [`crate::Simulator::advance`] starts each control period afresh.
    ///
    /// # Errors
    /// As [`Plant::step_rk4_with_attitude`]; on error `sc` is unchanged too.
    #[allow(clippy::too_many_arguments)]
    pub fn step_rk4_carrying(
        &self,
        state: &mut PlantState,
        base_attitude: &mut UnitQuaternion<f64>,
        sc: &mut JointSinCos,
        t_s: f64,
        dt_s: f64,
        drive_nm: &Vector3<f64>,
        base: &BaseMotion,
    ) -> Result<(), PlantError> {
        if !(dt_s.is_finite() && dt_s > 0.0) {
            return Err(PlantError::InvalidStep { dt_s });
        }
        if let Some(index) = drive_nm.iter().position(|x| !x.is_finite()) {
            return Err(PlantError::NonFiniteTorque { index, value: drive_nm[index] });
        }
        // The drive is held over the step: clamped once.
        let drive = self.clamp_drive(drive_nm);
        // sin/cos of the joint angles once, at the start; each later stage
        // is the start shifted by δ = k·h, by angle addition.
        let sc0 = sc.0;
        let rotations = |dq: &Vector3<f64>| {
            Rotations::from_sin_cos(&std::array::from_fn(|i| trig::rotate(sc0[i], trig::sin_cos_small(dq[i]))))
        };
        let f = |b: &(Vector3<f64>, Vector3<f64>), rot: &Rotations, s: &PlantState, att: &Quaternion<f64>| {
            self.stage_derivative(b, rot, s, att, &drive)
        };
        let stage = |k: &(Vector3<f64>, Vector3<f64>, Quaternion<f64>), h: f64| {
            let dq = k.0 * h;
            (rotations(&dq), PlantState { q: state.q + dq, qd: state.qd + k.1 * h })
        };
        let q0 = base_attitude.into_inner();
        let half = 0.5 * dt_s;
        let mut base_carry = sc.1;
        let [b0, b1, b2] = base.rk4_samples_carrying(t_s, dt_s, &mut base_carry);
        let k1 = f(&b0, &Rotations::from_sin_cos(&sc0), state, &q0);
        let (r2, s2) = stage(&k1, half);
        let k2 = f(&b1, &r2, &s2, &(q0 + k1.2 * half));
        let (r3, s3) = stage(&k2, half);
        let k3 = f(&b1, &r3, &s3, &(q0 + k2.2 * half));
        let (r4, s4) = stage(&k3, dt_s);
        let k4 = f(&b2, &r4, &s4, &(q0 + k3.2 * dt_s));
        let next = PlantState {
            q: state.q + (k1.0 + 2.0 * k2.0 + 2.0 * k3.0 + k4.0) * (dt_s / 6.0),
            qd: state.qd + (k1.1 + 2.0 * k2.1 + 2.0 * k3.1 + k4.1) * (dt_s / 6.0),
        };
        let att = q0 + (k1.2 + k2.2 * 2.0 + k3.2 * 2.0 + k4.2) * (dt_s / 6.0);
        if !next.is_finite() || !att.coords.iter().all(|x| x.is_finite()) {
            return Err(PlantError::Diverged { t_s: t_s + dt_s });
        }
        let dq = next.q - state.q;
        *sc = JointSinCos(std::array::from_fn(|i| trig::rotate(sc0[i], trig::sin_cos_small(dq[i]))), base_carry);
        *state = next;
        // One Newton step towards |q| = 1, q (3 − |q|²)/2: the RK4 step
        // leaves |q|² within ~1e-15 of 1, so this is exact to rounding
        // without a square root and a division per substep.
        *base_attitude = UnitQuaternion::new_unchecked(att * (0.5 * (3.0 - att.norm_squared())));
        Ok(())
    }

    /// One RK4 stage's derivative: (q̇, q̈, q̇_B) at joint state `s` with
    /// rotations `rot`, base attitude `att` and base rate and acceleration
    /// `b`, under the clamped drive `drive`. Called, not inlined: four
    /// inlined copies measured 30 % slower (405 against 312 ns per substep),
    /// one shared body 5 % faster than the closure it replaced.
    #[inline(never)]
    fn stage_derivative(
        &self,
        b: &(Vector3<f64>, Vector3<f64>),
        rot: &Rotations,
        s: &PlantState,
        att: &Quaternion<f64>,
        drive: &Vector3<f64>,
    ) -> (Vector3<f64>, Vector3<f64>, Quaternion<f64>) {
        let g = self.unbalance.is_some().then(|| gravity_in_base(&UnitQuaternion::new_normalize(*att)));
        // Quaternion rate ½ q ⊗ (0, ω).
        let qdot = att * Quaternion::from_imag(b.0) * 0.5;
        (s.qd, self.acceleration_at(rot, s, drive, &b.0, &b.1, g.as_ref()), qdot)
    }
}

/// (sin, cos) of the three joint angles, carried from substep to substep by
/// [`Plant::step_rk4_carrying`], with the base motion's phasor at the end
/// of the last substep ([`BaseMotion::rk4_samples_carrying`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointSinCos(pub [(f64, f64); 3], Option<(f64, (f64, f64))>);

impl JointSinCos {
    /// The sin/cos of `state.q`, computed (the base phasor afresh at the next substep).
    #[must_use]
    pub fn of(state: &PlantState) -> Self {
        Self(std::array::from_fn(|i| state.q[i].sin_cos()), None)
    }
}
