# The feed-forward section gimbal_tune wrote on the simulator (gimbal_tune --transport inprocess):
# the identified viscous and Coulomb friction per joint.
/**/gimbal_controller:
  ros__parameters:
    feedforward:
      friction:
        enabled: true
        viscous_nm_s_per_rad: [0.030023, 0.019933, 0.020016]
        coulomb_nm: [0.050000, 0.040013, 0.029996]
        smoothing_rad_s: 0.002000
