//! The payload attitude estimate: gyro integration by the exact exponential,
//! optionally corrected by the accelerometer (Mahony's explicit
//! complementary filter, with gyro-bias estimation), or taken from the IMU
//! driver's own `orientation`.
//!
//! Pure code: no clock, no I/O, no allocation in an update.
//!
//! Frames: the reference frame is earth-fixed, z up (REP-103), yaw zero at
//! start/reset (see the runtime for how the first attitude is chosen); the
//! attitude is active, payload → reference, as ROS quaternions are.

#[allow(unused_imports)]
use crate::prelude::*;

use nalgebra::{UnitQuaternion, Vector3};

use crate::geometry::attitude;
use crate::params::Rule;

/// Standard gravity, m/s²: the accelerometer's magnitude at rest.
pub const GRAVITY_M_S2: f64 = 9.806_65;

crate::spelled_enum! {
/// Where the attitude comes from. Parameter `attitude.source`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum AttitudeSource("attitude source") {
    /// Gyro integration only: drifts with the gyro bias.
    Gyro => "gyro",
    /// Gyro integration corrected in roll and pitch by the accelerometer,
    /// with the gyro bias estimated (Mahony). Yaw stays gyro-integrated.
    Complementary => "complementary",
    /// The IMU driver's `orientation` (an IMU message without one is refused).
    ImuOrientation => "imu_orientation",
}
}

crate::spelled_enum! {
/// What holds the estimate's heading (and its horizon when the vehicle
/// accelerates). Parameter `attitude.heading_source`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum HeadingSource("heading source") {
    /// Nothing: yaw is gyro-integrated and drifts with the gyro bias.
    None => "none",
    /// The vehicle's attitude (the autopilot's estimate) carried through
    /// the joint angles: the complementary filter corrects all three axes
    /// towards it instead of towards the accelerometer, so yaw holds the
    /// earth heading without drift and the horizon holds through sustained
    /// acceleration. Needs `attitude.source: complementary`.
    Vehicle => "vehicle",
}
}

/// Gains and thresholds of the estimator (parameters `attitude.*`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AttitudeParams {
    /// Where the attitude comes from.
    pub source: AttitudeSource,
    /// What holds the heading.
    pub heading_source: HeadingSource,
    /// Mahony proportional gain k_P (roll/pitch correction time constant 1/k_P), 1/s.
    pub kp_per_s: f64,
    /// Mahony integral gain k_I (gyro-bias estimation), 1/s².
    pub ki_per_s2: f64,
    /// The accelerometer is ignored while |‖a‖ − g| exceeds this, m/s².
    pub accel_tolerance_m_s2: f64,
    /// Clamp of the gyro-bias estimate per axis, rad/s.
    pub max_bias_rad_s: f64,
}

crate::param_table! {
    AttitudeParams {
        source = AttitudeSource::Complementary => (
            "attitude.source", "", Rule::None,
            "attitude estimate: gyro | complementary (accelerometer-corrected, gyro bias estimated) | imu_orientation"
        ),
        heading_source = HeadingSource::None => (
            "attitude.heading_source", "", Rule::None,
            "heading (and horizon) from: none (yaw gyro-integrated) | vehicle (the vehicle's attitude through the joints; needs source complementary)"
        ),
        kp_per_s = 1.0 => ("attitude.kp_per_s", "1/s", Rule::NonNegative, "complementary filter proportional gain"),
        // The bias settles in about 40 s.
        ki_per_s2 = 0.05 => (
            "attitude.ki_per_s2", "1/s²", Rule::NonNegative, "complementary filter bias (integral) gain"
        ),
        // Beyond: the payload is being accelerated, or the reading is bad.
        accel_tolerance_m_s2 = 1.0 => (
            "attitude.accel_tolerance_m_s2", "m/s²", Rule::Positive,
            "ignore the accelerometer while | |a| - g | exceeds this"
        ),
        // 5.7 °/s, beyond any MEMS gyro's bias.
        max_bias_rad_s = 0.1 => (
            "attitude.max_bias_rad_s", "rad/s", Rule::NonNegative, "clamp of the gyro-bias estimate per axis"
        ),
    }
}

/// What one update used.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct AttitudeUpdate {
    /// The accelerometer corrected the estimate.
    pub accel_used: bool,
    /// An accelerometer reading was given but ignored (beyond the tolerance).
    pub accel_ignored: bool,
    /// A reference attitude corrected the estimate (the accelerometer was not used).
    pub reference_used: bool,
}

/// The attitude estimator's state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AttitudeEstimator {
    q: UnitQuaternion<f64>,
    bias: Vector3<f64>,
    initialized: bool,
}

impl Default for AttitudeEstimator {
    fn default() -> Self {
        Self { q: UnitQuaternion::identity(), bias: Vector3::zeros(), initialized: false }
    }
}

