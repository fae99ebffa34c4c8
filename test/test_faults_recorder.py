"""Recorders stopped at random moments of a real lockstep run (SIGINT, SIGTERM, SIGKILL), next to a reference
recorder that runs to the end; plus the recorder's silence rule on a fake clock.

SIGINT/SIGTERM: the bag is complete as a file (read_run opens it, nothing missing), marked incomplete with
stop reason ``stopped``, and what it holds is exactly the beginning of the reference recording, message by
message (byte-identical payloads). SIGKILL: read_run refuses it and names recover; bagio.recover and
`millbot compare --recover` read what was flushed (again a byte-identical prefix) and say what is missing.
The moments are drawn from a seeded generator; the seed is printed.
"""

from __future__ import annotations

import os
import random
import signal
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

from millbot_bringup import bagio
from millbot_bringup.cli import main as millbot
from millbot_bringup.recording import Recorder
from millbot_bringup.runner import node_command
from millbot_common.messages import (
    encode_clock,
    encode_controller_state,
    encode_generalized_force,
    encode_joint_states,
    encode_path,
    encode_static_transforms,
    encode_string,
    encode_trajectory,
    encode_transforms,
    encode_triangle_marker,
    encode_wrenches,
)
from millbot_graph import STREAMS, params_files, raw_payloads, start_nodes, wait_for_steps, write_scenario
from rosproc import RosGraph


def stream_payloads(bag: Path) -> dict[str, list[bytes]]:
    """Serialized messages of the stream topics (copies of a republished state collapsed, see raw_payloads)."""
    payloads = raw_payloads(bag)
    return {topic: payloads.get(topic, []) for topic in STREAMS}


def plant_streams(stamps: np.ndarray, steps: int) -> dict[str, list[bytes]]:
    """Serialized messages of the plant's four stamped streams for one joint at ``stamps`` [ns]."""
    zeros = np.zeros((steps, 1))
    return {
        "/clock": encode_clock(stamps),
        "/joint_states": encode_joint_states(stamps, ["j"], zeros, zeros, zeros),
        "/millbot/cutting_wrench": encode_wrenches(stamps, np.zeros((steps, 6))),
        "/millbot/generalized_force": encode_generalized_force(stamps / 1e9, zeros),
    }


