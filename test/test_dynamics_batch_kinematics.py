"""Batched kinematics against Pinocchio (RobotModel, one configuration at a time) and against finite differences."""

import numpy as np
import pytest

from millbot_dynamics import load_robot
from millbot_dynamics.batch_kinematics import chain_geometry, relative_kinematics, robot_geometry

ROBOTS = {name: load_robot(name) for name in ("robot6", "robot8")}
COUNT = 40


def configurations(robot, seed=0):
    """q = 0 (wrist singular), home, and random configurations and rates (platform within its stroke)."""
    rng = np.random.default_rng(seed)
    q = rng.uniform(-np.pi, np.pi, (COUNT, robot.n_joints))
    q[:, 2] += np.pi
    if robot.n_joints == 8:
        q[:, 6:] = rng.uniform(-0.4, 0.4, (COUNT, 2))
    q[0], q[1] = 0.0, robot.home
    return q, rng.uniform(-2.0, 2.0, q.shape)


@pytest.fixture(params=sorted(ROBOTS))
def robot(request):
    return ROBOTS[request.param]


def test_pose_and_jacobian_equal_pinocchio(robot):
    q, _ = configurations(robot)
    batch = relative_kinematics(robot_geometry(robot), q)
    assert batch.jacobian.shape == (COUNT, 6, robot.n_joints)
    for k in range(COUNT):
        rotation, position, jacobian = robot.relative_pose_and_jacobian(q[k])
        np.testing.assert_allclose(batch.rotation[k], rotation, rtol=0, atol=1e-12)
        np.testing.assert_allclose(batch.position[k], position, rtol=0, atol=1e-12)
        np.testing.assert_allclose(batch.jacobian[k], jacobian, rtol=0, atol=1e-12)


def test_bias_acceleration_equals_pinocchio(robot):
    q, qd = configurations(robot, seed=1)
    bias = relative_kinematics(robot_geometry(robot), q).bias_acceleration(qd)
    for k in range(COUNT):
        np.testing.assert_allclose(bias[k], robot.relative_bias_acceleration(q[k], qd[k]), rtol=0, atol=1e-11)


def test_bias_acceleration_is_the_time_derivative_of_the_jacobian(robot):
    """J̇q̇ = d/dt [J(q + q̇ t)] q̇ at t = 0, by central differences (independent of Pinocchio)."""
    q, qd = configurations(robot, seed=2)
    geometry, step = robot_geometry(robot), 1e-6
    plus, minus = (relative_kinematics(geometry, q + sign * step * qd).jacobian for sign in (1, -1))
    numeric = np.einsum("nij,nj->ni", (plus - minus) / (2 * step), qd)
    np.testing.assert_allclose(relative_kinematics(geometry, q).bias_acceleration(qd), numeric, rtol=0, atol=1e-7)


def test_geometry_is_built_once_per_robot_and_checks_shapes(robot):
    assert robot_geometry(robot) is robot_geometry(robot)
    np.testing.assert_array_equal(chain_geometry(robot.description).base_origin, robot_geometry(robot).base_origin)
    with pytest.raises(ValueError, match=rf"q must have shape \(N, {robot.n_joints}\)"):
        relative_kinematics(robot_geometry(robot), np.zeros(robot.n_joints))
