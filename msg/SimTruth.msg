# Ground truth of gimbal_sim for one sample, on ~/truth: one message per sample (the separate ~/truth/* topics carry the same, each published only while it has a subscriber).
std_msgs/Header header          # stamp = simulation time of the sample (since the run started); frame_id "world"
float64[3] payload_rate         # true payload inertial rate omega_E, payload frame x, y, z, rad/s
float64[3] base_rate            # base rate omega_B, base frame x, y, z, rad/s
float64[3] joint_position       # exact joint angles (azimuth, roll, pitch), rad
float64[3] joint_velocity       # exact joint rates, rad/s
float64[4] payload_attitude     # x, y, z, w: true payload attitude, active payload -> world
float64[4] base_attitude        # x, y, z, w: base attitude, active base -> world
float64[3] effort               # drive torque held over the period that starts at this sample (after the limits), N·m
float64 effort_sample_age       # real time: age of the sensor sample that effort was computed from, when applied, s; -1 = none (zero torque, or lockstep)
