"""Milling cutters and their axial discretisation into disks dz (seed 000 Eqs. 22, 24; seed 004 Eq. 24).

Heights ``z`` are measured along the tool axis from the tool tip (z = 0) towards the shank, i.e. along
+z_E of the tool frame E.  Each cutter turns clockwise when seen from the shank (spindle M03, angular
velocity -Omega z_E) and carries right-hand helical flutes, so a flute point at height z lags the flute
tip by the radial lag angle psi(z) = z tan(beta) / R (constant lead; seed 000 Eq. 24).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

# Seed 000 and seed 004 give no helix angle ("helical teeth"): 30 deg is the common carbide end-mill value.
DEFAULT_HELIX_ANGLE = math.radians(30.0)


@dataclass(frozen=True, eq=False)
class AxialDisks:
    """Engaged flute length cut into disks dz: the quadrature of the axial integral of seed 000 Eq. 22."""

    height: np.ndarray  # z of each disk's reference point above the tip (m)
    thickness: np.ndarray  # disk thickness dz (m)
    radius: np.ndarray  # cutter radius r(z) at the reference point (m)
    axial_immersion: np.ndarray  # kappa(z): angle between the local edge normal (dF_r) and the tool axis (rad)
    edge_length: np.ndarray  # dS: unwound (zero-helix) edge length of the disk (m)
    lag: np.ndarray  # radial lag angle psi(z) (rad), seed 000 Eq. 24

    @staticmethod
    def concatenate(parts: list[AxialDisks]) -> AxialDisks:
        """Disks of several axial regions stacked tip first."""
        fields = ("height", "thickness", "radius", "axial_immersion", "edge_length", "lag")
        return AxialDisks(**{f: np.concatenate([getattr(p, f) for p in parts]) for f in fields})


def _validate(kind: str, diameter: float, flutes: int, helix_angle: float) -> None:
    if not (isinstance(diameter, (int, float)) and math.isfinite(diameter) and diameter > 0.0):
        raise ValueError(f"{kind}: diameter must be a positive length in m, got {diameter!r}")
    if isinstance(flutes, bool) or not isinstance(flutes, int) or flutes < 1:
        raise ValueError(f"{kind}: flutes must be an integer >= 1, got {flutes!r}")
    if not (isinstance(helix_angle, (int, float)) and 0.0 <= helix_angle < math.pi / 2):
        raise ValueError(f"{kind}: helix_angle must be in [0, pi/2) rad, got {helix_angle!r}")


def _validate_disks(kind: str, axial_depth: float, count: int) -> None:
    if not axial_depth > 0.0:
        raise ValueError(f"{kind}: axial_depth must be > 0 m, got {axial_depth!r}")
    if count < 1:
        raise ValueError(f"{kind}: disk count must be >= 1, got {count!r}")


def _cylinder_disks(radius: float, helix_angle: float, z_bottom: float, z_top: float, count: int) -> AxialDisks:
    """Equal disks on a cylindrical flute (kappa = pi/2, dS = dz): the flat end mill of seed 000 Fig. 2."""
    edges = np.linspace(z_bottom, z_top, count + 1)
    height = 0.5 * (edges[:-1] + edges[1:])
    thickness = np.diff(edges)
    return AxialDisks(
        height=height,
        thickness=thickness,
        radius=np.full(count, radius),
        axial_immersion=np.full(count, math.pi / 2),
        edge_length=thickness.copy(),
        lag=height * math.tan(helix_angle) / radius,
    )


@dataclass(frozen=True)
class EndMill:
    """Flat end mill with helical flutes (seed 000 §6, Table 4: D = 20 mm, Z = 4)."""

    diameter: float  # m
    flutes: int
    helix_angle: float = DEFAULT_HELIX_ANGLE  # rad

    def __post_init__(self) -> None:
        _validate("EndMill", self.diameter, self.flutes, self.helix_angle)

    @property
    def radius(self) -> float:
        """Cutter radius R = D/2 (m)."""
        return 0.5 * self.diameter

    def disks(self, axial_depth: float, count: int) -> AxialDisks:
        """``count`` equal disks over the engaged flute length [0, axial_depth] (seed 000 Eq. 22)."""
        _validate_disks("EndMill", axial_depth, count)
        return _cylinder_disks(self.radius, self.helix_angle, 0.0, axial_depth, count)


@dataclass(frozen=True)
class BallEndMill:
    """Ball-end mill: hemispherical tip of radius R on a cylindrical flute (seed 004 Table 5: D = 8 mm, Z = 2).

    On the ball (0 <= z <= R) kappa runs from 0 at the tip to pi/2 at the equator, r(z) = R sin(kappa),
    z = R (1 - cos kappa), and the unwound edge is the meridian arc dS = R dkappa.  Above the equator the
    flute is cylindrical (kappa = pi/2).  The ball is discretised in equal steps of kappa (the tip is where
    r(z) varies fastest), the cylinder in equal steps of z; each region gets ``count`` disks.
    """

    diameter: float  # m
    flutes: int
    helix_angle: float = DEFAULT_HELIX_ANGLE  # rad, at the equator; constant lead along the ball

    def __post_init__(self) -> None:
        _validate("BallEndMill", self.diameter, self.flutes, self.helix_angle)

    @property
    def radius(self) -> float:
        """Ball (and shank) radius R = D/2 (m)."""
        return 0.5 * self.diameter

    def disks(self, axial_depth: float, count: int) -> AxialDisks:
        """Disks over [0, axial_depth]: ``count`` on the ball, ``count`` more on the cylinder if depth > R."""
        _validate_disks("BallEndMill", axial_depth, count)
        radius = self.radius
        ball_top = min(axial_depth, radius)
        kappa_edges = np.linspace(0.0, math.acos((radius - ball_top) / radius), count + 1)
        kappa = 0.5 * (kappa_edges[:-1] + kappa_edges[1:])
        height = radius * (1.0 - np.cos(kappa))
        ball = AxialDisks(
            height=height,
            thickness=np.diff(radius * (1.0 - np.cos(kappa_edges))),
            radius=radius * np.sin(kappa),
            axial_immersion=kappa,
            edge_length=radius * np.diff(kappa_edges),
            lag=height * math.tan(self.helix_angle) / radius,
        )
        if axial_depth <= radius:
            return ball
        return AxialDisks.concatenate([ball, _cylinder_disks(radius, self.helix_angle, radius, axial_depth, count)])


Tool = EndMill | BallEndMill
