"""/millbot/scene (scene.py): the workpiece mesh of a generated path's surface, or a G-code program's stock box."""

import numpy as np
import pytest

from millbot_common.messages import MARKER_ARRAY, TYPESTORE
from millbot_common.parameters import validate
from millbot_planner.generators import default_part
from millbot_planner.planner_config import PLANNER_SCHEMA, load_toolpath
from millbot_planner.scene import STOCK_DEPTH, box_mesh, workpiece
from millbot_planner.toolpath import SegmentKind


def values(**changes):
    return validate(PLANNER_SCHEMA, {f"toolpath.{key}": value for key, value in changes.items()}, "test")


def normals(triangles: np.ndarray) -> np.ndarray:
    return np.cross(triangles[:, 1] - triangles[:, 0], triangles[:, 2] - triangles[:, 0])


def test_a_box_has_12_triangles_facing_outward_that_span_it():
    lower, upper = np.array([0.1, -0.2, 0.0]), np.array([0.4, 0.1, 0.05])
    triangles = box_mesh(lower, upper)
    assert triangles.shape == (12, 3, 3)
    outward = np.einsum("ij,ij->i", normals(triangles), triangles.mean(axis=1) - (lower + upper) / 2)
    assert (outward > 0).all()
    np.testing.assert_array_equal(triangles.reshape(-1, 3).min(axis=0), lower)
    np.testing.assert_array_equal(triangles.reshape(-1, 3).max(axis=0), upper)
    area = np.linalg.norm(normals(triangles), axis=1).sum() / 2
    size = upper - lower
    assert area == pytest.approx(2 * (size[0] * size[1] + size[1] * size[2] + size[0] * size[2]), rel=1e-12)


def test_the_default_raster_is_drawn_on_the_default_part_surface():
    chosen = values()
    part = workpiece(chosen, load_toolpath(chosen))
    points = part.triangles.reshape(-1, 3)
    surface = default_part().surface
    np.testing.assert_allclose(points[:, 2], surface.height(points[:, 0], points[:, 1]), rtol=0, atol=1e-15)
    centre, half = np.array(surface.centre), np.array(default_part().size) / 2
    np.testing.assert_allclose(points[:, :2].min(axis=0), centre - half, atol=1e-12)
    np.testing.assert_allclose(points[:, :2].max(axis=0), centre + half, atol=1e-12)
    assert part.kind == "surface" and part.rgba[3] == 1.0
    assert (normals(part.triangles)[:, 2] > 0).all()  # seen from above (+z, outside the part)


def test_a_gcode_program_is_drawn_as_the_stock_box_around_its_cuts():
    chosen = values(source="gcode", file="cam_pocket.ngc", interpreter="builtin")
    toolpath = load_toolpath(chosen)
    part = workpiece(chosen, toolpath)
    cuts = toolpath.points[1:][toolpath.segment_kind == SegmentKind.CUT]
    lower, upper = part.triangles.reshape(-1, 3).min(axis=0), part.triangles.reshape(-1, 3).max(axis=0)
    assert part.kind == "stock box" and len(part.triangles) == 12
    assert (cuts >= lower - 1e-12).all() and (cuts <= upper + 1e-12).all()
    assert lower[2] == pytest.approx(cuts[:, 2].min() - STOCK_DEPTH, abs=1e-12)


def test_the_scene_message_is_one_triangle_list_marker_in_the_jig_frame():
    chosen = values()
    part = workpiece(chosen, load_toolpath(chosen))
    (marker,) = TYPESTORE.deserialize_cdr(part.message(), MARKER_ARRAY).markers
    assert marker.type == marker.TRIANGLE_LIST and marker.header.frame_id == "jig" and marker.frame_locked
    assert marker.ns == "workpiece surface" and len(marker.points) == 3 * len(part.triangles)
    assert (marker.points[4].x, marker.points[4].y, marker.points[4].z) == tuple(part.triangles[1, 1])
