"""millbot animate: the frames of the animation core (times as requested, geometry = forward kinematics of the recorded
q, the tool-path error of compare_metrics, the workpiece of /millbot/scene), the written MP4 and GIF (decoded, frame
count), and bad input (exit 2 naming the file, no output file left behind).

Two short `millbot sim` bags (0.5 s): robot8 on the default part (fuzzy), robot6 (seed004_id_pd, ID+PD from an
initial deviation); the videos are small (192 × 128 px, 11 frames).
"""

from __future__ import annotations

import dataclasses
import re
from pathlib import Path

import imageio_ffmpeg
import numpy as np
import pytest
from PIL import Image
from rosbags.rosbag2 import StoragePlugin, Writer

from millbot_bringup import animation, animation_video, bag_windows, bagio
from millbot_bringup.cli import main as millbot
from millbot_bringup.compare_metrics import analyse_run
from millbot_common.messages import RUN_INFO_TOPIC, TYPESTORE
from millbot_common.parameters import validate
from millbot_dynamics import load_robot
from millbot_dynamics.transforms import dh_transform
from millbot_graph import write_scenario
from millbot_planner.planner_config import PLANNER_SCHEMA, load_toolpath
from millbot_planner.scene import Workpiece, box_mesh, workpiece

DURATION = 0.5
SMALL = ["--width", "192", "--height", "128", "--fps", "10", "--speed", "0.5"]  # 0.5 s at 0.5 s/s, 10 fps: 11 frames


@pytest.fixture(scope="module")
def bags(tmp_path_factory) -> dict[str, Path]:
    root = tmp_path_factory.mktemp("animate")
    scenarios = {"robot8": str(write_scenario(root / "robot8.yaml", duration=DURATION)), "robot6": "seed004_id_pd"}
    for name, scenario in scenarios.items():
        assert millbot(["sim", scenario, "--duration", str(DURATION), "-o", str(root / name)]) == 0
    return {name: root / name / "bag" for name in scenarios}


@pytest.fixture(scope="module")
def runs(bags) -> dict[str, bagio.Run]:
    return {name: bagio.read_run(bag) for name, bag in bags.items()}


def test_frame_times_are_as_requested(runs) -> None:
    t = runs["robot8"].t
    spec = animation.timing(t, fps=10.0, speed=0.5, start=0.1, end=0.4)
    np.testing.assert_allclose(spec.times(), 0.1 + 0.05 * np.arange(7), rtol=0, atol=1e-15)
    whole = animation.timing(t)
    assert (whole.start, whole.end, whole.fps, whole.speed) == (0.0, DURATION, 20.0, 1.0)  # short run: real time
    long = animation.timing(np.arange(0, 447.001, 0.001))
    assert long.speed == pytest.approx(44.7) and len(long.times()) == 201  # a 447 s run fits 10 s of video
    rows = animation.sample_indices(t, spec.times())
    assert np.all(t[rows] <= spec.times() + 1e-12) and np.all(t[np.minimum(rows + 1, len(t) - 1)] > spec.times())
    for kwargs, message in (
        ({"start": 0.4, "end": 0.1}, "must satisfy"),
        ({"end": 9.0}, "must satisfy"),
        ({"fps": 0.0}, "fps must be > 0"),
        ({"speed": -1.0}, "speed must be > 0"),
        ({"fps": 50.0, "speed": 0.01}, "closer than the /joint_states samples"),
    ):
        with pytest.raises(ValueError, match=message):
            animation.timing(t, **kwargs)


