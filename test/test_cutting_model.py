"""Flat end-mill force model (seed 000 Eqs. 21-26) against closed forms, identities and a loop reference."""

import math

import numpy as np
import pytest

from cutting_reference import reference_forces
from millbot_cutting import (
    BallEndMill,
    Coefficients,
    Cut,
    CuttingModel,
    EndMill,
    average_forces,
    cutting_model,
    cutting_wrench,
    seed000_setup,
    tool_forces,
    tool_forces_at,
)

MM = 1e-3
SEED000 = seed000_setup()
TOOL = SEED000.tool  # D = 20 mm, Z = 4, helix 30 deg (assumed)
STRAIGHT = EndMill(20 * MM, 4, 0.0)


def tooth_period_average(tool, coefficients, cut, samples=3600):
    """Midpoint-rule average of the simulated wrench over one tooth period."""
    period = 2 * math.pi / tool.flutes
    angles = (np.arange(samples) + 0.5) * period / samples
    return tool_forces(tool, coefficients, cut, angles).mean(axis=0)


def test_eq23_rotation_used_by_the_reference_is_orthogonal():
    for phi, kappa in [(0.3, 0.2), (2.0, 1.1), (5.5, math.pi / 2)]:
        s, c, sk, ck = math.sin(phi), math.cos(phi), math.sin(kappa), math.cos(kappa)
        rotation = np.array([[-c, -s * sk, -s * ck], [s, -c * sk, -c * ck], [0.0, ck, -sk]])
        np.testing.assert_allclose(rotation.T @ rotation, np.eye(3), atol=1e-15)


@pytest.mark.parametrize("case", [1, 2])
@pytest.mark.parametrize("down", [True, False])
@pytest.mark.parametrize("helix_deg", [0.0, 30.0])
def test_tooth_period_average_equals_closed_form(case, down, helix_deg):
    tool = EndMill(20 * MM, 4, math.radians(helix_deg))
    cut = Cut(2.2 * MM, 15 * MM, 0.1 * MM, down_milling=down)
    coefficients = Coefficients.case(case)
    simulated = tooth_period_average(tool, coefficients, cut)
    closed = np.array(average_forces(tool, coefficients, cut))
    np.testing.assert_allclose(simulated, closed, rtol=5e-3)


def test_closed_form_matches_textbook_immersion_for_half_immersion_up_milling():
    # half immersion up milling: phi in [0, pi/2]; Budak-Altintas Fy edge term -Z h/(2 pi) (Kte (0 - 1) + Kre (1 - 0))
    k = Coefficients(1.0, 0.0, 0.0, 3.0, 5.0, 0.0)
    fx, fy, fz, mz = average_forces(STRAIGHT, k, Cut(10 * MM, 1.0, 0.0, down_milling=False))
    scale = 4 * 1.0 / (2 * math.pi)
    assert fx == pytest.approx(scale * (-3.0 * 1 + 5.0 * (0 - 1)))
    assert fy == pytest.approx(scale * (-3.0 * (0 - 1) - 5.0 * 1))
    assert fz == pytest.approx(0.0, abs=1e-12)
    assert mz == pytest.approx(scale * 10 * MM * 3.0 * math.pi / 2)


@pytest.mark.parametrize("down", [True, False])
def test_no_force_outside_engagement_for_straight_flutes(down):
    cut = Cut(2.2 * MM, 15 * MM, 0.1 * MM, down_milling=down)
    swept = math.acos(1 - 2 * cut.radial_width / STRAIGHT.diameter)  # textbook immersion width
    entry, exit_ = (math.pi - swept, math.pi) if down else (0.0, swept)
    angles = np.linspace(0.0, 2 * math.pi, 2001)
    forces = tool_forces(STRAIGHT, Coefficients.case(1), cut, angles)
    immersion = (angles[:, None] - np.arange(4)[None, :] * math.pi / 2) % (2 * math.pi)
    margin = 1e-9
    inside = ((immersion > entry + margin) & (immersion < exit_ - margin)).any(axis=1)
    outside = ~((immersion >= entry - margin) & (immersion <= exit_ + margin)).any(axis=1)
    assert outside.sum() > 1000 and inside.sum() > 500
    assert np.all(forces[outside] == 0.0)
    assert np.all(np.abs(forces[inside, 3]) > 0.1)


