"""The plant's per-joint arrays (torque_limit, initial_deviation_joint): as lists or by joint name, and "none"."""

import json
from pathlib import Path

import numpy as np
import pytest
import yaml

from millbot_bringup.runner import write_node_params
from millbot_bringup.scenario import load_scenario
from millbot_common.parameters import ParameterError, Source, read_parameters_file
from millbot_dynamics.description import load_description
from millbot_dynamics.plant_config import initial_deviation, plant_parameters, plant_settings
from millbot_dynamics.plant_node import SCHEMA
from millbot_graph import write_scenario

SCENARIOS = Path(__file__).resolve().parents[1] / "config" / "scenarios"
PER_JOINT = ("torque_limit", "initial_deviation_joint")
ROBOT8 = load_description("robot8").joint_names


def read(path: Path) -> dict:
    """The validated plant parameters of a params file, as the plant node reads them (errors with file lines)."""
    values, lines = read_parameters_file(path, "plant")
    return plant_parameters(values, Source(str(path), lines), SCHEMA)


def write(path: Path, parameters: dict) -> Path:
    """A plant params file, one parameter a line from line 3 on (nested maps flow style, on their key's line)."""
    text = "".join(f"    {key}: {json.dumps(value)}\n" for key, value in parameters.items())
    path.write_text("plant:\n  ros__parameters:\n" + text)
    return path


def by_joint_name(parameters: dict, joints: tuple[str, ...], nested: bool) -> dict:
    """``parameters`` with every set per-joint array given by joint name: dotted keys or one nested map each."""
    result = {}
    for key, value in parameters.items():
        if key in PER_JOINT and value not in ([0.0], []):
            by_name = dict(zip(joints, value, strict=True))
            result |= {key: by_name} if nested else {f"{key}.{joint}": v for joint, v in by_name.items()}
        else:
            result[key] = value
    return result


def assert_same_plant(a: dict, b: dict) -> None:
    assert a == b
    assert plant_settings(a) == plant_settings(b)
    for x, y in zip(initial_deviation(a), initial_deviation(b), strict=True):
        np.testing.assert_array_equal(x, y)


@pytest.mark.parametrize("nested", [False, True], ids=["dotted", "nested"])
@pytest.mark.parametrize("name", sorted(p.stem for p in SCENARIOS.glob("*.yaml")))
def test_a_shipped_params_file_by_joint_name_gives_the_plant_config_of_the_lists(tmp_path, name, nested):
    """The plant.yaml `millbot run` writes for each shipped scenario, with a torque limit, rewritten by name."""
    path = write_node_params(load_scenario(name), tmp_path)["plant"]
    listed = yaml.safe_load(path.read_text())["plant"]["ros__parameters"]
    joints = load_description(listed["robot"]).joint_names
    listed["torque_limit"] = [1000.0 + 100.0 * i for i in range(len(joints))]
    named = write(tmp_path / "named.yaml", by_joint_name(listed, joints, nested))
    assert "torque_limit: [" not in named.read_text()  # the file really is by name
    if name == "seed004_id_pd":
        assert "initial_deviation_joint: [" not in named.read_text()
    by_list = read(write(tmp_path / "listed.yaml", listed))
    assert_same_plant(read(named), by_list)
    assert plant_settings(by_list).torque_limit == tuple(listed["torque_limit"])


def test_the_scenario_takes_the_arrays_by_joint_name_too(tmp_path):
    """initial_deviation.joint and plant.torque_limit by name (nested or dotted, also --set) = the lists."""
    deviation, limit = [0.01, 0.02, 0.0, 0.0, 0.0, 0.0, 0.003, 0.0], [5000.0] * 6 + [800.0, 900.0]
    listed = load_scenario(
        str(
            write_scenario(
                tmp_path / "listed.yaml", initial_deviation={"joint": deviation}, plant={"torque_limit": limit}
            )
        )
    )
    named = load_scenario(
        str(
            write_scenario(
                tmp_path / "named.yaml",
                initial_deviation={"joint": dict(zip(ROBOT8, deviation))},
                plant={f"torque_limit.{joint}": v for joint, v in zip(ROBOT8, limit)},
            )
        ),
        settings=["plant.torque_limit.platform_x_d=900"],
    )
    assert_same_plant(named.node_parameters["plant"], listed.node_parameters["plant"])
    assert listed.node_parameters["plant"]["initial_deviation_joint"] == deviation


@pytest.mark.parametrize("unset", [None, [0.0], [0], []], ids=["absent", "[0.0]", "[0]", "[]"])
def test_none_is_the_parameter_absent_or_its_default_or_empty(tmp_path, unset):
    values = {"robot": "robot6"} | ({} if unset is None else dict.fromkeys(PER_JOINT, unset))
    checked = plant_parameters(values, "test")
    assert [checked[key] for key in PER_JOINT] == [[0.0] if unset is None else [float(v) for v in unset]] * 2
    assert plant_settings(checked).torque_limit is None and initial_deviation(checked) == (None, None)


NAMED = {"robot": "robot8"} | {f"torque_limit.{joint}": 1000.0 for joint in ROBOT8}
# line 3: robot, 4-11: torque_limit by joint (joint_1 … platform_x_d), 12: the change


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (
            {"torque_limit.joint_7": 1.0},
            r"f\.yaml:12: parameter 'torque_limit' unknown joint 'joint_7' \(torque_limit\.joint_7\); "
            r"the joints: \['joint_1', .*'platform_x_d'\]$",
        ),
        ({"torque_limit.platform_y_b": None}, r"f\.yaml:4: parameter 'torque_limit' missing joint 'platform_y_b'"),
        ({"robot": "robot6"}, r"f\.yaml:10: parameter 'torque_limit' unknown joint 'platform_y_b'"),
        (
            {"torque_limit": [0.0]},
            r"f\.yaml:12: parameter 'torque_limit' give it as a list or by joint name, not both",
        ),
        (
            {"torque_limit.joint_3": 0.0},
            r"f\.yaml:6: parameter 'torque_limit' every value must be positive and finite; joint index 2 \(joint_3\)",
        ),
        (
            {"torque_limit.joint_2": "high"},
            r"f\.yaml:5: parameter 'torque_limit' expected a list of numbers, got 'high'",
        ),
        (
            {"initial_deviation_joint": {"joint_1": 0.1}},
            r"f\.yaml:12: parameter 'initial_deviation_joint' missing joint 'joint_2'",
        ),
        (
            {"initial_deviation_joint": [0.1, 0.2]},
            r"f\.yaml:12: parameter 'initial_deviation_joint' expected 8 values \(one per joint\), got 2$",
        ),
        (
            {"initial_deviation_tool_mm": [1.0, 2.0]},
            r"f\.yaml:12: parameter 'initial_deviation_tool_mm' must have 3 entries, got 2$",
        ),
        ({"torque_limit.joint_1.x": 1.0}, r"f\.yaml:12: unknown parameter\(s\) \['torque_limit\.joint_1\.x'\]"),
        ({"robot": "robot9"}, r"f\.yaml:3: parameter 'robot' robot description 'robot9' not found"),
    ],
)
def test_bad_per_joint_entries_name_the_parameter_joint_file_and_line(tmp_path, change, message):
    parameters = {key: value for key, value in (NAMED | change).items() if value is not None}
    path = write(tmp_path / "f.yaml", parameters)
    with pytest.raises(ParameterError, match=message):
        read(path)
