//! The gimbal's frame tree for `/tf`: base → azimuth → roll → pitch →
//! camera, from the joint angles, as `urdf/gimbal.urdf` describes it (all
//! axes through one point; the camera may sit off the pitch axis), and the
//! base in the controller's reference frame from the attitude estimate.

#[allow(unused_imports)]
use crate::prelude::*;

use nalgebra::{UnitQuaternion, Vector3};

use crate::geometry::kinematics;

/// One transform of the tree: `child`'s pose in `parent` (active, child →
/// parent), translation in m.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrameTransform {
    /// Index of the parent frame in [`FRAMES`] order (0 reference, 1 base, …).
    pub parent: usize,
    /// Index of the child frame.
    pub child: usize,
    /// Child origin in the parent frame, m.
    pub translation_m: [f64; 3],
    /// Child attitude in the parent frame.
    pub rotation: UnitQuaternion<f64>,
}

/// The frames in tree order: the reference frame, then the gimbal chain.
pub const FRAMES: [&str; 6] = ["reference", "base", "azimuth", "roll", "pitch", "camera"];

/// The four transforms of the gimbal chain at joint angles `joints_rad`
/// (azimuth, roll, pitch): base → azimuth (about z), azimuth → roll (about
/// x), roll → pitch (about y), pitch → camera (fixed, `camera_offset_m`).
#[must_use]
pub fn gimbal_chain(joints_rad: [f64; 3], camera_offset_m: [f64; 3]) -> [FrameTransform; 4] {
    let axis = [Vector3::z_axis(), Vector3::x_axis(), Vector3::y_axis()];
    let joint = |k: usize| FrameTransform {
        parent: k + 1,
        child: k + 2,
        translation_m: [0.0; 3],
        rotation: UnitQuaternion::from_axis_angle(&axis[k], joints_rad[k]),
    };
    [
        joint(0),
        joint(1),
        joint(2),
        FrameTransform { parent: 4, child: 5, translation_m: camera_offset_m, rotation: UnitQuaternion::identity() },
    ]
}

/// The base (vehicle) in the reference frame from the payload's estimated
/// attitude and the joint angles: q_base = q_payload ⊗ payload_in_base(q)⁻¹.
#[must_use]
pub fn base_in_reference(payload: &UnitQuaternion<f64>, joints_rad: [f64; 3]) -> FrameTransform {
    let base = payload * kinematics::payload_in_base(&Vector3::from(joints_rad)).inverse();
    FrameTransform { parent: 0, child: 1, translation_m: [0.0; 3], rotation: base }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_chain_composes_to_the_kinematics_payload_attitude() {
        let j = [0.7, -0.4, 1.2];
        let chain = gimbal_chain(j, [0.0; 3]);
        let composed = chain[0].rotation * chain[1].rotation * chain[2].rotation * chain[3].rotation;
        let want = kinematics::payload_in_base(&Vector3::from(j));
        assert!(composed.angle_to(&want) < 1e-12);
        for (k, t) in chain.iter().enumerate() {
            assert_eq!((t.parent, t.child), (k + 1, k + 2));
        }
        let payload = UnitQuaternion::from_euler_angles(0.1, 0.2, 0.3);
        let b = base_in_reference(&payload, j);
        assert!((b.rotation * want).angle_to(&payload) < 1e-12);
    }
}