@pytest.mark.parametrize("name", ["robot6", "robot8"])
def test_frames_are_the_forward_kinematics_of_the_recorded_q(runs, name: str) -> None:
    run = runs[name]
    scene = animation.build_scene(run, animation.timing(run.t, fps=10.0, speed=0.5))
    robot = load_robot(name)
    assert scene.frames == 11 and np.array_equal(scene.sample_times, run.t[scene.samples])
    for f in range(scene.frames):
        q = run.q[scene.samples[f]]
        tool = robot.tool_pose(q)
        np.testing.assert_allclose(scene.tool[f, 0], tool[:3, 3], rtol=0, atol=1e-12)
        np.testing.assert_allclose(scene.arm[f, -1], tool[:3, 3], rtol=0, atol=1e-12)
        np.testing.assert_allclose(scene.tool[f, 1] - scene.tool[f, 0], animation.TOOL_LENGTH * tool[:3, 2], atol=1e-12)
        np.testing.assert_allclose(scene.jig[f], robot.jig_pose(q), rtol=0, atol=1e-12)
        pose = np.eye(4)  # the joint origins by the DH product (seed 004 Eq. 6), independent of Pinocchio
        for i, row in enumerate(robot.description.dh):
            np.testing.assert_allclose(scene.arm[f, i], pose[:3, 3], rtol=0, atol=1e-12)
            pose = pose @ dh_transform(q[i], row.d, row.a, row.alpha)
        np.testing.assert_allclose(scene.arm[f, 6], pose[:3, 3], rtol=0, atol=1e-12)  # the flange
        np.testing.assert_allclose(scene.trail[scene.trail_end[f] - 1], robot.tool_pose_in_jig(q)[:3, 3], atol=1e-12)
    assert scene.platform.shape == (scene.frames, 3 if name == "robot8" else 0, 3)
    whole = analyse_run(run, name)  # the error of every sample, as `millbot compare` computes it
    index = np.searchsorted(whole.t, scene.sample_times)
    np.testing.assert_allclose(scene.error, whole.tool_position_error_norm[index], rtol=0, atol=1e-15)
    assert np.all(np.isfinite(scene.error)) and scene.error.max() > 0


def test_the_part_is_the_workpiece_of_the_bags_scene(runs) -> None:
    run = runs["robot8"]
    values = validate(PLANNER_SCHEMA, run.run_info["parameters"]["planner"], "run_info")
    kind, polygons = animation.part_polygons(run)
    assert kind == "workpiece surface"
    np.testing.assert_array_equal(polygons, workpiece(values, load_toolpath(values)).triangles)  # the planner's mesh
    box = Workpiece(box_mesh(np.array([0.1, -0.1, 0.0]), np.array([0.2, 0.1, 0.05])), "stock box")
    kind, polygons = animation.part_polygons(dataclasses.replace(run, scene=box.message()))
    assert kind == "workpiece stock box"
    np.testing.assert_array_equal(polygons, box.triangles)
    kind, polygons = animation.part_polygons(dataclasses.replace(run, scene=None))  # a bag from before /millbot/scene
    assert kind == "" and polygons.shape == (0, 3, 3)


def mp4_frames(path: Path) -> tuple[dict, int]:
    reader = imageio_ffmpeg.read_frames(str(path))
    meta = next(reader)
    return meta, sum(1 for _ in reader)


@pytest.mark.parametrize(
    "suffix, extra",
    [(".mp4", []), (".gif", []), (".gif", ["--speed", "0.01", "--end", "0.01"])],  # last: 1 ms apart, still 11
    ids=["mp4", "gif", "gif_1ms_frames"],
)
def test_animate_writes_a_video_that_decodes_with_the_expected_frame_count(
    bags, tmp_path: Path, suffix: str, extra: list[str]
) -> None:
    out = tmp_path / "video" / f"run{suffix}"
    assert millbot(["animate", str(bags["robot8"]), "-o", str(out), *SMALL, *extra]) == 0
    if suffix == ".mp4":
        meta, frames = mp4_frames(out)
        assert meta["size"] == (192, 128) and meta["fps"] == 10.0
    else:
        with Image.open(out) as gif:
            frames = gif.n_frames
            assert gif.size == (192, 128)
    assert frames == 11
    assert sorted(p.name for p in out.parent.iterdir()) == [out.name]  # no temporary file left


