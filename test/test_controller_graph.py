"""Each control law closes the loop through the node graph; parameter-file swap; runtime swap via the parameter
service."""

import json
from pathlib import Path

import numpy as np
import pytest
import yaml

from millbot_bringup.bag_reader import read_run
from millbot_bringup.compare_metrics import analyse_run
from millbot_graph import params_files, start_nodes, write_scenario
from rosproc import RosGraph

HERE = Path(__file__).resolve().parent
CONTROLLER_FILES = ("pd1.yaml", "pd2.yaml", "id_pid.yaml", "fuzzy.yaml", "fuzzy_pid.yaml")


def run_graph(tmp: Path, controller: str, duration: float, initial_tool_mm=None, client_args=None):
    """Run the whole graph with the given controller params file (exactly as `millbot run` does); return the bag."""
    extra = {"initial_deviation": {"tool_mm": initial_tool_mm}} if initial_tool_mm else {}
    scenario = write_scenario(tmp / "scenario.yaml", duration=duration, controller=controller, **extra)
    files = params_files(scenario, tmp / "out")
    with RosGraph(tmp) as graph:
        nodes = start_nodes(graph, files)
        client = graph.python("param_client", str(HERE / "param_client.py"), *client_args) if client_args else None
        assert nodes["recorder"].wait(timeout=120) == 0, nodes["recorder"].output() + nodes["plant"].output()
        outputs = client.output() if client else ""
        if client:
            client.wait(timeout=30)
            outputs = client.output()
        controller_log = nodes["controller"].output()
    return read_run(tmp / "out" / "bag"), outputs, controller_log


@pytest.mark.parametrize("controller", CONTROLLER_FILES)
def test_every_law_closes_the_loop_from_an_initial_deviation(controller, tmp_path):
    """Swap laws by parameter file; from a 3 mm tool deviation every law pulls the tool back to the path."""
    run, _, log = run_graph(tmp_path, controller, duration=0.5, initial_tool_mm=[2.0, 2.0, 1.0])
    assert (
        run.complete
        and run.law
        == yaml.safe_load(open(HERE.parent / "config" / "controllers" / controller))["controller"]["ros__parameters"][
            "controller.type"
        ]
    )
    error = analyse_run(run, controller).tool_position_error_norm  # m, per step
    assert error[0] == pytest.approx(3e-3, rel=0.05)
    assert error[-100:].max() < 0.3 * error[0], f"{controller}: tool error {error[0]:.3g} → {error[-100:].max():.3g} m"
    assert np.all(np.isfinite(run.command.effort))


def test_runtime_swap_is_bumpless_and_a_rejected_change_leaves_the_law(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump({"controller.kp": [-1.0] * 8}))
    fuzzy = yaml.safe_load(open(HERE.parent / "config" / "controllers" / "fuzzy.yaml"))["controller"]["ros__parameters"]
    good = tmp_path / "good.yaml"
    good.write_text(yaml.safe_dump({k: v for k, v in fuzzy.items() if k != "controller.robot"}))
    run, client_out, log = run_graph(tmp_path, "pd1.yaml", duration=3.0, client_args=["0.3", str(bad), str(good)])
    results = [json.loads(line) for line in client_out.splitlines() if line.startswith("{")]
    assert [r["successful"] for r in results] == [False, True], client_out + log
    assert "kp" in results[0]["reason"]
    laws = run.command.frame_ids
    assert set(laws) == {"id_pd", "fuzzy"}, laws
    # per-step torque change: the command at the switch equals the previous one (blend), later changes are smooth
    switch = int(np.argmax(np.array([f == "fuzzy" for f in _frame_ids_per_step(run)])))
    assert 0 < switch < len(run.t) - 1
    effort = run.command.effort
    jump_at_switch = np.abs(effort[switch] - effort[switch - 1]).max()
    before = np.abs(np.diff(effort[switch - 200 : switch], axis=0)).max()
    assert jump_at_switch <= before + 1e-6 * np.abs(effort).max(), (jump_at_switch, before)


def _frame_ids_per_step(run):
    """The law that produced each command (frame_id), per /millbot/command message in time order."""
    from millbot_bringup.bag_reader import raw_messages
    from millbot_common.messages import TYPESTORE

    raws = raw_messages(run.bag)["/millbot/command"]
    by_stamp = {}
    for raw in raws:
        message = TYPESTORE.deserialize_cdr(raw, "sensor_msgs/msg/JointState")
        by_stamp[message.header.stamp.sec * 10**9 + message.header.stamp.nanosec] = message.header.frame_id
    return [by_stamp[k] for k in sorted(by_stamp)]
