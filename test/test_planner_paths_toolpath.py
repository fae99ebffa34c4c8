"""ToolPath sources: CSV (seed 002 Table 1) round trip and errors, Cardan convention, generators, default part."""

import math

import numpy as np
import pytest

from millbot_planner.frames import (
    axis_angle_rotation,
    cardan_to_rotation,
    rotation_log,
    rotation_to_cardan,
    surface_frame,
)
from millbot_planner.generators import (
    arc_path,
    default_part,
    default_toolpath,
    line_path,
    pocket_corners,
    pocket_path,
    raster_corners,
    raster_path,
)
from millbot_planner.surfaces import GaussianBump, Plane, drape
from millbot_planner.toolpath import SegmentKind, ToolPathError, make_toolpath, read_csv, write_csv


def test_cardan_matches_the_project_convention_and_inverts():
    transforms = pytest.importorskip("millbot_dynamics.transforms")
    rng = np.random.default_rng(1)
    angles = rng.uniform([-3, -1.5, -3], [3, 1.5, 3], size=(20, 3))
    ours = cardan_to_rotation(angles)
    for a, rotation in zip(angles, ours):
        assert np.allclose(rotation, transforms.cardan_rotation(a), atol=1e-14)
    assert np.allclose(rotation_to_cardan(ours), angles, atol=1e-12)


def test_surface_frame_derivatives_match_finite_differences():
    u = np.linspace(0.0, 1.0, 2001)
    heading = np.stack((np.cos(u), np.sin(2 * u), 0.3 * u), axis=1)
    heading_1 = np.stack((-np.sin(u), 2 * np.cos(2 * u), 0.3 + 0 * u), axis=1)
    heading_2 = np.stack((-np.cos(u), -4 * np.sin(2 * u), 0 * u), axis=1)
    normal = np.stack((0.2 * u**2, 0.1 * np.sin(u), 1 + 0 * u), axis=1)
    normal_1 = np.stack((0.4 * u, 0.1 * np.cos(u), 0 * u), axis=1)
    normal_2 = np.stack((0.4 + 0 * u, -0.1 * np.sin(u), 0 * u), axis=1)
    R, R1, R2 = surface_frame((heading, heading_1, heading_2), (normal, normal_1, normal_2))
    h = u[1] - u[0]
    assert np.abs(np.gradient(R, h, axis=0) - R1)[2:-2].max() < 1e-5
    assert np.abs(np.gradient(R1, h, axis=0) - R2)[2:-2].max() < 1e-5
    assert np.allclose(np.einsum("kji,kjl->kil", R, R), np.eye(3), atol=1e-14)
    assert np.allclose(R[:, :, 2], normal / np.linalg.norm(normal, axis=1, keepdims=True))


def test_csv_round_trip_keeps_points_and_frames(tmp_path):
    path = arc_path((0.01, -0.02), 0.03, 0.3, 2.0, default_part().surface, spacing=0.003)
    for unit in ("mm", "m"):
        file = tmp_path / f"arc_{unit}.csv"
        write_csv(path, file, unit=unit)
        back = read_csv(file)
        assert np.abs(back.points - path.points).max() < 1e-15
        assert np.abs(back.normals - path.normals).max() < 1e-10
        assert np.abs(back.surface_frames() - path.surface_frames()).max() < 1e-12
        assert back.smooth_vertex[1:-1].all() and not back.smooth_vertex[[0, -1]].any()
        assert back.point_source[0] == f"{file}:3"  # comment line, header line, first point


def test_csv_units_and_normal_columns(tmp_path):
    file = tmp_path / "p.csv"
    file.write_text("x_m,y_m,z_m,nx,ny,nz\n0,0,0.2,0,0,2\n0.01,0,0.2,0,0,1\n0.01,0.01,0.2,0,1e-9,1\n")
    path = read_csv(file)
    assert np.allclose(path.points[1], [0.01, 0, 0.2])
    assert np.allclose(path.normals[0], [0, 0, 1])
    assert not path.smooth_vertex[1]  # a 90° turn is a corner
    file.write_text("X_MM,Y_MM,Z_MM,alpha_deg,beta_deg,eta_deg\n0,0,200,90,0,0\n10,0,200,90,0,0\n")
    assert np.allclose(read_csv(file).normals[0], [0, -1, 0], atol=1e-15)  # Rx(90°)·e_z


