# Seed 000 Figs. 11-12: PD2 (controller predicts with case-2 coefficients; plant uses case 1)
scenario:
  name: seed000_pd2
  description: "Seed 000 Figs. 11-12: PD2 (controller predicts with case-2 coefficients; plant uses case 1)"
  robot: robot8
  duration: 5.0
  control_rate: 1000.0
  mode: lockstep
  toolpath: {source: pocket, approach_mm: 0.0}  # the default part's pocket from outside to inside (seed 000 Fig. 8)
  cutting: {preset: seed000, coefficients: case1}
  disturbance: {}
  controller: pd2.yaml
  initial_deviation: {}
  controller_overrides: {}
