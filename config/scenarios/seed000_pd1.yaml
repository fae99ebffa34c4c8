# Seed 000 Figs. 11-12: PD1 (controller predicts the cutting load with the plant's case-1 coefficients)
scenario:
  name: seed000_pd1
  description: "Seed 000 Figs. 11-12: PD1 (controller predicts the cutting load with the plant's case-1 coefficients)"
  robot: robot8
  duration: 5.0
  control_rate: 1000.0
  mode: lockstep
  toolpath: {source: pocket, approach_mm: 0.0}  # the default part's pocket from outside to inside (seed 000 Fig. 8)
  cutting: {preset: seed000, coefficients: case1}
  disturbance: {}
  controller: pd1.yaml
  initial_deviation: {}
  controller_overrides: {}
