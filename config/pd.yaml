# PD of Table 3 (Bruzzone, Fanghella, Baggetta 2020): K_p = 0.25 N·m/rad,
# K_d = 3.236e-2 N·m·s/rad (ζ = 1), sampled at Ts = 6 ms, GL memory n = 6,
# viscous friction compensation K_f = 1.45e-3 N·m·s/rad.
#   controller_node --ros-args --params-file config/pd.yaml
fracpd_controller:
  ros__parameters:
    law: pd
    gain_form: dimensional
    kp: 0.25
    kd: 3.236e-2
    sample_time: 0.006
    memory: 6
    friction_compensation: 1.45e-3
