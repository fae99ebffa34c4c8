"""`millbot sim`'s bag written part by part (simulate_to_bag) is the bag of the whole run, message for message."""

from __future__ import annotations

from pathlib import Path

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


def test_a_bag_written_part_by_part_is_the_bag_of_the_whole_run(tmp_path, monkeypatch):
    """Parts of 1000 steps over 3001 (the last part one state): the latched plan with the first part, the final
    status with the last, the same messages in the same order and the same metadata as write_bag(simulate())."""
    monkeypatch.setattr(simulation, "STREAM_STEPS", 1000)
    scenario = load_scenario("default", {"duration": 3.0})
    whole = write_bag(simulate(scenario), scenario, tmp_path / "whole")
    streamed = simulate_to_bag(scenario, tmp_path / "parts")
    assert streamed.simulated_time == 3.0 and streamed.wall_time > 0
    messages = stored(streamed.bag)
    assert messages == stored(whole) and len(messages) > 6 * 3001
    topics = [topic for topic, _, _ in messages]
    assert topics.count("/millbot/trajectory") >= 1 and topics.count("/millbot/plant_status") == 1
    assert topics.index("/millbot/plant_status") > len(topics) - 10  # at the last stamp
    metadata = [yaml.safe_load((bag / "metadata.yaml").read_text()) for bag in (whole, streamed.bag)]
    for meta in metadata:  # the file names differ with the directories
        meta["rosbag2_bagfile_information"].pop("relative_file_paths")
        meta["rosbag2_bagfile_information"]["files"][0].pop("path")
    assert metadata[0] == metadata[1]
