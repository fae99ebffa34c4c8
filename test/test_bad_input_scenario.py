"""Bad scenarios through `millbot run` and `millbot sim`, bad parameter files through the nodes themselves.

A scenario with an unknown key, a wrong type, a wrong array length, a negative gain or an unknown controller
type is refused before anything starts: exit 2, one message naming the scenario file and the key or
parameter, no output directory (so no bag that could pass for a run). A params file with the same kinds of
error, given to the controller (or plant) node with --ros-args --params-file, stops the node at start with
exit 2 and a message naming the node and the parameter (and the file line, where the file is the source).
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest
import yaml

from millbot_bringup.cli import main as millbot
from millbot_bringup.runner import node_command, write_params_file
from millbot_graph import write_scenario
from rosproc import RosGraph, unique_domain_id

ROOT = Path(__file__).resolve().parents[1]

SCENARIOS = {  # name: (scenario keys replaced, expected message after '<file>: ' / '<file> (node …): ')
    "unknown_key": ({"colour": "red"}, r"key 'scenario\.colour': unknown key"),
    "unknown_plant_key": ({"plant": {"colour": 1}}, r"\(node plant\): unknown parameter\(s\) \['colour'\]"),
    "wrong_type": ({"duration": "long"}, r"\(node planner\): parameter 'duration' must be a finite number, got 'long'"),
    "wrong_type_plant": (
        {"plant": {"command_timeout": "fast"}},
        r"\(node plant\): parameter 'command_timeout' must be a finite number",
    ),
    "wrong_array_length": (
        {"initial_deviation": {"joint": [0.01, 0.02]}},
        r"\(node plant\): parameter 'initial_deviation_joint' expected 8 values \(one per joint\), got 2",
    ),
    "wrong_gain_array_length": (
        {"controller_overrides": {"controller.e_range": [0.001, 0.002, 0.003]}},
        r"scenario\.controller_overrides on fuzzy\.yaml: parameter 'controller\.e_range' expected 8 values",
    ),
    "negative_gain": (
        {"controller": "pd1.yaml", "controller_overrides": {"controller.kp": [-1.0] * 8}},
        r"scenario\.controller_overrides on pd1\.yaml: parameter 'controller\.kp' every value must be positive",
    ),
    "unknown_controller_type": (
        {"controller_overrides": {"controller.type": "bangbang"}},
        r"parameter 'controller\.type' unknown value 'bangbang'",
    ),
    "missing_controller_file": ({"controller": "nonexistent.yaml"}, r"nonexistent\.yaml"),
    "plan_rate_zero": (
        {"plan_rate": 0.0},
        r"\(node planner\): parameter 'plan_rate' must be positive and finite, got 0\.0",
    ),
    "plan_rate_above_control_rate": (
        {"plan_rate": 2000.0},
        r"key 'scenario\.plan_rate': parameter 'plan_rate' \(2000 Hz\) must not exceed "
        r"control_rate \(1000 Hz\)",
    ),
    "plan_rate_not_whole_ns": (
        {"control_rate": 16000.0, "plan_rate": 3000.0},
        r"key 'scenario\.plan_rate': parameter 'plan_rate' \(3000 Hz\) must give a whole number "
        r"of nanoseconds per waypoint, got 333333\.3333 ns",
    ),
}


@pytest.mark.parametrize("command", ["run", "sim"])
@pytest.mark.parametrize("case", sorted(SCENARIOS))
def test_a_bad_scenario_is_refused_before_anything_starts(
    tmp_path: Path, capsys, monkeypatch, case: str, command: str
) -> None:
    changes, pattern = SCENARIOS[case]
    # should a case ever get past validation, its nodes stay on loopback in a domain of their own
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    monkeypatch.setenv("ROS_DOMAIN_ID", str(unique_domain_id()))
    scenario = write_scenario(tmp_path / f"{case}.yaml", **changes)
    out = tmp_path / "out"
    assert (
        millbot(
            [command, str(scenario), "-o", str(out), "--quiet"]
            if command == "run"
            else [command, str(scenario), "-o", str(out)]
        )
        == 2
    )
    error = capsys.readouterr().err
    assert error.startswith(f"millbot {command}: error: ") and error.count("\n") == 1, error
    assert re.search(pattern, error), error
    assert case == "missing_controller_file" or f"{case}.yaml" in error  # names the scenario file
    assert not out.exists()


def test_the_unmodified_scenario_simulates(tmp_path: Path) -> None:
    """The base the cases are derived from is fine (each case fails for its own defect)."""
    assert (
        millbot(["sim", str(write_scenario(tmp_path / "base.yaml", duration=0.01)), "-o", str(tmp_path / "out")]) == 0
    )


BAD_PARAMETER_FILES = {  # node, parameters (besides the good fuzzy.yaml ones), expected message
    "unknown_type": (
        "controller",
        {"controller.type": "bangbang"},
        r"controller\.yaml:\d+: parameter 'controller\.type' unknown value 'bangbang'",
    ),
    "wrong_length": (
        "controller",
        {"controller.e_range": [0.001, 0.001]},
        r"parameter 'controller\.e_range' expected 8 values",
    ),
    "negative_gain": (
        "controller",
        {
            "controller.type": "id_pd",
            "controller.kp": [-1.0] * 8,
            "controller.kv": [300.0] * 8,
            "controller.cutting_coefficients": "case1",
            "controller.e_range": None,
            "controller.de_range": None,
            "controller.u_range": None,
            "controller.u_scale": None,
        },
        r"parameter 'controller\.kp' every value must be positive",
    ),
    "missing_domain": ("controller", {"controller.u_range": None}, r"controller\.u_range"),
    "unknown_parameter": ("controller", {"controller.gain_schedule": 1.0}, r"controller\.gain_schedule"),
    "unknown_joint": (
        "controller",
        {"controller.u_range": None} | {f"controller.u_range.joint_{i}": 1000.0 for i in range(1, 9)},
        r"controller\.yaml:\d+: parameter 'controller\.u_range' unknown joint 'joint_7'",
    ),
    "plant_wrong_length": (
        "plant",
        {"initial_deviation_joint": [0.1, 0.2, 0.3]},
        r"node 'plant': \S+/plant\.yaml:\d+: parameter 'initial_deviation_joint' expected 8 values \(one per joint\), "
        r"got 3",
    ),
    "plant_unknown_joint": (
        "plant",
        {f"torque_limit.joint_{i}": 1000.0 for i in range(1, 9)},
        r"node 'plant': \S+/plant\.yaml:\d+: parameter 'torque_limit' unknown joint 'joint_7' "
        r"\(torque_limit\.joint_7\)",
    ),
}


def test_nodes_stop_at_start_on_a_bad_parameter_file(ros_graph: RosGraph, tmp_path: Path) -> None:
    good = yaml.safe_load((ROOT / "config" / "controllers" / "fuzzy.yaml").read_text())["controller"]["ros__parameters"]
    started = {}
    for case, (node, changes, _) in BAD_PARAMETER_FILES.items():
        base = {**good, "robot": "robot8"} if node == "controller" else {"robot": "robot8"}
        values = {k: v for k, v in {**base, **changes}.items() if v is not None}
        params = write_params_file(tmp_path / case / f"{node}.yaml", node, values)
        started[case] = ros_graph.start(case, node_command(node, params))
    for case, process in started.items():
        code = process.wait(timeout=180)  # all started at once on 2 cores
        output = process.output()
        assert code == 2, f"{case}: exit {code}\n{output}"
        assert re.search(BAD_PARAMETER_FILES[case][2], output), f"{case}:\n{output}"
        assert "[ERROR]" in output and "Traceback" not in output, f"{case}:\n{output}"


def test_a_plan_chunk_after_a_gap_stops_the_controller_naming_it(ros_graph: RosGraph, tmp_path: Path) -> None:
    """The planner's chunks must continue each other: a missing chunk is a named controller error (exit 1), not a
    jump."""
    good = yaml.safe_load((ROOT / "config" / "controllers" / "fuzzy.yaml").read_text())["controller"]["ros__parameters"]
    params = write_params_file(tmp_path / "controller.yaml", "controller", {**good, "robot": "robot8"})
    controller = ros_graph.start("controller", node_command("controller", params))
    planner = ros_graph.python("bad_chunks", str(ROOT / "test" / "ros_probe.py"), "bad-chunks")
    planner.wait_for(r'"published": 2', timeout=60)
    code = controller.wait(timeout=60)
    output = controller.output()
    assert code == 1, output
    assert (
        "/millbot/trajectory: plan chunk 1 starts at t = 0.006000000 s but the plan received so far ends at "
        "t = 0.003000000 s: a gap; exiting"
    ) in output, output
    assert "Traceback" not in output, output
