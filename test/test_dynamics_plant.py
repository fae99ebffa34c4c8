"""Plant core: energy conservation, open-loop tracking of inverse dynamics, cutting load mapping."""

import numpy as np
import pytest

from millbot_cutting import Disturbance, tool_forces_at
from millbot_cutting.presets import seed004_setup
from millbot_dynamics import load_robot
from millbot_dynamics.cutting_load import CuttingLoad, CuttingSchedule, CuttingSetup
from millbot_dynamics.plant import TAPE_STEPS, Plant, PlantSettings
from millbot_planner.ik import solve_joint_trajectory
from test_planner_ik import circle

ROBOT6 = load_robot("robot6")


@pytest.mark.parametrize("name", ["robot6", "robot8"])
def test_zero_torque_free_fall_conserves_energy(name):
    robot = load_robot(name)
    plant = Plant(robot, PlantSettings(control_rate=1000.0, substeps=2))
    state = plant.reset(robot.home, np.full(robot.n_joints, 0.1))

    def energy(s):
        return robot.kinetic_energy(s.q, s.qd) + robot.potential_energy(s.q)

    start = energy(state)
    for _ in range(300):
        state = plant.step(np.zeros(robot.n_joints))
    assert state.t == pytest.approx(0.3, abs=1e-12)
    drift = abs(energy(state) - start)
    assert drift < 1e-6 * robot.kinetic_energy(state.q, state.qd)
    assert np.abs(state.q - robot.home).max() > 0.01  # it fell


REFERENCE, _ = solve_joint_trajectory(ROBOT6, circle(duration=0.3, omega=2.0, rate=8000.0))


def open_loop_error(rate):
    trajectory = REFERENCE  # sampled at 8 kHz: every mid-period time below is a sample (no interpolation)
    plant = Plant(ROBOT6, PlantSettings(control_rate=rate, substeps=1))
    plant.reset(trajectory.q[0], trajectory.qd[0])
    worst, steps = 0.0, int(round(0.25 * rate))
    for k in range(steps):
        t = k / rate
        # ZOH torque: inverse dynamics at the middle of the period (second-order accurate hold)
        q_d, qd_d, qdd_d = trajectory.sample(t + 0.5 / rate)
        state = plant.step(ROBOT6.inverse_dynamics(q_d, qd_d, qdd_d))
        worst = max(worst, np.abs(state.q - trajectory.sample(state.t)[0]).max())
    return worst


def test_inverse_dynamics_torque_tracks_open_loop_with_second_order_convergence():
    """τ = inverse_dynamics(q_d, q̇_d, q̈_d) sampled at mid-period: the error falls ≈ 4× when the rate doubles."""
    coarse, fine = open_loop_error(500.0), open_loop_error(1000.0)
    assert fine < 2e-6
    assert 2.5 < coarse / fine < 6.0


def test_cutting_load_maps_the_tool_wrench_through_the_jacobian():
    setup = seed004_setup()
    cutting = CuttingSetup(
        setup.tool, setup.coefficients, setup.cut, CuttingSchedule(((0.0, 0.0, setup.spindle_speed),), ((0.0, 1.0),))
    )
    load = CuttingLoad(ROBOT6, cutting)
    q = ROBOT6.home
    rotation = ROBOT6.tool_pose(q)[:3, :3]
    wrench = load.tool_wrenches(0.01)[0]
    generalized = load.generalized_force(q, wrench)
    assert np.linalg.norm(wrench[:3]) > 1.0
    np.testing.assert_allclose(
        generalized, ROBOT6.generalized_force(q, np.r_[rotation @ wrench[:3], rotation @ wrench[3:]]), atol=1e-9
    )
    # the wrench in E is the cutting model's at the planned spindle angle θ = Ωt
    np.testing.assert_allclose(
        wrench[[0, 1, 2, 5]], tool_forces_at(setup.tool, setup.coefficients, setup.cut, setup.spindle_speed * 0.01)
    )
    # outside the cutting interval: no load
    assert not np.any(load.generalized_force(q, load.tool_wrenches(1.5)[0]))


def test_bad_torque_and_settings_are_rejected():
    plant = Plant(ROBOT6, PlantSettings())
    with pytest.raises(ValueError, match="6 finite values"):
        plant.step(np.r_[np.zeros(5), np.nan])
    with pytest.raises(ValueError, match="6 finite values"):
        plant.step(np.zeros(8))
    with pytest.raises(ValueError, match="substeps"):
        PlantSettings(substeps=0)
    with pytest.raises(ValueError, match="torque_limit must have 6"):
        Plant(ROBOT6, PlantSettings(torque_limit=(1.0, 2.0)))


def test_the_wrench_tape_equals_the_wrench_at_each_substep_time_one_at_a_time():
    """Plant reads W_E from a tape computed TAPE_STEPS periods at a time: every substep's wrench is the one-time
    evaluation at Plant.step's own substep times, bit for bit, across tape refills, feed and spindle pieces, a turning
    heading and seeded noise; a feed hold gives zero without touching the tape."""
    setup = seed004_setup()
    omega = setup.spindle_speed
    schedule = CuttingSchedule(
        ((0.0, 0.0, omega), (0.05, 1.0, 1.5 * omega)),
        ((0.0, 0.03), (0.04, 1.0)),
        ((0.0, 0.002), (0.07, 0.004)),
        ((0.0, 0.0), (0.2, 1.0)),
    )
    load = CuttingLoad(ROBOT6, CuttingSetup(setup.tool, setup.coefficients, setup.cut, schedule))
    settings = PlantSettings(control_rate=1000.0, substeps=3)
    plant = Plant(ROBOT6, settings, load, Disturbance(scale=1.5, noise_fraction=0.5, seed=4, noise_period=2e-3))
    state = plant.reset(ROBOT6.home, np.zeros(6))
    h = settings.period / settings.substeps
    for k in range(1, 2 * TAPE_STEPS + 10):
        times = [state.t + sub * h for sub in range(1, settings.substeps)] + [k * settings.period_ns / 1e9]
        want = np.array([plant.disturbance.apply(load.tool_wrenches(t)[0], t) for t in times])
        np.testing.assert_array_equal(plant._substep_wrenches(k), want)
        state = plant.step(ROBOT6.gravity(state.q))
        np.testing.assert_array_equal(state.tool_wrench, want[-1])
    assert np.abs(state.tool_wrench).max() > 0  # cutting at the end
    plant.feed_hold = True
    assert not plant._substep_wrenches(state.step + 1).any()
    assert not plant.step(ROBOT6.gravity(state.q)).tool_wrench.any()
