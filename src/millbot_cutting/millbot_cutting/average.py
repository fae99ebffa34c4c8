"""Closed-form average milling forces of a flat end mill (Budak & Altintas), in the frame and signs of ``model``.

Averaged over one spindle revolution (equivalently one tooth period), the helix only shifts each disk's
force history in angle, so the averages are those of a straight-fluted cutter: for Z flutes, axial depth
h, feed S_z and immersion [phi_st, phi_ex] (seed 000 Eqs. 21-26 integrated in closed form),

    Fx = Z h / (2 pi) [ S_z/4 (Ktc cos 2p - Krc (2p - sin 2p)) - Kte sin p + Kre cos p ]
    Fy = Z h / (2 pi) [ S_z/4 (Ktc (2p - sin 2p) + Krc cos 2p) - Kte cos p - Kre sin p ]
    Fz = Z h / (2 pi) [ Kac S_z cos p - Kae p ]
    Mz = R Z h / (2 pi) [ -Ktc S_z cos p + Kte p ]

each evaluated between p = phi_st and p = phi_ex.
"""

from __future__ import annotations

import math

import numpy as np

from .coefficients import Coefficients
from .cut import Cut
from .tools import EndMill


def average_forces(tool: EndMill, coefficients: Coefficients, cut: Cut) -> tuple[float, float, float, float]:
    """Average (Fx, Fy, Fz, Mz) on the tool in frame E over a tooth period, closed form (flat end mill only)."""
    if not isinstance(tool, EndMill):
        raise ValueError(f"average_forces: closed form exists for a flat EndMill only, got {type(tool).__name__}")
    entry, exit_ = (float(a[0]) for a in cut.immersion_limits(tool.radius, np.array([tool.radius])))
    k, feed = coefficients, cut.feed_per_tooth

    def antiderivative(p: float) -> np.ndarray:
        return np.array(
            [
                feed / 4 * (k.tangential_cutting * math.cos(2 * p) - k.radial_cutting * (2 * p - math.sin(2 * p)))
                - k.tangential_edge * math.sin(p)
                + k.radial_edge * math.cos(p),
                feed / 4 * (k.tangential_cutting * (2 * p - math.sin(2 * p)) + k.radial_cutting * math.cos(2 * p))
                - k.tangential_edge * math.cos(p)
                - k.radial_edge * math.sin(p),
                k.axial_cutting * feed * math.cos(p) - k.axial_edge * p,
                tool.radius * (-k.tangential_cutting * feed * math.cos(p) + k.tangential_edge * p),
            ]
        )

    mean = tool.flutes * cut.axial_depth / (2 * math.pi) * (antiderivative(exit_) - antiderivative(entry))
    return tuple(float(v) for v in mean)
