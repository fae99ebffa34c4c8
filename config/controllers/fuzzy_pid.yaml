# Fuzzy controller with an integrated PID unit (seed 000 §6.3, Figs. 19-20) on the 8-DOF robot + platform:
#   tau = tau_d + u_fuzzy + M(q) (K_P e + K_V e' + K_I int(e) dt),   e = q_d - q;  no cutting-force model.
# Fuzzy domains: seed 000 Table 6 (as fuzzy.yaml).  PID unit in acceleration units (scaled by M(q)),
# with the gains of id_pid.yaml (seed 000 Eqs. 46-47 and the chosen k_i = k_p sqrt(k_p) / 10).
controller:
  ros__parameters:
    controller.type: fuzzy_pid
    controller.robot: robot8
    controller.e_range: [0.001, 0.001, 0.006, 0.009, 0.008, 0.008, 0.001, 0.001]
    controller.de_range: [0.5, 2.4, 2.5, 12.0, 7.0, 10.0, 0.2, 0.5]
    controller.u_range: [18000.0, 44000.0, 42000.0, 18000.0, 9800.0, 5200.0, 4700.0, 3100.0]
    controller.u_scale: 1.0
    controller.kp: [22500.0, 22500.0, 22500.0, 22500.0, 16900.0, 16900.0, 16900.0, 16900.0]
    controller.kv: [300.0, 300.0, 300.0, 300.0, 260.0, 260.0, 260.0, 260.0]
    controller.ki: [337500.0, 337500.0, 337500.0, 337500.0, 219700.0, 219700.0, 219700.0, 219700.0]
    controller.i_clamp: [100.0, 100.0, 100.0, 100.0, 100.0, 100.0, 100.0, 100.0]
    controller.blend_time: 0.05
