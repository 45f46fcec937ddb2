//! `urdf/gimbal.urdf` describes the gimbal the controller and the simulator
//! compute with: the controller's default joint names, in chain order, with
//! the kinematics' axes, and the simulator's default inertias.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use gimbal_core::geometry::{frames, kinematics};
use gimbal_plant::PlantParams;
use gimbal_runtime::ControllerParams;
use nalgebra::{UnitQuaternion, Vector3};

const URDF: &str = include_str!("../urdf/gimbal.urdf");

/// The value of `attr="..."` in `tag`.
fn attr<'a>(tag: &'a str, attr: &str) -> Option<&'a str> {
    let key = format!(" {attr}=\"");
    let start = tag.find(&key)? + key.len();
    tag[start..].find('"').map(|end| &tag[start..start + end])
}

/// Every `<name ...>...</name>` or `<name .../>` element, as text.
fn elements<'a>(xml: &'a str, name: &str) -> Vec<&'a str> {
    let open = format!("<{name} ");
    let mut out = Vec::new();
    let mut rest = xml;
    while let Some(i) = rest.find(&open) {
        let tail = &rest[i..];
        let head_end = tail.find('>').expect("a closed tag");
        let end = if tail[..head_end].ends_with('/') {
            head_end + 1
        } else {
            let close = format!("</{name}>");
            tail.find(&close).expect("a closing tag") + close.len()
        };
        out.push(&tail[..end]);
        rest = &tail[end..];
    }
    out
}

fn vec3(s: &str) -> Vector3<f64> {
    let v: Vec<f64> = s.split_whitespace().map(|x| x.parse().expect("a number")).collect();
    Vector3::new(v[0], v[1], v[2])
}

#[test]
fn the_urdf_has_the_controllers_joints_in_chain_order_with_the_kinematics_axes() {
    let joints = elements(URDF, "joint");
    let movable: Vec<&str> = joints.iter().copied().filter(|j| attr(j, "type") != Some("fixed")).collect();
    let names: Vec<&str> = movable.iter().map(|j| attr(j, "name").expect("a name")).collect();
    let want = ControllerParams::default().joints;
    assert_eq!(names, want.iter().map(String::as_str).collect::<Vec<_>>());
    // Chain: each joint's child is the next joint's parent; the camera hangs off the last.
    let link = |j: &str, which: &str| {
        let e = elements(j, which);
        attr(e[0], "link").expect("a link").to_owned()
    };
    assert_eq!(link(joints[0], "parent"), "base_link");
    for w in joints.windows(2) {
        assert_eq!(link(w[0], "child"), link(w[1], "parent"));
    }
    assert_eq!(link(joints[3], "child"), "camera_link");
    // Composing the URDF's joint rotations gives the kinematics' payload attitude.
    let q = [0.9, -0.35, 1.1];
    let mut composed = UnitQuaternion::identity();
    for (k, j) in movable.iter().enumerate() {
        let axis = vec3(attr(elements(j, "axis")[0], "xyz").expect("an axis"));
        let origin = elements(j, "origin")[0];
        assert_eq!(vec3(attr(origin, "xyz").unwrap()), Vector3::zeros(), "axes meet at one point");
        assert_eq!(vec3(attr(origin, "rpy").unwrap()), Vector3::zeros());
        composed *= UnitQuaternion::from_axis_angle(&nalgebra::Unit::new_normalize(axis), q[k]);
    }
    let want = kinematics::payload_in_base(&Vector3::from(q));
    assert!(composed.angle_to(&want) < 1e-12);
    let chain = frames::gimbal_chain(q, [0.0; 3]);
    assert!((chain[0].rotation * chain[1].rotation * chain[2].rotation).angle_to(&want) < 1e-12);
}

#[test]
fn the_urdf_inertias_and_effort_limits_are_the_simulators_defaults() {
    let p = PlantParams::default();
    let links = elements(URDF, "link");
    let inertia = |name: &str| {
        let l = links.iter().find(|l| attr(l, "name") == Some(name)).expect("the link");
        let i = elements(l, "inertia")[0];
        ["ixx", "iyy", "izz"].map(|k| attr(i, k).unwrap().parse::<f64>().unwrap())
    };
    assert_eq!(inertia("azimuth_link"), p.inertia_azimuth_kg_m2);
    assert_eq!(inertia("roll_link"), p.inertia_roll_kg_m2);
    assert_eq!(inertia("pitch_link"), p.inertia_pitch_kg_m2);
    for (k, j) in elements(URDF, "joint").iter().filter(|j| attr(j, "type") != Some("fixed")).enumerate() {
        let effort: f64 = attr(elements(j, "limit")[0], "effort").unwrap().parse().unwrap();
        assert_eq!(effort, p.torque_limit_nm[k]);
    }
}
