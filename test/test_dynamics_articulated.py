"""The compiled kernels of millbot_dynamics.articulated (ABA, RNEA, Q_cut = J_relᵀ W, plant step) against Pinocchio."""

import numpy as np
import pinocchio as pin
import pytest

from millbot_dynamics import load_robot
from millbot_dynamics.articulated import (
    ChainArrays,
    forward_dynamics,
    generalized_force_of_tool_wrench,
    inverse_dynamics,
    plant_step,
)


def random_states(robot, count, seed=7):
    """(q, q̇, τ) spread over the joint ranges, ±2 rad/s, ±500 N m (or N)."""
    rng = np.random.default_rng(seed)
    lower, upper = np.maximum(robot.lower_limits, -3.0), np.minimum(robot.upper_limits, 3.0)
    for _ in range(count):
        n = robot.n_joints
        yield rng.uniform(lower, upper), rng.uniform(-2.0, 2.0, n), rng.uniform(-500.0, 500.0, n)


def pinocchio_rk4(robot, q, qd, drive, h):
    """The RK4 step with four pin.aba calls (Plant.step before the compiled kernel)."""
    model, data = robot.model, robot.model.createData()
    a1 = pin.aba(model, data, q, qd, drive).copy()
    a2 = pin.aba(model, data, q + h / 2 * qd, qd + h / 2 * a1, drive).copy()
    a3 = pin.aba(model, data, q + h / 2 * qd + h * h / 4 * a1, qd + h / 2 * a2, drive).copy()
    a4 = pin.aba(model, data, q + h * qd + h * h / 2 * a2, qd + h * a3, drive).copy()
    return q + h * qd + h * h / 6 * (a1 + a2 + a3), qd + h / 6 * (a1 + 2 * a2 + 2 * a3 + a4)


@pytest.mark.parametrize("name", ["robot6", "robot8"])
def test_forward_dynamics_equals_pinocchio_aba(name):
    robot = load_robot(name)
    chain, data = ChainArrays.of_robot(robot), robot.model.createData()
    worst = 0.0
    for q, qd, tau in random_states(robot, 300):
        want = pin.aba(robot.model, data, q, qd, tau)
        worst = max(worst, np.abs(forward_dynamics(chain, q, qd, tau) - want).max() / np.abs(want).max())
    assert worst < 1e-13  # measured 7e-15: the same algorithm in another order of operations


@pytest.mark.parametrize("name", ["robot6", "robot8"])
def test_inverse_dynamics_equals_pinocchio_rnea_and_the_model_uses_it(name):
    robot = load_robot(name)
    chain, data = ChainArrays.of_robot(robot), robot.model.createData()
    worst = 0.0
    for q, qd, tau in random_states(robot, 300, seed=5):
        qdd = tau / 50.0  # ±10 rad/s² (m/s²)
        want = pin.rnea(robot.model, data, q, qd, qdd)
        got = inverse_dynamics(chain, q, qd, qdd)
        worst = max(worst, np.abs(got - want).max() / np.abs(want).max())
        assert np.array_equal(robot.inverse_dynamics(q, qd, qdd), got)
    assert worst < 1e-13  # measured 7e-16


@pytest.mark.parametrize("name", ["robot6", "robot8"])
def test_forward_dynamics_inverts_rnea_and_sees_gravity(name):
    """RNEA(q, q̇, ABA(q, q̇, τ)) = τ, an independent algorithm; at rest with τ = G(q) nothing moves."""
    robot = load_robot(name)
    chain, data = ChainArrays.of_robot(robot), robot.model.createData()
    for q, qd, tau in random_states(robot, 50, seed=3):
        qdd = forward_dynamics(chain, q, qd, tau)
        assert np.abs(pin.rnea(robot.model, data, q, qd, qdd) - tau).max() < 1e-9 * np.abs(tau).max()
        rest = forward_dynamics(chain, q, np.zeros_like(q), robot.gravity(q))
        assert np.abs(rest).max() < 1e-10
        falling = forward_dynamics(chain, q, np.zeros_like(q), np.zeros_like(q))
        assert np.abs(falling).max() > 0.1


@pytest.mark.parametrize("name", ["robot6", "robot8"])
def test_generalized_force_equals_the_pinocchio_relative_jacobian_transpose(name):
    robot = load_robot(name)
    chain = ChainArrays.of_robot(robot)
    rng = np.random.default_rng(5)
    for q, _, _ in random_states(robot, 200, seed=5):
        wrench = rng.uniform(-1000.0, 1000.0, 6)
        want = robot.generalized_force_of_tool_wrench(q, wrench)
        assert np.abs(generalized_force_of_tool_wrench(chain, q, wrench) - want).max() < 1e-13 * np.abs(want).max()
    zero = generalized_force_of_tool_wrench(chain, q, np.zeros(6))
    assert not zero.any() and not np.signbit(zero).any()  # exactly +0: no cutting, no load


@pytest.mark.parametrize(("name", "substeps"), [("robot6", 1), ("robot8", 1), ("robot8", 3)])
def test_plant_step_equals_rk4_of_pinocchio_calls_with_the_load_at_each_substep(name, substeps):
    robot = load_robot(name)
    chain, rng, h = ChainArrays.of_robot(robot), np.random.default_rng(9), 1e-3 / substeps
    for q, qd, torque in random_states(robot, 40, seed=9):
        wrenches = rng.uniform(-1000.0, 1000.0, (substeps, 6))
        load = robot.generalized_force_of_tool_wrench(q, rng.uniform(-1000.0, 1000.0, 6))
        q_next, qd_next, load_next = plant_step(chain, q, qd, torque, load, h, wrenches)
        q_want, qd_want = q, qd
        for sub in range(substeps):
            if sub > 0:
                load = robot.generalized_force_of_tool_wrench(q_want, wrenches[sub - 1])
            q_want, qd_want = pinocchio_rk4(robot, q_want, qd_want, torque + load, h)
        assert np.abs(q_next - q_want).max() < 1e-14 * np.abs(q_want).max()
        assert np.abs(qd_next - qd_want).max() < 1e-13 * np.abs(qd_want).max()
        want = robot.generalized_force_of_tool_wrench(q_want, wrenches[-1])
        assert np.abs(load_next - want).max() < 1e-12 * np.abs(want).max()


def test_other_joint_types_are_refused_by_name():
    model = pin.Model()
    model.addJoint(0, pin.JointModelRX(), pin.SE3.Identity(), "tilt")
    with pytest.raises(ValueError, match="JointModelRX"):
        ChainArrays.from_model(model, 0, 0)
