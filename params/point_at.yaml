# Pointing at a place over ROS 2 in real time: params/realtime.yaml's
# controller and plant, plus what pointing needs. Use both files, this one
# last:
#
#   gimbal_sim --ros-args --params-file params/realtime.yaml --params-file params/point_at.yaml -p mode:=realtime
#   gimbal_controller --ros-args --params-file params/realtime.yaml --params-file params/point_at.yaml
#
# then send a goal to /gimbal_controller/point_at (README, "Pointing at
# things"). The simulator flies an orbit of 20 m radius at 5 m/s, 10 m above
# the world origin, with the flight profile's rocking on top, and publishes
# vehicle/odometry (frame_id world).
/**/gimbal_controller:
  ros__parameters:
    # The heading of the world (pointing needs it) and the vehicle's
    # position, both from the autopilot's odometry.
    attitude:
      heading_source: vehicle
    vehicle:
      source: odometry
    kinematics: jacobian
    feedforward:
      # What gimbal_tune identifies on the simulator
      # (docs/results/friction_identified.yaml): the joints turn steadily
      # with the vehicle, and the FSMC, without integral action, would hold
      # the friction with a standing error of about 1 degree.
      friction:
        enabled: true
        viscous_nm_s_per_rad: [0.030023, 0.019933, 0.020016]
        coulomb_nm: [0.050000, 0.040013, 0.029996]
        smoothing_rad_s: 0.002
      # The vehicle's turns, fed forward through the frames' inertia.
      frame:
        enabled: true
        inertia_azimuth_kg_m2: [0.020, 0.022, 0.018]
        inertia_roll_kg_m2: [0.012, 0.010, 0.014]
        inertia_pitch_kg_m2: [0.020, 0.016, 0.022]

/**/gimbal_sim:
  ros__parameters:
    publish_setpoints: false
    scenario: orbit
    orbit:
      radius_m: 20.0
      speed_m_s: 5.0
      altitude_m: 10.0
