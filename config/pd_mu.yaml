# PD^mu of Table 3 (Bruzzone, Fanghella, Baggetta 2020): K_p = 0.25 N·m/rad,
# K_fd = 0.105 N·m·s^0.8/rad, mu = 0.8 (φ = 3.75), sampled at Ts = 6 ms, GL memory
# n = 6, viscous friction compensation K_f = 1.45e-3 N·m·s/rad.
#   controller_node --ros-args --params-file config/pd_mu.yaml
fracpd_controller:
  ros__parameters:
    law: pd_mu
    gain_form: dimensional
    kp: 0.25
    kfd: 0.105
    mu: 0.8
    sample_time: 0.006
    memory: 6
    friction_compensation: 1.45e-3
