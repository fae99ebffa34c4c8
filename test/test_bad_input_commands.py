"""Bad commands on the wire, published to a running lockstep plant by a test process (ros_probe.py).

For the state of step 0 the probe sends a command with 7 efforts for 8 joints, one with a NaN, one with an
inf and one stamped for a later step. Each is rejected with a counted warning that says what was wrong;
the live /millbot/plant_status reports the four rejections while the plant keeps waiting for a valid
answer; then the proper answer advances the plant, a repeated answer for the finished step 0 is ignored
(not counted: a duplicate answer to a re-sent state is normal), and the run finishes with the counters.
"""
from __future__ import annotations

import json
from pathlib import Path

from millbot_graph import params_files, start_nodes, write_scenario
from rosproc import RosGraph, ros_graph  # noqa: F401  (fixture)

HERE = Path(__file__).resolve().parent


def test_plant_rejects_and_counts_bad_commands_and_keeps_going(ros_graph: RosGraph, tmp_path: Path) -> None:
    scenario = write_scenario(tmp_path / "commands.yaml", duration=0.01)
    files = params_files(scenario, tmp_path / "run", {"plant": {"wait_for_recorders": 0}})
    nodes = start_nodes(ros_graph, files, names=("plant", "planner"))
    probe = ros_graph.python("probe", str(HERE / "ros_probe.py"), "bad-commands")
    assert probe.wait(timeout=90) == 0, probe.output() + nodes["plant"].output()
    lines = [json.loads(line) for line in probe.output().splitlines() if line.startswith("{")]
    during = next(line["status"] for line in lines if "status" in line)
    final = next(line for line in lines if "final" in line)
    assert during["state"] == "running" and during["step"] == 0 and during["rejected_commands"] == 4
    assert final["final"]["state"] == "finished" and final["final"]["step"] == 10 and final["answered"] == 11  # states 0..10
    assert final["final"]["rejected_commands"] == 4 and final["final"]["timeouts"] == 0 and final["states"] == 11
    log = nodes["plant"].output()
    for number, problem in ((1, "7 efforts, expected 8"), (2, "non-finite effort"), (3, "non-finite effort"),
                            (4, "stamp 0.005000 s does not answer the state at 0.000000 s")):
        assert f"rejected command ({number} so far): {problem}" in log, log
    assert "rejected command (5 so far)" not in log
