# Seed 000 Fig. 19: fuzzy + PID, normal cutting force
scenario:
  name: seed000_fuzzy_pid
  description: "Seed 000 Fig. 19: fuzzy + PID, normal cutting force"
  robot: robot8
  duration: 5.0
  control_rate: 1000.0
  mode: lockstep
  toolpath: {source: pocket, approach_mm: 0.0}  # the default part's pocket from outside to inside (seed 000 Fig. 8)
  cutting: {preset: seed000, coefficients: case1}
  disturbance: {}
  controller: fuzzy_pid.yaml
  initial_deviation: {}
  controller_overrides: {}
