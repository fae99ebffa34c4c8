"""Control-rate study: `--set` overrides, the doubling-rate convergence loop, and the ZOH critical-rate formula."""

from __future__ import annotations

import math

import numpy as np
import pytest
import yaml

from millbot_bringup.cli import main as millbot
from millbot_bringup.rate_study import (
    ConvergenceRule,
    chatter,
    converge,
    fuzzy_slopes,
    scan_rates,
    zoh_pd_critical_rate,
    zoh_pd_limits,
)
from millbot_bringup.scenario import load_scenario, parse_setting
from millbot_common.parameters import ParameterError
from millbot_fuzzy_ctrl.fuzzy import FuzzyDomains, MamdaniController
from rosproc import unique_domain_id

# ------------------------------------------------------------------------------------------------ --set


@pytest.mark.parametrize(
    "text, expected",
    [
        ("control_rate=16000", ("control_rate", None, 16000)),
        ("control_rate=16e3", ("control_rate", None, 16000.0)),
        ("duration=0.5", ("duration", None, 0.5)),
        ("controller_overrides.controller.u_scale=5", ("controller_overrides", "controller.u_scale", 5)),
        ("planner.redundancy.tool_spin=fixed", ("planner", "redundancy.tool_spin", "fixed")),
        (
            "initial_deviation.joint=[0.01, 0, 0, 0, 0, 0, 0, 0]",
            ("initial_deviation", "joint", [0.01, 0, 0, 0, 0, 0, 0, 0]),
        ),
        ("cutting.down_milling=false", ("cutting", "down_milling", False)),
        ("control_rate=abc", ("control_rate", None, "abc")),
    ],
)
def test_a_setting_is_a_dotted_key_and_a_yaml_value(text, expected):
    assert parse_setting(text) == expected


@pytest.mark.parametrize(
    "text, message",
    [
        ("nonsense=1", r"--set nonsense=1: unknown key 'nonsense'"),
        ("control_rate", r"expected KEY=VALUE"),
        ("=3", r"expected KEY=VALUE"),
        ("cutting=case2", r"key 'cutting' is a section"),
        ("control_rate.x=1", r"'control_rate' is a single value"),
        ("duration=[1, 2", r"key 'duration': value is not valid YAML"),
    ],
)
def test_a_malformed_setting_names_itself(text, message):
    with pytest.raises(ParameterError, match=message):
        parse_setting(text)


def test_settings_merge_into_sections_and_are_recorded_in_run_info():
    scenario = load_scenario(
        "seed000_fuzzy_u5",
        {"duration": 0.01},
        ["control_rate=16000", "cutting.coefficients=case2", "controller_overrides.controller.u_scale=3"],
    )
    assert scenario.node_parameters["plant"]["control_rate"] == 16000.0
    assert scenario.node_parameters["planner"]["control_rate"] == 16000.0
    assert scenario.node_parameters["plant"]["cutting.coefficients"] == "case2"
    assert scenario.node_parameters["plant"]["cutting.diameter_mm"] == 20.0  # the rest of the preset stays
    assert scenario.node_parameters["controller"]["controller.u_scale"] == 3
    assert scenario.raw["cutting"] == {"preset": "seed000", "coefficients": "case2"}
    info = yaml.safe_load(scenario.to_yaml())
    assert info["settings"] == [
        "control_rate=16000",
        "cutting.coefficients=case2",
        "controller_overrides.controller.u_scale=3",
    ]
    assert info["scenario"]["control_rate"] == 16000


@pytest.mark.parametrize(
    "setting, named",
    [
        ("nonsense=1", "'nonsense'"),
        ("control_rate=abc", "'control_rate' must be a finite number, got 'abc'"),
        ("cutting.nonsense=1", "'cutting.nonsense'"),
        ("controller_overrides.controller.u_scale=-5", "'controller.u_scale'"),
        ("disturbance.noise_period=0", "'disturbance.noise_period'"),
    ],
)
@pytest.mark.parametrize("command", ["sim", "run"])
def test_a_bad_setting_exits_2_naming_the_key_before_anything_starts(
    tmp_path, capsys, monkeypatch, setting, named, command
):
    # should a case ever get past validation, its nodes stay on loopback in a domain of their own
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    monkeypatch.setenv("ROS_DOMAIN_ID", str(unique_domain_id()))
    out = tmp_path / "out"
    assert millbot([command, "seed000_fuzzy_u5", "--set", setting, "-o", str(out)]) == 2
    error = capsys.readouterr().err
    assert error.startswith(f"millbot {command}: error: ") and named in error and "--set" in error, error
    assert not out.exists()