def test_cutting_terms_are_linear_in_feed_per_tooth():
    angles = np.linspace(0.0, 2 * math.pi, 97)
    sharp = Coefficients.case(1)
    no_edge = Coefficients(sharp.tangential_cutting, sharp.radial_cutting, sharp.axial_cutting, 0.0, 0.0, 0.0)
    base = tool_forces(TOOL, no_edge, Cut(2.2 * MM, 15 * MM, 0.1 * MM), angles)
    doubled = tool_forces(TOOL, no_edge, Cut(2.2 * MM, 15 * MM, 0.2 * MM), angles)
    assert np.abs(base).max() > 100.0
    np.testing.assert_allclose(doubled, 2.0 * base, rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(tool_forces(TOOL, no_edge, Cut(2.2 * MM, 15 * MM, 0.0), angles), 0.0, atol=1e-12)
    # with edge forces the response is affine: F(2 S_z) - F(0) = 2 (F(S_z) - F(0))
    affine = [tool_forces(TOOL, sharp, Cut(2.2 * MM, 15 * MM, s), angles) for s in (0.0, 0.1 * MM, 0.2 * MM)]
    np.testing.assert_allclose(affine[2] - affine[0], 2.0 * (affine[1] - affine[0]), rtol=1e-10, atol=1e-8)


def test_helix_changes_peaks_but_not_averages():
    cut, k = SEED000.cut, SEED000.coefficients
    angles = (np.arange(7200) + 0.5) * 2 * math.pi / 7200
    straight = tool_forces(STRAIGHT, k, cut, angles)
    helical = tool_forces(TOOL, k, cut, angles)
    np.testing.assert_allclose(helical.mean(axis=0), straight.mean(axis=0), rtol=2e-3)
    peak_straight, peak_helical = np.abs(straight).max(axis=0), np.abs(helical).max(axis=0)
    assert np.all(peak_helical < 0.9 * peak_straight)  # the helix spreads the flute's entry over the depth
    assert np.ptp(helical[:, 3]) < 0.9 * np.ptp(straight[:, 3])


def test_torque_is_radius_times_tangential_force_for_a_single_straight_flute():
    cut, k = SEED000.cut, SEED000.coefficients
    swept = math.acos(1 - 2 * cut.radial_width / STRAIGHT.diameter)
    phi = np.linspace(math.pi - swept + 0.01, math.pi - 0.01, 25)  # flute 1 alone in the cut
    fx, fy, _, mz = tool_forces(STRAIGHT, k, cut, phi).T
    tangential = -fx * np.cos(phi) + fy * np.sin(phi)  # undo Eq. 23 for kappa = pi/2
    radial = -fx * np.sin(phi) - fy * np.cos(phi)
    h = cut.axial_depth
    np.testing.assert_allclose(mz, STRAIGHT.radius * tangential, rtol=1e-12)
    np.testing.assert_allclose(
        tangential, h * (k.tangential_cutting * cut.feed_per_tooth * np.sin(phi) + k.tangential_edge), rtol=1e-12
    )
    np.testing.assert_allclose(
        radial, h * (k.radial_cutting * cut.feed_per_tooth * np.sin(phi) + k.radial_edge), rtol=1e-12
    )


@pytest.mark.parametrize("down", [True, False])
def test_vectorised_model_matches_loop_reference(down):
    cut = Cut(2.2 * MM, 15 * MM, 0.1 * MM, down_milling=down)
    k = Coefficients.case(2)
    angles = np.array([0.05, 0.7, 1.9, 2.8, 4.4, 6.1])
    expected = np.array([reference_forces(TOOL, k, cut, a) for a in angles])
    assert np.abs(expected).max() > 100.0
    np.testing.assert_allclose(tool_forces(TOOL, k, cut, angles), expected, rtol=1e-10, atol=1e-8)


def test_case_2_raises_torque_and_axial_pull():
    """Case 2 has the larger K_tc (Mz depends on K_tc, K_te only) and the larger K_ac (Fz on K_ac, K_ae only)."""
    one, two = (tooth_period_average(TOOL, Coefficients.case(c), SEED000.cut) for c in (1, 2))
    assert two[3] > one[3] > 0.0
    assert two[2] < one[2] < 0.0
    closed_one, closed_two = (average_forces(TOOL, Coefficients.case(c), SEED000.cut) for c in (1, 2))
    assert closed_two[3] / closed_one[3] == pytest.approx(two[3] / one[3], rel=1e-3)


def test_single_angle_path_and_wrench_helper_match_the_vectorised_path():
    k, cut = SEED000.coefficients, SEED000.cut
    angles = np.random.default_rng(7).uniform(-10.0, 10.0, 20)
    batch = tool_forces(TOOL, k, cut, angles)
    for angle, expected in zip(angles, batch):
        np.testing.assert_allclose(tool_forces_at(TOOL, k, cut, angle), expected, rtol=1e-12, atol=1e-9)
        wrench = cutting_wrench(TOOL, k, cut, angle, engaged=True)
        np.testing.assert_allclose(wrench, [*expected[:3], 0.0, 0.0, expected[3]], rtol=1e-12, atol=1e-9)
        assert np.all(cutting_wrench(TOOL, k, cut, angle, engaged=False) == 0.0)


def test_forces_are_periodic_in_the_tooth_period_and_batched_evaluation_is_seamless():
    model = cutting_model(TOOL, SEED000.coefficients, SEED000.cut)
    angles = np.linspace(0.0, 3.0, 20001)  # several internal batches
    forces = model.forces(angles)
    np.testing.assert_allclose(model.forces(angles + model.tooth_period), forces, atol=1e-8)
    np.testing.assert_allclose(forces[12345], model.forces(angles[12345:12346])[0], rtol=1e-13)


def test_bad_inputs_name_the_parameter():
    with pytest.raises(ValueError, match="radial_width"):
        CuttingModel.build(TOOL, SEED000.coefficients, Cut(21 * MM, 1 * MM, 0.1 * MM))
    with pytest.raises(ValueError, match="feed_per_tooth"):
        Cut(2 * MM, 1 * MM, -0.1 * MM)
    with pytest.raises(ValueError, match="flutes"):
        EndMill(20 * MM, 0)
    with pytest.raises(ValueError, match="helix_angle"):
        EndMill(20 * MM, 4, math.pi / 2)
    with pytest.raises(ValueError, match="EndMill only"):
        average_forces(BallEndMill(8 * MM, 2), SEED000.coefficients, SEED000.cut)
    with pytest.raises(ValueError, match="spindle_angles"):
        tool_forces(TOOL, SEED000.coefficients, SEED000.cut, np.zeros((2, 2)))
