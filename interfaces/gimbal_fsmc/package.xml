<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>gimbal_fsmc</name>
  <version>0.1.0</version>
  <description>
    Message definitions of gimbal_fsmc: gimbal_fsmc/msg/ControllerState, the
    per-step state the gimbal_controller node publishes on ~/state, and the
    action gimbal_fsmc/action/PointAt it serves as ~/point_at. The .msg
    files are the repository's msg/ (shared with the Rust nodes, which are the
    colcon package gimbal_fsmc_nodes at the repository root).
  </description>
  <maintainer email="gimbal-fsmc-developers@example.invalid">gimbal_fsmc developers</maintainer>
  <license>MIT</license>

  <buildtool_depend>ament_cmake</buildtool_depend>
  <buildtool_depend>rosidl_default_generators</buildtool_depend>

  <depend>std_msgs</depend>
  <depend>geometry_msgs</depend>
  <depend>action_msgs</depend>

  <exec_depend>rosidl_default_runtime</exec_depend>

  <member_of_group>rosidl_interface_packages</member_of_group>

  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>
