"""The IK kernels against Pinocchio (RobotModel, one configuration at a time), finite differences and numpy: pose
(one and a batch), Jacobian, J̇q̇, pose error (pin.log3, every angle up to π), LU solve, condition number (SVD)."""

import numpy as np
import pinocchio as pin
import pytest

from millbot_dynamics import load_robot
from millbot_planner.ik_kernels import (
    CONVERGED,
    SINGULAR,
    bias_acceleration,
    chain_geometry,
    condition_number,
    lu_factor,
    lu_solve,
    pose_error,
    relative_kinematics,
    robot_geometry,
    solve_path,
    tool_poses,
)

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


def kinematics(robot, q):
    """relative_kinematics of one configuration: (rotation, position, jacobian, axes, levers)."""
    out = (np.empty((3, 3)), np.empty(3), np.empty((6, robot.n_joints)), np.empty((3, 6)), np.empty((3, 6)))
    relative_kinematics(*robot_geometry(robot).arrays, np.asarray(q, float), *out)
    return out


def bias(robot, q, qd):
    """J̇q̇ of one configuration by the kernels."""
    _, _, _, axes, levers = kinematics(robot, q)
    out = np.empty(6)
    bias_acceleration(axes, levers, np.asarray(qd, float), out)
    return out


@pytest.fixture(params=sorted(ROBOTS))
def robot(request):
    return ROBOTS[request.param]


def test_pose_and_jacobian_equal_pinocchio(robot):
    q, _ = configurations(robot)
    for k in range(COUNT):
        rotation, position, jacobian, _, _ = kinematics(robot, q[k])
        expected_rotation, expected_position, expected_jacobian = robot.relative_pose_and_jacobian(q[k])
        np.testing.assert_allclose(rotation, expected_rotation, rtol=0, atol=1e-12)
        np.testing.assert_allclose(position, expected_position, rtol=0, atol=1e-12)
        np.testing.assert_allclose(jacobian, expected_jacobian, rtol=0, atol=1e-12)


def test_batch_tool_poses_equal_pinocchio_tool_pose_in_jig(robot):
    """tool_poses (compare's poses) row by row against RobotModel.tool_pose_in_jig, {}^dA_E of seed 004 Eq. 13."""
    q, _ = configurations(robot, seed=3)
    poses = np.full((COUNT, 4, 4), np.nan)
    tool_poses(*robot_geometry(robot).arrays, q, poses)
    for k in range(COUNT):
        np.testing.assert_allclose(poses[k], robot.tool_pose_in_jig(q[k]), rtol=0, atol=1e-12)


def test_bias_acceleration_equals_pinocchio(robot):
    q, qd = configurations(robot, seed=1)
    for k in range(COUNT):
        expected = robot.relative_bias_acceleration(q[k], qd[k])
        np.testing.assert_allclose(bias(robot, q[k], qd[k]), expected, rtol=0, atol=1e-11)


def test_bias_acceleration_is_the_time_derivative_of_the_jacobian(robot):
    """J̇q̇ = d/dt [J(q + q̇ t)] q̇ at t = 0, by central differences (independent of Pinocchio)."""
    q, qd = configurations(robot, seed=2)
    step = 1e-6
    for k in range(COUNT):
        plus, minus = (kinematics(robot, q[k] + sign * step * qd[k])[2] for sign in (1, -1))
        numeric = (plus - minus) / (2 * step) @ qd[k]
        np.testing.assert_allclose(bias(robot, q[k], qd[k]), numeric, rtol=0, atol=1e-7)


def test_geometry_is_built_once_per_robot(robot):
    assert robot_geometry(robot) is robot_geometry(robot)
    np.testing.assert_array_equal(chain_geometry(robot.description).base_origin, robot_geometry(robot).base_origin)
    assert robot_geometry(robot).n_joints == robot.n_joints


AXES = [sign * np.eye(3)[i] for i in range(3) for sign in (1.0, -1.0)] + list(
    np.random.default_rng(7).normal(size=(3, 3))
)


@pytest.mark.parametrize("axis", AXES, ids=lambda axis: np.array2string(axis, precision=2))
@pytest.mark.parametrize("angle", [0.0, 1e-9, 0.3, 2.0, 2.7, 3.0, np.pi - 1e-7, np.pi])
def test_pose_error_is_the_position_difference_and_pinocchios_log3(angle, axis):
    rng = np.random.default_rng(7)
    axis = axis / np.linalg.norm(axis)
    rotation = pin.exp3(rng.normal(size=3))
    target = pin.exp3(angle * axis) @ rotation  # R_target = exp(θ a) R: Δφ = θ a in the jig frame
    position, target_position = rng.normal(size=3), rng.normal(size=3)
    out = np.empty(6)
    pose_error(rotation, position, target, target_position, out)
    np.testing.assert_allclose(out[:3], target_position - position, rtol=0, atol=1e-15)
    expected = rotation @ pin.log3(rotation.T @ target)
    if angle < np.pi:  # at π exactly ±θa are both the logarithm
        np.testing.assert_allclose(
            out[3:], expected, rtol=0, atol=1e-9 if angle > 3.1 else 1e-13 if angle > 2.6 else 1e-14
        )
    np.testing.assert_allclose(np.abs(out[3:] @ axis), angle, rtol=0, atol=1e-9)
    np.testing.assert_allclose(pin.exp3(out[3:]) @ rotation, target, rtol=0, atol=1e-12)


