"""Loop-over-elements reference of seed 000 Eqs. 21-26 for the cutting tests (a second evaluation method)."""

import math

import numpy as np


def reference_forces(tool, coefficients, cut, theta, disks=40):
    """Loop over flutes and disks with the explicit Eq. 23 matrix and a geometric engagement test."""
    k = coefficients
    d = tool.disks(cut.axial_depth, disks)
    total = np.zeros(4)
    for i in range(1, tool.flutes + 1):
        for z in range(d.height.size):
            phi = (theta + (1 - i) * 2 * math.pi / tool.flutes - d.lag[z]) % (2 * math.pi)  # Eq. 24
            r, kappa = d.radius[z], d.axial_immersion[z]
            y = r * math.cos(phi)  # material strip of the cut, on the front half of the cutter
            in_strip = y <= -tool.radius + cut.radial_width if cut.down_milling else y >= tool.radius - cut.radial_width
            if not (in_strip and math.sin(phi) > 0.0):
                continue
            chip = cut.feed_per_tooth * math.sin(phi) * math.sin(kappa)  # Eq. 26
            width = d.thickness[z] / math.sin(kappa)  # db
            edge = d.edge_length[z]  # dS
            dft = k.tangential_cutting * chip * width + k.tangential_edge * edge  # Eq. 25
            dfr = k.radial_cutting * chip * width + k.radial_edge * edge
            dfa = k.axial_cutting * chip * width + k.axial_edge * edge
            s, c, sk, ck = math.sin(phi), math.cos(phi), math.sin(kappa), math.cos(kappa)
            rotation = np.array([[-c, -s * sk, -s * ck], [s, -c * sk, -c * ck], [0.0, ck, -sk]])  # Eq. 23
            total[:3] += rotation @ [dft, dfr, dfa]
            total[3] += r * dft
    return total
