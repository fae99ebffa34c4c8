"""Ball-end mill (seed 004 Eqs. 24-26): disk geometry, closed-form slot averages, flat-flute limit."""

import math

import numpy as np
import pytest

from cutting_reference import reference_forces
from millbot_cutting import BallEndMill, Coefficients, Cut, EndMill, seed004_setup, tool_forces

MM = 1e-3
BALL = BallEndMill(8 * MM, 2)  # seed 004 Table 5, helix 30 deg (assumed)
R = BALL.radius


@pytest.mark.parametrize("depth", [0.2 * MM, 0.6 * R, R, 3 * R])
def test_disks_cover_the_depth_on_the_sphere_with_exact_arc_length(depth):
    d = BALL.disks(depth, 40)
    assert d.thickness.sum() == pytest.approx(depth, rel=1e-12)
    on_ball = d.height <= R
    np.testing.assert_allclose(d.radius[on_ball] ** 2 + (R - d.height[on_ball]) ** 2, R**2, rtol=1e-12)
    np.testing.assert_allclose(np.sin(d.axial_immersion[on_ball]), d.radius[on_ball] / R, rtol=1e-12)
    meridian = R * math.acos((R - min(depth, R)) / R) + max(depth - R, 0.0)  # closed-form edge length
    assert d.edge_length.sum() == pytest.approx(meridian, rel=1e-12)
    np.testing.assert_allclose(d.lag, d.height * math.tan(BALL.helix_angle) / R, rtol=1e-12)


def slot_average(coefficients, feed, flutes, kappa_top):
    """Revolution-averaged wrench of a ball slot of depth R (1 - cos kappa_top), integrated by hand."""
    k = coefficients
    i_sz = R * (kappa_top / 2 - math.sin(2 * kappa_top) / 4)  # int sin(kappa) dz
    i_cz = R * math.sin(kappa_top) ** 2 / 2  # int cos(kappa) dz
    i_z = R * (1 - math.cos(kappa_top))  # int dz
    i_ss = R * (1 - math.cos(kappa_top))  # int sin(kappa) dS, dS = R dkappa
    i_cs = R * math.sin(kappa_top)  # int cos(kappa) dS
    i_s = R * kappa_top  # int dS (arc length)
    # phi over [0, pi]: int sin = 2, int sin^2 = pi/2, int sin cos = int cos = 0, int 1 = pi
    fx = -(
        math.pi / 2 * feed * (k.radial_cutting * i_sz + k.axial_cutting * i_cz)
        + 2 * (k.radial_edge * i_ss + k.axial_edge * i_cs)
    )
    fy = math.pi / 2 * k.tangential_cutting * feed * i_z + 2 * k.tangential_edge * i_s
    fz = 2 * feed * (k.radial_cutting * i_cz - k.axial_cutting * i_sz) + math.pi * (
        k.radial_edge * i_cs - k.axial_edge * i_ss
    )
    mz = 2 * k.tangential_cutting * feed * R * i_sz + math.pi * k.tangential_edge * R * i_ss  # r = R sin(kappa)
    return flutes / (2 * math.pi) * np.array([fx, fy, fz, mz])


@pytest.mark.parametrize("depth", [0.2 * MM, 0.6 * R, R])
@pytest.mark.parametrize("case", [1, 2])
def test_slot_revolution_average_matches_closed_form(depth, case):
    cut = Cut(BALL.diameter, depth, 0.1 * MM)  # B = D: every disk engaged over 0..pi
    k = Coefficients.case(case)
    angles = (np.arange(7200) + 0.5) * 2 * math.pi / 7200
    simulated = tool_forces(BALL, k, cut, angles).mean(axis=0)
    expected = slot_average(k, cut.feed_per_tooth, BALL.flutes, math.acos((R - depth) / R))
    np.testing.assert_allclose(simulated, expected, rtol=5e-3)


def test_seed004_ball_pushes_tool_out_of_the_part():
    """On the shallow ball tip (kappa < 18 deg) the edge-normal force dominates: Fz > 0 along +z_E."""
    setup = seed004_setup()
    forces = tool_forces(setup.tool, setup.coefficients, setup.cut, np.linspace(0, 2 * math.pi, 721))
    assert np.all(forces[:, 2] > 0.0)
    assert np.all(forces[:, 3] >= 0.0)


def test_cylinder_above_the_ball_behaves_like_a_flat_end_mill():
    """Ball(R + L) - Ball(R) is the flat flute [R, R + L]: a flat mill of depth L lagging by tan(beta)."""
    length = 5 * MM
    ball = BallEndMill(20 * MM, 4)
    flat = EndMill(20 * MM, 4, ball.helix_angle)
    k = Coefficients.case(1)
    angles = np.linspace(0.0, 2 * math.pi, 181)
    for down in (True, False):
        deep = tool_forces(ball, k, Cut(2.2 * MM, ball.radius + length, 0.1 * MM, down), angles)
        cap = tool_forces(ball, k, Cut(2.2 * MM, ball.radius, 0.1 * MM, down), angles)
        lag = ball.radius * math.tan(ball.helix_angle) / ball.radius
        flute = tool_forces(flat, k, Cut(2.2 * MM, length, 0.1 * MM, down), angles - lag)
        assert np.abs(flute).max() > 100.0
        np.testing.assert_allclose(deep - cap, flute, rtol=1e-9, atol=1e-7)


@pytest.mark.parametrize("width", [1.0 * MM, 3.0 * MM, 8.0 * MM])
@pytest.mark.parametrize("down", [True, False])
def test_ball_matches_loop_reference_with_partial_radial_width(width, down):
    cut = Cut(width, 2.5 * MM, 0.1 * MM, down_milling=down)
    k = Coefficients.case(1)
    angles = np.array([0.1, 0.9, 1.7, 2.6, 3.3, 4.8, 5.9])
    expected = np.array([reference_forces(BALL, k, cut, a) for a in angles])
    assert np.abs(expected).max() > 1.0
    np.testing.assert_allclose(tool_forces(BALL, k, cut, angles), expected, rtol=1e-9, atol=1e-9)


def test_disk_that_does_not_reach_the_material_carries_no_force():
    """Radial width 0.5 mm: ball disks with r < R - B never touch the strip -R <= y <= -R + B."""
    cut = Cut(0.5 * MM, 0.2 * MM, 0.1 * MM)  # r(0.2 mm) = 1.25 mm < R - B = 3.5 mm
    forces = tool_forces(BALL, Coefficients.case(1), cut, np.linspace(0, 2 * math.pi, 361))
    assert np.all(forces == 0.0)
