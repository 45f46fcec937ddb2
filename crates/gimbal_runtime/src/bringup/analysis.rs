//! From the responses to the edge parameters: the IMU's mounting fitted to
//! the joint axes, the joints' senses, and the candidates gravity and
//! `forward` leave.

use nalgebra::{Matrix3, Rotation3, Vector3};

use gimbal_core::edges::rpy_deg_of;
use gimbal_core::geometry::kinematics;

use super::{BringUpError, BringUpParams, Candidate, Report, Response};

/// Kabsch: the proper rotation R minimising Σ |R b_k − a_k|², and the RMS residual.
fn fit_rotation(b: &[Vector3<f64>; 3], a: &[Vector3<f64>; 3]) -> (Rotation3<f64>, f64) {
    let mut h = Matrix3::zeros();
    for k in 0..3 {
        h += b[k] * a[k].transpose();
    }
    let svd = h.svd(true, true);
    let (Some(u), Some(v_t)) = (svd.u, svd.v_t) else {
        return (Rotation3::identity(), f64::INFINITY);
    };
    let v = v_t.transpose();
    let d = (v * u.transpose()).determinant().signum();
    let r = v * Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, d)) * u.transpose();
    let rot = Rotation3::from_matrix_unchecked(r);
    let res = ((0..3).map(|k| (rot * b[k] - a[k]).norm_squared()).sum::<f64>() / 3.0).sqrt();
    (rot, res)
}

/// The axis-aligned rotation nearest to `r` if within 5°, else `r`.
fn snap(r: &Rotation3<f64>) -> Rotation3<f64> {
    let m = r.matrix();
    let mut s = Matrix3::zeros();
    for c in 0..3 {
        let (row, v) =
            (0..3).map(|i| (i, m[(i, c)])).max_by(|x, y| x.1.abs().total_cmp(&y.1.abs())).unwrap_or((c, 1.0));
        s[(row, c)] = v.signum();
    }
    let snapped = Rotation3::from_matrix_unchecked(s);
    if s.determinant() > 0.5 && snapped.angle_to(r) < 5f64.to_radians() { snapped } else { *r }
}

fn clean_deg(x: f64) -> f64 {
    let r = (x * 1e6).round() / 1e6;
    if r == 0.0 { 0.0 } else { r }
}

/// Every assembly (directions × mounting) fitted to the responses, best first.
fn candidates(responses: &[Response; 3], gravity_imu: Option<[f64; 3]>, q0: [f64; 3]) -> Vec<Candidate> {
    let mut out = Vec::new();
    for bits in 0..8u8 {
        let d: [f64; 3] = std::array::from_fn(|j| if bits & (1 << j) != 0 { -1.0 } else { 1.0 });
        let q_true = Vector3::from(std::array::from_fn::<f64, 3, _>(|j| d[j] * q0[j]));
        let jac = kinematics::jacobian(&q_true);
        // The payload turns about d_j a_j per unit of encoder count.
        let a: [Vector3<f64>; 3] = std::array::from_fn(|j| jac.column(j) * d[j]);
        let b: [Vector3<f64>; 3] = std::array::from_fn(|j| {
            let r = &responses[j];
            let w = Vector3::from(r.gyro_rad) / r.encoder_rad;
            w.try_normalize(1e-12).unwrap_or_else(Vector3::zeros)
        });
        let (rot, _) = fit_rotation(&b, &a);
        let rot = snap(&rot);
        let residual = ((0..3).map(|k| (rot * b[k] - a[k]).norm_squared()).sum::<f64>() / 3.0).sqrt();
        let up_error_rad = gravity_imu.and_then(|g| {
            let up = (rot * Vector3::from(g)).try_normalize(1e-9)?;
            let expected = kinematics::payload_in_base(&q_true).inverse_transform_vector(&Vector3::z());
            Some(up.dot(&expected).clamp(-1.0, 1.0).acos())
        });
        out.push(Candidate {
            direction: d,
            mounting_rpy_deg: rpy_deg_of(&rot).map(clean_deg),
            mounting: rot,
            residual,
            up_error_rad,
        });
    }
    out.sort_by(|x, y| x.residual.total_cmp(&y.residual));
    out
}

/// Largest fit residual accepted (unit vectors; ≈ 0.2 rad of misalignment).
const MAX_RESIDUAL: f64 = 0.2;

/// Largest tilt between gravity and the level-vehicle up, rad (30°).
const MAX_UP_ERROR_RAD: f64 = 0.52;