def no_joint_states_bag(path: Path) -> Path:
    """A closed rosbag2 bag with /millbot/run_info but no /joint_states."""
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        connection = writer.add_connection(RUN_INFO_TOPIC, "std_msgs/msg/String", typestore=TYPESTORE)
        message = TYPESTORE.types["std_msgs/msg/String"](data="scenario: {name: empty}")
        writer.write(connection, 0, TYPESTORE.serialize_cdr(message, "std_msgs/msg/String"))
    return path


def test_bad_input_exits_2_naming_the_file_and_leaves_no_output(bags, tmp_path: Path, capsys) -> None:
    not_a_bag = tmp_path / "notes.txt"
    not_a_bag.write_text("hello")
    garbage = tmp_path / "garbage"
    garbage.mkdir()
    (garbage / "garbage.mcap").write_bytes(b"this is not an MCAP file" * 10)
    out_dir = tmp_path / "out"
    cases = (
        (tmp_path / "missing", "run.mp4", "not a bag directory"),
        (not_a_bag, "run.gif", "not a bag directory"),
        (garbage, "run.mp4", "not an MCAP file|incomplete bag"),
        (no_joint_states_bag(tmp_path / "no_states"), "run.mp4", "is not a millbot run: it has no /joint_states"),
        (bags["robot8"], "run.avi", "unknown video format '.avi'"),
        (bags["robot8"], "run.mp4 --start 5", "must satisfy"),
    )
    for bag, output, message in cases:
        name, *extra = output.split()
        code = millbot(["animate", str(bag), "-o", str(out_dir / name), *SMALL, *extra])
        err = capsys.readouterr().err
        named = str(out_dir / name) if name.endswith(".avi") else str(bag)
        assert code == 2 and err.startswith("millbot animate: error: ") and named in err, (bag, err)
        assert re.search(message, err), (bag, err)
        assert not out_dir.exists() or not any(out_dir.iterdir()), list(out_dir.iterdir())


def test_a_failed_render_leaves_no_file(runs, tmp_path: Path, monkeypatch) -> None:
    run = runs["robot6"]
    scene = animation.build_scene(run, animation.timing(run.t, fps=10.0, speed=0.5))

    def fail(self, f: int) -> None:
        if f == 3:
            raise KeyboardInterrupt

    monkeypatch.setattr(animation_video._View, "update", fail)
    with pytest.raises(KeyboardInterrupt):
        animation_video.write_video(scene, tmp_path / "run.mp4", 192, 128)
    assert list(tmp_path.iterdir()) == []


def test_a_scene_gathered_window_by_window_is_the_scene_of_the_whole_run(tmp_path: Path) -> None:
    """millbot animate's way (the bag read twice in windows of 37 states, the tool path chunk by chunk from a plan in
    chunks of 100 waypoints) gives the Scene of the run read whole, array for array."""
    scenario = write_scenario(tmp_path / "chunked.yaml", duration=DURATION, planner={"chunk_waypoints": 100})
    assert millbot(["sim", str(scenario), "-o", str(tmp_path / "sim")]) == 0
    bag = tmp_path / "sim" / "bag"
    run = bagio.read_run(bag)
    assert run.plan_info["trajectory_chunks"] == 6
    spec = animation.timing(run.t, fps=10.0, speed=0.1)  # 51 frames over 5 windows of plan
    whole = animation.build_scene(run, spec)
    t = np.concatenate([window.t for window in bag_windows.read_windows(bag, 37)])
    np.testing.assert_array_equal(t, run.t)
    windowed = animation.scene_of_windows(
        lambda: bag_windows.read_windows(bag, 37), lambda: animation_video._tool_path_chunks(bag), t, spec
    )
    for field in dataclasses.fields(animation.Scene):
        a, b = getattr(whole, field.name), getattr(windowed, field.name)
        if isinstance(a, np.ndarray):
            np.testing.assert_array_equal(a, b, err_msg=field.name)
        else:
            assert a == b, field.name
    assert whole.frames == 51 and len(whole.planned) == 501 and np.isfinite(whole.error).all()
