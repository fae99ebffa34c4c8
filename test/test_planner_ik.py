"""Inverse kinematics against an analytic tool motion: FK round trip, derivatives, redundancy, failures."""

from dataclasses import dataclass

import numpy as np
import pytest

from millbot_dynamics import load_robot
from millbot_dynamics.transforms import rot_z
from millbot_planner.ik import IKSettings, PlanningError, RedundancySettings, solve_joint_trajectory

RATE = 1000.0


@dataclass
class AnalyticMotion:
    """Circle of radius r at height h in the jig frame, tool x along the tangent, z up; closed-form derivatives."""

    t: np.ndarray
    position: np.ndarray
    rotation: np.ndarray
    velocity: np.ndarray
    angular_velocity: np.ndarray
    acceleration: np.ndarray
    angular_acceleration: np.ndarray
    first: int = 0  # a whole path (Plan.first)


def circle(duration=0.5, radius=0.03, height=0.2, omega=2.0, center=(0.0, 0.0), rate=RATE):
    t = np.arange(0.0, duration, 1.0 / rate)
    phase = omega * t**2 / 2  # angular acceleration omega: nonzero p̈ tangential and normal
    rate, accel = omega * t, np.full_like(t, omega)
    c, s = np.cos(phase), np.sin(phase)
    position = np.stack((center[0] + radius * c, center[1] + radius * s, np.full_like(t, height)), axis=1)
    velocity = np.stack((-radius * s * rate, radius * c * rate, 0 * t), axis=1)
    acceleration = np.stack((-radius * (c * rate**2 + s * accel), radius * (-s * rate**2 + c * accel), 0 * t), axis=1)
    rotation = np.array([rot_z(p + np.pi / 2) for p in phase])
    zeros = np.zeros_like(t)
    angular_velocity = np.stack((zeros, zeros, rate), axis=1)
    angular_acceleration = np.stack((zeros, zeros, accel), axis=1)
    return AnalyticMotion(t, position, rotation, velocity, angular_velocity, acceleration, angular_acceleration)


@pytest.fixture(scope="module", params=["robot6", "robot8"])
def solved(request):
    robot = load_robot(request.param)
    motion = circle()
    return robot, motion, solve_joint_trajectory(robot, motion)[0]


def test_forward_kinematics_reproduces_the_planned_pose(solved):
    robot, motion, trajectory = solved
    for k in range(0, len(motion.t), 7):
        pose = robot.tool_pose_in_jig(trajectory.q[k])
        assert np.abs(pose[:3, 3] - motion.position[k]).max() < 1e-6  # 1 µm
        angle = np.arccos(np.clip((np.trace(pose[:3, :3].T @ motion.rotation[k]) - 1) / 2, -1, 1))
        assert angle < 1e-6


def test_velocities_and_accelerations_match_finite_differences(solved):
    _, motion, trajectory = solved
    dt = 1.0 / RATE
    fd_velocity = (trajectory.q[2:] - trajectory.q[:-2]) / (2 * dt)
    fd_acceleration = (trajectory.qd[2:] - trajectory.qd[:-2]) / (2 * dt)
    assert np.abs(fd_velocity - trajectory.qd[1:-1]).max() < 1e-5 * (1 + np.abs(trajectory.qd).max())
    assert np.abs(fd_acceleration - trajectory.qdd[1:-1]).max() < 1e-4 * (1 + np.abs(trajectory.qdd).max())


def test_tool_twist_is_reproduced(solved):
    robot, motion, trajectory = solved
    for k in (10, 250, 499):
        twist = robot.relative_jacobian(trajectory.q[k]) @ trajectory.qd[k]
        np.testing.assert_allclose(twist, np.r_[motion.velocity[k], motion.angular_velocity[k]], atol=1e-9)


def test_platform_moves_and_share_is_configurable(solved):
    robot, motion, trajectory = solved
    if robot.n_joints == 6:
        pytest.skip("6-DOF robot has no platform")
    travel = trajectory.q[:, 6:].max(axis=0) - trajectory.q[:, 6:].min(axis=0)
    path_travel = motion.position[:, [1, 0]].max(axis=0) - motion.position[:, [1, 0]].min(axis=0)
    np.testing.assert_allclose(travel, 0.5 * path_travel, rtol=1e-9)
    fixed, _ = solve_joint_trajectory(robot, motion, IKSettings(redundancy=RedundancySettings((0.0, 0.0))))
    assert np.abs(fixed.q[:, 6:]).max() == 0.0


def test_unreachable_point_names_the_sample():
    robot = load_robot("robot6")
    motion = circle(duration=0.01)
    motion.position[5] += [0.0, 0.0, 3.0]  # 3 m above the part
    with pytest.raises(PlanningError, match=r"sample 5 .*3200\.0"):
        solve_joint_trajectory(robot, motion)


def test_near_singular_path_is_refused():
    robot = load_robot("robot6")
    motion = circle(duration=0.01)
    with pytest.raises(PlanningError, match="condition number"):
        solve_joint_trajectory(robot, motion, IKSettings(max_condition=2.0))


def test_settings_are_validated():
    with pytest.raises(ValueError, match="max_condition"):
        IKSettings(max_condition=-1.0)
    with pytest.raises(ValueError, match="platform_share"):
        RedundancySettings((1.5, 0.0))
