"""`millbot run` (node graph, separate processes) vs `millbot sim` (same cores in-process) and `millbot compare`."""

import json
import math
import subprocess
import sys
from collections.abc import Sequence
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
import yaml
from mcap.reader import make_reader

from millbot_bringup.bag_reader import read_run
from millbot_bringup.compare import compare_runs
from millbot_bringup.scenario import load_scenario
from millbot_bringup.simulation import simulate, write_bag
from millbot_dynamics.frame_tree import FrameTree
from millbot_dynamics.model import load_robot
from millbot_graph import STREAMS, raw_payloads
from millbot_planner import planner_node
from millbot_planner.planner_node import PlannerNode
from rosproc import RosGraph

DURATION = 0.3


def millbot_run(out: Path, duration: float, settings: Sequence[str] = ()) -> list[str]:
    """The `millbot run` command of the default scenario for ``duration`` s with ``--set`` settings, bag in out."""
    sets = [arg for setting in settings for arg in ("--set", setting)]
    return [
        sys.executable,
        "-m",
        "millbot_bringup.cli",
        "run",
        "default",
        "--duration",
        str(duration),
        *sets,
        "-o",
        str(out),
        "--quiet",
    ]


@pytest.fixture(scope="module")
def bags(tmp_path_factory):
    """One short default-scenario run through the node graph and the same scenario simulated in-process."""
    tmp = tmp_path_factory.mktemp("run")
    with RosGraph(tmp) as graph:
        probe = graph.python("tf_probe", str(Path(__file__).parent / "ros_probe.py"), "listen", "/tf", "/tf_static")
        probe.wait_for('"listening": true')
        runner = graph.start("millbot_run", millbot_run(tmp / "run", DURATION))
        assert runner.wait(timeout=120) == 0, runner.output()
        probe.stop()
        (tmp / "tf_probe.jsonl").write_text(probe.output())
    scenario = load_scenario("default", {"duration": DURATION})
    sim_bag = write_bag(simulate(scenario), scenario, tmp / "sim" / "bag")
    return tmp / "run" / "bag", sim_bag, tmp


def test_run_writes_a_complete_bag_of_every_topic(bags):
    run = read_run(bags[0])
    assert run.complete and run.metadata["millbot.complete"] == "true"
    assert len(run.t) == int(DURATION * 1000) + 1 and run.t[-1] == pytest.approx(DURATION)
    for topic in (
        *STREAMS,
        "/millbot/trajectory",
        "/millbot/tool_path",
        "/millbot/plan_info",
        "/robot_description",
        "/millbot/run_info",
        "/millbot/plant_status",
    ):
        assert run.message_counts.get(topic, 0) > 0, topic
    assert run.run_info["scenario"]["name"] == "default"
    assert "<robot" in run.robot_description
    params = yaml.safe_load((bags[2] / "run" / "params" / "controller.yaml").read_text())
    assert params["controller"]["ros__parameters"]["controller.type"] == "fuzzy"


def test_run_and_sim_give_the_same_trajectories(bags):
    """Lockstep through DDS and the in-process simulation agree to 1e-9 (in fact bit for bit)."""
    run, sim = read_run(bags[0]), read_run(bags[1])
    np.testing.assert_array_equal(run.t, sim.t)
    for name in ("q", "qd", "applied_effort"):
        assert np.abs(getattr(run, name) - getattr(sim, name)).max() <= 1e-9, name
    assert np.abs(run.command.effort - sim.command.effort).max() <= 1e-9
    assert np.abs(run.controller_state.block - sim.controller_state.block).max() <= 1e-9
    assert np.abs(run.cutting_wrench.values - sim.cutting_wrench.values).max() <= 1e-9
    assert np.abs(run.cutting_wrench.values).max() > 100.0  # the tool really cuts (N)


def test_run_and_sim_record_byte_identical_stream_messages(bags):
    """The nodes publish the bytes of the same templates `millbot sim` writes (messages.PlantStepMessages,
    ControllerStepMessages): every stream message of the graph's bag equals the simulation's, byte for byte (the
    plant's re-sent copies of step 0 collapsed, millbot_graph.raw_payloads)."""
    run, sim = raw_payloads(bags[0]), raw_payloads(bags[1])
    for topic in STREAMS:
        assert len(run[topic]) == len(sim[topic]) == int(DURATION * 1000) + 1, topic
        differing = [k for k, (a, b) in enumerate(zip(run[topic], sim[topic])) if a != b]
        assert not differing, f"{topic}: {len(differing)} messages differ, the first at index {differing[0]}"


