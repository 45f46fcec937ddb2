//! Sensor models: the payload gyro and accelerometer, the joint encoders.

use nalgebra::Vector3;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

use crate::plant::GRAVITY_M_S2;
use crate::simulator::Sample;

/// Sensor imperfections.
#[derive(Debug, Clone, PartialEq)]
pub struct SensorParams {
    /// White-noise RMS added to each gyro axis, rad/s, ≥ 0 (0: none).
    pub gyro_noise_rad_s: f64,
    /// Joint encoder resolution, rad, ≥ 0 (0 = exact). Default the paper's
    /// angle sensor, 360/2^19 degrees.
    pub encoder_resolution_rad: f64,
    /// Seed of the noise generator.
    pub seed: u64,
    /// Constant gyro bias added to each axis (x, y, z), rad/s.
    pub gyro_bias_rad_s: [f64; 3],
    /// White-noise standard deviation per sample added to each
    /// accelerometer axis, m/s², ≥ 0 (0: none).
    pub accel_noise_m_s2: f64,
    /// Constant accelerometer bias (x, y, z), m/s².
    pub accel_bias_m_s2: [f64; 3],
}

impl Default for SensorParams {
    fn default() -> Self {
        Self {
            gyro_noise_rad_s: 0.0,
            encoder_resolution_rad: (360.0_f64 / f64::from(1u32 << 19)).to_radians(),
            seed: 0,
            gyro_bias_rad_s: [0.0; 3],
            accel_noise_m_s2: 0.0,
            accel_bias_m_s2: [0.0; 3],
        }
    }
}

/// What the sensors report for one sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Measurement {
    /// Gyro on the pitch frame (x, y, z), rad/s.
    pub gyro_rad_s: [f64; 3],
    /// Encoder angles (azimuth, roll, pitch), rad, quantized.
    pub joint_position_rad: [f64; 3],
    /// Joint rates (azimuth, roll, pitch), rad/s, as a motor driver reports them (exact).
    pub joint_velocity_rad_s: [f64; 3],
    /// Accelerometer on the pitch frame (x, y, z), m/s²: the specific force
    /// −g in payload axes (the rotation point does not translate), so
    /// (0, 0, +9.80665) when the payload is level, plus noise and bias.
    pub accel_m_s2: [f64; 3],
}

/// The true specific force at the payload in payload axes, m/s²: a − g,
/// the acceleration `accel_m_s2` of the rotation point minus gravity
/// (0, 0, −g), both in the reference frame, seen from the payload attitude
/// (active, payload → reference).
#[must_use]
pub fn specific_force(payload_attitude: &nalgebra::UnitQuaternion<f64>, accel_m_s2: [f64; 3]) -> [f64; 3] {
    let a = Vector3::from(accel_m_s2);
    payload_attitude.inverse_transform_vector(&(a + Vector3::new(0.0, 0.0, GRAVITY_M_S2))).into()
}

/// Stateful sensor model (owns the noise generator).
#[derive(Debug, Clone)]
pub struct Sensors {
    params: SensorParams,
    rng: ChaCha8Rng,
    noise: Option<Normal<f64>>,
    /// The accelerometer's own stream of the same seed, so that adding
    /// accelerometer noise leaves the gyro noise sequence unchanged.
    accel_rng: ChaCha8Rng,
    accel_noise: Option<Normal<f64>>,
}

/// ChaCha stream of the accelerometer noise (the gyro uses stream 0).
const ACCEL_STREAM: u64 = 1;

impl Sensors {
    /// Builds the sensors. A negative or non-finite noise RMS is treated as
    /// an error by the caller's parameter validation; here it disables noise.
    #[must_use]
    pub fn new(params: SensorParams) -> Self {
        let noise = (params.gyro_noise_rad_s > 0.0).then(|| Normal::new(0.0, params.gyro_noise_rad_s).ok()).flatten();
        let accel_noise =
            (params.accel_noise_m_s2 > 0.0).then(|| Normal::new(0.0, params.accel_noise_m_s2).ok()).flatten();
        let mut accel_rng = ChaCha8Rng::seed_from_u64(params.seed);
        accel_rng.set_stream(ACCEL_STREAM);
        Self { rng: ChaCha8Rng::seed_from_u64(params.seed), noise, accel_rng, accel_noise, params }
    }

    /// The parameters in use.
    #[must_use]
    pub fn params(&self) -> &SensorParams {
        &self.params
    }

