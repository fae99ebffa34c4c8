"""The planner from its parameters: default paths on both robots, a CSV path, a G-code file, the CLI."""

import subprocess
import sys

import numpy as np
import pytest

from millbot_common.parameters import validate
from millbot_dynamics import load_robot
from millbot_planner.planner_config import PLANNER_SCHEMA, load_toolpath
from millbot_planner.planning import plan_run
from millbot_planner.timelaw import CuttingData, TimeLawConfig, plan_time_law

CASES = {
    "default-robot6": ("robot6", {"toolpath.source": "default"}),
    "default-robot8": ("robot8", {"toolpath.source": "default", "toolpath.approach_mm": 0.0}),
    "csv-robot6": ("robot6", {"toolpath.source": "csv", "toolpath.file": "table1_example.csv"}),
    "gcode-robot8": ("robot8", {"toolpath.source": "gcode", "toolpath.file": "square.ngc"}),
}


@pytest.fixture(scope="module", params=sorted(CASES))
def planned(request):
    robot_name, values = CASES[request.param]
    values = validate(PLANNER_SCHEMA, {"robot": robot_name, "duration": 3.0, **values}, "test")
    robot = load_robot(robot_name)
    return request.param, robot, values, plan_run(robot, values)


def test_plans_reproduce_the_tool_pose_at_every_sample(planned):
    name, robot, _, run = planned
    for k in range(0, len(run.plan.t), 25):
        pose = robot.tool_pose_in_jig(run.trajectory.q[k])
        assert np.abs(pose[:3, 3] - run.plan.position[k]).max() < 1e-6, (name, k)
        angle = np.arccos(np.clip((np.trace(pose[:3, :3].T @ run.plan.rotation[k]) - 1) / 2, -1, 1))
        assert angle < 1e-6, (name, k)
    assert run.info.duration == pytest.approx(3.0) and run.info.max_condition_number < 1e3


def test_plan_info_names_the_spindle_law_and_the_cutting_intervals(planned):
    name, _, values, run = planned
    assert run.info.spindle_rpm > 0 and run.info.joint_names == tuple(run.trajectory.joint_names)
    period = 1.0 / run.info.control_rate
    for start, end in run.info.cutting_intervals:  # [start, end): end is the first sample that does not cut
        assert 0.0 <= start < end <= run.info.duration + period + 1e-12
        inside = (run.plan.t >= start) & (run.plan.t < end)
        assert run.plan.cutting[inside].all()
    assert (
        sum(((run.plan.t >= a) & (run.plan.t < b)).sum() for a, b in run.info.cutting_intervals)
        == run.plan.cutting.sum()
    )


def test_eight_dof_platform_moves(planned):
    name, robot, _, run = planned
    if robot.n_joints == 8:
        assert np.ptp(run.trajectory.q[:, 6:], axis=0).max() > 1e-3  # metres of platform travel


@pytest.mark.parametrize("robot_name", ["robot6", "robot8"])
def test_the_whole_default_path_plans_on_both_robots(robot_name):
    """The default source (raster over the default part) plans to its end: no limit, branch jump or singularity."""
    values = validate(PLANNER_SCHEMA, {"robot": robot_name}, "test")
    run = plan_run(load_robot(robot_name), values)
    assert run.info.duration > 300 and run.info.max_condition_number < 1e3
    assert run.plan.cutting.sum() > 0.9 * len(run.plan.t)


@pytest.mark.parametrize("source,file", [("csv", "table1_example.csv"), ("gcode", "arc.ngc")])
def test_a_whole_csv_path_and_a_whole_gcode_file_plan(source, file):
    values = validate(PLANNER_SCHEMA, {"robot": "robot8", "toolpath.source": source, "toolpath.file": file}, "test")
    run = plan_run(load_robot("robot8"), values)
    assert run.info.duration > 10 and run.info.max_condition_number < 1e3


def test_prefix_planning_equals_planning_the_whole_path():
    """Only the reachable prefix of the path is time-lawed for a short duration; the samples agree to 1e-12."""
    values = validate(
        PLANNER_SCHEMA,
        {"robot": "robot6", "duration": 2.0, "spindle_rpm": 498.155, "flutes": 4, "toolpath.approach_mm": 0.0},
        "test",
    )
    short = plan_run(load_robot("robot6"), values)
    full = plan_time_law(load_toolpath(values), TimeLawConfig(cutting=CuttingData(498.155, 4, 1e-4)))
    count = len(short.plan.t)
    np.testing.assert_allclose(short.plan.position, full.position[:count], rtol=0, atol=1e-12)  # m
    np.testing.assert_allclose(short.plan.velocity, full.velocity[:count], rtol=0, atol=1e-12)  # m/s


def test_millbot_plan_cli_writes_trajectory_and_figure(tmp_path):
    """The whole G-code square, with the tool at a fixed heading (the seed's tangent frame winds the wrist up)."""
    out = tmp_path / "square.csv"
    done = subprocess.run(
        [
            sys.executable,
            "-m",
            "millbot_bringup.cli",
            "plan",
            "square.ngc",
            "--robot",
            "robot6",
            "--tool-spin",
            "fixed",
            "-o",
            str(out),
            "--plot",
        ],
        capture_output=True,
        text=True,
    )
    assert done.returncode == 0, done.stderr
    table = np.loadtxt(out, delimiter=",", skiprows=1)
    assert table.shape[1] == 1 + 3 * 6 and table[-1, 0] > 19.0
    assert out.with_suffix(".png").stat().st_size > 10_000


def test_millbot_plan_cli_reports_a_bad_file(tmp_path):
    bad = tmp_path / "bad.ngc"
    bad.write_text("G21 G90\nG1 X10 Y0\nM30\n")
    done = subprocess.run(
        [sys.executable, "-m", "millbot_bringup.cli", "plan", str(bad), "-o", str(tmp_path / "t.npz")],
        capture_output=True,
        text=True,
    )
    assert done.returncode == 2 and "bad.ngc:2: Cannot do g1 with zero feed rate" in done.stderr
    assert not (tmp_path / "t.npz").exists()


def test_a_plan_longer_than_max_waypoints_is_refused_before_it_is_sampled():
    """A plan made whole takes about 1 KB a waypoint: LinuxCNC's stellabee1.ngc would be 103,751,817 waypoints (28.8 h,
    ~99 GiB)."""
    values = validate(PLANNER_SCHEMA, {"robot": "robot6", "max_waypoints": 5000}, "test")
    pattern = r"generator:raster: the plan has [\d,]+ waypoints \(\d+ s of motion at 1000 Hz\), more than max_waypoints"
    with pytest.raises(ValueError, match=pattern):
        plan_run(load_robot("robot6"), values)
    assert len(plan_run(load_robot("robot6"), {**values, "duration": 4.0}).trajectory.t) == 4001  # a part of it
