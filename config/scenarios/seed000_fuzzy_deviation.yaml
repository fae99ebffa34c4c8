# Seed 000 Figs. 15b-16: fuzzy controller from an initial tool deviation (2, 2, 1) mm in the jig frame
scenario:
  name: seed000_fuzzy_deviation
  description: "Seed 000 Figs. 15b-16: fuzzy controller from an initial tool deviation (2, 2, 1) mm in the jig frame"
  robot: robot8
  duration: 5.0
  control_rate: 1000.0
  mode: lockstep
  toolpath: {source: pocket, approach_mm: 0.0}  # the default part's pocket from outside to inside (seed 000 Fig. 8)
  cutting: {preset: seed000, coefficients: case1}
  disturbance: {}
  controller: fuzzy.yaml
  initial_deviation: {tool_mm: [2.0, 2.0, 1.0]}
  controller_overrides: {}
