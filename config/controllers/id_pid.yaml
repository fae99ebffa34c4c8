# Inverse dynamics + PID (seed 000 §6.3, Fig. 20) on the 8-DOF robot + platform:
#   tau = M(q) (q''_d + K_V e' + K_P e + K_I int(e) dt) + C q' + G - Q_hat,   e = q_d - q.
# K_P, K_V: seed 000 Eqs. 46-47, i.e. the critically damped pair (s + w)^2 with w = sqrt(k_p) = 150 | 130 1/s.
# K_I (chosen, the seed prints none): integral pole ten times slower, k_i = k_p * w / 10
#   (s^3 + k_v s^2 + k_p s + k_i is Hurwitz: k_v k_p = 6.75e6 > k_i = 3.375e5).
# Anti-windup: the integral term is clamped, |K_I int(e) dt| <= i_clamp (rad/s^2 | m/s^2; chosen).
controller:
  ros__parameters:
    controller.type: id_pid
    controller.robot: robot8
    controller.kp: [22500.0, 22500.0, 22500.0, 22500.0, 16900.0, 16900.0, 16900.0, 16900.0]
    controller.kv: [300.0, 300.0, 300.0, 300.0, 260.0, 260.0, 260.0, 260.0]
    controller.ki: [337500.0, 337500.0, 337500.0, 337500.0, 219700.0, 219700.0, 219700.0, 219700.0]
    controller.i_clamp: [100.0, 100.0, 100.0, 100.0, 100.0, 100.0, 100.0, 100.0]
    controller.cutting_coefficients: case1
    controller.blend_time: 0.05
