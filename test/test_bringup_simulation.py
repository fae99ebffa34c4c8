"""`millbot sim`'s bag written part by part (simulate_to_bag) is the bag of the whole run, message for message."""

from __future__ import annotations

import tracemalloc
from pathlib import Path

import pytest
import yaml
from mcap.reader import make_reader

from millbot_bringup import bag_writer, simulation
from millbot_bringup.scenario import load_scenario
from millbot_bringup.simulation import Simulation, simulate, simulate_to_bag, write_bag


def stored(bag: Path) -> list[tuple[str, int, bytes]]:
    """(topic, log time, payload) of every message in file order."""
    with next(bag.glob("*.mcap")).open("rb") as handle:
        return [
            (channel.topic, message.log_time, message.data)
            for _, channel, message in make_reader(handle).iter_messages(log_time_order=False)
        ]


@pytest.mark.parametrize(
    ("part_steps", "duration", "compiled", "settings"),
    [
        (1000, 3.0, True, ()),  # the plan one chunk
        (10, 0.051, False, ()),  # the last part one state; parts without /tf, the per-step path
        # the plan made again chunk by chunk: parts across chunk boundaries, waypoints between the control steps
        (250, 3.0, True, ("planner.chunk_waypoints=150", "plan_rate=250")),
        (137, 2.0, False, ("planner.chunk_waypoints=300", "planner.redundancy.tool_spin=fixed")),
    ],
)
def test_a_bag_written_part_by_part_is_the_bag_of_the_whole_run(
    tmp_path, monkeypatch, part_steps, duration, compiled, settings
):
    """Parts of a few steps: the latched plan with the first part, the final status with the last, the same messages
    in the same order and the same metadata as write_bag(simulate()), whose plan is made whole."""
    monkeypatch.setattr(simulation, "STREAM_STEPS", part_steps)
    scenario = load_scenario("default", {"duration": duration}, settings=settings)
    whole = write_bag(simulate(scenario, compiled=compiled), scenario, tmp_path / "whole")
    streamed = simulate_to_bag(scenario, tmp_path / "parts", compiled=compiled)
    steps = round(duration * 1000) + 1
    assert streamed.simulated_time == (steps - 1) / 1000 and streamed.wall_time > 0
    messages = stored(streamed.bag)
    assert messages == stored(whole) and len(messages) > 6 * steps
    topics = [topic for topic, _, _ in messages]
    chunks = topics.count("/millbot/trajectory")
    assert chunks == topics.count("/millbot/tool_path") and chunks > (4 if settings else 0)
    assert topics.count("/millbot/plant_status") == 1
    assert topics.index("/millbot/plant_status") > len(topics) - 10  # at the last stamp
    metadata = [yaml.safe_load((bag / "metadata.yaml").read_text()) for bag in (whole, streamed.bag)]
    for meta in metadata:  # the file names differ with the directories
        meta["rosbag2_bagfile_information"].pop("relative_file_paths")
        meta["rosbag2_bagfile_information"]["files"][0].pop("path")
    assert metadata[0] == metadata[1]


def test_a_streamed_simulation_holds_only_the_plan_chunks_its_part_spans():
    """Parts of 0.25 s on chunks of 0.596 s: each part's reference holds at most two chunks, and they span it."""
    scenario = load_scenario("default", {"duration": 3.0}, settings=("planner.chunk_waypoints=150", "plan_rate=250"))
    run = Simulation(scenario, streamed=True)
    assert run.plan.info.trajectory_chunks == 6
    for first in range(0, run.steps, 250):
        stop = min(first + 250, run.steps)
        run.run(first, stop)
        held = run.controller.trajectory
        assert len(run.plan.kept) <= 2 and held.t[0] <= first / 1000 and held.t[-1] >= (stop - 1) / 1000


def test_millbot_sim_memory_does_not_grow_with_the_run(tmp_path, monkeypatch):
    """issue 13: the traced peak of simulate_to_bag (plan, parts, bag writing) for a 20 s and a 200 s run of a cheap
    scenario (100 Hz, a 10-minute path) are within 20 % of each other, with parts, writer windows and plan chunks of
    a few seconds so that both runs reach the steady state. Made whole, the plan alone would add 9 MB at 200 s."""
    monkeypatch.setattr(simulation, "STREAM_STEPS", 1024)
    monkeypatch.setattr(bag_writer, "WINDOW_STEPS", 1024)
    cheap = (
        "control_rate=100",
        "planner.spindle_rpm=200",
        "planner.ik.max_joint_step=0.2",
        "planner.chunk_waypoints=500",
    )
    peaks = []
    for duration in (20.0, 200.0):
        scenario = load_scenario("default", {"duration": duration}, settings=cheap)
        tracemalloc.start()
        try:
            result = simulate_to_bag(scenario, tmp_path / f"{duration:g}" / "bag")
            peaks.append(tracemalloc.get_traced_memory()[1])
        finally:
            tracemalloc.stop()
        assert result.simulated_time == duration
    assert peaks[1] < 1.2 * peaks[0], [f"{peak / 1e6:.1f} MB" for peak in peaks]


def test_a_simulation_runs_its_steps_in_order_once():
    run = Simulation(load_scenario("default", {"duration": 0.01}))
    assert len(run.run(0, 5).q) == 5
    with pytest.raises(ValueError, match=r"next steps are 5\.\.10"):
        run.run(0, 5)
    with pytest.raises(ValueError, match="next steps"):
        run.run(5, 12)