@pytest.mark.parametrize(
    "text, expected",
    [
        ("x_mm,y_mm\n0,0\n1,0\n", ["missing column 'z_mm'"]),
        ("x_mm,y_mm,z_mm\n0,0,0\n1,abc,0\n", [":3", "column 2 'y_mm'", "not a number: 'abc'"]),
        ("x_mm,y_mm,z_mm\n0,0,0\n1,nan,0\n", [":3", "column 2", "finite"]),
        ("x_mm,y_mm,z_mm\n0,0,0\n1,0,inf\n", [":3", "column 3", "finite"]),
        ("# c\nx_mm,y_mm,z_mm\n0,0,0\n1,0,0\n1,0,0\n", [":5", "duplicates the previous point", ":4"]),
        ("x_mm,y_mm,z_mm\n0,0,0\n", ["at least 2 points"]),
        ("x_mm,y_mm,z_mm,w_mm\n0,0,0,1\n1,0,0,1\n", [":1", "column 4", "unknown column 'w_mm'"]),
        ("x_mm,y_mm,z_mm\n0,0,0\n1,0\n", [":3", "2 fields"]),
        ("x_mm,y_mm,z_mm,alpha_rad,beta_rad\n0,0,0,0,0\n1,0,0,0,0\n", ["angles columns incomplete", "eta"]),
        ("point,x_mm,y_mm,z_mm\n1,0,0,0\n3,1,0,0\n", [":3", "'point': expected 2"]),
        ("", ["empty file"]),
    ],
)
def test_csv_errors_name_file_line_and_column(tmp_path, text, expected):
    file = tmp_path / "bad.csv"
    file.write_text(text)
    with pytest.raises(ToolPathError) as error:
        read_csv(file)
    message = str(error.value)
    assert str(file) in message
    for part in expected:
        assert part in message


def test_toolpath_rejects_bad_arrays():
    with pytest.raises(ToolPathError, match="duplicates"):
        make_toolpath(np.array([[0, 0, 0], [0, 0, 0.0]]))
    with pytest.raises(ToolPathError, match="not a unit vector"):
        make_toolpath(np.zeros((2, 3)) + [[0, 0, 0], [1, 0, 0]], normals=np.ones((2, 3)))
    with pytest.raises(ToolPathError, match="not finite"):
        make_toolpath(np.array([[0, 0, 0], [np.nan, 0, 0]]))
    path = make_toolpath(np.array([[0, 0, 0], [1, 0, 0.0]]))
    with pytest.raises(ValueError):
        path.points[0, 0] = 1.0  # immutable


def test_line_on_a_flat_plane_has_the_jig_frame():
    path = line_path((-0.02, 0.0), (0.03, 0.0), Plane(0.2), spacing=0.01)
    assert np.allclose(path.points[:, 2], 0.2)
    assert np.allclose(path.surface_frames(), np.eye(3), atol=1e-15)


def test_drape_normals_are_the_surface_normals():
    surface = default_part().surface
    rng = np.random.default_rng(3)
    xy = rng.uniform(-0.07, 0.07, size=(50, 2))
    points, normals = drape(surface, xy)
    h = 1e-6
    fx = (surface.height(xy[:, 0] + h, xy[:, 1]) - surface.height(xy[:, 0] - h, xy[:, 1])) / (2 * h)
    fy = (surface.height(xy[:, 0], xy[:, 1] + h) - surface.height(xy[:, 0], xy[:, 1] - h)) / (2 * h)
    reference = np.column_stack((-fx, -fy, np.ones_like(fx)))
    reference /= np.linalg.norm(reference, axis=1, keepdims=True)
    assert np.abs(normals - reference).max() < 1e-8
    assert np.allclose(points[:, 2], surface.height(xy[:, 0], xy[:, 1]))


