# Seed 000 Fig. 19: fuzzy + PID, normal cutting force
scenario:
  name: seed000_fuzzy_pid
  description: "Seed 000 Fig. 19: fuzzy + PID, normal cutting force"
  robot: robot8
  duration: 5.0
  control_rate: 1000.0
  mode: lockstep
  toolpath: {source: default, approach_mm: 0.0}
  cutting: {preset: seed000, coefficients: case1}
  disturbance: {}
  controller: fuzzy_pid.yaml
  initial_deviation: {}
  controller_overrides: {}