/// The assembly from the responses.
///
/// # Errors
/// [`BringUpError::NoFit`] when no assembly fits.
pub fn analyze(
    responses: &[Response; 3],
    gravity_imu: Option<[f64; 3]>,
    q0: [f64; 3],
    zero_offset_rad: [f64; 3],
    params: &BringUpParams,
) -> Result<Report, BringUpError> {
    let all = candidates(responses, gravity_imu, q0);
    let best_residual = all.first().map_or(f64::INFINITY, |c| c.residual);
    let fits: Vec<Candidate> = all
        .iter()
        .filter(|c| c.residual <= MAX_RESIDUAL && c.up_error_rad.is_none_or(|e| e <= MAX_UP_ERROR_RAD))
        .cloned()
        .collect();
    if fits.is_empty() {
        return Err(BringUpError::NoFit {
            residual: best_residual,
            detail: if gravity_imu.is_some() {
                "is the vehicle level and the payload upright? are the joint names in joints order?".into()
            } else {
                "are the joint names in joints order?".into()
            },
        });
    }
    let mut warnings = Vec::new();
    if gravity_imu.is_none() {
        warnings.push(
            "no accelerometer: up and down cannot be told apart, flips of two joints other than roll + pitch are \
             possible too"
                .to_owned(),
        );
    }
    // Order: the forward hint first, then fewer reversals, then the
    // smaller mounting rotation; ties (the symmetry) within 1e-6.
    let forward_score = |c: &Candidate| {
        params.forward.map_or(0.0, |f| {
            // The payload's x (the camera's view) in IMU axes.
            let x_in_imu = c.mounting.inverse() * Vector3::x();
            x_in_imu.dot(&f.vector())
        })
    };
    let reversals = |c: &Candidate| c.direction.iter().filter(|&&d| d < 0.0).count();
    let mut ranked = fits.clone();
    ranked.sort_by(|x, y| {
        forward_score(y)
            .total_cmp(&forward_score(x))
            .then(reversals(x).cmp(&reversals(y)))
            .then(x.mounting.angle().total_cmp(&y.mounting.angle()))
    });
    let chosen = ranked[0].clone();
    let partner = ranked.iter().skip(1).find(|c| {
        c.direction[0] == chosen.direction[0]
            && c.direction[1] == -chosen.direction[1]
            && c.direction[2] == -chosen.direction[2]
    });
    let tie = partner.is_some_and(|p| {
        (forward_score(p) - forward_score(&chosen)).abs() < 0.3
            && reversals(p) == reversals(&chosen)
            && (p.mounting.angle() - chosen.mounting.angle()).abs() < 1e-6
    });
    let resolved = partner.is_none() || (!tie && params.forward.is_some());
    if !resolved || partner.is_some() && params.forward.is_none() {
        warnings.push(
            "the roll and pitch senses could both be the other way with the IMU turned 180 deg about z (the \
             gimbal facing backwards): no sensor on the gimbal tells these apart; give the IMU axis that points \
             where the camera looks (--forward)"
                .to_owned(),
        );
    }
    let mut ratio = [0.0; 3];
    let mut against = [false; 3];
    for j in 0..3 {
        let r = &responses[j];
        ratio[j] = Vector3::from(r.gyro_rad).norm() / r.encoder_rad.abs().max(1e-12);
        against[j] = r.encoder_rad < 0.0;
        if !(0.5..=2.0).contains(&ratio[j]) {
            warnings.push(format!(
                "{}: the gyro turned {:.2}x the encoder angle (expected about 1): are both in radians?",
                params.joints[j], ratio[j]
            ));
        }
        if against[j] {
            warnings.push(format!(
                "{}: the encoder moved against the pushed torque: the driver's encoder and torque directions \
                 disagree (fix it in the driver; joints.direction flips both)",
                params.joints[j]
            ));
        }
    }
    if chosen.residual > 0.05 {
        warnings.push(format!(
            "the fit is loose (residual {:.3}): the mounting is not axis-aligned or the joints were far from zero",
            chosen.residual
        ));
    }
    Ok(Report {
        alternative: partner.filter(|_| !resolved || params.forward.is_none()).cloned(),
        chosen,
        resolved: resolved && !tie,
        zero_offset_rad,
        gyro_to_encoder_ratio: ratio,
        encoder_against_torque: against,
        warnings,
        responses: *responses,
        joints: params.joints.clone(),
    })
}
