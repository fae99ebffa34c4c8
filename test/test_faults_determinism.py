"""Determinism: two lockstep runs of one scenario through `millbot run` record byte-identical payloads.

Compared per topic, message by message, on the serialized (CDR) payloads of the two bags. Nothing is
excluded: every stamp is simulation time (t_k = k·dt, integer nanoseconds), /millbot/plant_status carries
no wall time, and /millbot/run_info holds the scenario and the resolved node parameters but not the
output directory (the recorder's own parameters are not part of it), so it is identical too. Only
consecutive byte-identical copies are collapsed (the plant re-sends the state of step 0 until the
controller answers; how often depends on timing — see millbot_graph.raw_payloads). The bag metadata
(file names, wall-clock start time in metadata.yaml) is not a message payload and is not compared.
"""

from __future__ import annotations

from pathlib import Path

from millbot_bringup import bagio
from millbot_common.messages import TOPICS
from millbot_graph import payload_differences, raw_payloads, write_scenario
from rosproc import RosGraph


def run(graph: RosGraph, scenario: Path, out: Path) -> Path:
    """One `millbot run` in the test's namespace; the bag of a finished run."""
    runner = graph.start(f"millbot_run_{out.name}", ["millbot", "run", str(scenario), "-o", str(out), "--quiet"])
    assert runner.wait(timeout=90) == 0, runner.output()
    assert bagio.read_run(out / "bag").complete
    return out / "bag"


def test_two_lockstep_runs_record_byte_identical_payloads(ros_graph: RosGraph, tmp_path: Path) -> None:
    scenario = write_scenario(tmp_path / "determinism.yaml", duration=0.5)
    first, second = run(ros_graph, scenario, tmp_path / "first"), run(ros_graph, scenario, tmp_path / "second")
    a, b = raw_payloads(first), raw_payloads(second)
    assert not payload_differences(a, b), payload_differences(a, b)
    assert len(a["/joint_states"]) == 501 and set(a) == {spec.name for spec in TOPICS}  # every topic, every step
    assert [m for m in bagio.read_run(first).plant_status if m["state"] == "finished"]
