"""plan_info's spindle law and chip load (G-code S and F words) and the cutting schedule the plant builds from them."""

import dataclasses
import math

import numpy as np
import pytest

from millbot_common.parameters import validate
from millbot_common.plan_info import PlanInfo
from millbot_cutting import cutting_wrench
from millbot_dynamics import load_robot
from millbot_dynamics.cutting_load import CuttingLoad, CuttingSchedule
from millbot_dynamics.plant_config import CUTTING_SCHEMA, cutting_setup
from millbot_planner.planner_config import PLANNER_SCHEMA
from millbot_planner.planning import plan_run

PROGRAM = """(two feeds, two spindle speeds)
G21 G90 G17
G54
S4000 M3
G0 X-20 Y-20 Z5
G1 Z-0.2 F800
G1 X0
G1 X20 F400
S2000
G1 Y20
M5
G0 Z5
M30
"""


# the built-in interpreter: the program's path starts cutting at t = 0 (LinuxCNC's starts at the machine home); the
# seed's tool frame (x_E on the feed: the wrench needs no turn by a feed heading ψ)
BUILTIN = {"toolpath.source": "gcode", "toolpath.interpreter": "builtin", "redundancy.tool_spin": "tangent"}


@pytest.fixture(scope="module")
def planned(tmp_path_factory):
    path = tmp_path_factory.mktemp("gcode") / "two_speeds.ngc"
    path.write_text(PROGRAM)
    values = validate(PLANNER_SCHEMA, {**BUILTIN, "robot": "robot6", "toolpath.file": str(path), "flutes": 2}, "test")
    return plan_run(load_robot("robot6"), values)


def test_the_spindle_law_has_a_piece_per_s_word_and_reproduces_theta(planned):
    assert [piece[2] for piece in planned.info.spindle_law] == [4000.0, 2000.0, 0.0]  # S4000, S2000, M5
    schedule = CuttingSchedule.from_plan_info(planned.info)
    theta = np.array([schedule.spindle_angle(t) for t in planned.plan.t])
    np.testing.assert_allclose(theta, planned.plan.spindle_angle, rtol=0, atol=1e-9)
    rate = np.diff(theta) / np.diff(planned.plan.t)  # 2πn/60 of the block each sample belongs to
    assert rate[:100] == pytest.approx(4000 * 2 * math.pi / 60) and rate[-100:] == pytest.approx(0.0, abs=1e-9)


def test_the_chip_load_is_the_programmed_feed_per_tooth(planned):
    assert [v for _, v in planned.info.feed_mm_s] == pytest.approx([800 / 60, 400 / 60])  # F800, then F400 mm/min
    schedule = CuttingSchedule.from_plan_info(planned.info)
    robot = load_robot("robot6")
    values = validate(
        CUTTING_SCHEMA, {"cutting.enabled": True, "cutting.flutes": 2, "cutting.feed_per_tooth_mm": 0.3}, "test"
    )
    setup = cutting_setup(values, schedule)
    load = CuttingLoad(robot, setup)
    checked = set()
    for t in planned.plan.t[planned.plan.cutting][::211]:
        rpm = schedule.spindle_speed(float(t)) * 60 / (2 * math.pi)
        per_tooth = {(4000.0, 800): 0.1e-3, (4000.0, 400): 0.05e-3, (2000.0, 400): 0.1e-3}[
            (round(rpm, 6), round(schedule.feed_speed(float(t)) * 60e3))
        ]  # S_z = F / (S Z), Z = 2
        expected = cutting_wrench(
            setup.tool,
            setup.coefficients,
            dataclasses.replace(setup.cut, feed_per_tooth=per_tooth),
            schedule.spindle_angle(float(t)),
            True,
        )
        np.testing.assert_allclose(
            load.tool_wrenches(float(t))[0], expected, rtol=1e-12, atol=1e-9
        )  # not the params' 0.3 mm
        checked.add((round(rpm), per_tooth))
    assert checked == {(4000, 0.1e-3), (4000, 0.05e-3), (2000, 0.1e-3)}


def test_generator_paths_keep_the_cutting_data_feed_per_tooth():
    values = validate(
        PLANNER_SCHEMA,
        {"robot": "robot6", "duration": 1.0, "feed_per_tooth_mm": 0.1, "toolpath.approach_mm": 0.0},
        "test",
    )
    info = plan_run(load_robot("robot6"), values).info
    schedule = CuttingSchedule.from_plan_info(info)
    setup = cutting_setup(validate(CUTTING_SCHEMA, {"cutting.feed_per_tooth_mm": 0.3}, "test"), schedule)
    expected = cutting_wrench(
        setup.tool,
        setup.coefficients,
        dataclasses.replace(setup.cut, feed_per_tooth=0.1e-3),
        schedule.spindle_angle(0.5),
        True,
    )
    # v_f / (n Z) of the planner's v_f = n Z S_z gives S_z = 0.1 mm exactly (bit for bit), not the params' 0.3 mm
    np.testing.assert_array_equal(CuttingLoad(load_robot("robot6"), setup).tool_wrenches(0.5)[0], expected)


def test_a_cut_with_the_spindle_reversed_is_refused_only_when_the_plant_cuts(tmp_path):
    path = tmp_path / "m4.ngc"
    path.write_text(PROGRAM.replace("S4000 M3", "S4000 M4"))
    values = validate(PLANNER_SCHEMA, {**BUILTIN, "robot": "robot6", "toolpath.file": str(path)}, "test")
    planned = plan_run(load_robot("robot6"), values)  # plans
    info, rpm = planned.info, planned.plan.spindle_speed_rpm
    assert info.spindle_rpm == float(np.max(rpm)) == 0.0 and rpm.min() == -4000.0  # the largest: M4, then M5
    schedule = CuttingSchedule.from_plan_info(info)
    assert cutting_setup(validate(CUTTING_SCHEMA, {"cutting.enabled": False}, "test"), schedule) is None
    with pytest.raises(
        ValueError, match=r"the plan cuts from t = 0 s with the spindle reversed or stopped \(n = -4000 rpm"
    ):
        cutting_setup(validate(CUTTING_SCHEMA, {}, "test"), schedule)
    with pytest.raises(ValueError, match="spindle_law times must increase, entry 1 has t = 0 s after 0 s"):
        CuttingSchedule(((0.0, 0.0, 1.0), (0.0, 0.0, 1.0)))
    with pytest.raises(ValueError, match="/millbot/plan_info has no 'spindle_law'"):
        PlanInfo.from_mapping({k: v for k, v in info.to_mapping().items() if k != "spindle_law"})
