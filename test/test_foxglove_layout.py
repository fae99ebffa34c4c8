"""config/foxglove/*.json: generated from the topic table, and every topic and message path it uses is in our bags."""

import json
import math
import re
from pathlib import Path

import pytest

from millbot_bringup.bag_reader import raw_messages
from millbot_bringup.foxglove_layout import LAYOUTS, text
from millbot_bringup.scenario import load_scenario
from millbot_bringup.simulation import simulate, write_bag
from millbot_common.messages import TOPIC_BY_NAME, TYPESTORE

FOLDER = Path(__file__).resolve().parents[1] / "config" / "foxglove"
SCENARIOS = {"robot8": "default", "robot6": "seed002_trajectory"}
STEP = re.compile(r"\.(\w+)|\[(\d+)\]")


@pytest.fixture(scope="module", params=sorted(LAYOUTS))
def layout_and_bag(request, tmp_path_factory):
    """(file name, the layout, the messages of a short `millbot sim` bag of the layout's robot)."""
    robot = LAYOUTS[request.param]
    scenario = load_scenario(SCENARIOS[robot], {"duration": 0.1})
    bag = write_bag(simulate(scenario), scenario, tmp_path_factory.mktemp(robot) / "bag")
    return request.param, json.loads((FOLDER / request.param).read_text()), raw_messages(bag)


def resolve(message, path: str) -> object:
    """The value a Foxglove message path's fields and indices (``.field[index]...``) select in a message."""
    value, end = message, 0
    for match in STEP.finditer(path):
        assert match.start() == end, f"cannot parse {path!r} at {path[end:]!r}"
        value = getattr(value, match[1]) if match[1] else value[int(match[2])]
        end = match.end()
    assert end == len(path), f"cannot parse {path!r} at {path[end:]!r}"
    return value


def test_the_shipped_layouts_are_the_generated_ones():
    for name, robot in LAYOUTS.items():
        assert (FOLDER / name).read_text() == text(robot), f"{name}: run python -m millbot_bringup.foxglove_layout"


def test_every_topic_and_message_path_of_the_layout_is_in_the_bag(layout_and_bag):
    name, layout, messages = layout_and_bag
    panels = layout["configById"]
    topics = set(panels["3D!millbot"]["topics"]) | {panels["RawMessages!plant_status"]["topicPath"]}
    paths = [series["value"] for panel in panels.values() for series in panel.get("paths", [])]
    assert len(paths) >= 20
    for value in paths:
        topic, field_path = re.match(r"(/[\w/]+?)(\..*)$", value).groups()
        topics.add(topic)
        message = TYPESTORE.deserialize_cdr(messages[topic][-1], TOPIC_BY_NAME[topic].msgtype)
        number = resolve(message, field_path)
        assert isinstance(number, float) and math.isfinite(number), (name, value, number)
    assert topics <= set(TOPIC_BY_NAME), topics - set(TOPIC_BY_NAME)
    assert all(messages.get(topic) for topic in topics), [topic for topic in topics if not messages.get(topic)]
    assert {"/robot_description", "/millbot/scene", "/millbot/tool_path", "/millbot/tool_error"} <= topics


def test_the_mosaic_shows_every_panel_once(layout_and_bag):
    _, layout, _ = layout_and_bag

    def leaves(node) -> list[str]:
        return [node] if isinstance(node, str) else leaves(node["first"]) + leaves(node["second"])

    assert sorted(leaves(layout["layout"])) == sorted(layout["configById"])
