//! Where the controller takes the vehicle's attitude and rate from
//! (`vehicle.source`): the frame IMU's orientation and angular velocity
//! (`vehicle/imu`) or the autopilot's odometry (`vehicle/odometry`: the
//! pose's orientation, the twist's angular velocity in `child_frame_id`),
//! and the frame check of the latter. A rate marked unknown (`covariance[0]`
//! −1, `sensor_msgs/Imu`'s convention, also read on the odometry's twist)
//! is not taken.

use super::control::Input;
use crate::msgs::{Imu, Odometry};

gimbal_core::spelled_enum! {
/// The topic the vehicle's attitude comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum VehicleSource("vehicle source") {
    /// `vehicle/imu` (`sensor_msgs/Imu`): its orientation.
    Imu => "imu",
    /// `vehicle/odometry` (`nav_msgs/Odometry`): its pose's orientation.
    Odometry => "odometry",
}
}

/// Why a frame name is refused: the frame's name says NED or FRD axes
/// (mavros' `odom_ned` and `base_link_frd`, PX4's conventions), while the
/// controller's vehicle attitude is ENU/FLU (REP-103). Such a message would
/// turn the heading by 90° and flip the horizon: refused, never converted
/// by guesswork.
pub const NOT_REP103: &str =
    "names NED/FRD axes; vehicle/odometry must be ENU/FLU (REP-103), as mavros' odom/base_link";

/// `ned`, `frd`, or a name ending `_ned` / `_frd`, in any case (no
/// allocation: this runs on the control thread).
fn says_ned_or_frd(frame: &str) -> bool {
    let b = frame.as_bytes();
    let Some(tail) = b.len().checked_sub(3).map(|k| &b[k..]) else { return false };
    let axes = tail.eq_ignore_ascii_case(b"ned") || tail.eq_ignore_ascii_case(b"frd");
    axes && (b.len() == 3 || b[b.len() - 4] == b'_')
}

/// The input of one `vehicle/imu` message.
pub(super) fn from_imu(m: &Imu, rx_ns: i64) -> Input {
    let (o, w) = (m.orientation, m.angular_velocity);
    Input::Vehicle {
        stamp_ns: m.header.stamp.to_nanos(),
        q: (m.orientation_covariance[0] != -1.0).then_some([o.x, o.y, o.z, o.w]),
        rate: (m.angular_velocity_covariance[0] != -1.0).then_some([w.x, w.y, w.z]),
        position: None,
        rx_ns,
    }
}

/// An odometry's linear velocity in its world frame, m/s: the twist's is in
/// the child frame (the vehicle's), turned by the pose's orientation. None
/// when the twist is marked unknown (`covariance[0]` −1) or the orientation
/// is no rotation.
pub(crate) fn odometry_velocity_world(m: &Odometry) -> Option<[f64; 3]> {
    let (o, l) = (m.pose.pose.orientation, m.twist.twist.linear);
    let q = nalgebra::Quaternion::new(o.w, o.x, o.y, o.z);
    (q.norm().is_finite() && q.norm() > 0.5 && m.twist.covariance[0] != -1.0).then(|| {
        let v = nalgebra::UnitQuaternion::new_normalize(q) * nalgebra::Vector3::new(l.x, l.y, l.z);
        [v.x, v.y, v.z]
    })
}

/// The input of one `vehicle/odometry` message: the orientation of
/// `child_frame_id` (the vehicle) in `header.frame_id` (the world), or the
/// refusal of a frame that is not REP-103.
pub(super) fn from_odometry(m: Odometry, rx_ns: i64) -> Input {
    if says_ned_or_frd(&m.header.frame_id) {
        return Input::VehicleFrame { field: "header.frame_id", frame: m.header.frame_id };
    }
    if says_ned_or_frd(&m.child_frame_id) {
        return Input::VehicleFrame { field: "child_frame_id", frame: m.child_frame_id };
    }
    let (o, w, p) = (m.pose.pose.orientation, m.twist.twist.angular, m.pose.pose.position);
    let velocity = odometry_velocity_world(&m);
    Input::Vehicle {
        stamp_ns: m.header.stamp.to_nanos(),
        q: Some([o.x, o.y, o.z, o.w]),
        rate: (m.twist.covariance[0] != -1.0).then_some([w.x, w.y, w.z]),
        position: Some(([p.x, p.y, p.z], velocity, m.header.frame_id)),
        rx_ns,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn odometry(frame: &str, child: &str) -> Odometry {
        let mut m = Odometry { child_frame_id: child.into(), ..Odometry::default() };
        m.header.frame_id = frame.into();
        m.pose.pose.orientation.z = 0.0;
        m
    }

    #[test]
    fn odometry_in_enu_flu_frames_gives_its_orientation() {
        for (f, c) in [("odom", "base_link"), ("map", "base_link"), ("", "")] {
            let i = from_odometry(odometry(f, c), 5);
            assert!(matches!(i, Input::Vehicle { q: Some([0.0, 0.0, 0.0, 1.0]), rx_ns: 5, .. }), "{f}/{c}: {i:?}");
        }
    }

    #[test]
    fn ned_and_frd_frames_are_refused_naming_the_field_and_frame() {
        let i = from_odometry(odometry("odom_ned", "base_link"), 0);
        assert!(matches!(&i, Input::VehicleFrame { field: "header.frame_id", frame } if frame == "odom_ned"), "{i:?}");
        let i = from_odometry(odometry("odom", "base_link_FRD"), 0);
        assert!(
            matches!(&i, Input::VehicleFrame { field: "child_frame_id", frame } if frame == "base_link_FRD"),
            "{i:?}"
        );
        let i = from_odometry(odometry("NED", "base_link"), 0);
        assert!(matches!(&i, Input::VehicleFrame { field: "header.frame_id", .. }), "{i:?}");
        // A name merely ending in the letters is not an axes convention.
        assert!(!says_ned_or_frd("planned") && !says_ned_or_frd("ed"));
        let i = from_odometry(odometry("odom", "base_link_FRD"), 0);
        assert!(
            matches!(&i, Input::VehicleFrame { field: "child_frame_id", frame } if frame == "base_link_FRD"),
            "{i:?}"
        );
    }

    #[test]
    fn the_rate_comes_from_the_imu_s_angular_velocity_and_the_odometry_s_twist_unless_marked_unknown() {
        let mut imu = Imu::default();
        imu.angular_velocity.x = 0.5;
        imu.angular_velocity.z = -1.0;
        let i = from_imu(&imu, 0);
        assert!(matches!(i, Input::Vehicle { rate: Some([0.5, 0.0, -1.0]), .. }), "{i:?}");
        imu.angular_velocity_covariance[0] = -1.0;
        imu.orientation_covariance[0] = -1.0;
        let i = from_imu(&imu, 0);
        assert!(matches!(i, Input::Vehicle { q: None, rate: None, .. }), "{i:?}");
        let mut m = odometry("odom", "base_link");
        m.twist.twist.angular.y = 0.25;
        let i = from_odometry(m.clone(), 0);
        assert!(matches!(i, Input::Vehicle { rate: Some([0.0, 0.25, 0.0]), .. }), "{i:?}");
        m.twist.covariance[0] = -1.0;
        let i = from_odometry(m, 0);
        assert!(matches!(i, Input::Vehicle { q: Some(_), rate: None, .. }), "{i:?}");
    }
}
