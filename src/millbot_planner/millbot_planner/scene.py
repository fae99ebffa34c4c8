"""The workpiece as viewers draw it (/millbot/scene): a triangle mesh in the jig frame, from the tool path's source.

Generated paths (line, arc, raster, pocket, default) lie on a known surface: the mesh is that surface over the
default part's plan-view extent (and the path's, if it reaches beyond), the part's top as the cutter meets it. A CSV
or G-code program defines no stock, so its workpiece is drawn as the box around its cutting moves, STOCK_DEPTH deep
below the lowest cut (an approximation, said in the marker's namespace).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np

from millbot_common.messages import encode_triangle_marker

from .generators import default_part, named_surface
from .surfaces import GaussianBump, Plane
from .toolpath import SegmentKind, ToolPath

TITANIUM = (0.62, 0.62, 0.66)  # RGB of the drawn workpiece
MESH_CELLS = 30  # grid cells per side of a surface mesh (2 triangles each)
STOCK_DEPTH = 0.010  # m of stock drawn below the lowest cut of a program


@dataclass(frozen=True)
class Workpiece:
    """Triangles (T, 3, 3) [m] in the jig frame and what they show (``surface`` or ``stock box``)."""

    triangles: np.ndarray
    kind: str

    @property
    def rgba(self) -> tuple[float, float, float, float]:
        """Its colour: opaque titanium for a known surface, half transparent for an approximated stock box."""
        return (*TITANIUM, 1.0 if self.kind == "surface" else 0.5)

    def message(self) -> bytes:
        """Serialized /millbot/scene: one TRIANGLE_LIST marker in the jig frame, namespace ``workpiece <kind>``."""
        return encode_triangle_marker(self.triangles, f"workpiece {self.kind}", self.rgba)


def grid_triangles(corners: np.ndarray) -> np.ndarray:
    """Two triangles per cell of a grid of points (R, C, 3), corners[i, j] at (x_i, y_j): counter-clockwise seen from
    +z."""
    a, b, c, d = corners[:-1, :-1], corners[1:, :-1], corners[1:, 1:], corners[:-1, 1:]  # (i, j), +x, +x+y, +y
    return np.concatenate([np.stack((a, b, c), axis=-2), np.stack((a, c, d), axis=-2)]).reshape(-1, 3, 3)


def surface_mesh(surface: Plane | GaussianBump, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """Triangles of z = f(x, y) over the plan-view rectangle lower..upper (x, y) [m]."""
    x, y = np.meshgrid(*(np.linspace(lower[i], upper[i], MESH_CELLS + 1) for i in range(2)), indexing="ij")
    return grid_triangles(np.stack((x, y, surface.height(x, y)), axis=-1))


BOX_FACES = ((0, 4, 6, 2), (1, 3, 7, 5), (0, 1, 5, 4), (2, 6, 7, 3), (0, 2, 3, 1), (4, 5, 7, 6))
"""Quads of the box corners (corner i = x bit 0, y bit 1, z bit 2 of i), counter-clockwise seen from outside."""


def box_mesh(lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """The 12 triangles of the axis-aligned box lower..upper [m], counter-clockwise seen from outside."""
    bounds = np.array([lower, upper], float)
    corners = np.array([[bounds[(i >> axis) & 1, axis] for axis in range(3)] for i in range(8)])
    quads = corners[np.array(BOX_FACES)]  # (6, 4, 3)
    return np.concatenate((quads[:, [0, 1, 2]], quads[:, [0, 2, 3]]))


def workpiece(values: Mapping[str, Any], toolpath: ToolPath) -> Workpiece:
    """The workpiece of the planner's toolpath.* parameters and the (whole) tool path they gave."""
    if values["toolpath.source"] in ("csv", "gcode"):
        cuts = toolpath.segment_kind == SegmentKind.CUT
        points = (
            np.concatenate((toolpath.points[:-1][cuts], toolpath.points[1:][cuts])) if cuts.any() else toolpath.points
        )
        lower, upper = points.min(axis=0), points.max(axis=0)
        return Workpiece(box_mesh(lower - [0.0, 0.0, STOCK_DEPTH], upper), "stock box")
    part = default_part()
    surface = named_surface(values["toolpath.surface"])
    half = np.array(part.size) / 2
    lower = np.minimum(np.array(part.surface.centre) - half, toolpath.points[:, :2].min(axis=0))
    upper = np.maximum(np.array(part.surface.centre) + half, toolpath.points[:, :2].max(axis=0))
    return Workpiece(surface_mesh(surface, lower, upper), "surface")
