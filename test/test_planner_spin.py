"""The tool's turn about its axis (millbot_planner.spin): fixed heading frames, feed heading ψ, and its cutting load."""

import dataclasses

import numpy as np
import pytest

from millbot_common.parameters import validate
from millbot_cutting import tool_forces_at
from millbot_dynamics import load_robot
from millbot_dynamics.cutting_load import CuttingLoad, CuttingSchedule
from millbot_dynamics.plant_config import CUTTING_SCHEMA, cutting_setup
from millbot_planner.ik import PlanningError
from millbot_planner.planner_config import PLANNER_SCHEMA
from millbot_planner.planning import plan_run
from millbot_planner.spin import HEADING_TOLERANCE, heading_breakpoints

# the built-in interpreter: its path starts at the square's first point (LinuxCNC's at the machine home)
SQUARE = {"toolpath.source": "gcode", "toolpath.file": "square.ngc", "toolpath.interpreter": "builtin"}


def _plan(robot_name: str, spin: str, **values):
    values = validate(PLANNER_SCHEMA, {"robot": robot_name, "redundancy.tool_spin": spin, **SQUARE, **values}, "test")
    return plan_run(load_robot(robot_name), values)


@pytest.fixture(scope="module")
def square_runs():
    return _plan("robot6", "tangent", duration=14.0), _plan("robot6", "fixed")


def test_the_seed_frame_winds_the_wrist_up_and_the_error_says_what_to_do():
    with pytest.raises(
        PlanningError, match=r"joint limit violated at path sample \d+ .*joint_4.*redundancy.tool_spin: fixed"
    ):
        _plan("robot6", "tangent")


def test_fixed_heading_keeps_the_tool_axis_and_holds_x_on_the_heading(square_runs):
    tangent, fixed = square_runs
    count = len(tangent.plan.t)
    feed_frame, tool_frame = tangent.plan.rotation, fixed.plan.rotation[:count]
    np.testing.assert_allclose(tool_frame[:, :, 2], feed_frame[:, :, 2], atol=1e-12)  # same tool axis z_E
    # on the plane of square.ngc the tool does not turn at all: x_E = the first feed direction throughout
    np.testing.assert_allclose(
        fixed.plan.rotation, np.broadcast_to(fixed.plan.rotation[0], fixed.plan.rotation.shape), atol=1e-12
    )
    np.testing.assert_allclose(fixed.plan.angular_velocity, 0.0, atol=1e-12)
    # ψ turns x_E into the feed direction: x_F = cos ψ x_E + sin ψ y_E, and the square turns it by 3 × 90°
    psi = fixed.plan.feed_heading[:count, None]
    np.testing.assert_allclose(
        feed_frame[:, :, 0], np.cos(psi) * tool_frame[:, :, 0] + np.sin(psi) * tool_frame[:, :, 1], atol=1e-9
    )
    assert fixed.plan.feed_heading[-1] == pytest.approx(1.5 * np.pi, abs=1e-9)
    assert fixed.info.tool_spin == "fixed" and tangent.info.feed_heading == ()


def test_fixed_heading_rates_equal_finite_differences_on_a_curved_surface():
    """Raster over the default part (normal tilts): ω and ω̇ of the fixed-heading frame against central differences."""
    run = _plan("robot6", "fixed", **{"toolpath.source": "default", "duration": 4.0})
    plan, h = run.plan, float(run.plan.t[1] - run.plan.t[0])
    rotation = plan.rotation
    rate = (rotation[2:] - rotation[:-2]) / (2 * h)
    skew = rate @ np.swapaxes(rotation[1:-1], 1, 2)
    omega = 0.5 * np.stack(
        (skew[:, 2, 1] - skew[:, 1, 2], skew[:, 0, 2] - skew[:, 2, 0], skew[:, 1, 0] - skew[:, 0, 1]), axis=1
    )
    assert np.abs(plan.angular_velocity).max() > 1e-4  # the frame does turn (the normal tilts)
    np.testing.assert_allclose(omega, plan.angular_velocity[1:-1], atol=2e-6 * np.abs(plan.angular_velocity).max())
    alpha = (plan.angular_velocity[2:] - plan.angular_velocity[:-2]) / (2 * h)
    np.testing.assert_allclose(
        alpha, plan.angular_acceleration[1:-1], atol=2e-3 * np.abs(plan.angular_acceleration).max()
    )


