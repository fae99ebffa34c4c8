"""A plan made chunk by chunk (planning.plan_stream) holds the values of the plan made whole (plan_run), bit for bit."""

from __future__ import annotations

import numpy as np
import pytest

from millbot_bringup.scenario import load_scenario
from millbot_dynamics.model import load_robot
from millbot_planner.ik import PlanningError
from millbot_planner.planning import plan_run, plan_stream
from millbot_planner.spin import _unwrap

PLAN_FIELDS = (
    "t",
    "position",
    "rotation",
    "velocity",
    "angular_velocity",
    "acceleration",
    "angular_acceleration",
    "arc_length",
    "feed_speed",
    "programmed_feed",
    "spindle_angle",
    "spindle_speed_rpm",
    "cutting",
    "feed_heading",
)


def planner_values(name: str, duration: float | None, *settings: str) -> dict:
    """The planner parameters of a scenario (duration None: the scenario's own)."""
    overrides = {} if duration is None else {"duration": duration}
    return load_scenario(name, overrides, settings=settings).node_parameters["planner"]


@pytest.mark.parametrize(
    ("name", "duration", "settings"),
    [
        ("default", 6.0, ("planner.chunk_waypoints=700",)),  # robot8, tangent spin, the platform's reference
        ("seed000_fuzzy", 40.0, ("planner.chunk_waypoints=3000", "planner.redundancy.tool_spin=fixed")),  # ψ(t)
        ("seed004_id_pd", None, ("planner.chunk_waypoints=300", "plan_rate=500")),  # robot6, a lower plan rate
    ],
)
def test_the_chunks_of_a_streamed_plan_are_the_rows_of_the_whole_plan(name, duration, settings):
    """Every chunk, made again in any order, equals its rows of plan_run's arrays; the plan_info is the same."""
    values = planner_values(name, duration, *settings)
    robot = load_robot(values["robot"])
    whole, streamed = plan_run(robot, values), plan_stream(robot, values)
    assert streamed.info == whole.info and streamed.chunk_count == whole.info.trajectory_chunks > 3
    bounds = [
        (int(round(a * values["plan_rate"])), int(round(b * values["plan_rate"])) + 1) for a, b in streamed.chunk_times
    ]
    assert bounds[0][0] == 0 and bounds[-1][1] == len(whole.plan.t)
    for index in np.random.default_rng(1).permutation(streamed.chunk_count).tolist():
        chunk, rows = streamed.chunk(index), slice(*bounds[index])
        assert chunk.plan.first == rows.start
        for name_ in PLAN_FIELDS:
            np.testing.assert_array_equal(getattr(chunk.plan, name_), getattr(whole.plan, name_)[rows], err_msg=name_)
            np.testing.assert_array_equal(getattr(streamed.motion(index), name_), getattr(chunk.plan, name_))
        for name_ in ("t", "q", "qd", "qdd"):
            np.testing.assert_array_equal(getattr(chunk.trajectory, name_), getattr(whole.trajectory, name_)[rows])
        np.testing.assert_array_equal(chunk.condition, whole.condition[rows])
    if values["redundancy.tool_spin"] == "fixed":
        assert len(whole.info.feed_heading) > 2


def test_the_feed_heading_unwrapped_part_by_part_is_unwrapped_whole():
    """spin._unwrap over parts that share their boundary sample, each from the correction the part before ended
    with, gives np.unwrap of the whole series, on a random walk that wraps many times (and in steps of exactly π)."""
    steps = np.random.default_rng(3).normal(0.0, 1.5, 5000)
    steps[::97] = np.pi
    psi = np.angle(np.exp(1j * np.cumsum(steps)))  # wrapped to (−π, π]
    expected = np.unwrap(psi)
    assert np.ptp(expected) > 20 * np.pi
    parts, correction = [], 0.0
    for a in range(0, len(psi) - 1, 333):
        part, correction = _unwrap(psi[a : a + 334], correction, a == 0)
        parts.append(part if a == 0 else part[1:])
    np.testing.assert_array_equal(np.concatenate(parts), expected)


def test_an_error_in_a_later_chunk_names_the_sample_of_the_whole_plan():
    """Seed 004's whole path winds joint 4 out of its range in a later chunk: both ways refuse it with one message."""
    values = planner_values("seed004_id_pd", 0.0)
    robot = load_robot(values["robot"])
    with pytest.raises(PlanningError) as whole_error:
        plan_run(robot, values)
    with pytest.raises(PlanningError) as streamed_error:
        plan_stream(robot, values)
    assert str(whole_error.value) == str(streamed_error.value)
    sample = int(str(whole_error.value).split("path sample ")[1].split()[0])
    assert "joint_4" in str(whole_error.value) and sample > values["chunk_waypoints"]