def test_default_part_geometry():
    part = default_part()
    assert part.size == (0.150, 0.150)
    assert 0.195 < part.surface.base_z < 0.205
    assert np.allclose(part.origin, [0, 0, part.surface.base_z + part.surface.amplitude])
    edge = np.linspace(-0.075, 0.075, 301)
    grid_x, grid_y = np.meshgrid(edge, edge)
    _, normals = drape(part.surface, np.column_stack((grid_x.ravel(), grid_y.ravel())))
    tilt = np.degrees(np.arccos(normals[:, 2].min()))
    assert 5.0 < tilt <= 15.0
    assert abs(tilt - np.degrees(part.surface.max_tilt())) < 0.1
    assert np.allclose(drape(part.surface, np.zeros((1, 2)))[1], [[0, 0, 1]])  # flat spot at the top


def test_pocket_goes_from_outside_to_inside():
    corners = pocket_corners((0.0, 0.0), 0.13, 0.13, 0.015)
    ring_size = np.maximum(np.abs(corners[:, 0]), np.abs(corners[:, 1]))
    assert ring_size[0] == pytest.approx(0.065)
    assert np.all(np.diff(ring_size) <= 1e-12)  # never steps outwards
    assert ring_size[-1] == pytest.approx(0.005)
    path = default_toolpath()
    kinds = path.segment_kind
    assert kinds[0] == SegmentKind.APPROACH and kinds[-1] == SegmentKind.APPROACH
    assert np.all(kinds[1:-1] == SegmentKind.CUT)
    assert np.allclose(path.points[0] - path.points[1], 0.010 * path.normals[1])
    on_surface = path.points[1:-1]
    surface = default_part().surface
    assert np.abs(on_surface[:, 2] - surface.height(on_surface[:, 0], on_surface[:, 1])).max() < 1e-15
    assert 1.3 < path.segment_lengths[1:-1].sum() < 1.5  # ≈ 4·(130+100+70+40+10) mm


def test_raster_alternates_and_stays_on_the_plane():
    corners = raster_corners((0.0, 0.0), 0.04, 0.02, 0.005)
    assert len(corners) == 10
    directions = np.sign(corners[1::2, 0] - corners[::2, 0])
    assert np.all(directions[::2] > 0) and np.all(directions[1::2] < 0)
    path = raster_path((0.0, 0.0), 0.04, 0.02, 0.005, Plane(0.1), spacing=0.004)
    assert np.allclose(path.points[:, 2], 0.1)
    assert (~path.smooth_vertex).sum() == len(corners)


def test_arc_generator_is_on_the_circle():
    surface = GaussianBump(0.2, 0.01, 0.04, 0.03)
    path = arc_path((0.0, 0.0), 0.025, 0.0, 2 * math.pi, surface, spacing=0.001)
    radius = np.hypot(path.points[:, 0], path.points[:, 1])
    assert np.abs(radius - 0.025).max() < 1e-15
    assert np.linalg.norm(path.points[0] - path.points[-1]) < 1e-15  # closed
    with pytest.raises(ToolPathError, match="radius"):
        arc_path((0, 0), -1.0, 0.0, 1.0)
    with pytest.raises(ToolPathError, match="pocket"):
        pocket_path((0, 0), 0.1, 0.1, 0.0)


@pytest.mark.parametrize("angle", [0.0, 1e-10, 1e-5, 0.7, math.pi - 1e-7, math.pi])
def test_rotation_log_inverts_axis_angle(angle):
    axis = np.array([0.3, -0.5, 0.81])
    axis /= np.linalg.norm(axis)
    rotation = axis_angle_rotation(axis, np.array([angle]))[0]
    found_axis, found_angle = rotation_log(rotation)
    assert found_angle == pytest.approx(angle, abs=1e-12)
    if angle > 1e-6:
        assert np.allclose(found_axis, axis, atol=1e-6)
    assert rotation_log(np.eye(3))[1] == 0.0
