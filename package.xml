<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<!--
  The Rust nodes (this Cargo package) for colcon-ros-cargo (build type
  ament_cargo). The colcon package is named gimbal_fsmc_nodes because the
  ROS package gimbal_fsmc is the interface package in interfaces/gimbal_fsmc
  (a ROS type is named after its package: gimbal_fsmc/msg/ControllerState)
  and colcon refuses two packages of one name. cargo-ament-build installs
  under the Cargo package name, so the nodes still run as
  `ros2 run gimbal_fsmc gimbal_controller`. See docs/ros2-workspace.md.
-->
<package format="3">
  <name>gimbal_fsmc_nodes</name>
  <version>0.1.0</version>
  <description>
    MIMO fuzzy sliding-mode stabilization of a three-axis gimbal: the ROS 2
    nodes gimbal_controller and gimbal_sim and the experiment runner
    gimbal_experiment (Rust, ros2-client/RustDDS). Installed as the ROS
    package gimbal_fsmc (binaries in lib/gimbal_fsmc, params/ and
    launch_scripts/ in share/gimbal_fsmc).
  </description>
  <maintainer email="gimbal-fsmc-developers@example.invalid">gimbal_fsmc developers</maintainer>
  <license>MIT</license>

  <!-- Pure Rust (ros2-client speaks DDS itself): no ROS library is needed to
       build or run the binaries. These run dependencies are the interfaces
       they publish and serve, so that ros2 topic/param/service tools can
       decode them, and they order the build after the interface package. -->
  <exec_depend>gimbal_fsmc</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>

  <export>
    <build_type>ament_cargo</build_type>
  </export>
</package>
