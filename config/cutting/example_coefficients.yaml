# User cutting-force coefficient set for millbot_cutting (seed 000 Eq. 25: dF_u = K_uc a db + K_ue dS).
# Load with millbot_cutting.Coefficients.from_yaml(path); values are converted to SI on load.
# Units are explicit:
#   cutting_unit (Ktc, Krc, Kac): N/mm^2 | N/mm2 | MPa | N/m^2 | N/m2 | Pa
#   edge_unit    (Kte, Kre, Kae): N/mm | N/m   (per unit edge length = per unit axial depth on a flat flute)
# The values below are seed 000 Table 5, case 1 (Ti6Al4V, carbide end mill); edit them for your material.
coefficients:
  name: ti6al4v_table5_case1
  source: "seed 000 (Phan, Ha, Hoang 2020), Table 5, case 1"
  cutting_unit: N/mm^2
  edge_unit: N/mm
  Ktc: 1825.0   # tangential cutting
  Krc: 770.0    # radial cutting
  Kac: 735.0    # axial cutting
  Kte: 29.7     # tangential edge
  Kre: 55.7     # radial edge
  Kae: 1.8      # axial edge
