# PD2: inverse dynamics + PD (seed 000 §4, Eqs. 27-33; gains Eqs. 46-47) on the 8-DOF robot + platform.
# The controller predicts the cutting load with seed 000 Table 5 case 2 while the plant cuts with case 1
# (the mis-predicted load of §6.1).  Plant convention: M q'' + C q' + G = tau + Q_cut,
# so the law applies tau = M(q) u + C q' + G - Q_hat.  Joint order: 1..6, B (y_b), D (x_d).
# Numbers are written as floats so ROS 2 types the arrays as double arrays.
controller:
  ros__parameters:
    controller.type: id_pd
    controller.robot: robot8
    controller.kp: [22500.0, 22500.0, 22500.0, 22500.0, 16900.0, 16900.0, 16900.0, 16900.0]  # 1/s^2, Eq. 46
    controller.kv: [300.0, 300.0, 300.0, 300.0, 260.0, 260.0, 260.0, 260.0]                  # 1/s,   Eq. 47
    controller.cutting_coefficients: case2
    controller.blend_time: 0.05
