"""Exact Mamdani fuzzy law (seed 000 Eqs. 36–45, Table 3) against an independent fine-grid evaluation."""

import numpy as np
import pytest

from millbot_fuzzy_ctrl import (
    RULE_TABLE,
    TERMS,
    FuzzyDomains,
    MamdaniController,
    fuzzy_adjustment,
    fuzzy_inference,
)

GRID_POINTS = 200_001
# Table 3 as printed in seed 000 (rows e = NB..PB, columns ė = NB..PB), typed in independently.
TABLE_3 = """PB PB PB PS Z
             PB PS PS Z NS
             PB PS Z NS NB
             PS Z NS NS NB
             Z NS NB NB NB"""


def membership_eq36_40(y: float, y_min: float, y_max: float) -> dict[str, float]:
    """Memberships of the five terms, transcribed from the piecewise formulas Eqs. 36–40."""
    q1, q2, q3 = 0.75 * y_min + 0.25 * y_max, 0.5 * y_min + 0.5 * y_max, 0.25 * y_min + 0.75 * y_max
    d = 0.25 * y_min - 0.25 * y_max  # negative
    mu = dict.fromkeys(TERMS, 0.0)
    if y <= y_min:
        mu["NB"] = 1.0
    elif y <= q1:
        mu["NB"] = (y - q1) / d
        mu["NS"] = (y - y_min) / -d
    elif y <= q2:
        mu["NS"] = (y - q2) / d
        mu["Z"] = (y - q1) / -d
    elif y <= q3:
        mu["Z"] = (y - q3) / d
        mu["PS"] = (y - q2) / -d
    elif y < y_max:
        mu["PS"] = (y - y_max) / d
        mu["PB"] = (y - q3) / -d
    else:
        mu["PB"] = 1.0
    return mu


def grid_reference(e, de, e_dom, de_dom, u_dom, points=GRID_POINTS):
    """Max–min inference over the 25 rules by name and COA on a fine grid (trapezoid rule)."""
    mu_e = membership_eq36_40(e, *e_dom)
    mu_de = membership_eq36_40(de, *de_dom)
    rows = [row.split() for row in TABLE_3.splitlines()]
    clip = dict.fromkeys(TERMS, 0.0)
    for te, row in zip(TERMS, rows):
        for tde, out in zip(TERMS, row):
            clip[out] = max(clip[out], min(mu_e[te], mu_de[tde]))
    y = np.linspace(u_dom[0], u_dom[1], points)
    h = (u_dom[1] - u_dom[0]) / 4
    aggregated = np.zeros_like(y)
    for k, term in enumerate(TERMS):
        shape = np.clip(1.0 - np.abs(y - (u_dom[0] + k * h)) / h, 0.0, 1.0)
        aggregated = np.maximum(aggregated, np.minimum(clip[term], shape))
    return np.trapezoid(y * aggregated, y) / np.trapezoid(aggregated, y), np.array([clip[t] for t in TERMS])


def test_rule_table_matches_seed_table_3():
    assert [list(r) for r in RULE_TABLE] == [row.split() for row in TABLE_3.splitlines()]


@pytest.mark.parametrize("case", ["symmetric", "asymmetric"])
def test_exact_centroid_matches_fine_grid(case):
    rng = np.random.default_rng(7)
    if case == "symmetric":
        e_dom, de_dom, u_dom = (-0.001, 0.001), (-0.5, 0.5), (-18000.0, 18000.0)
    else:
        e_dom, de_dom, u_dom = (-0.002, 0.006), (-3.0, 1.0), (-500.0, 2500.0)
    centres = lambda dom: [dom[0] + k * (dom[1] - dom[0]) / 4 for k in range(5)]  # noqa: E731
    e_pts = centres(e_dom) + list(rng.uniform(*e_dom, 6)) + [e_dom[0] * 1.7, e_dom[1] * 3.0, 0.0]
    de_pts = centres(de_dom) + list(rng.uniform(*de_dom, 6)) + [de_dom[0] * 2.5, de_dom[1] * 1.2, 0.0]
    e = np.array([a for a in e_pts for _ in de_pts])
    de = np.array([b for _ in e_pts for b in de_pts])
    out = fuzzy_inference(e, de, np.array([e_dom]), np.array([de_dom]), np.array([u_dom]))
    ref = [grid_reference(a, b, e_dom, de_dom, u_dom) for a, b in zip(e, de)]
    u_ref = np.array([r[0] for r in ref])
    tol = 1e-9 * (u_dom[1] - u_dom[0])
    np.testing.assert_allclose(out.u, u_ref, rtol=0.0, atol=tol)
    np.testing.assert_allclose(out.activation, np.array([r[1] for r in ref]), rtol=0.0, atol=1e-12)


def test_grid_error_shrinks_quadratically_towards_the_exact_value():
    """The remaining difference is the grid's O(Δy²) error, not a bias of the closed form."""
    dom = ((-0.001, 0.001), (-0.5, 0.5), (-18000.0, 18000.0))
    e, de = 0.0006, 0.2  # clip points off the grid nodes, so the grid error is visible
    u = fuzzy_adjustment(np.array([e]), np.array([de]), np.array([dom[0]]), np.array([dom[1]]), np.array([dom[2]]))[0]
    coarse, fine = (abs(grid_reference(e, de, *dom, points=p)[0] - u) for p in (20_001, 200_001))
    assert 1e-10 < coarse / 36000.0 and 70.0 < coarse / fine < 130.0