impl AttitudeEstimator {
    /// Whether an initial attitude has been set since start or reset.
    #[must_use]
    pub fn initialized(&self) -> bool {
        self.initialized
    }

    /// Forgets the attitude and the bias estimate.
    pub fn reset(&mut self) {
        *self = Self::default();
    }

    /// Sets the attitude (the bias estimate is kept).
    pub fn set(&mut self, q: UnitQuaternion<f64>) {
        self.q = q;
        self.initialized = true;
    }

    /// The attitude estimate (payload → reference).
    #[must_use]
    pub fn attitude(&self) -> UnitQuaternion<f64> {
        self.q
    }

    /// The gyro-bias estimate (payload x, y, z), rad/s.
    #[must_use]
    pub fn bias(&self) -> Vector3<f64> {
        self.bias
    }

    /// `from` tilted by the smallest rotation that makes its "up" agree with
    /// a specific-force reading (which points up at rest): the levelled
    /// start. The rotation is about a horizontal axis, so `from`'s heading
    /// is kept, at every pose: unlike roll and pitch from atan2 of the
    /// reading's components, it stays defined at and near nadir, where the
    /// reading lies along the payload's x axis.
    #[must_use]
    pub fn levelled(accel: &Vector3<f64>, from: &UnitQuaternion<f64>) -> UnitQuaternion<f64> {
        let v = from.inverse_transform_vector(&Vector3::z());
        let a = accel.normalize();
        // d takes the measured up onto the predicted one: (from ⊗ d)⁻¹ z = a.
        let d = UnitQuaternion::rotation_between(&a, &v).unwrap_or_else(|| {
            // Upside down: half a turn about any axis across the reading.
            let across = a.cross(&Vector3::x());
            let across = if across.norm() > 0.5 { across } else { a.cross(&Vector3::y()) };
            UnitQuaternion::from_axis_angle(&nalgebra::Unit::new_normalize(across), core::f64::consts::PI)
        });
        from * d
    }

    /// Advances by one sample of `dt_s` with the gyro reading `gyro` (payload
    /// axes, rad/s) and, for the complementary source, the specific force
    /// `accel` (payload axes, m/s²). Returns the bias-corrected rate to feed
    /// the controller (the gyro unchanged when no bias is estimated) and
    /// what was used. `params` are validated.
    pub fn update(
        &mut self,
        params: &AttitudeParams,
        gyro: &Vector3<f64>,
        accel: Option<&Vector3<f64>>,
        dt_s: f64,
    ) -> (Vector3<f64>, AttitudeUpdate) {
        self.update_with_reference(params, gyro, accel, None, dt_s)
    }

