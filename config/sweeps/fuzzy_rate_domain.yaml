# The Mamdani fuzzy law of seed 000 over control rate x output-domain scale (seed 000 s6.3, Figs. 17-18):
# the x3 and x5 domains need a faster controller (see results/report.md, "Control-rate study").
sweep:
  scenario: seed000_fuzzy
  duration: 2.0
  grid:
    control_rate: [1000, 2000, 4000, 8000, 16000]
    controller_overrides.controller.u_scale: [1, 3, 5]
  heatmap: {x: control_rate, y: controller_overrides.controller.u_scale, value: tool_rms_mm}
