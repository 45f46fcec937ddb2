//! Pointing the camera at a place: the payload attitude whose x axis (the
//! optical axis, REP-103 forward) lies along a line of sight, with the
//! horizon level, continuous through nadir and zenith.
//!
//! The upright attitude for a line of sight x̂ has y = ẑ × x̂ (normalised:
//! the image's left, horizontal) and z = x̂ × y (the image's up). It is not
//! defined when x̂ is vertical, and passing through the vertical it turns
//! by half a turn about x̂ at once: a straight pass over the target would
//! ask the payload for an infinite rate. [`LookAt`] therefore commands the
//! upright attitude turned about the line of sight by an angle ψ, chosen
//! every step so that the command is continuous, and brought back to 0 (the
//! image upright) at a bounded rate. A turn about x̂ does not move the
//! optical axis, so the camera stays on the target throughout; only the
//! image's roll lags.

#[allow(unused_imports)]
use crate::prelude::*;

use core::f64::consts::{PI, TAU};

use nalgebra::{Matrix3, Rotation3, UnitQuaternion, Vector3};

use super::attitude;

/// Below this |ẑ × x̂| (the sine of the angle between the line of sight and
/// the vertical) the upright attitude is taken as undefined.
pub const VERTICAL_SIN: f64 = 1e-9;

/// The upright attitude (payload → reference) for the line of sight `los`
/// (any length): x along `los`, y horizontal, z up in the image. None when
/// `los` is not finite, zero, or vertical within [`VERTICAL_SIN`].
#[must_use]
pub fn upright(los: &Vector3<f64>) -> Option<UnitQuaternion<f64>> {
    let n = los.norm();
    if !n.is_finite() || n <= 0.0 {
        return None;
    }
    let x = los / n;
    let y = Vector3::z().cross(&x);
    let s = y.norm();
    if s < VERTICAL_SIN {
        return None;
    }
    Some(frame(&x, &(y / s)))
}

/// The attitude with axes `x` and `y` (unit, orthogonal; z = x × y).
fn frame(x: &Vector3<f64>, y: &Vector3<f64>) -> UnitQuaternion<f64> {
    let z = x.cross(y);
    let m = Matrix3::from_columns(&[*x, *y, z]);
    UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(m))
}

/// The angle (rad, in (−π, π]) of the twist of `p` about x.
fn twist_x(p: &UnitQuaternion<f64>) -> f64 {
    wrap(2.0 * p.i.atan2(p.w))
}

/// `a` wrapped into (−π, π].
fn wrap(a: f64) -> f64 {
    let a = a % TAU;
    if a > PI {
        a - TAU
    } else if a <= -PI {
        a + TAU
    } else {
        a
    }
}

/// The pointing command from step to step: continuous through the vertical,
/// upright again at a bounded rate.
#[derive(Debug, Clone, Copy, Default)]
pub struct LookAt {
    /// The last attitude commanded (payload → reference).
    last: Option<UnitQuaternion<f64>>,
}

impl LookAt {
    /// A command that starts from `from` (the payload's attitude now, so the
    /// first command turns it the short way), or from upright without one.
    #[must_use]
    pub fn starting_at(from: Option<UnitQuaternion<f64>>) -> Self {
        Self { last: from }
    }

    /// The last attitude commanded.
    #[must_use]
    pub fn last(&self) -> Option<UnitQuaternion<f64>> {
        self.last
    }

    /// The attitude for line of sight `los`, `dt_s` after the last step:
    /// the upright attitude turned about `los` by the angle closest to the
    /// last command, that angle brought towards 0 by at most
    /// `upright_rate_rad_s`·dt. Vertical `los`: the last command's y axis
    /// projected square to `los`. None (and nothing changed) when `los` is
    /// not finite or zero, or vertical before any command.
    pub fn step(&mut self, los: &Vector3<f64>, dt_s: f64, upright_rate_rad_s: f64) -> Option<UnitQuaternion<f64>> {
        let n = los.norm();
        if !n.is_finite() || n <= 0.0 {
            return None;
        }
        let x = los / n;
        let q = match (upright(&x), self.last) {
            (Some(u), None) => u,
            (Some(u), Some(last)) => {
                // ψ: the twist about x of the last command against upright
                // (the x axes differ by this step's motion only, so the
                // twist is well defined), then towards 0.
                let psi = twist_x(&(u.inverse() * last));
                let step = (upright_rate_rad_s * dt_s).max(0.0);
                let psi = psi - psi.clamp(-step, step);
                u * UnitQuaternion::from_axis_angle(&Vector3::x_axis(), psi)
            }
            (None, Some(last)) => {
                let y_last = last * Vector3::y();
                let y = y_last - x * x.dot(&y_last);
                let s = y.norm();
                if s < VERTICAL_SIN {
                    // The last y along the line of sight: the last z instead.
                    let z_last = last * Vector3::z();
                    let z = z_last - x * x.dot(&z_last);
                    frame(&x, &(z.cross(&x) / z.norm()))
                } else {
                    frame(&x, &(y / s))
                }
            }
            (None, None) => return None,
        };
        self.last = Some(q);
        Some(q)
    }
}

