# Seed 004 Figs. 8-10: 6-DOF robot, ball-end mill (Table 5), ID+PD K_P = 6400, K_D = 160, from a 0.01 rad initial deviation on every joint
scenario:
  name: seed004_id_pd
  description: "Seed 004 Figs. 8-10: 6-DOF robot, ball-end mill (Table 5), ID+PD K_P = 6400, K_D = 160, from a 0.01 rad initial deviation on every joint"
  robot: robot6
  duration: 2.0
  control_rate: 1000.0
  mode: lockstep
  toolpath: {source: pocket, approach_mm: 0.0}  # the default part's pocket from outside to inside (seed 000 Fig. 8)
  cutting: {preset: seed004}
  disturbance: {}
  controller: id_pd_robot6.yaml
  initial_deviation: {joint: [0.01, 0.01, 0.01, 0.01, 0.01, 0.01]}  # joint order, or by name {joint: {joint_1: 0.01, …}}
  controller_overrides: {}