def wait_for_plan(bag: Path, timeout: float = 20.0) -> None:
    """Until the live bag (flushed every 0.2 s) holds the plan topics."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        counts = bagio.recover(bag).message_counts
        if all(counts.get(topic) for topic in ("/millbot/trajectory", "/millbot/tool_path", "/millbot/plan_info")):
            return
        time.sleep(0.1)
    pytest.fail(f"{bag}: no plan recorded within {timeout} s")


def assert_prefix(part: dict[str, list[bytes]], whole: dict[str, list[bytes]], name: str) -> int:
    """Every stream of ``part`` is the beginning of the same stream of ``whole``; returns the /joint_states count."""
    for topic in STREAMS:
        assert part[topic] == whole[topic][: len(part[topic])], f"{name}: {topic} is not a prefix of the reference"
    return len(part["/joint_states"])


def test_recorders_stopped_at_random_moments_keep_a_readable_prefix_of_the_run(
    ros_graph: RosGraph, tmp_path: Path, capsys
) -> None:
    seed = random.SystemRandom().randrange(10**6)
    # stops 0.3-1.35 s into a 4 s run: inside it even at 3 sim s per wall s (the lockstep graph runs at about 2, bounded
    # by its DDS round trips), so no recorder is stopped after the run ended (it would close a complete bag)
    moments = dict(
        zip(("sigint", "sigterm", "sigkill"), random.Random(seed).sample([0.3 + 0.15 * i for i in range(8)], 3))
    )
    scenario = write_scenario(tmp_path / "recorders.yaml", duration=4.0)
    files = params_files(
        scenario,
        tmp_path / "reference",
        {
            "recorder": {"flush_period_s": 0.2},  # step 0 waits for all four
            "plant": {"wait_for_recorders": 4},
            "controller": {"wait_for_recorders": 4},
        },
    )
    recorders = {}
    for name in moments:  # more recorders of the same run, each with its own output
        document = yaml.safe_load(files["recorder"].read_text())
        document["recorder"]["ros__parameters"].update(output=str(tmp_path / name / "bag"), stop_when_finished=False)
        (tmp_path / name).mkdir()
        (tmp_path / name / "recorder.yaml").write_text(yaml.safe_dump(document))
        recorders[name] = ros_graph.start(
            f"recorder_{name}", node_command("recorder", tmp_path / name / "recorder.yaml")
        )
    nodes = start_nodes(ros_graph, files)
    for process in recorders.values():
        process.wait_for(r"recording \d+ topics to")
    nodes["controller"].wait_for(r"4 recorder\(s\) subscribed: answering the states", timeout=40)
    for name in moments:  # the latched plan reaches each recorder once DDS matched it with the planner: that can
        wait_for_plan(tmp_path / name / "bag")  # take seconds on a loaded machine, so the clock starts after it
    started = time.monotonic()
    for name, moment in sorted(moments.items(), key=lambda item: item[1]):
        time.sleep(max(0.0, started + moment - time.monotonic()))
        sig = {"sigint": signal.SIGINT, "sigterm": signal.SIGTERM, "sigkill": signal.SIGKILL}[name]
        assert recorders[name].stop(sig) == (-signal.SIGKILL if sig == signal.SIGKILL else 0)
    assert nodes["recorder"].wait(timeout=30) == 0
    reference = bagio.read_run(tmp_path / "reference" / "bag")
    assert reference.complete and len(np.unique(reference.t)) == 4001
    whole = stream_payloads(reference.bag)

    counts = {}
    for name in ("sigint", "sigterm"):
        run = bagio.read_run(tmp_path / name / "bag")  # a closed bag: summary, footer, metadata.yaml
        assert not run.missing and not run.complete and run.metadata[bagio.STOP_REASON_KEY] == "stopped"
        assert run.run_info == reference.run_info and run.trajectory is not None
        counts[name] = assert_prefix(stream_payloads(run.bag), whole, name)

    killed = tmp_path / "sigkill" / "bag"
    with pytest.raises(bagio.TruncatedBagError, match="recover"):
        bagio.read_run(killed)
    recovered = bagio.recover(killed)
    assert not recovered.complete and any("metadata.yaml is missing" in m for m in recovered.missing)
    assert recovered.run_info == reference.run_info  # written and flushed first
    counts["sigkill"] = len(np.unique(recovered.t))
    np.testing.assert_array_equal(recovered.q, reference.q[: len(recovered.q)])
    np.testing.assert_array_equal(recovered.command.effort, reference.command.effort[: len(recovered.command.effort)])
    assert millbot(["compare", str(killed), "-o", str(tmp_path / "compare_refused"), "--no-figures"]) == 2
    assert "incomplete bag" in capsys.readouterr().err
    assert (
        millbot(
            ["compare", str(killed), str(reference.bag), "-o", str(tmp_path / "compare"), "--no-figures", "--recover"]
        )
        == 0
    )
    output = capsys.readouterr()
    assert "is incomplete (metadata.yaml is missing" in output.err and "| no |" in output.out
    with capsys.disabled():
        print(
            f"\nseed {seed}: stop moments {moments} s after the clock start; steps kept {counts} of "
            f"{len(reference.t)} (clock started once every recorder had the plan)"
        )


def test_recorder_ends_on_silence_only_after_the_streams_started_and_before_the_plant_ended(tmp_path: Path) -> None:
    now = [100.0]
    clock_message = encode_clock(np.array([5_000_000]))[0]

    def recorder(name: str, timeout: float) -> Recorder:
        return Recorder(tmp_path / name, "{scenario: {name: silence}}", data_timeout_s=timeout, clock=lambda: now[0])

    silent, ended, never = recorder("silent", 2.0), recorder("ended", 2.0), recorder("never", 0.0)
    now[0] += 50.0
    assert not silent.done  # nothing streamed yet: waiting for the graph is not silence
    for r in (silent, ended, never):
        r.on_message("/clock", clock_message)
    ended.on_message("/millbot/plant_status", encode_string("{state: finished, step: 5, message: done}"))
    now[0] += 1.999
    assert not silent.done
    now[0] += 0.001
    assert silent.done and not ended.done and not never.done  # after the end, silence is no loss; 0 = never
    now[0] += 1000.0
    assert not ended.done and not never.done
    assert (
        silent.close() == "no data for 2 s (plant gone?)" and ended.close() == "finished" and never.close() == "stopped"
    )
    metadata = bagio.recover(tmp_path / "silent").metadata
    assert (
        metadata[bagio.COMPLETE_KEY] == "false" and metadata[bagio.STOP_REASON_KEY] == "no data for 2 s (plant gone?)"
    )


def test_at_the_end_the_recorder_waits_longer_for_plan_topics_that_have_not_arrived(tmp_path: Path) -> None:
    now = [0.0]
    plan = {
        "/millbot/plan_info": encode_string("{robot: robot8}"),
        "/robot_description": encode_string("<robot/>"),
        "/millbot/trajectory": encode_trajectory(
            ["j"], np.zeros(1), np.zeros((1, 1)), np.zeros((1, 1)), np.zeros((1, 1))
        ),
        "/millbot/tool_path": encode_path(np.zeros(1, np.int64), np.zeros((1, 3)), np.array([[0.0, 0.0, 0.0, 1.0]])),
        "/millbot/scene": encode_triangle_marker(np.zeros((1, 3, 3)), "workpiece", (1.0, 1.0, 1.0, 1.0)),
        "/tf_static": encode_static_transforms(
            ["base_link"], ["tool"], np.zeros((1, 3)), np.array([[0.0, 0.0, 0.0, 1.0]])
        ),
    }

    def ended(name: str) -> Recorder:
        recorder = Recorder(
            tmp_path / name,
            "{scenario: {name: plan}}",
            stop_when_finished=True,
            drain_s=0.5,
            end_wait_s=3.0,
            clock=lambda: now[0],
        )
        for topic, raw in plant_streams(np.array([0]), 1).items():
            recorder.on_message(topic, raw[0])
        recorder.on_message("/millbot/plant_status", encode_string("{state: finished, step: 0, message: done}"))
        return recorder

    never, late = ended("never"), ended("late")
    now[0] += 1.0
    assert not never.done and not late.done  # drained, but no plan yet
    for topic, raw in plan.items():
        late.on_message(topic, raw)  # DDS matched the planner late: the latched plan arrives now
    now[0] += 0.5
    assert late.done and not never.done  # with the plan, the normal drain applies again
    now[0] += 1.999
    assert not never.done
    now[0] += 0.001
    assert never.done  # drain + end_wait_s after the last message: closes without the plan, says so
    assert late.close() == "finished"
    assert never.close() == (
        "finished, but /millbot/trajectory, /millbot/tool_path, /millbot/plan_info, "
        "/millbot/scene, /robot_description, /tf_static did not arrive completely"
    )
    assert bagio.recover(tmp_path / "never").metadata[bagio.COMPLETE_KEY] == "false"
    assert bagio.recover(tmp_path / "late").metadata[bagio.COMPLETE_KEY] == "true"
    assert set(plan) <= set(bagio.recover(tmp_path / "late").message_counts)


def recorder_with_plan(bag: Path, now: list[float]) -> Recorder:
    """A stop-when-finished recorder on the fake clock ``now`` that has received the whole (one-chunk) plan."""
    recorder = Recorder(
        bag,
        f"{{scenario: {{name: {bag.name}}}}}",
        stop_when_finished=True,
        drain_s=0.5,
        end_wait_s=3.0,
        clock=lambda: now[0],
    )
    for topic, raw in (
        ("/millbot/plan_info", encode_string("{robot: robot8}")),
        ("/robot_description", encode_string("<r/>")),
        ("/millbot/trajectory", encode_trajectory(["j"], np.zeros(1), *[np.zeros((1, 1))] * 3)),
        ("/millbot/tool_path", encode_path(np.zeros(1, np.int64), np.zeros((1, 3)), np.array([[0, 0, 0, 1.0]]))),
        ("/millbot/scene", encode_triangle_marker(np.zeros((1, 3, 3)), "workpiece", (1.0, 1.0, 1.0, 1.0))),
        (
            "/tf_static",
            encode_static_transforms(["base_link"], ["tool"], np.zeros((1, 3)), np.array([[0.0, 0.0, 0.0, 1.0]])),
        ),
    ):
        recorder.on_message(topic, raw)
    return recorder


def test_at_the_end_the_recorder_waits_longer_for_plant_streams_behind_the_newest_stamp(tmp_path: Path) -> None:
    """Samples lost in transport come back after the writer's next heartbeat: the bag waits for them."""
    now = [0.0]
    recorder = recorder_with_plan(tmp_path / "lag", now)
    stamps = np.arange(3) * 1_000_000
    for topic, raws in plant_streams(stamps, 3).items():
        for raw in raws[: 1 if topic == "/clock" else 3]:  # /clock lost steps 1 and 2 on the way
            recorder.on_message(topic, raw)
    recorder.on_message("/millbot/plant_status", encode_string("{state: finished, step: 2, message: done}"))
    assert recorder.missing_at_end() == ["/clock"]
    now[0] += 1.0
    assert not recorder.done  # drained, but /clock is behind
    for raw in encode_clock(stamps)[1:]:
        recorder.on_message("/clock", raw)  # repaired
    assert recorder.missing_at_end() == []
    now[0] += 0.5
    assert recorder.done and recorder.close() == "finished"


