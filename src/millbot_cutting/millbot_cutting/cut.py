"""Cutter-workpiece engagement: radial width, axial depth, feed per tooth (seed 000 Table 4, seed 004 Table 5).

Immersion angles phi are measured in the tool frame E from +y_E, positive in the turning sense of the
cutter (clockwise seen from the shank, i.e. from +y_E towards +x_E = feed direction).  A flute point at
radius r sits at r (sin phi, cos phi, .) and cuts a chip of thickness S_z sin(phi) sin(kappa) (seed 000
Eq. 26), which is positive on the front half 0 < phi < pi.  In down milling (seed 000 §6) the material
lies on the -y_E side: the strip -R <= y <= -R + B; in up milling on the +y_E side: R - B <= y <= R.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


def _positive(name: str, value: float, allow_zero: bool = False) -> None:
    ok = isinstance(value, (int, float)) and math.isfinite(value) and (value >= 0.0 if allow_zero else value > 0.0)
    if not ok:
        bound = ">= 0" if allow_zero else "> 0"
        raise ValueError(f"Cut: {name} must be a finite length {bound} m, got {value!r}")


@dataclass(frozen=True)
class Cut:
    """Engagement of one pass: radial width B, axial depth h, feed per tooth S_z (m), milling mode."""

    radial_width: float  # B (m), measured from the cutter's outer radius into the material
    axial_depth: float  # h (m), engaged flute length from the tool tip
    feed_per_tooth: float  # S_z (m/tooth)
    down_milling: bool = True  # seed 000 §6 mills down (climb)

    def __post_init__(self) -> None:
        _positive("radial_width", self.radial_width)
        _positive("axial_depth", self.axial_depth)
        _positive("feed_per_tooth", self.feed_per_tooth, allow_zero=True)
        if not isinstance(self.down_milling, bool):
            raise ValueError(f"Cut: down_milling must be a bool, got {self.down_milling!r}")

    def immersion_limits(self, tool_radius: float, disk_radius: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Entry and exit angles [phi_st, phi_ex] of disks of radius r; phi_st = inf where a disk misses the
        material."""
        if self.radial_width > 2.0 * tool_radius * (1.0 + 1e-12):
            raise ValueError(
                f"Cut: radial_width {self.radial_width!r} m exceeds the cutter diameter {2.0 * tool_radius!r} m"
            )
        disk_radius = np.asarray(disk_radius, dtype=float)
        # signed y of the material boundary line, as a fraction of the disk radius, on the material side
        boundary = (self.radial_width - tool_radius) / disk_radius
        reaches = boundary > -1.0
        limit = np.arccos(np.clip(boundary, -1.0, 1.0))
        if self.down_milling:  # material y <= -R + B: from arccos(boundary) to the exit at pi
            entry = np.where(reaches, limit, np.inf)
            exit_ = np.full_like(entry, np.pi)
        else:  # material y >= R - B: from 0 to arccos(-boundary)
            entry = np.where(reaches, 0.0, np.inf)
            exit_ = np.pi - limit
        return entry, exit_