def test_run_and_sim_record_the_same_tf_tool_error_and_scene(bags):
    """/tf and /millbot/tool_error (every 20th step at 1 kHz: 50 Hz of simulation time), /tf_static and the
    planner's /millbot/scene: the same bytes from the node graph as from `millbot sim`."""
    run, sim = raw_payloads(bags[0]), raw_payloads(bags[1])
    assert len(run["/tf"]) == len(sim["/tf"]) == int(DURATION * 50) + 1
    assert run["/tf"] == sim["/tf"] and run["/tf_static"] == sim["/tf_static"]
    assert len(run["/millbot/scene"]) == 1 and run["/millbot/scene"] == sim["/millbot/scene"]
    assert run["/millbot/tool_error"] == sim["/millbot/tool_error"] and len(run["/millbot/tool_error"]) == len(
        run["/tf"]
    )


def test_a_running_graph_publishes_tf_that_rclpy_receives_as_tf2_msgs(bags):
    """A separate rclpy process subscribed to /tf and /tf_static while the graph ran gets tf2_msgs/msg/TFMessage: the
    latched /tf_static and every /tf message from the first one it got to the end (the plant waits for recorders, not
    for it: a CI run's probe matched the plant after its first /tf message)."""
    lines = [json.loads(line) for line in (bags[2] / "tf_probe.jsonl").read_text().splitlines() if line.startswith("{")]
    by_topic = {topic: [line for line in lines if line.get("topic") == topic] for topic in ("/tf", "/tf_static")}
    published = np.round(read_run(bags[0]).tf.t * 1e9).astype(np.int64).tolist()
    received = [line["stamp_ns"] for line in by_topic["/tf"]]
    assert len(published) == int(DURATION * 50) + 1 and received  # discovery may match it any time during the run
    assert received == published[-len(received) :] and len(by_topic["/tf_static"]) == 1
    assert {line["type"] for line in lines if "type" in line} == {"tf2_msgs/msg/TFMessage"}
    tree = FrameTree(load_robot("robot8"))
    assert all(line["children"] == list(tree.moving_children) for line in by_topic["/tf"])
    assert by_topic["/tf_static"][0]["children"] == list(tree.static.children)


def test_compare_reads_both_bags_and_writes_tables_and_figures(bags, tmp_path):
    summary = compare_runs([bags[0], bags[1]], tmp_path / "cmp")
    assert len(summary.runs) == 2
    first, second = summary.runs
    np.testing.assert_allclose(first.position_error_rms, second.position_error_rms, rtol=0, atol=1e-12)
    assert first.tool_position_error_rms_m > 0
    names = {f.name for f in summary.files}
    assert {
        "summary.md",
        "summary.csv",
        "joint_position_errors.png",
        "tool_path_error.png",
        "cutting_wrench.png",
    } <= names


