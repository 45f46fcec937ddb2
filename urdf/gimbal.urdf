<?xml version="1.0"?>
<!--
  The default three-axis gimbal of gimbal_fsmc (the simulator's default plant).
  Joint order and axes as the controller and the simulator have them:
    base_link -> azimuth_joint (about z) -> roll_joint (about x) -> pitch_joint (about y) -> camera_link,
  i.e. payload-in-base = Rz(azimuth) Rx(roll) Ry(pitch); REP-103 frames (x forward, y left, z up).
  The three axes meet at one point (the paper's platform), so every joint origin is at zero offset;
  set the camera's offset from the pitch axis in camera_joint (and tf.camera_offset_m on the controller).
  Inertias are the simulator's defaults (plant.inertia_*_kg_m2, principal moments about the frame's axes);
  the masses only matter with gravity (plant.mass_kg, 0 by default): the values here are typical of a
  small camera gimbal, for viewers and physics engines that require one. Effort limits are
  plant.torque_limit_nm (1 N m).
-->
<robot name="gimbal_fsmc">
  <link name="base_link"/>

  <link name="azimuth_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.3"/>
      <inertia ixx="0.020" ixy="0" ixz="0" iyy="0.022" iyz="0" izz="0.018"/>
    </inertial>
  </link>

  <link name="roll_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.3"/>
      <inertia ixx="0.012" ixy="0" ixz="0" iyy="0.010" iyz="0" izz="0.014"/>
    </inertial>
  </link>

  <link name="pitch_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="0.020" ixy="0" ixz="0" iyy="0.016" iyz="0" izz="0.022"/>
    </inertial>
  </link>

  <!-- The camera's optical frame convention is not used: camera_link is x forward (the optical axis), z up. -->
  <link name="camera_link"/>

  <joint name="azimuth_joint" type="continuous">
    <parent link="base_link"/>
    <child link="azimuth_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit effort="1.0" velocity="10.0"/>
  </joint>

  <joint name="roll_joint" type="revolute">
    <parent link="azimuth_link"/>
    <child link="roll_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-1.5707963267948966" upper="1.5707963267948966" effort="1.0" velocity="10.0"/>
  </joint>

  <joint name="pitch_joint" type="revolute">
    <parent link="roll_link"/>
    <child link="pitch_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.356194490192345" upper="2.356194490192345" effort="1.0" velocity="10.0"/>
  </joint>

  <joint name="camera_joint" type="fixed">
    <parent link="pitch_link"/>
    <child link="camera_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
</robot>
