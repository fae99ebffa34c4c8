"""Recorder core without DDS: log times (stamp, t_k in data[0], else the latest simulation time), malformed
messages, the end of a run (finished/fault + drain) and how the bag is marked."""

from __future__ import annotations

import numpy as np
import pytest
from rosbags.rosbag2 import Reader

from millbot_bringup import bagio
from millbot_bringup.recording import Recorder
from millbot_common import messages


class FakeClock:
    def __init__(self) -> None:
        self.now = 100.0

    def __call__(self) -> float:
        return self.now


def ns(seconds: float) -> np.ndarray:
    return messages.seconds_to_ns(np.array([seconds]))


def joint_state(seconds: float) -> bytes:
    return messages.encode_joint_states(ns(seconds), ["a"], np.ones((1, 1)), np.ones((1, 1)), np.ones((1, 1)))[0]


def status(state: str, message: str = "") -> bytes:
    return messages.encode_string(f"state: {state}\nstep: 3\nmessage: '{message}'\n")


def logged(bag) -> list[tuple[str, int]]:
    with Reader(bag) as reader:
        return [(c.topic, t) for c, t, _ in reader.messages()]


def test_log_times_are_simulation_times(tmp_path):
    clock = FakeClock()
    recorder = Recorder(tmp_path / "bag", "{scenario: unit}", clock=clock)
    recorder.on_message("/millbot/plan_info", messages.encode_string("robot: robot6"))  # before any time: 0
    recorder.on_message("/clock", messages.encode_clock(ns(0.25))[0])
    recorder.on_message("/joint_states", joint_state(0.5))
    recorder.on_message(
        "/millbot/controller_state", messages.encode_controller_state(np.array([0.75]), np.zeros((1, 9, 1)))[0]
    )
    recorder.on_message(
        "/millbot/generalized_force", messages.encode_generalized_force(np.array([0.125]), np.zeros((1, 1)))[0]
    )
    recorder.on_message("/millbot/plant_status", status("running"))  # latest seen: 0.75 s (not 0.125)
    recorder.on_message("/millbot/cutting_wrench", messages.encode_wrenches(ns(1.0), np.zeros((1, 6)))[0])
    recorder.on_message("/robot_description", messages.encode_string("<robot/>"))
    assert recorder.close() == "stopped"
    assert sorted(logged(tmp_path / "bag"), key=lambda x: x[1]) == [
        ("/millbot/run_info", 0),
        ("/millbot/plan_info", 0),
        ("/millbot/generalized_force", 125_000_000),
        ("/clock", 250_000_000),
        ("/joint_states", 500_000_000),
        ("/millbot/controller_state", 750_000_000),
        ("/millbot/plant_status", 750_000_000),
        ("/millbot/cutting_wrench", 1_000_000_000),
        ("/robot_description", 1_000_000_000),
    ]


def test_malformed_messages_are_reported_and_skipped(tmp_path):
    recorder = Recorder(tmp_path / "bag", clock=FakeClock())
    assert "malformed" in recorder.on_message("/joint_states", b"\x00\x01\x00\x00\x01")
    assert "malformed" in recorder.on_message(
        "/millbot/controller_state", messages.float64_multi_array(np.zeros((1, 0)), [], 1)[0]
    )
    assert recorder.on_message("/millbot/plant_status", messages.encode_string("state: [unclosed")).startswith(
        "/millbot/plant_status: not YAML"
    )
    assert recorder.rejected == {"/joint_states": 1, "/millbot/controller_state": 1}
    recorder.close()
    recorded = bagio.raw_messages(tmp_path / "bag")
    assert "/joint_states" not in recorded and len(recorded["/millbot/plant_status"]) == 1  # kept as sent
    with pytest.raises(bagio.BagError, match="/millbot/plant_status: not valid YAML"):
        bagio.recover(tmp_path / "bag")  # the reader names the bad topic instead of guessing


def test_a_string_topic_message_that_is_not_a_string_is_reported_kept_and_named_by_the_reader(tmp_path):
    """Bytes that do not decode as a std_msgs/String on /millbot/plant_status or /millbot/plan_info (once rosbags'
    SerdeError: the recorder's callback raised)."""
    recorder = Recorder(tmp_path / "bag", clock=FakeClock())
    not_a_string = b"\x00\x01\x00\x00\xf0\xff\xff\xffstate"  # its length claims 2^32 - 16 bytes
    for topic in ("/millbot/plant_status", "/millbot/plan_info"):
        assert "not a serialized std_msgs/String" in recorder.on_message(topic, not_a_string)
    recorder.close()
    assert bagio.raw_messages(tmp_path / "bag")["/millbot/plan_info"] == [not_a_string]  # kept as sent
    with pytest.raises(bagio.BagError, match="/millbot/plan_info: not a serialized std_msgs/String"):
        bagio.recover(tmp_path / "bag")


