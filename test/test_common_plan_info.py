"""The typed /millbot/plan_info: round trips, the planner's bytes, the documented keys and named bad input."""

import dataclasses
import json
import re
from pathlib import Path

import pytest
import yaml

from millbot_common.parameters import validate
from millbot_common.plan_info import PlanInfo
from millbot_dynamics import load_robot
from millbot_planner.planner_config import PLANNER_SCHEMA
from millbot_planner.planning import plan_run

ROOT = Path(__file__).resolve().parents[1]


PLANS = {
    "default": {"duration": 1.0},  # the default raster (approach from 10 mm: no cut within 1 s)
    "arc, fixed heading, in the cut": {
        "duration": 1.0,
        "toolpath.source": "arc",
        "toolpath.approach_mm": 0.0,
        "redundancy.tool_spin": "fixed",
    },
}


@pytest.fixture(scope="module")
def plans() -> dict[str, PlanInfo]:
    """The plan_info of two short robot8 runs."""
    return {
        name: plan_run(load_robot("robot8"), validate(PLANNER_SCHEMA, {"robot": "robot8", **values}, "test")).info
        for name, values in PLANS.items()
    }


@pytest.fixture(scope="module")
def info(plans) -> PlanInfo:
    """The plan_info whose lists all have entries."""
    info = plans["arc, fixed heading, in the cut"]
    assert info.spindle_law and info.cutting_intervals and info.feed_mm_s and info.feed_heading
    return info


def test_from_yaml_of_to_yaml_is_the_same_plan_info(plans):
    for name, info in plans.items():
        assert PlanInfo.from_yaml(info.to_yaml()) == info, name
        assert PlanInfo.from_mapping(info.to_mapping()) == info, name
        text = info.to_yaml()
        assert PlanInfo.from_yaml(text).to_yaml() == text, name


def test_to_yaml_is_the_bytes_of_safe_dump_of_the_plain_dict(plans):
    """What the planner published when plan_info was a dict: yaml.safe_dump of lists, floats and ints."""
    for name, info in plans.items():
        plain = json.loads(json.dumps(dataclasses.asdict(info)))  # tuples → lists, field order, floats exact
        assert info.to_yaml() == yaml.safe_dump(plain), name
        assert info.to_mapping() == plain and list(info.to_mapping()) == sorted(plain), name
        assert "&id" not in info.to_yaml(), name  # no YAML anchors: every list is its own object


def test_the_fields_are_the_documented_keys_in_their_order():
    row = next(
        line for line in (ROOT / "docs" / "ARCHITECTURE.md").read_text().splitlines() if "`/millbot/plan_info`" in line
    )
    keys, previous = row.strip().strip("|").split("|")[-1], None
    while keys != previous:  # drop the explanations: (…), […] and the half-open [t0, t1)
        previous, keys = keys, re.sub(r"\([^()]*\)|\[[^\[\]]*[\])]", "", keys)
    assert [key.split()[0] for key in keys.split(",")] == [field.name for field in dataclasses.fields(PlanInfo)]


def test_integers_are_numbers_where_a_number_is_expected(info):
    decoded = PlanInfo.from_mapping({**info.to_mapping(), "duration": 1, "spindle_law": [[0, 0, 500]]})
    assert decoded.duration == 1.0 and type(decoded.duration) is float
    assert decoded.spindle_law == ((0.0, 0.0, 500.0),) and all(type(v) is float for v in decoded.spindle_law[0])


BAD = {
    "missing key": ({"spindle_law": None}, r"/millbot/plan_info has no 'spindle_law'"),
    "unknown key": ({"spindle_direction": "cw"}, r"/millbot/plan_info has unknown key\(s\) 'spindle_direction'"),
    "string for a number": ({"duration": "1 s"}, r"/millbot/plan_info: 'duration' must be a number, got '1 s'"),
    "float for an integer": ({"samples": 9.5}, r"/millbot/plan_info: 'samples' must be an integer, got 9.5"),
    "bool for an integer": ({"trajectory_chunks": True}, r"'trajectory_chunks' must be an integer, got True"),
    "number for a string": ({"robot": 8}, r"/millbot/plan_info: 'robot' must be a string, got 8"),
    "scalar for a list": ({"cutting_intervals": 0.5}, r"'cutting_intervals' must be \[\[number, number\], …\]"),
    "short row": ({"spindle_law": [[0.0, 0.0]]}, r"'spindle_law'\[0\] must be \[number, number, number\]"),
    "long row": ({"feed_mm_s": [[0.0, 1.0, 2.0]]}, r"'feed_mm_s'\[0\] must be \[number, number\], got \[0.0, 1"),
    "bad entry": ({"feed_heading": [[0.0, "x"]]}, r"/millbot/plan_info: 'feed_heading'\[0\]\[1\] must be a number"),
    "bad name": ({"joint_names": ["joint_1", None]}, r"/millbot/plan_info: 'joint_names'\[1\] must be a string"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_input_names_the_key(info, case):
    changes, message = BAD[case]
    mapping = {k: v for k, v in {**info.to_mapping(), **changes}.items() if v is not None}
    with pytest.raises(ValueError, match=message):
        PlanInfo.from_mapping(mapping)
    with pytest.raises(ValueError, match=message):
        PlanInfo.from_yaml(yaml.safe_dump(mapping))


def test_text_that_is_no_plan_info_mapping_is_refused():
    with pytest.raises(ValueError, match="/millbot/plan_info is not valid YAML"):
        PlanInfo.from_yaml("robot: [robot8")
    with pytest.raises(ValueError, match="/millbot/plan_info must be a mapping, got list"):
        PlanInfo.from_yaml("- robot8\n")
    with pytest.raises(ValueError, match="/millbot/plan_info must be a mapping, got NoneType"):
        PlanInfo.from_yaml("")