def test_sim_runs_at_the_rate_set_on_the_command_line(tmp_path):
    from millbot_bringup.bag_reader import read_run

    assert (
        millbot(["sim", "seed000_fuzzy_u5", "--set", "control_rate=16000", "--duration", "0.01", "-o", str(tmp_path)])
        == 0
    )
    run = read_run(tmp_path / "bag")
    assert len(run.t) == 161 and np.allclose(np.diff(run.t), 1 / 16000)
    assert run.run_info["settings"] == ["control_rate=16000"]


# ------------------------------------------------------------------------------------------------ convergence


def test_the_loop_stops_at_the_first_pair_within_the_relative_tolerance():
    calls = []

    def metric(rate: float) -> float:  # first-order discretisation error on top of a limit of 1
        calls.append(rate)
        return 1.0 + 100.0 / rate

    study = converge(metric, lambda value: value, ConvergenceRule(relative=0.02, absolute=0.0))
    # changes 100/r - 100/2r = 50/r: 0.05 (1→2 k, 4.8 %), 0.025 (2.4 %), 0.0125 (1.2 % < 2 %): stop at 8 kHz
    assert study.rates == (1000.0, 2000.0, 4000.0, 8000.0) and calls == list(study.rates)
    assert study.converged and study.rate == 8000.0 and study.value == pytest.approx(1.0125)
    assert study.order == pytest.approx(1.0)
    assert study.needed_rate(0.10) == 1000.0 and study.needed_rate(0.02) == 4000.0  # 1.05 is 3.7 % off


def test_the_absolute_tolerance_stops_a_metric_that_converges_to_zero():
    study = converge(lambda rate: 13e-9 * 1000.0 / rate, lambda value: value, ConvergenceRule(absolute=1e-6))
    assert study.rates == (1000.0, 2000.0, 4000.0)  # 13 nm, 6.5 nm, 3.25 nm: below 1 µm, three rates for the order
    assert study.converged and study.order == pytest.approx(1.0)
    assert study.needed_rate(0.10) == 4000.0  # relative to a limit of zero only the last rate is within 10 %
    assert study.needed_rate(0.10, absolute=1e-6) == 1000.0  # but 1 kHz is within 1 µm of it


def test_the_cap_ends_a_study_that_does_not_converge_and_says_so():
    study = converge(lambda rate: math.sqrt(rate), lambda value: value, ConvergenceRule(cap_rate=16000.0))
    assert study.rates == (1000.0, 2000.0, 4000.0, 8000.0, 16000.0) and not study.converged
    assert math.isnan(study.order)  # the changes grow: no order of convergence


def test_a_scan_has_whole_nanosecond_periods():
    rates = scan_rates(250.0, 8000.0, per_octave=4)
    assert len(rates) == 21 and rates[0] == 250.0 and rates[-1] == 8000.0
    assert all(abs(1e9 / r - round(1e9 / r)) < 1e-6 for r in rates)
    assert np.allclose(np.diff(np.log2(rates)), 0.25, atol=1e-5)


# ------------------------------------------------------------------------------------------------ critical rate


def _zoh_pd_growth(mass: float, k_e: float, k_de: float, rate: float, periods: int = 3000) -> float:
    """max |e| over the last 200 control periods over that of the first 200: m ë = u with u = −k_e e − k_ė ė sampled
    at the period's start and held over it (the motion under a constant u is integrated exactly), step by step."""
    period = 1.0 / rate
    e, de = 1e-3, 0.0
    history = np.empty(periods)
    for k in range(periods):
        acceleration = (-k_e * e - k_de * de) / mass
        e, de = e + period * de + period * period * acceleration / 2, de + period * acceleration
        history[k] = abs(e)
    return float(history[-200:].max() / history[:200].max())


