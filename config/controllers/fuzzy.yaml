# Mamdani fuzzy controller (seed 000 §5, Figs. 5-7) on the 8-DOF robot + platform:
#   tau = tau_d + u,  tau_d = M(q_d) q''_d + C(q_d, q'_d) q'_d + G(q_d)  (no cutting force),
#   u = fuzzy(q - q_d, q' - q'_d), Table 3 rules, max-min inference, exact centre of area.
# Domains: seed 000 Table 6, as half-widths of the symmetric domains [-r, r].
# Joint order 1..6 (rad, rad/s, N m), B and D (m, m/s, N).
controller:
  ros__parameters:
    controller.type: fuzzy
    controller.robot: robot8
    controller.e_range: [0.001, 0.001, 0.006, 0.009, 0.008, 0.008, 0.001, 0.001]
    controller.de_range: [0.5, 2.4, 2.5, 12.0, 7.0, 10.0, 0.2, 0.5]
    controller.u_range: [18000.0, 44000.0, 42000.0, 18000.0, 9800.0, 5200.0, 4700.0, 3100.0]
    controller.u_scale: 1.0   # seed 000 §6.3 / Figs. 17-18 also use 3.0 and 5.0
    controller.blend_time: 0.05
