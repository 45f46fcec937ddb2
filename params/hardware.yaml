# Hardware start: the default controller set (params/default.yaml) with a
# safe start and the edge parameters of your gimbal. Only the controller's
# section: there is no simulator on a drone. Use:
#   gimbal_controller --ros-args --params-file params/hardware.yaml
# then, with the vehicle on the ground and the payload still for 2 s:
#   ros2 service call /gimbal_controller/enable std_srvs/srv/SetBool "{data: true}"
# Sections keyed /**/<node> apply to the node in any namespace.
/**/gimbal_controller:
  ros__parameters:
    rate_hz: 1000.0
    controller: fsmc
    joints: [azimuth_joint, roll_joint, pitch_joint]
    # Safe start: zero effort until ~/enable, and ~/enable is refused until
    # the gyro bias has been averaged over 2 s of a still payload (and while
    # the payload moves, or the IMU or joint states are stale).
    start_enabled: false
    calibration:
      gyro_bias_s: 2.0
      still_rate_rad_s: 0.01    # 0.57 deg/s between 50 ms means
      max_bias_rad_s: 0.1       # a steadier rate than this is a turn
    # How the gimbal is built: run gimbal_bringup (docs/bringup.md) and paste
    # the values it prints. The IMU's attitude on the payload (REP-103 roll,
    # pitch, yaw, degrees, IMU -> payload), each driver's sense (+1/-1: a
    # reversed motor reverses torque and encoder), and each encoder's reading
    # at the joint's zero.
    imu:
      mounting_rpy_deg: [0.0, 0.0, 0.0]
    joints.direction: [1.0, 1.0, 1.0]
    joints.zero_offset_rad: [0.0, 0.0, 0.0]
    # A real driver's joint_states: stop the effort when they stop.
    joint_state_timeout_s: 0.05
    # Payload torque -> joint torques by the Jacobian, tau = J(q)^T T (needs
    # joint_states; correct at any pose). `paper` is the paper's fixed
    # pairing, exact only at zero joint angles (it loses the payload near nadir).
    kinematics: jacobian
    jacobian:
      min_singular_value: 0.2
      damping: 0.2
    # Attitude: gyro integration corrected in roll and pitch by the
    # accelerometer, gyro bias estimated (Mahony).
    attitude:
      source: complementary
      kp_per_s: 1.0
      ki_per_s2: 0.05
      accel_tolerance_m_s2: 1.0
      max_bias_rad_s: 0.1
    # Yaw of angle setpoints: follow the vehicle (MAVLink gimbal v2 default) or lock to the earth.
    yaw_mode: follow
    yaw_follow_time_s: 0.3
    yaw_follow_deadband_rad: 0.013089969389957472   # 0.75 °
    effort_limit_nm: [1.0, 1.0, 1.0]
    fsmc:
      c: [10.0, 10.0, 10.0]
      a: [1.0, 1.0, 1.0]
      eta: [16.0, 16.0, 16.0]
      gamma: [10.0, 1.0, 1.0,
              1.0, 10.0, 1.0,
              1.0, 1.0, 10.0]
      fuzzy_phi_rad_s: 0.008726646259971648   # 0.5 °/s
      f_initial: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
      sigma_initial: [0.0, 0.0, 0.0]
      adaptation: bounded
      f_max_nm: 0.15
      sigma_max: 1.0
      leakage_per_s: 0.01
      dead_zone_rad_s: 0.0
      freeze_on_saturation: true
    pi:
      kp: [8.0, 6.0, 6.0]
      ki: [20.0, 20.0, 6.0]
      angle_kp_per_s: [10.0, 10.0, 10.0]
