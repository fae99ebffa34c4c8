# Seed 000 Figs. 13-15a: Mamdani fuzzy controller, Table 6 domains, no cutting model
scenario:
  name: seed000_fuzzy
  description: "Seed 000 Figs. 13-15a: Mamdani fuzzy controller, Table 6 domains, no cutting model"
  robot: robot8
  duration: 5.0
  control_rate: 1000.0
  mode: lockstep
  toolpath: {source: pocket, approach_mm: 0.0}  # the default part's pocket from outside to inside (seed 000 Fig. 8)
  cutting: {preset: seed000, coefficients: case1}
  disturbance: {}
  controller: fuzzy.yaml
  initial_deviation: {}
  controller_overrides: {}
