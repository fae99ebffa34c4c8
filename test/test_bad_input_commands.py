"""Bad commands on the wire, published to a running plant by a test process (ros_probe.py) acting as controller.

For the state of step 0 the probe sends bytes that are no JointState (ignored with a warning naming the topic),
then a command with 7 efforts for 8 joints, one with a NaN, one with an
inf and one stamped for a later step. Each is rejected with a counted warning that says what was wrong;
the live /millbot/plant_status reports the four rejections while the plant keeps waiting for a valid
answer; then the proper answer starts the run. A repeated answer for the finished step 0 is ignored (not
counted: a duplicate answer to a re-sent state is normal), and after its third answer the probe answers
the previous state again: in lockstep that is the same harmless duplicate, in realtime a command older
than the one in use (out of order), rejected and counted. The run finishes with the counters.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from millbot_graph import params_files, start_nodes, write_scenario
from rosproc import RosGraph

HERE = Path(__file__).resolve().parent
SCENARIOS = {
    "lockstep": {"duration": 0.01},  # 10 steps of 1 ms
    "realtime": {"duration": 0.3, "control_rate": 100.0, "plant": {"command_timeout": 0.05}},
}


@pytest.mark.parametrize("mode", sorted(SCENARIOS))
def test_plant_rejects_and_counts_bad_commands_and_keeps_going(ros_graph: RosGraph, tmp_path: Path, mode: str) -> None:
    scenario = write_scenario(tmp_path / "commands.yaml", mode=mode, **SCENARIOS[mode])
    files = params_files(scenario, tmp_path / "run", {"plant": {"wait_for_recorders": 0}})
    nodes = start_nodes(ros_graph, files, names=("plant", "planner"))
    probe = ros_graph.python("probe", str(HERE / "ros_probe.py"), "bad-commands", "--out-of-order-at", "3")
    assert probe.wait(timeout=90) == 0, probe.output() + nodes["plant"].output()
    lines = [json.loads(line) for line in probe.output().splitlines() if line.startswith("{")]
    during = next(line["status"] for line in lines if "status" in line)
    final = next(line for line in lines if "final" in line)
    assert during["state"] == "running" and during["step"] == 0 and during["rejected_commands"] == 4
    rejected = 4 if mode == "lockstep" else 5
    steps = 10 if mode == "lockstep" else 30
    assert final["final"]["state"] == "finished" and final["final"]["step"] == steps and final["states"] == steps + 1
    assert final["final"]["rejected_commands"] == rejected, final
    if mode == "lockstep":
        assert final["answered"] == 11 and final["final"]["timeouts"] == 0  # states 0..10, each answered once
    log = nodes["plant"].output()
    problems = [
        "7 efforts, expected 8",
        "non-finite effort",
        "non-finite effort",
        "stamp 0.005000 s does not answer the state at 0.000000 s",
    ]
    if mode == "realtime":
        problems.append("stamp 0.010000 s is older than the command in use (0.020000 s)")
    for number, problem in enumerate(problems, start=1):
        assert f"rejected command ({number} so far): {problem}" in log, log
    assert f"rejected command ({rejected + 1} so far)" not in log
    assert "ignored a malformed /millbot/command message: message ends at byte 8 inside field " in log, log