def test_term_centres_give_closed_form_outputs():
    """With both inputs at term centres one rule fires fully: u is that output term's own centroid."""
    half = 6.0
    closed_form = dict(zip(TERMS, np.array([-5 / 6, -1 / 2, 0.0, 1 / 2, 5 / 6]) * half))
    rows = [row.split() for row in TABLE_3.splitlines()]
    for i in range(5):
        for j in range(5):
            e, de = np.array([-2.0 + i]), np.array([-0.2 + 0.1 * j])
            out = fuzzy_inference(e, de, 2.0, 0.2, half)
            assert out.u[0] == pytest.approx(closed_form[rows[i][j]], abs=1e-12)
            np.testing.assert_allclose(out.activation[0], [float(t == rows[i][j]) for t in TERMS], atol=1e-12)


def test_surface_is_odd_and_swap_symmetric():
    rng = np.random.default_rng(3)
    e_half, de_half, u_half = np.array([0.001, 0.009]), np.array([2.4, 12.0]), np.array([44000.0, 18000.0])
    controller = MamdaniController(FuzzyDomains.from_ranges(e_half, de_half, u_half))
    for _ in range(200):
        xe, xde = rng.uniform(-1.3, 1.3, (2, 2))
        u = controller.adjustment(xe * e_half, xde * de_half)
        tol = 1e-9 * u_half.max()
        np.testing.assert_allclose(controller.adjustment(-xe * e_half, -xde * de_half), -u, rtol=0, atol=tol)
        # Table 3 is symmetric: exchanging the normalised inputs leaves u unchanged
        np.testing.assert_allclose(controller.adjustment(xde * e_half, xe * de_half), u, rtol=0, atol=tol)


def test_bounded_by_five_sixths_and_monotone_along_axes():
    x = np.linspace(-1.2, 1.2, 241)
    xe, xde = np.meshgrid(x, x, indexing="ij")
    u = fuzzy_adjustment(xe.ravel(), xde.ravel(), 1.0, 1.0, 1.0).reshape(xe.shape)
    assert np.max(np.abs(u)) <= 5 / 6 + 1e-12
    assert fuzzy_adjustment(np.array([-1.0]), np.array([-1.0]), 1.0, 1.0, 1.0)[0] == pytest.approx(5 / 6, abs=1e-12)
    axis = 120  # x == 0
    for line in (u[:, axis], u[axis, :], np.diagonal(u)):
        assert np.all(np.diff(line) <= 1e-12), "u must not increase along the e, ė axes and the diagonal"
        assert line[0] > 0 > line[-1], "sign: positive measured − desired error gives negative adjustment"
    # mean trend: on average u falls with either error everywhere in the grid
    assert np.all(np.mean(np.diff(u, axis=0), axis=0) < 0) and np.all(np.mean(np.diff(u, axis=1), axis=1) < 0)


def test_max_min_surface_is_not_globally_monotone():
    """Two Table 3 rules conclude NB from e ∈ {Z, PS}; max aggregation lets λ_NB dip near e = h/2.

    At ė = 0.88 (normalised) u rises from e = 0.22 to 0.24; the independent grid evaluation agrees,
    so this is a property of max–min inference with Table 3, not of the exact centroid.
    """
    dom = (-1.0, 1.0)
    u = fuzzy_adjustment(np.array([0.22, 0.24]), np.array([0.88, 0.88]), 1.0, 1.0, 1.0)
    ref = [grid_reference(e, 0.88, dom, dom, dom)[0] for e in (0.22, 0.24)]
    np.testing.assert_allclose(u, ref, atol=1e-9)
    assert u[1] - u[0] > 5e-3


def test_zero_error_gives_zero_and_pure_z_activation():
    out = fuzzy_inference(np.zeros(3), np.zeros(3), [0.001, 0.006, 0.009], [0.5, 2.5, 12.0], [1.0, 2.0, 3.0])
    np.testing.assert_array_equal(out.u, np.zeros(3))
    np.testing.assert_array_equal(out.activation, np.tile([0.0, 0.0, 1.0, 0.0, 0.0], (3, 1)))


def test_output_scale_widens_u_linearly_and_keeps_activation():
    rng = np.random.default_rng(11)
    e, de = rng.uniform(-1, 1, 8) * 0.004, rng.uniform(-1, 1, 8) * 3.0
    base = fuzzy_inference(e, de, 0.004, 3.0, 1000.0)
    for scale in (3.0, 5.0):
        wide = fuzzy_inference(e, de, 0.004, 3.0, 1000.0, u_scale=scale)
        np.testing.assert_allclose(wide.u, scale * base.u, rtol=1e-12, atol=1e-9)
        np.testing.assert_array_equal(wide.activation, base.activation)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        (dict(e_range=[0.001, -0.001]), "e_range"),
        (dict(de_range=[0.5, 0.0]), "de_range"),
        (dict(u_range=[np.nan, 1.0]), "u_range"),
        (dict(u_range=[1.0, 2.0, 3.0]), "u_range"),
        (dict(u_scale=-3.0), "u_scale"),
    ],
)
def test_bad_domains_are_rejected_with_parameter_name(kwargs, message):
    args = dict(e_range=[0.001, 0.001], de_range=[0.5, 0.5], u_range=[1.0, 1.0], u_scale=1.0) | kwargs
    with pytest.raises(ValueError, match=message):
        fuzzy_adjustment(np.zeros(2), np.zeros(2), **args)


def test_wrong_input_shape_is_rejected():
    controller = MamdaniController(FuzzyDomains.from_ranges(np.ones(3), np.ones(3), np.ones(3)))
    with pytest.raises(ValueError, match="de: expected shape"):
        controller.adjustment(np.zeros(3), np.zeros(4))
