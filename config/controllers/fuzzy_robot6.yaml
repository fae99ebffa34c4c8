# Mamdani fuzzy controller on the 6-DOF robot.  Seed 004 has no fuzzy controller; the domains are
# derived from seed 000 Table 6 rows 1-6: the arm of the 8-DOF system is the same 6-DOF arm (the
# millbot_dynamics robot8 model extends robot6 by the platform), so its joints need the same ranges.
controller:
  ros__parameters:
    controller.type: fuzzy
    controller.robot: robot6
    controller.e_range: [0.001, 0.001, 0.006, 0.009, 0.008, 0.008]
    controller.de_range: [0.5, 2.4, 2.5, 12.0, 7.0, 10.0]
    controller.u_range: [18000.0, 44000.0, 42000.0, 18000.0, 9800.0, 5200.0]
    controller.u_scale: 1.0
    controller.blend_time: 0.05
