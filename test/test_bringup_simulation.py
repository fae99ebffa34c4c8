"""`millbot sim`'s bag written part by part (simulate_to_bag) is the bag of the whole run, message for message."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml
from mcap.reader import make_reader

from millbot_bringup import simulation
from millbot_bringup.scenario import load_scenario
from millbot_bringup.simulation import simulate, simulate_to_bag, write_bag


def stored(bag: Path) -> list[tuple[str, int, bytes]]:
    """(topic, log time, payload) of every message in file order."""
    with next(bag.glob("*.mcap")).open("rb") as handle:
        return [
            (channel.topic, message.log_time, message.data)
            for _, channel, message in make_reader(handle).iter_messages(log_time_order=False)
        ]


@pytest.mark.parametrize(
    ("part_steps", "duration", "compiled"),
    [(1000, 3.0, True), (10, 0.051, False)],  # the last part one state; parts without /tf, the per-step path
)
def test_a_bag_written_part_by_part_is_the_bag_of_the_whole_run(tmp_path, monkeypatch, part_steps, duration, compiled):
    """Parts of a few steps: the latched plan with the first part, the final status with the last, the same messages
    in the same order and the same metadata as write_bag(simulate())."""
    monkeypatch.setattr(simulation, "STREAM_STEPS", part_steps)
    scenario = load_scenario("default", {"duration": duration})
    whole = write_bag(simulate(scenario, compiled=compiled), scenario, tmp_path / "whole")
    streamed = simulate_to_bag(scenario, tmp_path / "parts", compiled=compiled)
    steps = round(duration * 1000) + 1
    assert streamed.simulated_time == (steps - 1) / 1000 and streamed.wall_time > 0
    messages = stored(streamed.bag)
    assert messages == stored(whole) and len(messages) > 6 * steps
    topics = [topic for topic, _, _ in messages]
    assert topics.count("/millbot/trajectory") >= 1 and topics.count("/millbot/plant_status") == 1
    assert topics.index("/millbot/plant_status") > len(topics) - 10  # at the last stamp
    metadata = [yaml.safe_load((bag / "metadata.yaml").read_text()) for bag in (whole, streamed.bag)]
    for meta in metadata:  # the file names differ with the directories
        meta["rosbag2_bagfile_information"].pop("relative_file_paths")
        meta["rosbag2_bagfile_information"]["files"][0].pop("path")
    assert metadata[0] == metadata[1]


def test_a_simulation_runs_its_steps_in_order_once():
    from millbot_bringup.simulation import Simulation

    run = Simulation(load_scenario("default", {"duration": 0.01}))
    assert len(run.run(0, 5).q) == 5
    with pytest.raises(ValueError, match=r"next steps are 5\.\.10"):
        run.run(0, 5)
    with pytest.raises(ValueError, match="next steps"):
        run.run(5, 12)
