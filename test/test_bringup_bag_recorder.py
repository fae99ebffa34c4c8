"""The recorder node through real DDS: four recorders hear one fake graph (bringup_fake_graph.py) in one
private network namespace, then stop differently: SIGINT, SIGTERM (complete bags, exit 0), SIGKILL
(recover reads everything flushed), and on its own after the plant's ``finished`` (complete, marked so)."""

from __future__ import annotations

import signal
import time
from pathlib import Path

import numpy as np
import pytest
from rosbags.rosbag2 import Reader

from bringup_fake_graph import JOINTS, LAW, expected
from millbot_bringup import bagio
from millbot_common.messages import TOPIC_BY_NAME, message_time_ns
from millbot_graph import STREAMS
from rosproc import RosGraph

STEPS = 200
HERE = Path(__file__).resolve().parent


def check_recorded(run: bagio.Run) -> None:
    want = expected(STEPS)
    assert run.joint_names == JOINTS
    np.testing.assert_allclose(run.t, want["t"], rtol=0, atol=1e-12)
    for got, key in (
        (run.q, "q"),
        (run.qd, "qd"),
        (run.applied_effort, "effort"),
        (run.command.position, "q_d"),
        (run.command.velocity, "qd_d"),
        (run.command.effort, "tau"),
        (run.controller_state.block, "block"),
        (run.cutting_wrench.values, "wrench"),
        (run.generalized_force.values, "generalized_force"),
    ):
        np.testing.assert_array_equal(got, want[key], err_msg=key)
    assert run.law == LAW
    np.testing.assert_array_equal(run.trajectory.q, want["q_d"])
    np.testing.assert_array_equal(run.tool_path.positions[:, 0], [0.0, 1.0, 2.0])
    assert run.plan_info == {"robot": "fake", "duration": 1.0}
    assert run.robot_description == "<robot name='fake'/>"
    assert run.run_info == {"scenario": {"name": "recorder-test"}, "dt": 0.001}


def check_log_times(bag: Path) -> None:
    """Stamped messages are logged at their stamp; the others at the latest simulation time seen before them."""
    with Reader(bag) as reader:
        for connection, log_time, raw in reader.messages():
            stamp = message_time_ns(TOPIC_BY_NAME[connection.topic], raw)
            if stamp is not None:
                assert log_time == stamp, connection.topic
            elif connection.topic in ("/millbot/trajectory", "/millbot/plan_info", "/millbot/run_info"):
                assert log_time == 0, connection.topic  # published before the first stamped message


def wait_until_flushed(bag: Path, timeout: float = 60.0) -> None:
    """Until the (live) bag's file holds every step of every stream: delivered and flushed."""
    deadline = time.monotonic() + timeout
    while True:
        counts = bagio.recover(bag).message_counts
        if all(counts.get(topic) == STEPS for topic in STREAMS):
            return
        assert time.monotonic() < deadline, f"{bag} holds only {counts}"
        time.sleep(0.1)


def test_recorder_stops_cleanly_on_signals_and_at_the_end_of_the_run(ros_graph: RosGraph, tmp_path: Path) -> None:
    finish = tmp_path / "finish"
    run_info = "{scenario: {name: recorder-test}, dt: 0.001}"
    recorders = {}
    for name in ("sigint", "sigterm", "sigkill", "finished"):
        args = [
            "-m",
            "millbot_bringup.recorder_node",
            "--ros-args",
            "-p",
            f"output:={tmp_path / name}",
            "-p",
            f"run_info:='{run_info}'",
            "-p",
            "flush_period_s:=0.2",
            "-p",
            "drain_s:=0.3",
        ]
        if name == "finished":
            args += ["-p", "stop_when_finished:=true"]
        recorders[name] = ros_graph.python(name, *args)
    for process in recorders.values():
        process.wait_for(r"recording \d+ topics to")
    graph = ros_graph.python(
        "fake_graph",
        str(HERE / "bringup_fake_graph.py"),
        "--steps",
        str(STEPS),
        "--subscribers",
        str(len(recorders)),
        "--finish-file",
        str(finish),
    )
    graph.wait_for(f"published {STEPS} steps", timeout=30)
    for name in ("sigint", "sigterm", "sigkill"):  # a signal ends a recording without draining
        wait_until_flushed(tmp_path / name)
    assert recorders["sigint"].stop(signal.SIGINT) == 0
    assert recorders["sigterm"].stop(signal.SIGTERM) == 0
    assert recorders["sigkill"].stop(signal.SIGKILL) == -signal.SIGKILL
    finish.touch()
    graph.wait_for("published finished")
    assert recorders["finished"].wait(timeout=20) == 0

    for name in ("sigint", "sigterm"):
        run = bagio.read_run(tmp_path / name)
        check_recorded(run)
        check_log_times(tmp_path / name)
        assert not run.missing and not run.complete and run.metadata[bagio.STOP_REASON_KEY] == "stopped"
        assert run.metadata[bagio.SCENARIO_KEY] == "recorder-test"
    finished = bagio.read_run(tmp_path / "finished")
    check_recorded(finished)
    assert finished.complete and finished.metadata[bagio.STOP_REASON_KEY] == "finished"
    assert [s["state"] for s in finished.plant_status] == ["running", "finished"]

    with pytest.raises(bagio.TruncatedBagError, match="metadata.yaml is missing"):
        bagio.read_run(tmp_path / "sigkill")
    killed = bagio.recover(tmp_path / "sigkill")
    check_recorded(killed)
    assert not killed.complete and any("metadata.yaml" in m for m in killed.missing)
    assert bagio.SCENARIO_KEY not in killed.metadata  # custom metadata is only written on close