def test_a_plant_stream_that_skipped_a_step_leaves_the_bag_incomplete_and_says_which(tmp_path: Path) -> None:
    """A sample that fell out of the writer's history is never repaired: newest stamp current, a step missing."""
    now = [0.0]
    recorder = recorder_with_plan(tmp_path / "gap", now)
    for topic, raws in plant_streams(np.arange(4) * 1_000_000, 4).items():
        for k, raw in enumerate([raws[0], *raws]):  # step 0 republished once: one step, not two
            if not (topic == "/joint_states" and k == 2):  # /joint_states skipped step 1
                recorder.on_message(topic, raw)
    recorder.on_message("/millbot/plant_status", encode_string("{state: finished, step: 3, message: done}"))
    assert recorder.missing_at_end() == ["/joint_states (3 of 4 steps)"]
    now[0] += 3.5
    assert recorder.done
    assert recorder.close() == "finished, but /joint_states (3 of 4 steps) did not arrive completely"
    assert bagio.recover(tmp_path / "gap").metadata[bagio.COMPLETE_KEY] == "false"


def recorder_after_three_steps(bag: Path, now: list[float]) -> tuple[Recorder, list[bytes], list[bytes]]:
    """``recorder_with_plan`` that has recorded the plant's streams of steps 0..2, and the controller's three commands
    and states, not recorded yet."""
    recorder = recorder_with_plan(bag, now)
    stamps = np.arange(3) * 1_000_000
    for topic, raws in plant_streams(stamps, 3).items():
        for raw in raws:
            recorder.on_message(topic, raw)
    zeros = np.zeros((3, 1))
    commands = encode_joint_states(stamps, ["j"], zeros, zeros, zeros, frame_id="fuzzy")
    return recorder, commands, encode_controller_state(stamps / 1e9, np.zeros((3, 9, 1)))