    /// [`Self::update`] with a reference attitude (payload → reference
    /// frame) from elsewhere, e.g. the vehicle's attitude composed with the
    /// joint angles: for the complementary source, the estimate is then
    /// corrected towards it on all three axes (the rotation error
    /// log(q̂⁻¹ q_ref), with the same k_P and k_I) and the accelerometer is
    /// not used (a vehicle in a turn accelerates it). Without a reference,
    /// or for the other sources, it is [`Self::update`].
    pub fn update_with_reference(
        &mut self,
        params: &AttitudeParams,
        gyro: &Vector3<f64>,
        accel: Option<&Vector3<f64>>,
        reference: Option<&UnitQuaternion<f64>>,
        dt_s: f64,
    ) -> (Vector3<f64>, AttitudeUpdate) {
        let mut used = AttitudeUpdate::default();
        if params.source != AttitudeSource::Complementary {
            // Gyro integration (also between driver orientations, which
            // replace the estimate on arrival).
            self.q = attitude::integrate(&self.q, gyro, dt_s);
            return (*gyro, used);
        }
        let rate = gyro - self.bias;
        let mut correction = Vector3::zeros();
        if let Some(r) = reference {
            let err = attitude::log(&(self.q.inverse() * r));
            correction = params.kp_per_s * err;
            let m = params.max_bias_rad_s;
            self.bias = (self.bias - dt_s * params.ki_per_s2 * err).map(|b| b.clamp(-m, m));
            used.reference_used = true;
        } else if let Some(a) = accel {
            let norm = a.norm();
            if (norm - GRAVITY_M_S2).abs() <= params.accel_tolerance_m_s2 && norm > 0.0 {
                // Measured (â) and predicted (v̂) "up" in payload axes; the
                // error â × v̂ is the small rotation that lines them up.
                let a_hat = a / norm;
                let v_hat = self.q.inverse_transform_vector(&Vector3::z());
                let err = a_hat.cross(&v_hat);
                correction = params.kp_per_s * err;
                let m = params.max_bias_rad_s;
                self.bias = (self.bias - dt_s * params.ki_per_s2 * err).map(|b| b.clamp(-m, m));
                used.accel_used = true;
            } else {
                used.accel_ignored = true;
            }
        }
        self.q = attitude::integrate(&self.q, &(rate + correction), dt_s);
        (rate, used)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn up_in(q: &UnitQuaternion<f64>) -> Vector3<f64> {
        q.inverse_transform_vector(&Vector3::new(0.0, 0.0, GRAVITY_M_S2))
    }

    #[test]
    fn gyro_source_integrates_exactly() {
        let p = AttitudeParams { source: AttitudeSource::Gyro, ..AttitudeParams::default() };
        let mut est = AttitudeEstimator::default();
        let w = Vector3::new(0.1, -0.2, 0.3);
        for _ in 0..1000 {
            est.update(&p, &w, None, 1e-3);
        }
        assert!(est.attitude().angle_to(&attitude::exp(&w)) < 1e-12);
    }

    #[test]
    fn complementary_converges_from_a_wrong_roll() {
        let p = AttitudeParams::default();
        let truth = attitude::from_euler(0.0, -0.5, 0.0);
        let mut est = AttitudeEstimator::default();
        est.set(attitude::from_euler(20_f64.to_radians(), -0.5, 0.0));
        let a = up_in(&truth);
        // 120 s: the tilt settles in about 1/k_P = 1 s, but the transient
        // charges the bias estimate, which drains with about k_P/k_I = 20 s.
        for _ in 0..120_000 {
            est.update(&p, &Vector3::zeros(), Some(&a), 1e-3);
        }
        // The accelerometer fixes the tilt (the direction of "up" in
        // payload axes), not the heading about the vertical.
        let tilt = up_in(&est.attitude()).angle(&a);
        assert!(tilt < 0.05_f64.to_radians(), "tilt error {} deg", tilt.to_degrees());
    }

    #[test]
    fn complementary_estimates_a_constant_bias_within_five_percent() {
        let p = AttitudeParams::default();
        let truth = attitude::from_euler(0.0, 0.0, 0.0);
        let bias = Vector3::new(0.5_f64.to_radians(), -0.5_f64.to_radians(), 0.0);
        let mut est = AttitudeEstimator::default();
        est.set(truth);
        let a = up_in(&truth);
        for _ in 0..300_000 {
            est.update(&p, &bias, Some(&a), 1e-3);
        }
        let b = est.bias();
        for i in 0..2 {
            assert!((b[i] - bias[i]).abs() < 0.05 * bias[i].abs(), "axis {i}: {} vs {}", b[i], bias[i]);
        }
        let e = attitude::to_euler(&est.attitude());
        assert!(e[0].abs() < 0.01 && e[1].abs() < 0.01, "{e:?}");
    }

    #[test]
    fn accelerometer_beyond_the_tolerance_is_ignored() {
        let p = AttitudeParams::default();
        let mut est = AttitudeEstimator::default();
        est.set(attitude::from_euler(0.3, 0.0, 0.0));
        let (_, used) = est.update(&p, &Vector3::zeros(), Some(&Vector3::new(0.0, 0.0, 15.0)), 1e-3);
        assert!(used.accel_ignored && !used.accel_used);
        assert!((attitude::to_euler(&est.attitude())[0] - 0.3).abs() < 1e-12);
        let (_, used) = est.update(&p, &Vector3::zeros(), Some(&Vector3::zeros()), 1e-3);
        assert!(used.accel_ignored, "an all-zero reading (no accelerometer) is ignored");
    }

    #[test]
    fn levelled_start_takes_the_tilt_from_gravity_and_keeps_the_heading_at_every_pose() {
        let truth = attitude::from_euler(0.2, -1.2, 0.7);
        let q = AttitudeEstimator::levelled(&up_in(&truth), &truth);
        assert!(q.angle_to(&truth) < 1e-12);
        // From a start 3° off in roll and pitch, at nadir too: the tilt is the
        // reading's, the heading the start's.
        for pitch in [-90.0_f64, -45.0, 0.0, 89.99, 90.0] {
            let truth = attitude::from_euler(0.0, pitch.to_radians(), 0.4);
            let from = attitude::exp(&Vector3::new(0.05, -0.03, 0.0)) * truth;
            let q = AttitudeEstimator::levelled(&up_in(&truth), &from);
            assert!(up_in(&q).angle(&up_in(&truth)) < 1e-7, "pitch {pitch}");
            let h = attitude::heading_error(&q, &truth);
            assert!(h.abs() < 0.2_f64.to_radians(), "pitch {pitch}: heading moved {h}");
        }
        let flipped = AttitudeEstimator::levelled(&Vector3::new(0.0, 0.0, -GRAVITY_M_S2), &UnitQuaternion::identity());
        assert!(up_in(&flipped).angle(&Vector3::new(0.0, 0.0, -1.0)) < 1e-7);
    }
}
