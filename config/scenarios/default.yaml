# Default scenario (the README's main-job command runs it first): seed 000 §6, 8-DOF robot + platform,
# flat end mill (Table 4), plant with Table 5 case 1, Mamdani fuzzy controller (Table 6 domains).
scenario:
  name: default
  description: 8-DOF robot + platform, flat end mill, fuzzy controller, default raster over the default part
  robot: robot8
  duration: 5.0
  control_rate: 1000.0
  mode: lockstep
  toolpath: {source: default, approach_mm: 0.0}
  cutting: {preset: seed000, coefficients: case1}
  disturbance: {scale: 1.0, noise_fraction: 0.0, seed: 0}
  controller: fuzzy.yaml
