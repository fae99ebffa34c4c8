# Diagnostic (not in the seeds): seed000_fuzzy with the periodic cutting wrench replaced by its constant tooth-period average
scenario:
  name: seed000_fuzzy_constant_load
  description: "Diagnostic: seed000_fuzzy under the constant average cutting wrench"
  robot: robot8
  duration: 5.0
  control_rate: 1000.0
  mode: lockstep
  toolpath: {source: pocket, approach_mm: 0.0}  # the default part's pocket from outside to inside (seed 000 Fig. 8)
  cutting: {preset: seed000, coefficients: case1}
  disturbance: {recorded_csv: seed000_case1_average.csv, recorded_mode: replace}
  controller: fuzzy.yaml
  initial_deviation: {}
  controller_overrides: {}
