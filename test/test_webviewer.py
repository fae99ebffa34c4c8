"""A recorded bag opened in a web build of Foxglove Studio (headless Chromium) draws the robot (issue 18 item 5).

npm has no Lichtblick web build (@lichtblick/suite is the extension API's typings only); the web build here is the
prebuilt bundle of Foxglove Studio 1.48.0 in npm's @foxglove/studio-base, the code base Lichtblick forked. It and
Debian's chromium are not part of `make build`: `scripts/install_webviewer.sh` installs them, and without them this
test is skipped. The page, the bag and the layout are served on 127.0.0.1 only (scripts/webviewer/).
"""

import json
import sys
from pathlib import Path

import pytest

from millbot_bringup.scenario import load_scenario
from millbot_bringup.simulation import simulate, write_bag

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "scripts" / "webviewer"))
import webviewer  # noqa: E402

LAYOUT = ROOT / "config" / "foxglove" / "millbot.json"
MIN_ROBOT_PIXELS = 1500

needs_viewer = pytest.mark.skipif(webviewer.missing() is not None, reason=str(webviewer.missing()))


@pytest.fixture(scope="module")
def bag(tmp_path_factory):
    """The .mcap of a fresh `millbot sim default --duration 1` run."""
    scenario = load_scenario("default", {"duration": 1.0})
    directory = write_bag(simulate(scenario), scenario, tmp_path_factory.mktemp("sim") / "bag")
    (mcap,) = Path(directory).glob("*.mcap")
    return mcap


def test_the_robot_pixel_criterion_ignores_text_and_lines():
    """robot_pixels counts solid white surfaces only: white text and one-pixel white lines count nothing."""
    import io

    from PIL import Image, ImageDraw

    image = Image.new("RGB", (400, 200), (21, 21, 26))
    draw = ImageDraw.Draw(image)
    draw.text((10, 10), "link_1 base_link tool jig", fill=(255, 255, 255))
    draw.line((0, 100, 399, 120), fill=(255, 255, 255), width=2)
    png = io.BytesIO()
    image.save(png, "PNG")
    assert webviewer.robot_pixels(png.getvalue()) == 0
    draw.rectangle((200, 50, 260, 70), fill=(230, 230, 230))  # a 61 x 21 px "cylinder"
    png = io.BytesIO()
    image.save(png, "PNG")
    assert webviewer.robot_pixels(png.getvalue()) == (61 - 8) * (21 - 8)


@needs_viewer
def test_a_recorded_bag_opened_with_the_layout_draws_the_robot(bag, tmp_path):
    """The viewer opens the bag from a loopback URL with the layout, and its 3-D panel draws the URDF from
    /robot_description posed by /tf: enough solid white pixels in the panel's canvas. Nothing is fetched from
    another host."""
    shot = tmp_path / "webviewer.png"
    result = webviewer.shoot(bag, shot, LAYOUT, timeout=180, min_pixels=MIN_ROBOT_PIXELS)
    report = json.dumps({k: v for k, v in result.items() if k != "console"}, indent=1)
    assert "bag.mcap" in result["title"], f"the page did not open the bag: {report}\n" + "\n".join(result["console"])
    assert result["foreign_requests"] == [], report
    assert result["robot_pixels"] >= MIN_ROBOT_PIXELS, f"no robot in {shot}: {report}\n" + "\n".join(result["console"])
