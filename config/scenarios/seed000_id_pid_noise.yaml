# Seed 000 Fig. 20: ID+PID (case-1 prediction), cutting load increased by seeded noise within 50 %
scenario:
  name: seed000_id_pid_noise
  description: "Seed 000 Fig. 20: ID+PID (case-1 prediction), cutting load increased by seeded noise within 50 %"
  robot: robot8
  duration: 5.0
  control_rate: 1000.0
  mode: lockstep
  toolpath: {source: pocket, approach_mm: 0.0}  # the default part's pocket from outside to inside (seed 000 Fig. 8)
  cutting: {preset: seed000, coefficients: case1}
  disturbance: {noise_fraction: 0.5, seed: 7}
  controller: id_pid.yaml
  initial_deviation: {}
  controller_overrides: {}
