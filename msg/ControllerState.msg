# State of gimbal_controller at one control step. Arrays of 3 are in `joint_names` order (azimuth, roll, pitch joints by default); f is 3x3 row-major (row i: surface s_i, column j: fuzzy output u_f_j), all in those joint-axis terms.
std_msgs/Header header          # stamp = stamp of the sensor sample used
string controller               # "fsmc" or "pi"
bool enabled
string[] joint_names
float64[3] e                    # integrated rate error psi - psi_d, rad
float64[3] e_dot                # rate error omega - omega_d, rad/s
float64[3] s                    # sliding surface, rad/s
float64[3] sigma                # adaptive gain, N·m·s/rad (u_o = (a + sigma) s)
float64[9] f                    # adaptive coupling factors, N·m (u_c = f u_f)
float64[3] u_f                  # fuzzy outputs, dimensionless, in [-1, 1]
float64[3] u_o                  # N·m
float64[3] u_c                  # N·m
float64[3] pi_integral          # PI integrator (rad), zero under fsmc
float64[3] effort_unsaturated   # N·m
float64[3] effort               # N·m, as published
bool[3] saturated
bool adaptation_frozen
float64 loop_period_s           # last measured control period
float64 loop_period_p50_s
float64 loop_period_p99_s
float64 loop_period_max_s
uint64 deadline_misses
uint64 rejected_inputs
string kinematics                # payload -> joint torque mapping: "jacobian" or "paper"
float64[4] attitude             # attitude estimate x, y, z, w (payload -> reference frame)
float64[3] attitude_rpy         # REP-103 roll, pitch, yaw of the estimate, rad
float64[3] gyro_bias            # gyro-bias estimate (payload x, y, z), rad/s
float64 jacobian_condition      # condition number of J(q); 0 = not computed (paper mapping)
bool jacobian_damped            # mapping damped near the roll singularity
uint64 dropped_inputs            # input messages dropped: the control thread's queue was full
uint64 dropped_outputs           # steps not published: the publisher's queue was full
