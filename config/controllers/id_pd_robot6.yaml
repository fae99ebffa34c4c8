# Inverse dynamics + outer PD loop on the 6-DOF robot (seed 004 §IV, Eqs. 27-33; gains Eqs. 34-35:
# (s + 80)^2, critically damped).  Q_hat: seed 000 Table 5 case 1 (seed 004 prints no coefficients;
# millbot_cutting's seed004_setup uses case 1 too).
controller:
  ros__parameters:
    controller.type: id_pd
    controller.robot: robot6
    controller.kp: [6400.0, 6400.0, 6400.0, 6400.0, 6400.0, 6400.0]   # 1/s^2, seed 004 Eq. 34
    controller.kv: [160.0, 160.0, 160.0, 160.0, 160.0, 160.0]         # 1/s,   seed 004 Eq. 35
    controller.cutting_coefficients: case1
    controller.blend_time: 0.05