def test_at_the_end_the_recorder_waits_for_controller_states_behind_the_commands(tmp_path: Path) -> None:
    """The controller publishes a command and a state per answer: a stream with fewer stamps than the other lacks
    samples (seen in a clean-clone `make test`: all commands but 1,750 of 4,001 states), so the bag waits for them."""
    now = [0.0]
    recorder, commands, states = recorder_after_three_steps(tmp_path / "answers", now)
    for raw in commands:
        recorder.on_message("/millbot/command", raw)
    recorder.on_message("/millbot/controller_state", states[0])  # the states of steps 1 and 2 are still in flight
    recorder.on_message("/millbot/plant_status", encode_string("{state: finished, step: 2, message: done}"))
    assert recorder.missing_at_end() == ["/millbot/controller_state (1 of 3 answers)"]
    now[0] += 1.0
    assert not recorder.done
    for raw in states[1:]:
        recorder.on_message("/millbot/controller_state", raw)
    assert recorder.missing_at_end() == []
    now[0] += 0.5
    assert recorder.done and recorder.close() == "finished"


def test_at_the_end_the_recorder_waits_for_as_many_controller_messages_as_the_plant_says_were_answered(
    tmp_path: Path,
) -> None:
    """Both controller streams can lack the same samples (seen in a CI run: 1,473 of 4,001 of each when a recorder
    stopped for 3 s closed): the plant's finished status says how many states were answered, the bag waits for them,
    then names what is still missing; one answer short after the wait is a controller that ended between its sends
    (recording.ANSWER_SLACK), not a loss."""
    short = "finished, but /millbot/command (1 of 3 answers), /millbot/controller_state (1 of 3 answers) did not"
    for delivered, reason in ((1, short), (2, "finished")):
        now = [0.0]
        recorder, commands, states = recorder_after_three_steps(tmp_path / f"answered_{delivered}", now)
        status = "{state: finished, step: 2, message: done, answered: 3}"
        recorder.on_message("/millbot/plant_status", encode_string(status))
        recorder.on_message("/millbot/command", commands[0])
        recorder.on_message("/millbot/controller_state", states[0])
        assert recorder.missing_at_end() == [
            "/millbot/command (1 of 3 answers)",
            "/millbot/controller_state (1 of 3 answers)",
        ]
        now[0] += 1.0
        assert not recorder.done  # drained, but waiting (end_wait_s = 3)
        for k in range(1, delivered):
            recorder.on_message("/millbot/command", commands[k])
            recorder.on_message("/millbot/controller_state", states[k])
        now[0] += 3.5
        assert recorder.done and recorder.close().startswith(reason)
        complete = bagio.recover(tmp_path / f"answered_{delivered}").metadata[bagio.COMPLETE_KEY]
        assert complete == ("true" if reason == "finished" else "false")