@pytest.mark.parametrize(
    ("end", "complete", "reason"), [("finished", "true", "finished"), ("fault", "false", "fault: command timeout")]
)
def test_stop_when_finished_waits_for_the_drain_then_marks_the_bag(tmp_path, end, complete, reason):
    clock = FakeClock()
    recorder = Recorder(tmp_path / "bag", "{scenario: unit}", stop_when_finished=True, drain_s=0.5, clock=clock)
    recorder.on_message("/joint_states", joint_state(0.0))
    recorder.on_message("/millbot/plant_status", status("running"))
    clock.now += 10
    assert not recorder.done  # still running
    recorder.on_message("/millbot/plant_status", status(end, "command timeout"))
    clock.now += 0.4
    recorder.on_message("/millbot/command", joint_state(0.0))  # the last command, still in flight
    clock.now += 0.4
    assert not recorder.done  # quiet for only 0.4 s
    clock.now += 0.2
    assert recorder.done
    assert recorder.close() == reason
    run = bagio.read_run(tmp_path / "bag")
    assert run.metadata[bagio.COMPLETE_KEY] == complete and run.metadata[bagio.STOP_REASON_KEY] == reason
    assert run.complete == (complete == "true") and len(run.command.t) == 1


def test_without_stop_when_finished_the_recorder_never_ends_by_itself(tmp_path):
    clock = FakeClock()
    recorder = Recorder(tmp_path / "bag", clock=clock)
    recorder.on_message("/millbot/plant_status", status("finished"))
    clock.now += 100
    assert not recorder.done
    assert recorder.close() == "finished"  # closed by a signal later: the bag still says the plant finished
    assert bagio.recover(tmp_path / "bag").metadata[bagio.COMPLETE_KEY] == "true"


def test_bad_run_info_is_refused_before_the_bag_is_created(tmp_path):
    with pytest.raises(ValueError, match="parameter 'run_info' is not valid YAML"):
        Recorder(tmp_path / "bag", "scenario: [unclosed")
    assert not (tmp_path / "bag").exists()


def test_a_silent_graph_ends_the_recording_marked_incomplete(tmp_path):
    clock = FakeClock()
    recorder = Recorder(tmp_path / "bag", stop_when_finished=True, data_timeout_s=2.0, clock=clock)
    recorder.on_message("/millbot/plan_info", messages.encode_string("robot: robot6"))
    clock.now += 60
    assert not recorder.done  # only latched topics so far: the run has not started, keep waiting
    recorder.on_message("/joint_states", joint_state(0.0))
    clock.now += 1.9
    assert not recorder.done
    clock.now += 0.2
    assert recorder.done  # streams started, then 2 s of silence without an end status
    assert recorder.close() == "no data for 2 s (plant gone?)"
    assert bagio.read_run(tmp_path / "bag").metadata[bagio.COMPLETE_KEY] == "false"


def test_a_silent_graph_still_waits_end_wait_for_a_plan_that_has_not_arrived(tmp_path):
    """The plant died before the recorder had the (latched) plan: wait end_wait_s longer for it."""
    clock = FakeClock()
    recorder = Recorder(tmp_path / "bag", stop_when_finished=True, data_timeout_s=2.0, end_wait_s=5.0, clock=clock)
    recorder.on_message("/joint_states", joint_state(0.0))
    clock.now += 2.1
    assert recorder.silent and not recorder.done  # no plan yet: the planner may still deliver it
    recorder.on_message("/millbot/plan_info", messages.encode_string("robot: robot6"))
    clock.now += 2.1
    assert recorder.silent and not recorder.done  # the other plan topics are still missing
    clock.now += 5.0
    assert recorder.done
    assert recorder.close() == "no data for 2 s (plant gone?)"
    assert bagio.recover(tmp_path / "bag").plan_info == {"robot": "robot6"}
    full = Recorder(tmp_path / "full", stop_when_finished=True, data_timeout_s=2.0, end_wait_s=5.0, clock=clock)
    for topic in ("/millbot/plan_info", "/robot_description"):
        full.on_message(topic, messages.encode_string("robot: robot6"))
    full.on_message("/millbot/trajectory", messages.encode_trajectory(["a"], np.zeros(1), *np.zeros((3, 1, 1))))
    full.on_message(
        "/millbot/tool_path",
        messages.encode_path(np.zeros(1, np.int64), np.zeros((1, 3)), np.array([[0.0, 0.0, 0.0, 1.0]])),
    )
    full.on_message(
        "/millbot/scene", messages.encode_triangle_marker(np.zeros((1, 3, 3)), "workpiece", (1.0, 1.0, 1.0, 1.0))
    )
    full.on_message(
        "/tf_static",
        messages.encode_static_transforms(["base_link"], ["tool"], np.zeros((1, 3)), np.array([[0.0, 0.0, 0.0, 1.0]])),
    )
    full.on_message("/joint_states", joint_state(0.0))
    clock.now += 2.1
    assert full.done  # with the whole plan recorded, silence ends the recording after data_timeout_s
    full.close()