def test_lu_solves_like_numpy_and_reports_an_exactly_singular_matrix():
    rng = np.random.default_rng(3)
    lu, pivots, x = np.empty((6, 6)), np.empty(6, np.int64), np.empty(6)
    for _ in range(20):
        matrix, rhs = rng.normal(size=(6, 6)), rng.normal(size=6)
        assert lu_factor(matrix, lu, pivots)
        lu_solve(lu, pivots, rhs, x)
        np.testing.assert_allclose(x, np.linalg.solve(matrix, rhs), rtol=1e-10, atol=1e-12)
    singular = rng.normal(size=(6, 6))
    singular[4] = 2.0 * singular[1]
    singular[:, 2] = 0.0
    assert not lu_factor(singular, lu, pivots)


def test_condition_number_equals_the_svd_one_cold_and_warm_started(robot):
    """From the identity (cold) and from the previous matrix's singular vectors along a path (warm), to 1e-12 of the
    SVD's ratio (relative to σ_max: 1e-12 · cond / 1e3 above 1e3); a singular matrix gives inf."""
    q, qd = configurations(robot, seed=4)
    basis, work = np.eye(6), np.empty((6, 6))
    for k in range(COUNT):
        for s in np.linspace(0.0, 1e-3, 4):  # warm: a short path from q_k
            arm = kinematics(robot, q[k] + s * qd[k])[2][:, :6]
            singular_values = np.linalg.svd(arm, compute_uv=False)
            cold = condition_number(arm, np.eye(6), np.empty((6, 6)))
            warm = condition_number(arm, basis, work)
            expected = singular_values[0] / singular_values[-1]
            if expected > 1e10:  # singular to rounding (q = 0: the wrist): σ_min is noise, and may come out 0
                assert min(cold, warm) > 1e10
            else:
                np.testing.assert_allclose([cold, warm], expected, rtol=1e-12 * max(1.0, expected / 1e3))
            np.testing.assert_allclose(basis.T @ basis, np.eye(6), rtol=0, atol=1e-14)
    singular = np.random.default_rng(5).normal(size=(6, 6))
    singular[:, 3] = 0.0  # a zero column (from the identity: a zero column of W)
    assert condition_number(singular, np.eye(6), np.empty((6, 6))) == np.inf


def solve_one(robot, target_q, home, first_iterations=200):
    """solve_path on a one-sample path (at rest) whose target is the pose of target_q, from ``home``: (outcome, q)."""
    rotation, position, _, _, _ = kinematics(robot, target_q)
    n = robot.n_joints
    q, qd, qdd = np.zeros((1, n)), np.zeros((1, n)), np.zeros((1, n))
    q[0, 6:] = target_q[6:]
    rest = np.zeros((1, 3))
    outcome, sample = solve_path(
        *robot_geometry(robot).arrays,
        np.zeros(1),
        rotation[None],
        position[None],
        rest, rest, rest, rest,
        np.asarray(home, float),
        np.array([1e-9, 1e-9]),
        np.array([30, first_iterations], np.int64), 0,
        q, qd, qdd, np.empty(1), np.zeros(2), np.eye(6),
    )  # fmt: skip
    return outcome, sample, q[0]


def test_an_exactly_singular_solution_is_refused_and_a_singular_start_is_left_by_a_least_squares_step(robot):
    zero = np.zeros(robot.n_joints)
    assert not lu_factor(kinematics(robot, zero)[2][:, :6], np.empty((6, 6)), np.empty(6, np.int64))  # q = 0: singular
    assert solve_one(robot, zero, zero)[:2] == (SINGULAR, 0)  # converged at once, on a singular J
    outcome, _, q = solve_one(robot, robot.home, zero)  # from the singular q = 0 to the home pose
    assert outcome == CONVERGED
    rotation, position, _, _, _ = kinematics(robot, q)
    target_rotation, target_position, _, _, _ = kinematics(robot, robot.home)
    np.testing.assert_allclose(position, target_position, rtol=0, atol=1e-9)
    np.testing.assert_allclose(rotation, target_rotation, rtol=0, atol=1e-8)
