# The interface package gimbal_fsmc: generates the C, C++ and Python type
# support of gimbal_fsmc/msg/ControllerState (so `ros2 topic echo`, rclpy,
# rclcpp, rosbag2 and ros2_control nodes can use it) from the repository's
# msg/ directory, which the Rust nodes also embed, and of the action
# gimbal_fsmc/action/PointAt (action/; served as gimbal_controller's
# ~/point_at). Nothing here builds Rust.
cmake_minimum_required(VERSION 3.16)
project(gimbal_fsmc)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)
find_package(geometry_msgs REQUIRED)
find_package(action_msgs REQUIRED)

# msg/ lives two levels up (the repository root). Resolve this directory
# physically first, so that a symlink to it in a workspace's src/ (see
# docs/ros2-workspace.md) still finds the repository root.
get_filename_component(_gimbal_fsmc_here "${CMAKE_CURRENT_SOURCE_DIR}" REALPATH)
get_filename_component(_gimbal_fsmc_root "${_gimbal_fsmc_here}/../.." ABSOLUTE)

# "<absolute base>:<relative path>": rosidl installs the file as
# share/gimbal_fsmc/msg/ControllerState.msg (the relative part).
rosidl_generate_interfaces(${PROJECT_NAME}
  "${_gimbal_fsmc_root}:msg/ControllerState.msg"
  "${_gimbal_fsmc_root}:action/PointAt.action"
  DEPENDENCIES std_msgs geometry_msgs action_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
