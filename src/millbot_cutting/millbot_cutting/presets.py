"""The two seeds' milling examples as (tool, cut, spindle speed, coefficients), SI, with the choices made.

Seed 000 §6, Table 4 (flat end mill, Ti6Al4V, down milling): D = 20 mm, Z = 4, v_c = 31.3 m/min, S_z = 0.1 mm.
  The text says "B is milling width (B = 2.2 mm) and h is milling depth (h = 15 mm)" while Table 4 lists
  only h0 = 2.2 mm.  Choice: B = 2.2 mm is the radial width and h = 15 mm the axial depth (a side-milling
  pass on the 50 mm flute length L2; Table 4's h0 is read as B).  The opposite reading (2.2 mm axial,
  15 mm radial) removes the same volume per second; it is ``Cut(15e-3, 2.2e-3, 0.1e-3)``.
  Spindle speed Omega = 2 v_c / D = 52.2 rad/s (498 rpm); the feed speed S_z Z Omega / (2 pi) = 3.32 mm/s
  reproduces Table 4's v_r = 3.3 mm/s.  Helix angle: not given, 30 deg assumed.
Seed 004 §V, Table 5 (ball-end mill): D = 8 mm, Z = 2, n = 4000 rpm, S_z = 0.1 mm, h0 = 0.2 mm.
  Radial width: not given; choice B = D (the ball ploughs a full-width groove of depth h0, every disk is
  engaged over the whole front half 0..pi, so up/down milling give the same forces).  Coefficients: seed 004
  takes them from a reference without printing values; seed 000 Table 5 case 1 (same material) is used.
Seed 002 Table 4 (ball-end mill): D = 20 mm, Z = 4, n = 1200 rpm, S_z = 0.1 mm, h0 = 0.5 mm; radial width B = D
  as for seed 004 (not given); coefficients: case 1.

``PRESETS`` names them for scenarios (``cutting: {preset: seed000}``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

from .coefficients import Coefficients
from .cut import Cut
from .tools import BallEndMill, EndMill, Tool

_MM = 1e-3


@dataclass(frozen=True)
class MillingSetup:
    """Tool, engagement, spindle speed Omega (rad/s) and coefficient set of one milling example."""

    tool: Tool
    cut: Cut
    spindle_speed: float  # Omega = 2 pi n / 60 (rad/s), seed 000 Eq. 24
    coefficients: Coefficients

    @property
    def spindle_rpm(self) -> float:
        """Spindle speed n = 60 Omega / (2 pi) (rpm)."""
        return self.spindle_speed * 60.0 / (2 * math.pi)

    @property
    def feed_speed(self) -> float:
        """Tool feed speed along the path v_r = S_z Z Omega / (2 pi) (m/s)."""
        return self.cut.feed_per_tooth * self.tool.flutes * self.spindle_speed / (2 * math.pi)


def seed000_setup(case: int = 1) -> MillingSetup:
    """Seed 000 Table 4 with Table 5 coefficient ``case`` (1 or 2)."""
    diameter = 20 * _MM
    cutting_speed = 31.3 / 60.0  # v_c (m/s)
    return MillingSetup(
        tool=EndMill(diameter, 4),
        cut=Cut(radial_width=2.2 * _MM, axial_depth=15 * _MM, feed_per_tooth=0.1 * _MM, down_milling=True),
        spindle_speed=2.0 * cutting_speed / diameter,
        coefficients=Coefficients.case(case),
    )


def _ball_end_groove(diameter: float, flutes: int, depth: float, rpm: float) -> MillingSetup:
    """A ball-end mill ploughing a full-width groove (B = D) at S_z = 0.1 mm with case-1 coefficients."""
    return MillingSetup(
        tool=BallEndMill(diameter, flutes),
        cut=Cut(radial_width=diameter, axial_depth=depth, feed_per_tooth=0.1 * _MM, down_milling=True),
        spindle_speed=rpm * 2 * math.pi / 60,
        coefficients=Coefficients.case(1),
    )


def seed004_setup() -> MillingSetup:
    """Seed 004 Table 5 ball-end mill example (radial width and coefficients chosen, see module docstring)."""
    return _ball_end_groove(8 * _MM, 2, 0.2 * _MM, 4000.0)


def seed002_setup() -> MillingSetup:
    """Seed 002 Table 4 ball-end mill example (radial width and coefficients chosen, see module docstring)."""
    return _ball_end_groove(20 * _MM, 4, 0.5 * _MM, 1200.0)


PRESETS: dict[str, Callable[[], MillingSetup]] = {
    "seed000": seed000_setup,
    "seed002": seed002_setup,
    "seed004": seed004_setup,
}