    /// Measures `sample`, advancing the noise generators.
    pub fn measure(&mut self, sample: &Sample) -> Measurement {
        let mut gyro = sample.payload_rate_rad_s;
        if let Some(n) = &self.noise {
            for g in &mut gyro {
                *g += n.sample(&mut self.rng);
            }
        }
        // A zero bias is not added: x + 0.0 turns −0.0 into +0.0, and the
        // reference set must stay bit for bit.
        for (g, b) in gyro.iter_mut().zip(self.params.gyro_bias_rad_s) {
            if b != 0.0 {
                *g += b;
            }
        }
        let mut accel = specific_force(&sample.payload_attitude, sample.base_acceleration_m_s2);
        for (a, b) in accel.iter_mut().zip(self.params.accel_bias_m_s2) {
            if let Some(n) = &self.accel_noise {
                *a += n.sample(&mut self.accel_rng);
            }
            *a += b;
        }
        let res = self.params.encoder_resolution_rad;
        let quantize = |x: f64| if res > 0.0 { (x / res).round() * res } else { x };
        Measurement {
            gyro_rad_s: gyro,
            joint_position_rad: sample.joint_position_rad.map(quantize),
            joint_velocity_rad_s: sample.joint_velocity_rad_s,
            accel_m_s2: accel,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> Sample {
        Sample {
            t_s: 0.0,
            payload_rate_rad_s: [0.1, 0.2, 0.3],
            base_rate_rad_s: [0.0; 3],
            joint_position_rad: [0.123_456_7, -0.5, 1e-7],
            joint_velocity_rad_s: [0.0; 3],
            payload_attitude: nalgebra::UnitQuaternion::identity(),
            base_attitude: nalgebra::UnitQuaternion::identity(),
            base_acceleration_m_s2: [0.0; 3],
        }
    }

    #[test]
    fn encoder_quantizes_to_the_paper_resolution() {
        let mut s = Sensors::new(SensorParams::default());
        let m = s.measure(&sample());
        let res = SensorParams::default().encoder_resolution_rad;
        for (x, exact) in m.joint_position_rad.iter().zip(sample().joint_position_rad) {
            assert!((x - exact).abs() <= 0.5 * res + 1e-18);
            assert!(((x / res) - (x / res).round()).abs() < 1e-6);
        }
    }

    #[test]
    fn gyro_noise_has_the_requested_rms_and_is_reproducible() {
        let p = SensorParams { gyro_noise_rad_s: 0.01, seed: 7, ..SensorParams::default() };
        let (mut a, mut b) = (Sensors::new(p.clone()), Sensors::new(p));
        let n = 20_000;
        let mut sum_sq = 0.0;
        for _ in 0..n {
            let (ma, mb) = (a.measure(&sample()), b.measure(&sample()));
            assert_eq!(ma, mb);
            sum_sq += (ma.gyro_rad_s[0] - 0.1).powi(2);
        }
        let rms = (sum_sq / f64::from(n)).sqrt();
        assert!((rms - 0.01).abs() < 0.0005, "rms {rms}");
    }

    fn at(payload_attitude: nalgebra::UnitQuaternion<f64>) -> Sample {
        Sample { payload_attitude, ..sample() }
    }

    #[test]
    fn accelerometer_reads_plus_g_up_when_level() {
        let mut s = Sensors::new(SensorParams::default());
        assert_eq!(s.measure(&sample()).accel_m_s2, [0.0, 0.0, 9.80665]);
    }

    #[test]
    fn accelerometer_reads_the_rotated_gravity_at_a_pose() {
        let mut s = Sensors::new(SensorParams::default());
        // Pitched by θ about y (nose down for θ > 0): up is (−sin θ, 0, cos θ) in payload axes.
        let theta: f64 = 0.7;
        let a = s.measure(&at(gimbal_core::geometry::attitude::from_euler(0.0, theta, 0.4))).accel_m_s2;
        let g = 9.80665;
        let expected = [-theta.sin() * g, 0.0, theta.cos() * g];
        for i in 0..3 {
            assert!((a[i] - expected[i]).abs() < 1e-12, "{a:?} vs {expected:?}");
        }
        // Any attitude: the reference z axis seen in payload axes, times g (rows of Rᵀ).
        let q = gimbal_core::geometry::attitude::from_euler(-0.3, 1.1, 2.0);
        let r = q.to_rotation_matrix();
        let a = s.measure(&at(q)).accel_m_s2;
        for i in 0..3 {
            assert!((a[i] - g * r[(2, i)]).abs() < 1e-12, "{a:?}");
        }
        // Camera straight down (pitch +90°): gravity along the payload's +x... up is −x.
        let a = s
            .measure(&at(gimbal_core::geometry::attitude::from_euler(0.0, std::f64::consts::FRAC_PI_2, 0.0)))
            .accel_m_s2;
        assert!((a[0] + g).abs() < 1e-12 && a[1].abs() < 1e-12 && a[2].abs() < 1e-12, "{a:?}");
    }

    #[test]
    fn biases_are_added() {
        let p = SensorParams {
            gyro_bias_rad_s: [0.01, -0.02, 0.03],
            accel_bias_m_s2: [0.1, 0.2, -0.3],
            ..SensorParams::default()
        };
        let m = Sensors::new(p).measure(&sample());
        assert_eq!(m.gyro_rad_s, [0.1 + 0.01, 0.2 - 0.02, 0.3 + 0.03]);
        assert_eq!(m.accel_m_s2, [0.1, 0.2, 9.80665 - 0.3]);
    }

    #[test]
    fn accelerometer_noise_has_its_rms_and_leaves_the_gyro_sequence_unchanged() {
        let gyro_only = SensorParams { gyro_noise_rad_s: 0.01, seed: 3, ..SensorParams::default() };
        let both = SensorParams { accel_noise_m_s2: 0.05, ..gyro_only.clone() };
        let (mut a, mut b) = (Sensors::new(gyro_only), Sensors::new(both));
        let n = 20_000;
        let mut sum_sq = [0.0; 3];
        for _ in 0..n {
            let (ma, mb) = (a.measure(&sample()), b.measure(&sample()));
            assert_eq!(ma.gyro_rad_s, mb.gyro_rad_s, "same gyro noise with accelerometer noise on");
            assert_eq!(ma.accel_m_s2, [0.0, 0.0, 9.80665]);
            for i in 0..3 {
                sum_sq[i] += (mb.accel_m_s2[i] - ma.accel_m_s2[i]).powi(2);
            }
        }
        for x in sum_sq {
            let rms = (x / f64::from(n)).sqrt();
            assert!((rms - 0.05).abs() < 0.0025, "rms {rms}");
        }
    }
}
