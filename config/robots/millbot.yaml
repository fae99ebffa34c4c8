# millbot robot description, in the seeds' own units (converted to SI by millbot_dynamics.description).
#
# Sources: seed 004 Table 1 (DH, = seed 002 Table 1), Table 2 (tool frame 6A_E), Table 3 (jig frame 0A_d),
# Table 4 (link dynamics); seed 000 Table 1 (8-DOF robot + 2-DOF platform, q = [θ1..θ6, y_b, x_d]).
#
# Conventions
# - Standard (distal) Denavit–Hartenberg: {}^{i-1}A_i = Rz(θ_i) · Tz(d_i) · Tx(a_i) · Rx(α_i); joint i
#   turns about z_{i-1}; q_i = θ_i with no offset (q = 0 is the table's zero; it is a wrist singularity).
# - Cardan angles (α, β, η) of every "pose" below mean R = Rx(α) · Ry(β) · Rz(η) (rotate about x, then the
#   new y, then the new z), and the pose is Trans(x, y, z) · R.
# - Link dynamics (Table 4): the centre of mass is given in the link's own DH frame i; the inertia tensor
#   is about the centre of mass with axes parallel to frame i. The "products" I_xy, I_yz, I_zx are the
#   off-diagonal entries of the tensor itself, i.e. I = [[Ixx, Ixy, Izx], [Ixy, Iyy, Iyz], [Izx, Iyz, Izz]]
#   (not the negated products of the -∫xy dm convention).
# - Gravity acts along -z of the base frame.
units:
  length: mm
  angle: rad
  mass: kg
  inertia: kg*mm^2
  gravity: m/s^2

gravity: [0.0, 0.0, -9.81]

robot:
  joint_names: [joint_1, joint_2, joint_3, joint_4, joint_5, joint_6]
  # Joint limits are not given by the seeds; the ABB IRB 6660-like ranges below are assumptions
  # (wide on purpose: q3 works near π and angles are never wrapped).
  dh:  # θ_i (variable), d_i, a_i, α_i
    - {d: 514.5,   a: 300.0,  alpha: 1.5707963267948966,  lower: -3.1416, upper: 3.1416}
    - {d: 0.0,     a: 700.0,  alpha: 0.0,                 lower: -3.1416, upper: 3.1416}
    - {d: 0.0,     a: 280.0,  alpha: -1.5707963267948966, lower: 0.0,     upper: 6.2832}
    - {d: 1060.24, a: 0.0,    alpha: 1.5707963267948966,  lower: -6.2832, upper: 6.2832}
    - {d: 0.0,     a: 0.0,    alpha: -1.5707963267948966, lower: -3.1416, upper: 3.1416}
    - {d: 377.0,   a: -256.0, alpha: 0.0,                 lower: -6.2832, upper: 6.2832}
  links:  # Table 4 of seed 004
    - {mass: 979.776, com: [101.27, -161.53, 17.51],
       inertia: {xx: 107464105.56, yy: 106997584.679, zz: 76391174.876, xy: -15737765.26, yz: 1079510.623, zx: 2528210.401}}
    - {mass: 255.520, com: [-389.98, 57.61, 15.15],
       inertia: {xx: 3908083.112, yy: 12110291.517, zz: 11739707.489, xy: -454581.588, yz: 110524.194, zx: 877218.740}}
    - {mass: 356.302, com: [-70.78, -52.67, -194.76],
       inertia: {xx: 15150531.425, yy: 15511051.346, zz: 10981064.424, xy: -843859.157, yz: 109739.085, zx: 349159.306}}
    - {mass: 268.237, com: [0.0, -344.49, -14.39],
       inertia: {xx: 25403793.206, yy: 3355342.987, zz: 23996196.983, xy: -13888.740, yz: 1000831.563, zx: 9449.097}}
    - {mass: 55.235, com: [0.0, 40.29, 1.05],
       inertia: {xx: 465398.004, yy: 441427.864, zz: 231978.283, xy: 70.639, yz: 9848.368, zx: 19.282}}
    - {mass: 36.306, com: [290.94, 40.29, -64.09],
       inertia: {xx: 305737.658, yy: 512275.019, zz: 383507.486, xy: -92.536, yz: -36.246, zx: -41461.026}}
  # Tool frame relative to link 6 (Table 2 of seed 004): 6A_E = Trans(0,0,0)·Rx(π)·Ry(π/2)·Rz(0).
  tool: {xyz: [0.0, 0.0, 0.0], cardan: [3.141592653589793, 1.5707963267948966, 0.0]}

# Fixed table (seeds 002/004): jig frame 0A_d, Table 3 of seed 004.
jig: {xyz: [0.0, -1361.0, 196.6], cardan: [0.0, 0.0, 0.0]}

# 2-DOF prismatic platform of seed 000 (Table 1): 0A_0' fixed, then y_b along y_0, then x_d along x_b.
# ASSUMPTIONS (seed 000 gives no numbers): the placement is chosen so that at y_b = x_d = 0 the jig frame
# is exactly the jig frame of seed 004 above (0' + b + d offsets = (0, -1361, 196.6) mm); masses, inertias
# (solid steel-like boxes) and strokes are plausible values for a 2-axis positioning table under a 1.5 m part.
platform:
  joint_names: [platform_y_b, platform_x_d]
  base: {xyz: [0.0, -1361.0, 0.0], cardan: [0.0, 0.0, 0.0]}        # 0A_0'
  links:
    - name: carriage_b            # link B, prismatic along y_b // y_0
      axis: y
      offset: {xyz: [0.0, 0.0, 100.0], cardan: [0.0, 0.0, 0.0]}   # 0'A_b at y_b = 0
      stroke: [-500.0, 500.0]
      mass: 400.0
      com: [0.0, 0.0, -50.0]
      inertia: {xx: 5.0e+7, yy: 3.5e+7, zz: 8.0e+7, xy: 0.0, yz: 0.0, zx: 0.0}
    - name: table_d               # link D, prismatic along x_d // x_b, carries the jig and workpiece
      axis: x
      offset: {xyz: [0.0, 0.0, 96.6], cardan: [0.0, 0.0, 0.0]}    # bA_d at x_d = 0 (= jig frame)
      stroke: [-500.0, 500.0]
      mass: 250.0
      com: [0.0, 0.0, -48.3]
      inertia: {xx: 2.0e+7, yy: 2.0e+7, zz: 3.8e+7, xy: 0.0, yz: 0.0, zx: 0.0}

# The two robot configurations built from this one description.
# home: the joint configuration at the default part's centre (tool at 200 mm above the jig origin, tool frame
# aligned with the jig frame), the elbow branch with q3 near π; the planner warm-starts its IK from it.
configurations:
  robot6: {platform: false, home: [-1.8410, 1.3410, 3.1120, -1.6420, 1.8320, -1.8400]}
  robot8: {platform: true, home: [-1.8410, 1.3410, 3.1120, -1.6420, 1.8320, -1.8400, 0.0, 0.0]}
default_configuration: robot6