def test_bad_scenario_is_refused_with_its_key(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("scenario:\n  name: bad\n  robot: robot8\n  duration: 0.1\n  controler: fuzzy.yaml\n")
    done = subprocess.run(
        [sys.executable, "-m", "millbot_bringup.cli", "sim", str(bad), "-o", str(tmp_path / "x")],
        capture_output=True,
        text=True,
    )
    assert done.returncode == 2
    assert "bad.yaml" in done.stderr and "scenario.controler" in done.stderr
    assert not (tmp_path / "x").exists()


def test_chunked_plan_at_a_lower_rate_than_control_runs_bit_identical_to_sim(tmp_path):
    """4 kHz control from 1 kHz waypoints sent in chunks of 50 (5 chunks per plan topic): through DDS the controller
    re-assembles the chunks and interpolates exactly as the in-process simulation does."""
    settings = ["control_rate=4000", "planner.chunk_waypoints=50"]
    with RosGraph(tmp_path) as graph:
        runner = graph.start("millbot_run", millbot_run(tmp_path / "run", 0.2, settings))
        assert runner.wait(timeout=180) == 0, runner.output()
    scenario = load_scenario("default", {"duration": 0.2}, settings)
    run, sim = read_run(tmp_path / "run" / "bag"), read_run(write_bag(simulate(scenario), scenario, tmp_path / "sim"))
    assert run.plan_info["plan_rate"] == 1000.0 and run.plan_info["trajectory_chunks"] == 5
    assert run.message_counts["/millbot/trajectory"] == run.message_counts["/millbot/tool_path"] == 5
    assert len(run.trajectory.t) == 201 and np.array_equal(run.trajectory.q, sim.trajectory.q)
    assert len(np.unique(run.t)) == 801
    step = np.r_[True, np.diff(run.t) > 0]  # the re-sent copies of step 0 collapse
    np.testing.assert_array_equal(run.q[step], sim.q)
    np.testing.assert_array_equal(run.command.effort[np.r_[True, np.diff(run.command.t) > 0]], sim.command.effort)


def test_a_paced_plan_reaches_the_controller_chunk_by_chunk_and_runs_bit_identical_to_sim(tmp_path):
    """13 chunks of 0.25 s published 1 s ahead of the plant (planner.plan_lead_s): the first at once, the others as
    the plant's progress reports come, so the recorder logs them through the run; the controller, which keeps only
    the chunks ahead of its states, answers every state as the in-process simulation (whole plan) does. The log times
    are the recorder's latest stamp, which lags the plant under load (a recorder behind by a few hundred steps once
    logged a chunk "early" under a CPU burner), so only their order and spread are checked here; the pacing rule
    itself is `test_the_planner_publishes_each_chunk_once_the_plant_is_within_the_lead`."""
    settings = ["planner.chunk_waypoints=250", "planner.plan_lead_s=1"]
    with RosGraph(tmp_path) as graph:
        runner = graph.start("millbot_run", millbot_run(tmp_path / "run", 3.0, settings))
        assert runner.wait(timeout=180) == 0, runner.output()
    bag = tmp_path / "run" / "bag"
    scenario = load_scenario("default", {"duration": 3.0}, settings)
    run, sim = read_run(bag), read_run(write_bag(simulate(scenario), scenario, tmp_path / "sim"))
    assert run.complete and run.plan_info["trajectory_chunks"] == 13
    assert run.message_counts["/millbot/trajectory"] == run.message_counts["/millbot/tool_path"] == 13
    assert np.array_equal(run.trajectory.q, sim.trajectory.q) and len(run.trajectory.t) == 3001
    step = np.r_[True, np.diff(run.t) > 0]  # the re-sent copies of step 0 collapse
    np.testing.assert_array_equal(run.q[step], sim.q)
    np.testing.assert_array_equal(run.command.effort[np.r_[True, np.diff(run.command.t) > 0]], sim.command.effort)
    with next(bag.glob("*.mcap")).open("rb") as handle:
        logged = [
            message.log_time / 1e9
            for _, channel, message in make_reader(handle).iter_messages(log_time_order=False)
            if channel.topic == "/millbot/trajectory"
        ]
    assert logged == sorted(logged) and logged[0] == 0.0 and logged[-1] > 0.0  # not all at once


def test_the_planner_publishes_each_chunk_once_the_plant_is_within_the_lead(monkeypatch):
    """PlannerNode's pacing on a stand-in node (no DDS): chunks starting every 0.25 s, a 1 s lead; the chunks up to
    t + lead at each progress report, every one at the plant's end, then the status subscription is dropped."""
    sent, dropped = [], []
    node = SimpleNamespace(
        starts=np.arange(13) * 0.25,
        lead=1.0,
        published=0,
        status="subscription",
        planned=SimpleNamespace(chunk=lambda index: index),
        destroy_subscription=dropped.append,
    )
    node.trajectory = node.tool_path = SimpleNamespace(publish=sent.append)
    node.publish_until = lambda now: PlannerNode.publish_until(node, now)
    for builder in ("chunk_trajectory_message", "chunk_tool_path_message"):
        monkeypatch.setattr(planner_node, builder, lambda chunk, name=builder: (name, chunk))
    PlannerNode.publish_until(node, 0.0)
    assert node.published == 5  # starts 0 … 1.0 at once
    for t, count in ((0.25, 6), (0.25, 6), (0.6, 7), ("not a time", 7), (2.0, 13)):
        PlannerNode.on_plant_status(node, SimpleNamespace(data=yaml.safe_dump({"state": "running", "t": t})))
        assert node.published == count, (t, node.published)
    assert sent[::2] == [("chunk_trajectory_message", k) for k in range(13)]
    assert sent[1::2] == [("chunk_tool_path_message", k) for k in range(13)]
    assert dropped == ["subscription"] and node.status is None


def test_the_planner_publishes_the_rest_when_the_plant_ends():
    node = SimpleNamespace(starts=np.arange(13) * 0.25, lead=1.0, published=5, status="subscription")
    calls = []
    node.publish_until = calls.append
    for state in ("finished", "fault", "stopped"):
        PlannerNode.on_plant_status(node, SimpleNamespace(data=yaml.safe_dump({"state": state, "t": 0.5})))
    assert calls == [math.inf] * 3
