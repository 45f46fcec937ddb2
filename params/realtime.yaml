# Tuned for a real-time loop on one host (1-2 control periods of latency):
# the reference set of params/default.yaml with a wider fuzzy boundary layer
# (phi = 1 deg/s) and the bounded adaptation law. See README "Real time".
# Arrays of three are in joint order (azimuth, roll, pitch) = the `joints`
# parameter's order; fsmc.gamma and fsmc.f_initial are 3x3 row-major in that
# order (row: sliding surface s_i, column: fuzzy output u_f_j).
# Sections keyed /**/<node> apply to the node in any namespace
# (e.g. --ros-args -r __ns:=/gimbal); a bare `gimbal_controller:` would
# match only /gimbal_controller.
/**/gimbal_controller:
  ros__parameters:
    rate_hz: 1000.0
    # The control thread at SCHED_FIFO 50 with memory locked, when the OS
    # allows it (root, CAP_SYS_NICE or an rtprio limit); otherwise a warning.
    realtime:
      fifo_priority: 50
      lock_memory: true
    controller: fsmc
    joints: [azimuth_joint, roll_joint, pitch_joint]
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
      fuzzy_phi_rad_s: 0.017453292519943295   # 1 °/s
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

/**/gimbal_sim:
  ros__parameters:
    physics_substeps: 10
    plant:
      inertia_azimuth_kg_m2: [0.020, 0.022, 0.018]
      inertia_roll_kg_m2: [0.012, 0.010, 0.014]
      inertia_pitch_kg_m2: [0.020, 0.016, 0.022]
      coulomb_friction_nm: [0.05, 0.04, 0.03]
      viscous_friction_nm_s_per_rad: [0.03, 0.02, 0.02]
      torque_limit_nm: [1.0, 1.0, 1.0]
      friction_smoothing_rad_s: 0.001
