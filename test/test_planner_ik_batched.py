"""The batched IK (coarse points one by one, the rest interpolated and refined at once) against the point-by-point
solver (coarse_step = 1): same q, q̇, q̈ and condition numbers on a real plan, same error at the same first sample."""

import dataclasses

import numpy as np
import pytest

from millbot_common.parameters import validate
from millbot_dynamics import RobotModel, load_robot
from millbot_dynamics.transforms import rot_z
from millbot_planner import ik
from millbot_planner.ik import IKSettings, PlanningError, solve_joint_trajectory
from millbot_planner.planner_config import PLANNER_SCHEMA, plan_run
from test_planner_ik import circle

POINT_BY_POINT = IKSettings(coarse_step=1)


@pytest.fixture(scope="module", params=["robot6", "robot8"])
def default_plan(request):
    robot = load_robot(request.param)
    return robot, plan_run(robot, validate(PLANNER_SCHEMA, {"robot": request.param, "duration": 2.0}, "test")).plan


def test_batched_solution_equals_the_point_by_point_one_on_the_default_path(default_plan):
    robot, plan = default_plan
    calls = []
    pose_and_jacobian = robot.relative_pose_and_jacobian
    robot.relative_pose_and_jacobian = lambda q: calls.append(1) or pose_and_jacobian(q)
    try:
        batched, batched_condition = solve_joint_trajectory(robot, plan)
    finally:
        del robot.relative_pose_and_jacobian
    reference, reference_condition = solve_joint_trajectory(robot, plan, POINT_BY_POINT)
    assert len(calls) < len(plan.t) / 10  # most samples were solved by the batched kinematics
    assert np.abs(batched.q - reference.q).max() < 1e-8  # both converged to 1e-9 m / 1e-9 rad on the same branch
    assert np.abs(batched.qd - reference.qd).max() < 1e-9 * (1 + np.abs(reference.qd).max())
    assert np.abs(batched.qdd - reference.qdd).max() < 1e-8 * (1 + np.abs(reference.qdd).max())
    np.testing.assert_allclose(batched_condition, reference_condition, rtol=1e-8)
    for k in range(0, len(plan.t), 97):  # and the batched q reproduces the planned pose (Pinocchio)
        pose = robot.tool_pose_in_jig(batched.q[k])
        assert np.abs(pose[:3, 3] - plan.position[k]).max() < 1e-9


def narrowed_limit(robot, joint, upper):
    """The robot with joint ``joint``'s upper limit lowered to ``upper``."""
    description = robot.description
    rows = list(description.dh)
    rows[joint] = dataclasses.replace(rows[joint], upper=upper)
    return RobotModel(dataclasses.replace(description, dh=tuple(rows)))


def failing_cases():
    """(name, robot, plan, settings, expected message pattern) of each kind of failure, in the middle of a 1 s
    circle."""
    robot6, motion = load_robot("robot6"), circle(duration=1.0)
    trajectory, condition = solve_joint_trajectory(robot6, motion, POINT_BY_POINT)
    unreachable = circle(duration=1.0)
    unreachable.position[700:] += [0.0, 0.0, 3.0]
    turned = circle(duration=1.0)
    turned.rotation[600:] = turned.rotation[600:] @ rot_z(0.3)  # the tool turns by 0.3 rad in one sample
    steps = np.abs(np.diff(trajectory.q, axis=0)).max(axis=1)
    assert (
        np.all(np.diff(trajectory.q[:, 0]) > 0) and condition[0] < condition.max()
    )  # joint_1 rises, the condition too at first
    return [
        ("unreachable", robot6, unreachable, IKSettings(), r"unreachable path sample 700 "),
        ("branch jump", robot6, turned, IKSettings(), r"branch jump at path sample 600 "),
        (
            "near-singular",
            robot6,
            motion,
            IKSettings(max_condition=0.5 * float(condition[0] + condition.max())),
            r"near-singular configuration at path sample [1-9]",
        ),
        (
            "joint step",
            robot6,
            motion,
            IKSettings(max_joint_step=float(np.quantile(steps, 0.7))),
            "branch jump at path sample [1-9]",
        ),
        (
            "joint limit",
            narrowed_limit(robot6, 0, float(trajectory.q[600, 0])),
            motion,
            IKSettings(),
            "joint limit violated at path sample 601 .* joint_1",
        ),
    ]


@pytest.mark.parametrize("case", failing_cases(), ids=lambda case: case[0])
def test_a_failure_names_the_same_first_sample_with_the_same_message(case):
    _, robot, motion, settings, pattern = case
    with pytest.raises(PlanningError, match=pattern) as reference:
        solve_joint_trajectory(robot, motion, dataclasses.replace(settings, coarse_step=1))
    with pytest.raises(PlanningError) as batched:
        solve_joint_trajectory(robot, motion, settings)
    assert str(batched.value) == str(reference.value)


def test_a_batched_sample_on_another_branch_is_solved_again_one_by_one(monkeypatch):
    """Newton guesses on the flipped wrist (θ4 + π, −θ5, θ6 + π: the same tool pose) converge at once, on the wrong
    branch."""
    robot, motion = load_robot("robot6"), circle(duration=0.5)
    interpolate = ik._interpolate

    def flipped(work, left, right, samples):
        guess = interpolate(work, left, right, samples)
        some = (samples >= 200) & (samples < 230)
        guess[some, 3] += np.pi
        guess[some, 4] *= -1.0
        guess[some, 5] += np.pi
        return guess

    monkeypatch.setattr(ik, "_interpolate", flipped)
    batched, _ = solve_joint_trajectory(robot, motion)
    reference, _ = solve_joint_trajectory(robot, motion, POINT_BY_POINT)
    assert np.abs(batched.q - reference.q).max() < 1e-8


def test_coarse_step_is_validated():
    with pytest.raises(ValueError, match="coarse_step"):
        IKSettings(coarse_step=0)