@pytest.mark.parametrize(
    "mass, k_e, k_de",
    [
        (0.49, 4.9e6, 3900.0),  # wrist joint 6 of the ×5 law: the flip limit k_ė/2m ≈ 4 kHz binds
        (508.0, 6.6e7, 2.75e4),  # joint 2 of the ×1 law: the oscillatory limit k_e/2k_ė = 1.2 kHz binds
    ],
)
def test_the_critical_rate_is_the_stability_limit_of_a_sampled_double_integrator_under_pd(mass, k_e, k_de):
    critical = float(zoh_pd_critical_rate(mass, k_e, k_de))
    flip, oscillatory = zoh_pd_limits(mass, k_e, k_de)
    assert critical == max(flip, oscillatory)
    assert _zoh_pd_growth(mass, k_e, k_de, 1.03 * critical) < 1.0  # decays just above the limit
    assert _zoh_pd_growth(mass, k_e, k_de, 0.97 * critical) > 1.0  # grows just below


def test_fuzzy_slopes_scale_with_the_output_domain_and_inversely_with_the_input_domain():
    base = FuzzyDomains.from_ranges([0.001, 0.008], [0.5, 10.0], [18000.0, 5200.0])
    k_e, k_de = fuzzy_slopes(base)
    assert np.all(k_e > 0) and np.all(k_de > 0)
    wide = fuzzy_slopes(base.scaled(5.0))
    np.testing.assert_allclose(wide[0], 5 * k_e, rtol=1e-6)
    np.testing.assert_allclose(wide[1], 5 * k_de, rtol=1e-6)
    halved = fuzzy_slopes(FuzzyDomains.from_ranges([0.0005, 0.004], [0.25, 5.0], [18000.0, 5200.0]))
    np.testing.assert_allclose(halved[0], 2 * k_e, rtol=1e-6)
    law = MamdaniController(base)  # the slope is the law's: a small step along the e axis moves u by −k_e e
    step = np.array([1e-8, 8e-8])
    np.testing.assert_allclose(law.adjustment(step, np.zeros(2)), -k_e * step, rtol=1e-4)


def test_chatter_measures_the_period_two_content_of_a_command():
    k = np.arange(2000)[:, None]
    flip = 0.8 * (-1.0) ** k * np.ones((1, 2))
    np.testing.assert_allclose(chatter(flip, np.array([1.0, 2.0])), [0.8, 0.4], rtol=1e-12)
    rate, frequency = 1000.0, 20.0
    smooth = np.sin(2 * np.pi * frequency * k / rate)
    expected = np.sin(np.pi * frequency / rate) ** 2 / np.sqrt(2)  # second difference / 4 = −sin²(w/2) sin(wk)
    assert chatter(smooth, np.array([1.0]))[0] == pytest.approx(expected, rel=1e-3)


def test_a_scenario_study_on_the_simulator_sees_pd1_converge_at_first_order():
    """PD1 (exact cutting model) keeps only the ZOH discretisation error: it halves with each doubling."""
    from millbot_bringup.compare_metrics import analyse_run
    from millbot_bringup.rate_study import study_scenario
    from millbot_bringup.simulation import as_run, simulate

    def analyse(rate: float):
        scenario = load_scenario("seed000_pd1", {"duration": 0.2}, [f"control_rate={rate!r}"])
        return analyse_run(as_run(simulate(scenario), scenario), "pd1")

    study = study_scenario("seed000_pd1", analyse(1000.0), analyse, 0.2, ConvergenceRule(cap_rate=8000.0))
    c = study.convergence
    assert c.rates == (1000.0, 2000.0, 4000.0) and c.converged  # nm-sized changes: the 1 µm rule stops it
    assert 1e-9 < c.values[0] < 1e-7 and c.order == pytest.approx(1.0, abs=0.15)
    assert [p.analysis is None for p in c.results] == [True, True, False]
    assert study.final.run.run_info["parameters"]["plant"]["control_rate"] == 4000.0


def test_the_coupled_flip_limit_is_the_decoupled_one_for_a_diagonal_mass_matrix_and_above_it_otherwise():
    from millbot_bringup.rate_study import coupled_flip_limit

    k_de = np.array([2.0e4, 3.9e3])
    diagonal = np.diag([500.0, 0.49])
    assert coupled_flip_limit(diagonal, k_de) == pytest.approx(
        float(zoh_pd_limits(np.diag(diagonal), 0.0 * k_de + 1, k_de)[0].max())
    )
    coupled = np.array([[500.0, 10.0], [10.0, 0.49]])  # positive definite, strong coupling into the light joint
    expected = np.linalg.eigvals(np.linalg.solve(coupled, np.diag(k_de))).real.max() / 2
    assert coupled_flip_limit(np.stack([diagonal, coupled]), k_de) == pytest.approx(expected)
    assert expected > 3.9e3 / (2 * 0.49)