def test_at_the_end_the_recorder_waits_for_the_tf_stamps_the_plant_published(tmp_path: Path) -> None:
    """The plant's finished status says how many /tf stamps it published: a bag with fewer waits, then says so."""
    now = [0.0]
    recorder = recorder_with_plan(tmp_path / "tf", now)
    for topic, raws in plant_streams(np.arange(3) * 1_000_000, 3).items():
        for raw in raws:
            recorder.on_message(topic, raw)
    transforms = encode_transforms(
        np.array([0, 2_000_000]), ["base_link"], ["body_1"], np.zeros((2, 1, 3)), np.tile([0, 0, 0, 1.0], (2, 1, 1))
    )
    recorder.on_message("/tf", transforms[0])
    recorder.on_message(
        "/millbot/plant_status", encode_string("{state: finished, step: 2, message: done, tf_stamps: 2}")
    )
    assert recorder.missing_at_end() == ["/tf (1 of 2 published)"]
    now[0] += 1.0
    assert not recorder.done
    recorder.on_message("/tf", transforms[1])
    assert recorder.missing_at_end() == []
    now[0] += 0.5
    assert recorder.done and recorder.close() == "finished"


def test_a_recorder_paused_for_seconds_mid_run_loses_no_message(ros_graph: RosGraph, tmp_path: Path) -> None:
    """SIGSTOP the recorder for 3 s of a lockstep run (it takes nothing, its DDS threads too): the writers' and its
    readers' histories (STREAM_DEPTH) hold what came meanwhile (the plant and the controller stay until the runner
    stops them, after the recorder). A depth of 1000 lost about 2000 messages per topic here."""
    scenario = write_scenario(tmp_path / "paused.yaml", duration=4.0)
    files = params_files(
        scenario, tmp_path, {"plant": {"wait_for_recorders": 1}, "controller": {"wait_for_recorders": 1}}
    )
    nodes = start_nodes(ros_graph, files)
    wait_for_steps(tmp_path / "bag", 100, nodes["recorder"])
    os.kill(nodes["recorder"].pid, signal.SIGSTOP)
    try:
        time.sleep(3.0)
    finally:
        os.kill(nodes["recorder"].pid, signal.SIGCONT)
    assert nodes["recorder"].wait(timeout=60) == 0, nodes["recorder"].output()
    run = bagio.read_run(tmp_path / "bag")
    assert run.complete and not run.missing, run.missing
    steps = {topic: len(messages) for topic, messages in stream_payloads(run.bag).items()}
    assert steps == dict.fromkeys(STREAMS, 4001), steps
