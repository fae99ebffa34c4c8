"""plan_info's spindle law and chip load (G-code S and F words) and the cutting schedule the plant builds from them."""
import dataclasses
import math

import numpy as np
import pytest

from millbot_cutting import cutting_wrench
from millbot_dynamics import load_robot
from millbot_dynamics.cutting_load import CuttingLoad, CuttingSchedule
from millbot_dynamics.parameters import validate
from millbot_dynamics.plant_config import CUTTING_SCHEMA, cutting_setup
from millbot_planner.planner_config import PLANNER_SCHEMA, plan_run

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


@pytest.fixture(scope="module")
def planned(tmp_path_factory):
    path = tmp_path_factory.mktemp("gcode") / "two_speeds.ngc"
    path.write_text(PROGRAM)
    values = validate(PLANNER_SCHEMA, {"robot": "robot6", "toolpath.source": "gcode", "toolpath.file": str(path),
                                       "flutes": 2}, "test")
    return plan_run(load_robot("robot6"), values)


def test_the_spindle_law_has_a_piece_per_s_word_and_reproduces_theta(planned):
    assert [piece[2] for piece in planned.info["spindle_law"]] == [4000.0, 2000.0, 0.0]  # S4000, S2000, M5
    schedule = CuttingSchedule.from_plan_info(planned.info)
    theta = np.array([schedule.spindle_angle(t) for t in planned.plan.t])
    np.testing.assert_allclose(theta, planned.plan.spindle_angle, rtol=0, atol=1e-9)
    rate = np.diff(theta) / np.diff(planned.plan.t)  # 2πn/60 of the block each sample belongs to
    assert rate[:100] == pytest.approx(4000 * 2 * math.pi / 60) and rate[-100:] == pytest.approx(0.0, abs=1e-9)


def test_the_chip_load_is_the_programmed_feed_per_tooth(planned):
    # S_z = F / (S Z): 800 / (4000·2), 400 / (4000·2), 400 / (2000·2) mm
    assert [s for _, s in planned.info["chip_load_mm"]] == [0.1, 0.05, 0.1]
    schedule = CuttingSchedule.from_plan_info(planned.info)
    robot = load_robot("robot6")
    values = validate(CUTTING_SCHEMA, {"cutting.enabled": True, "cutting.feed_per_tooth_mm": 0.3}, "test")
    setup = cutting_setup(values, schedule)
    load = CuttingLoad(robot, setup)
    checked = set()
    for t in planned.plan.t[planned.plan.cutting][::211]:
        per_tooth = schedule.feed_per_tooth(float(t))
        expected = cutting_wrench(setup.tool, setup.coefficients, dataclasses.replace(setup.cut, feed_per_tooth=per_tooth),
                                  schedule.spindle_angle(float(t)), True)
        np.testing.assert_array_equal(load.tool_wrench(float(t)), expected)  # not the params' 0.3 mm
        checked.add(round(per_tooth * 1e3, 9))
    assert checked == {0.1, 0.05}


def test_generator_paths_keep_the_cutting_data_feed_per_tooth():
    values = validate(PLANNER_SCHEMA, {"robot": "robot6", "duration": 1.0, "feed_per_tooth_mm": 0.1, "toolpath.approach_mm": 0.0}, "test")
    assert plan_run(load_robot("robot6"), values).info["chip_load_mm"] == [[0.0, 0.1]]


def test_a_cut_with_the_spindle_reversed_is_refused():
    with pytest.raises(ValueError, match=r"cuts at t = 1 s with spindle speed -1000 rpm; the cutting model needs M3"):
        CuttingSchedule(((0.0, 0.0, 100.0), (1.0, 100.0, -1000 * 2 * math.pi / 60)), ((0.5, 2.0),))
    with pytest.raises(ValueError, match="spindle_law times must increase"):
        CuttingSchedule(((0.0, 0.0, 1.0), (0.0, 0.0, 1.0)))
