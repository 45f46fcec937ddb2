//! The `gimbal_mavlink` ROS 2 node: the controller as a MAVLink gimbal
//! protocol v2 gimbal device. Usage: `gimbal_mavlink [--ros-args ...]`.

use std::process::ExitCode;

fn main() -> ExitCode {
    match gimbal_ros::mavlink_bridge::run(std::env::args().skip(1).collect()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("gimbal_mavlink: error: {e}");
            ExitCode::from(2)
        }
    }
}
