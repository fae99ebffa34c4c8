"""Plan rate ≠ control rate: waypoints at 1 kHz, the reference at 16 kHz by quintic Hermite interpolation.

Goal (issue "Plan at the plan's own rate"): the interpolated reference differs from the plan evaluated directly at
the control instants by ≤ 1e-9 rad in q and ≤ 1e-6 rad/s in q̇ (measured on 5 s of the seed scenarios: ≤ 1.05e-11
rad and ≤ 4.9e-8 rad/s), and a closed-loop run on interpolated waypoints differs from the run on the directly
planned reference by no more than that reference error (measured: Δq 1.0e-11 rad, Δq̇ 4.7e-8 rad/s)."""

import numpy as np
import pytest

from millbot_bringup.scenario import load_scenario
from millbot_bringup.simulation import simulate
from millbot_dynamics.model import load_robot
from millbot_planner.planning import plan_run

Q_BOUND, QD_BOUND = 1e-9, 1e-6  # rad, rad/s


def _plans(name: str, duration: float):
    values = load_scenario(name, settings=["control_rate=16000", f"duration={duration}"]).node_parameters["planner"]
    robot = load_robot(values["robot"])
    return (
        plan_run(robot, {**values, "plan_rate": 1000.0}).trajectory.as_transmitted(),
        plan_run(robot, {**values, "plan_rate": 16000.0}).trajectory.as_transmitted(),
    )


@pytest.mark.parametrize("name", ["seed000_fuzzy", "seed002_trajectory"])
def test_16_khz_reference_from_1_khz_waypoints_matches_the_16_khz_plan(name):
    coarse, fine = _plans(name, 1.5)
    assert len(coarse.t) == 1501 and np.array_equal(coarse.t[1:3], [1e-3, 2e-3])
    count = (len(coarse.t) - 1) * 16 + 1
    assert np.array_equal(fine.t[:count:16], coarse.t)  # every 16th control instant is a waypoint
    q, qd, _ = coarse.sample_many(fine.t[:count])
    assert np.abs(q - fine.q[:count]).max() <= Q_BOUND
    assert np.abs(qd - fine.qd[:count]).max() <= QD_BOUND
    between = np.arange(count) % 16 != 0
    assert np.abs(q - fine.q[:count])[between].max() > 0  # the instants between waypoints are interpolated


def test_closed_loop_on_interpolated_waypoints_differs_by_no_more_than_the_reference_error():
    runs = {
        rate: simulate(
            load_scenario("seed004_id_pd", settings=["control_rate=16000", "duration=0.2", f"plan_rate={rate}"])
        )
        for rate in (16000, 1000)
    }
    direct, interpolated = runs[16000], runs[1000]
    assert direct.planned.info.samples == 3201 and interpolated.planned.info.samples == 201
    assert len(direct.stamps_ns) == len(interpolated.stamps_ns) == 3201
    reference_q = np.abs(direct.q_desired - interpolated.q_desired).max()
    reference_qd = np.abs(direct.qd_desired - interpolated.qd_desired).max()
    assert 0 < reference_q <= Q_BOUND and reference_qd <= QD_BOUND
    assert np.abs(direct.q - interpolated.q).max() <= Q_BOUND
    assert np.abs(direct.qd - interpolated.qd).max() <= QD_BOUND


@pytest.mark.parametrize(
    "plan_rate, control_rate, message",
    [
        (0.0, 1000.0, "parameter 'plan_rate' must be > 0, got 0.0"),
        (-5.0, 1000.0, "parameter 'plan_rate' must be > 0, got -5.0"),
        (float("nan"), 1000.0, "parameter 'plan_rate' must be > 0, got nan"),
        (2000.0, 1000.0, "parameter 'plan_rate' (2000 Hz) must not exceed control_rate (1000 Hz)"),
        (
            3000.0,
            16000.0,
            "parameter 'plan_rate' (3000 Hz) must give a whole number of nanoseconds per waypoint, got "
            "333333.3333 ns (e.g. 1000, 2000, 4000, 5000, 8000 Hz)",
        ),
    ],
)
def test_a_bad_plan_rate_is_refused_naming_the_parameter(plan_rate, control_rate, message):
    values = load_scenario("seed000_fuzzy").node_parameters["planner"]
    with pytest.raises(ValueError) as error:
        plan_run(load_robot("robot8"), {**values, "plan_rate": plan_rate, "control_rate": control_rate})
    assert str(error.value) == message
