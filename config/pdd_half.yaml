# PDD^1/2 of Table 3 (Bruzzone, Fanghella, Baggetta 2020): K_p = 0.25 N·m/rad,
# K_d = 3.527e-2 N·m·s/rad, K_hd = 0.127 N·m·s^1/2/rad (ζ = 1.09, ψ = 2), sampled
# at Ts = 6 ms, GL memory n = 6, viscous friction compensation K_f = 1.45e-3 N·m·s/rad.
#   controller_node --ros-args --params-file config/pdd_half.yaml
fracpd_controller:
  ros__parameters:
    law: pdd_half
    gain_form: dimensional
    kp: 0.25
    kd: 3.527e-2
    khd: 0.127
    sample_time: 0.006
    memory: 6
    friction_compensation: 1.45e-3
