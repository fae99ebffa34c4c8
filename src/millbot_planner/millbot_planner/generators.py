"""Parametric forming curves laid on a part surface (seed 002 Eqs. 17-18; seed 000 §6, Fig. 8) and the default part.

Every generator works in plan view (x, y in the jig frame), samples the curve every ``spacing`` metres,
and drapes the samples on the surface (contact point z = f(x, y), normal = outward surface normal), so the
tool z axis follows the surface normal. Samples inside a side or an arc are ``smooth_vertex`` points; the
corners of a contour are not (the time law blends them). All segments are cutting moves at the configured
feed (NaN feed in the ToolPath).

Default part (seed 000 §6: mold prototype of a pump housing, milled "from outside to inside"): a gentle
Gaussian bump, 150 × 150 mm, centred on the jig origin, its flat rim at z = 200 mm, 12 mm high
(σx = 45 mm, σy = 35 mm: largest normal tilt 11.7°); the default tool path is a rectangular
contour-parallel pocket from the outside ring (±65 mm) inwards with a 15 mm stepover, with a 10 mm
approach along the normal before and a retract after it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .surfaces import GaussianBump, Plane, drape
from .toolpath import SegmentKind, ToolPath, ToolPathError, concatenate, make_toolpath

DEFAULT_SPACING = 2e-3  # m between samples of a draped curve

Surface = Plane | GaussianBump


def _sample_polyline(corners: np.ndarray, spacing: float) -> tuple[np.ndarray, np.ndarray]:
    """Samples (K, 2) of a plan-view polyline every ≤ spacing, and the smooth flag (True inside a side)."""
    corners = np.asarray(corners, dtype=float)
    pieces, flags = [corners[:1]], [np.array([False])]
    for a, b in zip(corners[:-1], corners[1:]):
        count = max(1, math.ceil(np.linalg.norm(b - a) / spacing))
        w = np.linspace(0.0, 1.0, count + 1)[1:, None]
        pieces.append(a + w * (b - a))
        flags.append(np.r_[np.ones(count - 1, bool), False])
    return np.vstack(pieces), np.concatenate(flags)


def _check_spacing(spacing: float) -> None:
    if not (math.isfinite(spacing) and spacing > 0):
        raise ToolPathError(f"generator: spacing must be > 0, got {spacing}")


def _draped(xy: np.ndarray, smooth: np.ndarray, surface: Surface, name: str) -> ToolPath:
    points, normals = drape(surface, xy)
    return make_toolpath(
        points,
        normals,
        smooth_vertex=smooth,
        source=f"generator:{name}",
        point_source=tuple(f"generator:{name} point {i}" for i in range(len(points))),
    )


def polyline_path(
    corners_xy: np.ndarray, surface: Surface = Plane(), spacing: float = DEFAULT_SPACING, name: str = "polyline"
) -> ToolPath:
    """Plan-view polyline through ``corners_xy`` (K, 2) draped on ``surface`` (corners are blended later)."""
    _check_spacing(spacing)
    corners = np.asarray(corners_xy, dtype=float)
    keep = np.r_[True, np.linalg.norm(np.diff(corners, axis=0), axis=1) > 1e-12]
    corners = corners[keep]
    if len(corners) < 2:
        raise ToolPathError(f"generator:{name}: needs at least 2 distinct corners")
    direction = np.diff(corners, axis=0)
    cross = direction[:-1, 0] * direction[1:, 1] - direction[:-1, 1] * direction[1:, 0]
    dot = np.einsum("ij,ij->i", direction[:-1], direction[1:])
    straight = np.r_[False, (np.abs(cross) < 1e-12 * np.abs(dot)) & (dot > 0), False]
    corners = corners[~straight]  # collinear middle corners are no corners
    return _draped(*_sample_polyline(corners, spacing), surface, name)


def line_path(
    start_xy: tuple[float, float],
    end_xy: tuple[float, float],
    surface: Surface = Plane(),
    spacing: float = DEFAULT_SPACING,
) -> ToolPath:
    """Straight plan-view line from ``start_xy`` to ``end_xy`` on the surface (seed 002 Eq. 17)."""
    return polyline_path(np.array([start_xy, end_xy]), surface, spacing, "line")


def arc_path(
    centre_xy: tuple[float, float],
    radius: float,
    start_angle: float,
    sweep: float,
    surface: Surface = Plane(),
    spacing: float = DEFAULT_SPACING,
) -> ToolPath:
    """Circular arc (full circle for |sweep| = 2π), counter-clockwise for sweep > 0, on the surface."""
    _check_spacing(spacing)
    if not (radius > 0 and math.isfinite(radius)) or not (sweep != 0 and math.isfinite(sweep)):
        raise ToolPathError(f"generator:arc: radius must be > 0 and sweep non-zero, got {radius}, {sweep}")
    count = max(4, math.ceil(radius * abs(sweep) / spacing))
    angle = start_angle + np.linspace(0.0, sweep, count + 1)
    xy = np.column_stack((centre_xy[0] + radius * np.cos(angle), centre_xy[1] + radius * np.sin(angle)))
    smooth = np.r_[False, np.ones(count - 1, bool), False]
    return _draped(xy, smooth, surface, "arc")


def pocket_corners(centre_xy: tuple[float, float], width: float, height: float, stepover: float) -> np.ndarray:
    """Corners of a rectangular contour-parallel pocket from outside to inside (seed 000 Fig. 8).

    Ring k has half sizes (width/2 − k·stepover, height/2 − k·stepover), starts at its (−x, −y) corner and
    runs counter-clockwise; it stops one stepover short of its start and steps in along +x to the start of
    ring k+1. The innermost ring is closed.
    """
    if not (stepover > 0 and width > 0 and height > 0):
        raise ToolPathError(f"generator:pocket: width, height, stepover must be > 0, got {width}, {height}, {stepover}")
    cx, cy = centre_xy
    rings = []
    k = 0
    while min(width, height) / 2 - k * stepover > 1e-12:
        rings.append((width / 2 - k * stepover, height / 2 - k * stepover))
        k += 1
    corners = []
    for index, (ax, ay) in enumerate(rings):
        corners += [(-ax, -ay), (ax, -ay), (ax, ay), (-ax, ay)]
        last = index == len(rings) - 1
        corners.append((-ax, -ay) if last or 2 * ay <= stepover else (-ax, -ay + stepover))
        if last or 2 * ay <= stepover:
            break
    return np.array(corners) + np.array([cx, cy])


def pocket_path(
    centre_xy: tuple[float, float],
    width: float,
    height: float,
    stepover: float,
    surface: Surface = Plane(),
    spacing: float = DEFAULT_SPACING,
) -> ToolPath:
    """Rectangular contour-parallel pocket from outside to inside on the surface (seed 000 §6, Fig. 8)."""
    return polyline_path(pocket_corners(centre_xy, width, height, stepover), surface, spacing, "pocket")


def raster_corners(centre_xy: tuple[float, float], width: float, height: float, stepover: float) -> np.ndarray:
    """Zig-zag raster: lines along x at y = −height/2 + j·stepover, alternating direction, joined along +y."""
    if not (stepover > 0 and width > 0 and height > 0):
        raise ToolPathError(f"generator:raster: width, height, stepover must be > 0, got {width}, {height}, {stepover}")
    lines = int(math.floor(height / stepover + 1e-9)) + 1
    corners = []
    for j in range(lines):
        y = -height / 2 + j * stepover
        xs = (-width / 2, width / 2) if j % 2 == 0 else (width / 2, -width / 2)
        corners += [(xs[0], y), (xs[1], y)]
    return np.array(corners) + np.array(centre_xy)


def raster_path(
    centre_xy: tuple[float, float],
    width: float,
    height: float,
    stepover: float,
    surface: Surface = Plane(),
    spacing: float = DEFAULT_SPACING,
) -> ToolPath:
    """Zig-zag raster (direction-parallel) path on the surface."""
    return polyline_path(raster_corners(centre_xy, width, height, stepover), surface, spacing, "raster")


def with_approach(path: ToolPath, clearance: float, kind: SegmentKind = SegmentKind.APPROACH) -> ToolPath:
    """Prepend an approach from ``clearance`` above the first point along its normal and append a retract."""
    if not (clearance > 0 and math.isfinite(clearance)):
        raise ToolPathError(f"with_approach: clearance must be > 0, got {clearance}")
    start, end = path.points[0], path.points[-1]
    n0, n1 = path.normals[0], path.normals[-1]
    approach = make_toolpath(
        np.array([start + clearance * n0, start]),
        np.array([n0, n0]),
        kind=kind,
        source=path.source,
        point_source=(f"{path.source}: approach start", path.point_source[0]),
    )
    retract = make_toolpath(
        np.array([end, end + clearance * n1]),
        np.array([n1, n1]),
        kind=kind,
        source=path.source,
        point_source=(path.point_source[-1], f"{path.source}: retract end"),
    )
    return concatenate([approach, path, retract], source=path.source)


@dataclass(frozen=True)
class DefaultPart:
    """The default workpiece: surface, plan-view extent [m] and the program zero (centre of the surface top)."""

    surface: GaussianBump
    size: tuple[float, float]

    @property
    def origin(self) -> np.ndarray:
        """Program zero in the jig frame: the top of the bump above its centre [m]."""
        cx, cy = self.surface.centre
        return np.array([cx, cy, float(self.surface.height(cx, cy))])


def default_part() -> DefaultPart:
    """The default mold-like part (module docstring): 150 × 150 mm Gaussian bump, rim at z = 0.2 m."""
    return DefaultPart(
        surface=GaussianBump(base_z=0.2, amplitude=0.012, sigma_x=0.045, sigma_y=0.035), size=(0.150, 0.150)
    )


def named_surface(name: str) -> GaussianBump | Plane:
    """The surface the generators drape on (``toolpath.surface``): ``default_part`` or ``plane`` (flat, at its top)."""
    part = default_part()
    return part.surface if name == "default_part" else Plane(z0=float(part.origin[2]))


def default_toolpath(spacing: float = DEFAULT_SPACING) -> ToolPath:
    """Contour-parallel pocket from outside to inside on the default part, with approach and retract (seed 000 Fig. 8).

    The planner's ``toolpath.source: pocket`` is this pocket; its ``default`` source is a raster over the same part,
    because the whole pocket winds the wrist beyond its range (see planner_config.load_toolpath).
    """
    part = default_part()
    pocket = pocket_path(part.surface.centre, 0.130, 0.130, 0.015, part.surface, spacing)
    return with_approach(pocket, clearance=0.010)