/// The body rate (rad/s, body axes of `a`) that turns `a` into `b` in `dt_s`.
#[must_use]
pub fn rate_between(a: &UnitQuaternion<f64>, b: &UnitQuaternion<f64>, dt_s: f64) -> Vector3<f64> {
    if dt_s <= 0.0 {
        return Vector3::zeros();
    }
    attitude::log(&(a.inverse() * b)) / dt_s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn axis(q: &UnitQuaternion<f64>) -> Vector3<f64> {
        q * Vector3::x()
    }

    #[test]
    fn upright_points_x_along_the_line_of_sight_with_a_level_horizon() {
        for los in [Vector3::new(1.0, 0.0, 0.0), Vector3::new(3.0, -4.0, -2.0), Vector3::new(-1.0, 0.2, 5.0)] {
            let q = upright(&los).unwrap();
            assert!((axis(&q) - los.normalize()).norm() < 1e-12, "{los:?}");
            // y horizontal, z up in the image.
            assert!((q * Vector3::y()).z.abs() < 1e-12);
            assert!((q * Vector3::z()).z > 0.0);
        }
        // Level flight ahead: identity; left: yaw 90°.
        assert!(upright(&Vector3::x()).unwrap().angle() < 1e-12);
        let left = upright(&Vector3::y()).unwrap();
        assert!(left.angle_to(&attitude::from_euler(0.0, 0.0, PI / 2.0)) < 1e-12);
        // Down 45° ahead: REP-103 pitch +45°.
        let down = upright(&Vector3::new(1.0, 0.0, -1.0)).unwrap();
        assert!(down.angle_to(&attitude::from_euler(0.0, PI / 4.0, 0.0)) < 1e-12);
        assert!(upright(&Vector3::new(0.0, 0.0, -1.0)).is_none());
        assert!(upright(&Vector3::zeros()).is_none());
        assert!(upright(&Vector3::new(f64::NAN, 0.0, 0.0)).is_none());
    }

    /// A straight pass over the target at 10 m height and 5 m/s, 1 kHz: the
    /// optical axis is on the target at every step, the command is
    /// continuous (no step turns by more than the line of sight's motion
    /// plus the upright rate allows), and after the pass the image is
    /// upright again.
    #[test]
    fn a_straight_pass_over_the_target_goes_through_nadir_continuously() {
        let (h, v, dt, rate) = (10.0, 5.0, 1e-3, 1.0);
        let mut look = LookAt::default();
        let mut last: Option<UnitQuaternion<f64>> = None;
        let mut worst_step = 0.0_f64;
        let mut most_tilted = 0.0_f64;
        let mut t = -6.0;
        while t <= 6.0 {
            // Vehicle at (v t, 0, h), target at the origin: through nadir at t = 0
            // (here exactly: t takes the value 0 within rounding).
            let los = Vector3::new(-v * t, 1e-12 * t, -h);
            let q = look.step(&los, dt, rate).unwrap();
            assert!((axis(&q) - los.normalize()).norm() < 1e-9, "t {t}");
            if let Some(p) = last {
                worst_step = worst_step.max(p.angle_to(&q));
            }
            if let Some(u) = upright(&los) {
                most_tilted = most_tilted.max(q.angle_to(&u));
            }
            last = Some(q);
            t += dt;
        }
        // The line of sight turns at most v/h = 0.5 rad/s, the image at most
        // `rate`: a step turns at most their sum times dt.
        assert!(worst_step <= (v / h + rate) * dt * 1.001, "{worst_step}");
        // Through nadir the upright attitude turned by half a turn at once;
        // the command did not: it was up to π off upright, then came back.
        assert!(most_tilted > 3.0, "{most_tilted}");
        // 6 s after nadir (π/rate ≈ 3.1 s of turning): upright again.
        let q = last.unwrap();
        assert!((q * Vector3::z()).z > 0.0 && (q * Vector3::y()).z.abs() < 1e-9);
        assert!(q.angle_to(&upright(&axis(&q)).unwrap()) < 1e-9);
    }

    #[test]
    fn exactly_vertical_keeps_the_last_roll_and_refuses_without_one() {
        let mut look = LookAt::default();
        assert!(look.step(&Vector3::new(0.0, 0.0, -1.0), 1e-3, 1.0).is_none());
        let q0 = look.step(&Vector3::new(1.0, 0.0, -100.0), 1e-3, 1.0).unwrap();
        let q1 = look.step(&Vector3::new(0.0, 0.0, -1.0), 1e-3, 1.0).unwrap();
        assert!((axis(&q1) - Vector3::new(0.0, 0.0, -1.0)).norm() < 1e-12);
        assert!(q0.angle_to(&q1) < 0.011, "{}", q0.angle_to(&q1));
        assert!(look.step(&Vector3::new(f64::INFINITY, 0.0, 0.0), 1e-3, 1.0).is_none());
        assert!(look.last().unwrap().angle_to(&q1) < 1e-15, "a bad line of sight changes nothing");
    }

    #[test]
    fn the_first_command_from_the_payload_s_attitude_turns_the_short_way() {
        // Payload rolled 170°: the first command keeps that roll about the
        // line of sight (then rights it at the upright rate).
        let from = attitude::from_euler(170_f64.to_radians(), 0.0, 0.0);
        let mut look = LookAt::starting_at(Some(from));
        let q = look.step(&Vector3::x(), 1e-3, 1.0).unwrap();
        assert!(q.angle_to(&from) < 1.01e-3, "{}", q.angle_to(&from));
    }

    #[test]
    fn rate_between_recovers_a_constant_body_rate() {
        let a = attitude::from_euler(0.1, -0.4, 1.0);
        let w = Vector3::new(0.2, -0.3, 0.5);
        let b = attitude::integrate(&a, &w, 0.01);
        assert!((rate_between(&a, &b, 0.01) - w).norm() < 1e-12);
        assert_eq!(rate_between(&a, &b, 0.0), Vector3::zeros());
    }
}
