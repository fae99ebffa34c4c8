# Seed 002 Fig. 4: joint trajectory of the 6-DOF robot along the default path (ball-end D20, Table 4 of seed 002), tracked by ID+PD
scenario:
  name: seed002_trajectory
  description: "Seed 002 Fig. 4: joint trajectory of the 6-DOF robot along the default path (ball-end D20, Table 4 of seed 002), tracked by ID+PD"
  robot: robot6
  duration: 20.0
  control_rate: 1000.0
  mode: lockstep
  toolpath: {source: pocket, approach_mm: 0.0}  # the default part's pocket from outside to inside (seed 000 Fig. 8)
  cutting: {preset: seed002}
  disturbance: {}
  controller: id_pd_robot6.yaml
  initial_deviation: {}
  controller_overrides: {}
