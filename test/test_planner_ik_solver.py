"""The compiled IK solver against an independent point-by-point one (Pinocchio kinematics, numpy's lstsq, inv and
SVD): same q, q̇, q̈ and condition numbers on real plans; each kind of failure names its first sample."""

import dataclasses

import numpy as np
import pinocchio as pin
import pytest

from millbot_common.parameters import validate
from millbot_dynamics import RobotModel, load_robot
from millbot_dynamics.transforms import rot_z
from millbot_planner import ik
from millbot_planner.ik import ARM_JOINTS, IKSettings, PlanningError, solve_joint_trajectory
from millbot_planner.planner_config import PLANNER_SCHEMA
from millbot_planner.planning import plan_run
from test_planner_ik import circle


def pinocchio_solution(robot, plan, settings=IKSettings()):
    """(q, q̇, q̈, condition numbers) by warm-started Newton on Pinocchio's pose and Jacobian, sample by sample
    (seed 004 Eq. 16; the platform prescribed by the solver's own redundancy resolution, taken from its q)."""
    solved, _ = solve_joint_trajectory(robot, plan, settings)
    count, tolerance = len(plan.t), settings.position_tolerance
    q, qd, qdd, condition = np.zeros_like(solved.q), np.zeros_like(solved.q), np.zeros_like(solved.q), np.zeros(count)
    qd[:, ARM_JOINTS:], qdd[:, ARM_JOINTS:] = solved.qd[:, ARM_JOINTS:], solved.qdd[:, ARM_JOINTS:]
    for k in range(count):
        h = plan.t[k] - plan.t[k - 1] if k else 0.0
        guess = robot.home.copy() if k == 0 else q[k - 1] + qd[k - 1] * h + 0.5 * qdd[k - 1] * h * h
        guess[ARM_JOINTS:] = solved.q[k, ARM_JOINTS:]
        for _ in range(settings.first_point_iterations):
            rotation, position, jacobian = robot.relative_pose_and_jacobian(guess)
            error = np.r_[plan.position[k] - position, rotation @ pin.log3(rotation.T @ plan.rotation[k])]
            if np.linalg.norm(error[:3]) < tolerance and np.linalg.norm(error[3:]) < settings.orientation_tolerance:
                break
            step = np.linalg.lstsq(jacobian[:, :ARM_JOINTS], error, rcond=None)[0]
            guess[:ARM_JOINTS] += step * (min(1.0, 0.2 / np.abs(step).max()) if k == 0 else 1.0)
        else:
            raise AssertionError(f"sample {k} did not converge")
        q[k], arm, platform = guess, jacobian[:, :ARM_JOINTS], jacobian[:, ARM_JOINTS:]
        inverse = np.linalg.inv(arm)
        qd[k, :ARM_JOINTS] = inverse @ (
            np.r_[plan.velocity[k], plan.angular_velocity[k]] - platform @ qd[k, ARM_JOINTS:]
        )
        bias = robot.relative_bias_acceleration(q[k], qd[k])
        accel = np.r_[plan.acceleration[k], plan.angular_acceleration[k]]
        qdd[k, :ARM_JOINTS] = inverse @ (accel - bias - platform @ qdd[k, ARM_JOINTS:])
        singular_values = np.linalg.svd(arm, compute_uv=False)
        condition[k] = singular_values[0] / singular_values[-1]
    return q, qd, qdd, condition


@pytest.fixture(scope="module", params=["robot6", "robot8"])
def default_plan(request):
    robot = load_robot(request.param)
    return robot, plan_run(robot, validate(PLANNER_SCHEMA, {"robot": request.param, "duration": 2.0}, "test")).plan


def test_the_solution_equals_pinocchios_point_by_point_one_on_the_default_path(default_plan):
    robot, plan = default_plan
    solved, condition = solve_joint_trajectory(robot, plan)
    q, qd, qdd, reference_condition = pinocchio_solution(robot, plan)
    assert np.abs(solved.q - q).max() < 1e-8  # both converged to 1e-9 m / 1e-9 rad on the same branch
    assert np.abs(solved.qd - qd).max() < 1e-9 * (1 + np.abs(qd).max())
    assert np.abs(solved.qdd - qdd).max() < 1e-8 * (1 + np.abs(qdd).max())
    np.testing.assert_allclose(condition, reference_condition, rtol=1e-8)
    for k in range(0, len(plan.t), 97):  # and q reproduces the planned pose (Pinocchio)
        pose = robot.tool_pose_in_jig(solved.q[k])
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
    trajectory, condition = solve_joint_trajectory(robot6, motion)
    unreachable = circle(duration=1.0)
    unreachable.position[700:] += [0.0, 0.0, 3.0]
    turned = circle(duration=1.0)
    turned.rotation[600:] = turned.rotation[600:] @ rot_z(0.3)  # the tool turns by 0.3 rad in one sample
    steps = np.abs(np.diff(trajectory.q, axis=0)).max(axis=1)
    max_condition, max_step = 0.5 * float(condition[0] + condition.max()), float(np.quantile(steps, 0.7))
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
            IKSettings(max_condition=max_condition),
            rf"near-singular configuration at path sample {np.argmax(condition > max_condition)} ",
        ),
        (
            "joint step",
            robot6,
            motion,
            IKSettings(max_joint_step=max_step),
            rf"branch jump at path sample {np.argmax(steps > max_step) + 1} ",
        ),
        (
            "joint limit",
            narrowed_limit(robot6, 0, float(trajectory.q[600, 0])),
            motion,
            IKSettings(),
            "joint limit violated at path sample 601 .* joint_1",
        ),
    ]


@pytest.mark.parametrize("check_rows", [ik.CHECK_ROWS, 7])  # 7: the motion checks cross block boundaries
@pytest.mark.parametrize("case", failing_cases(), ids=lambda case: case[0])
def test_a_failure_names_its_first_sample(case, check_rows, monkeypatch):
    _, robot, motion, settings, pattern = case
    monkeypatch.setattr(ik, "CHECK_ROWS", check_rows)
    with pytest.raises(PlanningError, match=pattern):
        solve_joint_trajectory(robot, motion, settings)