def test_breakpoints_interpolate_psi_within_the_tolerance(square_runs):
    _, fixed = square_runs
    points = np.array(fixed.info.feed_heading)
    assert len(points) < len(fixed.plan.t) / 20  # compressed
    schedule = CuttingSchedule.from_plan_info(fixed.info)
    assert schedule.heading(float(points[0, 0])) == points[0, 1]
    interpolated = np.array([schedule.heading(t) for t in fixed.plan.t])
    assert np.abs(interpolated - fixed.plan.feed_heading).max() <= HEADING_TOLERANCE * (1 + 1e-9)
    assert heading_breakpoints(fixed.plan.t, np.zeros(len(fixed.plan.t))) == []
    with pytest.raises(ValueError, match="must increase"):
        CuttingSchedule(((0.0, 0.0, 1.0),), (), (), ((0.0, 0.0), (0.0, 1.0)))


def test_the_cutting_force_follows_the_feed_frame_of_the_actual_tool(square_runs):
    """Physical check, independent of spin.py's ψ: at each sample the feed frame F comes from the tangent-frame
    plan (x_F on the tangent), the tool frame E from FK of the fixed-heading plan; the spindle turns relative to
    E, so a tooth at θ from y_E is at θ + ψ from y_F, ψ = angle(x_E → x_F); the force the plant applies must be
    the seed model's in F at that angle (S_z = F800 / (S4000 · 4 flutes) = 0.05 mm)."""
    tangent, fixed = square_runs
    robot = load_robot("robot6")
    values = validate(CUTTING_SCHEMA, {"cutting.enabled": True}, "test")
    setup = cutting_setup(values, CuttingSchedule.from_plan_info(fixed.info))
    load = CuttingLoad(robot, setup)
    cut = dataclasses.replace(setup.cut, feed_per_tooth=0.05e-3)
    compared = 0
    for k in range(0, len(tangent.plan.t), 97):
        t = float(tangent.plan.t[k])
        if not setup.schedule.engaged(t):
            continue
        tool = robot.tool_pose_in_jig(fixed.trajectory.q[k])[:3, :3]
        x_feed = tangent.plan.rotation[k][:, 0]
        psi = np.arctan2(tool[:, 1] @ x_feed, tool[:, 0] @ x_feed)
        feed_frame = np.column_stack((x_feed, np.cross(tool[:, 2], x_feed), tool[:, 2]))
        expected = (
            feed_frame @ tool_forces_at(setup.tool, setup.coefficients, cut, setup.schedule.spindle_angle(t) + psi)[:3]
        )
        np.testing.assert_allclose(
            tool @ load.tool_wrenches(t)[0, :3], expected, atol=1e-3 * np.linalg.norm(expected) + 1e-9
        )
        compared += abs(psi) > 0.1  # after the first corner, E and F differ
    assert compared > 10


def test_the_whole_seed000_pocket_plans_on_the_eight_dof_robot():
    values = validate(
        PLANNER_SCHEMA, {"robot": "robot8", "toolpath.source": "pocket", "redundancy.tool_spin": "fixed"}, "test"
    )
    run = plan_run(load_robot("robot8"), values)
    assert run.info.duration > 400 and run.info.max_condition_number < 10
    assert np.ptp(run.plan.feed_heading) > 8 * np.pi  # more than four turns of the feed direction, none in the wrist


def test_pd1_predicts_the_turned_cutting_load_exactly_in_closed_loop():
    """In-process sim of PD1 on square.ngc with a fixed heading: the plant and the controller's Q̂ turn the
    wrench by the same ψ, so PD1 keeps tracking exactly through the corners (ψ from 0 to 3π/2)."""
    from millbot_bringup.scenario import load_scenario
    from millbot_bringup.simulation import simulate

    scenario = load_scenario(
        "seed000_pd1",
        {
            "duration": 12.0,
            "robot": "robot6",
            "controller": "id_pd_robot6.yaml",
            "toolpath": {"source": "gcode", "file": "square.ngc"},
            "planner": {"redundancy.tool_spin": "fixed"},
        },
    )
    result = simulate(scenario)
    t = result.stamps_ns / 1e9
    turned = result.tool_wrench[:, :3].any(axis=1) & (t > 5.0)
    assert turned.sum() > 1000 and np.linalg.norm(result.tool_wrench[turned, :2], axis=1).mean() > 100.0
    error = np.abs(result.q - result.q_desired)[t > 1.0].max()
    assert error < 2e-6, error  # ZOH error in the corners (5e-7 rad); a Q̂ without ψ would be off by ~1e-4 rad


def test_a_tool_axis_that_comes_near_the_fixed_heading_is_an_error_naming_the_sample(square_runs):
    from millbot_planner.spin import HeadingError, fix_tool_heading

    plan = square_runs[0].plan
    rotation = plan.rotation.copy()
    tilted = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])  # z along the start heading x_F(0)
    rotation[500:] = rotation[0] @ tilted
    with pytest.raises(
        HeadingError, match=r"fixed tool heading at path sample 500 \(t = 0.5000 s.*within 0.0° of the heading"
    ):
        fix_tool_heading(dataclasses.replace(plan, rotation=rotation))
