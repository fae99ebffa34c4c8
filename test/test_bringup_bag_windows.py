"""Reading a bag window by window (bag_windows): the windows together are read_run's series exactly, with states
re-sent across window boundaries too; each window's plan part spans its stamps; a state logged too late is refused
and compare reads that bag whole; compare's numbers and figures do not depend on the window size; compare's traced
memory does not grow with the run's length."""

from __future__ import annotations

import dataclasses
import tracemalloc
import warnings
from pathlib import Path

import numpy as np
import pytest

from bringup_synthetic import make_run
from millbot_bringup import animation, animation_video, bagio, compare
from millbot_bringup.bag_reader import STEP_TOPICS
from millbot_bringup.bag_types import JointSeries, WindowOrderError
from millbot_bringup.bag_windows import HOLD_STEPS, BagPlan, concatenated, read_windows
from millbot_bringup.bag_writer import BagWriter
from millbot_common.messages import Topic

STEP_FIELDS = (
    "joint_states",
    "command",
    "controller_state",
    "cutting_wrench",
    "generalized_force",
    "clock",
    "tool_error",
    "tf",
)
RESENT_EVERY = 301  # a state re-sent (same stamp, other values: the later copy counts) every this many states


def _error(t: np.ndarray) -> np.ndarray:
    return np.outer(np.sin(3.0 * t), np.arange(1, 7)) * 2e-4 + np.exp(-t)[:, None] * 1e-4


def _with_resent_states(run: bagio.Run) -> bagio.Run:
    """The run with every RESENT_EVERY-th state sent twice, the first copy 1 mrad off."""
    js = run.joint_states
    index = np.sort(np.concatenate([np.arange(len(js.t)), np.arange(5, len(js.t), RESENT_EVERY)]))
    first_copy = np.append(index[1:] == index[:-1], False)
    position = js.position[index] + 1e-3 * first_copy[:, None]
    resent = JointSeries(js.t[index], position, js.velocity[index], js.effort[index], js.joint_names, js.frame_ids)
    return dataclasses.replace(run, joint_states=resent)


@pytest.fixture(scope="module")
def long_bag(tmp_path_factory) -> Path:
    run = make_run("long", duration=6.0, law="fuzzy", error=_error)
    run = dataclasses.replace(run, plan_info={**run.plan_info, "chunk_waypoints": 700})
    return bagio.write_run(tmp_path_factory.mktemp("windows") / "long", _with_resent_states(run))


def _equal(a, b) -> bool:
    if a is None or b is None:
        return a is b
    if isinstance(a, np.ndarray):
        return np.array_equal(a, b)
    return all(
        np.array_equal(getattr(a, f.name), getattr(b, f.name))
        if isinstance(getattr(a, f.name), np.ndarray)
        else getattr(a, f.name) == getattr(b, f.name)
        for f in dataclasses.fields(a)
    )


@pytest.mark.parametrize("steps", [1, 200, 1000, 10**6])
def test_the_windows_together_are_the_whole_run(long_bag, steps):
    whole = bagio.read_run(long_bag)
    windows = list(read_windows(long_bag, steps))
    assert len(windows) == 1 if steps == 10**6 else len(windows) >= 5
    for name in STEP_FIELDS:
        joined = None
        for window in windows:
            joined = concatenated(joined, getattr(window, name))
        assert _equal(joined, getattr(whole, name)), name
    assert sorted(STEP_TOPICS) == sorted(
        [Topic.CLOCK, Topic.JOINT_STATES, Topic.COMMAND, Topic.CONTROLLER_STATE, Topic.CUTTING_WRENCH]
        + [Topic.GENERALIZED_FORCE, Topic.TOOL_ERROR, Topic.TF]
    )
    resent = whole.message_counts[Topic.JOINT_STATES] - len(whole.t)
    assert resent == len(range(5, 6000, RESENT_EVERY))  # every re-sent state read once, the later copy
    for window in windows:
        assert window.message_counts == whole.message_counts and window.plan_info == whole.plan_info
        assert window.run_info == whole.run_info and window.plant_status == whole.plant_status
        assert window.metadata == whole.metadata and window.tf_static.children == whole.tf_static.children
        plan = window.trajectory  # the plan chunks that span the window's states, joined
        assert plan.t[0] <= window.t[0] and plan.t[-1] >= window.t[-1]
        first = int(np.searchsorted(whole.trajectory.t, plan.t[0]))
        part = slice(first, first + len(plan.t))
        assert np.array_equal(plan.q, whole.trajectory.q[part]) and np.array_equal(plan.t, whole.trajectory.t[part])
        assert len(plan.t) <= 2 * 700 + len(window.t)
        path = window.tool_path  # 51 poses in one chunk, the last at 5.88 s
        assert path.t[0] <= window.t[0] and path.t[-1] >= min(window.t[-1], whole.tool_path.t[-1])


def test_the_plan_index_reads_the_whole_plan_chunk_by_chunk(long_bag):
    whole = bagio.read_run(long_bag)
    with BagPlan(long_bag) as plan:
        chunks = list(plan.messages(Topic.TRAJECTORY))
        assert len(chunks) == 9 and plan.waypoints(Topic.TRAJECTORY) == len(whole.trajectory.t)
        assert np.array_equal(np.concatenate([chunks[0].q] + [c.q[1:] for c in chunks[1:]]), whole.trajectory.q)
        assert plan.waypoints(Topic.TOOL_PATH) == len(whole.tool_path.t)


def _rewritten(source: Path, target: Path, topic: str, late: int) -> Path:
    """The bag's messages again, message ``late`` of ``topic`` logged at the end (a log time after every other)."""
    from mcap.reader import make_reader

    with (source / f"{source.name}.mcap").open("rb") as handle:
        records = [(c.topic, m.log_time, m.data) for _, c, m in make_reader(handle).iter_messages()]
    of_topic = [i for i, r in enumerate(records) if r[0] == topic]
    moved, _, data = records.pop(of_topic[late])
    records.append((moved, records[-1][1] + 1, data))
    with BagWriter(target, custom_data={}) as writer:
        for name, log_time, data in records:
            writer.write(name, log_time, data)
        writer.close(complete=True, stop_reason="finished")
    return target


@pytest.mark.parametrize("topic", [Topic.JOINT_STATES, Topic.CONTROLLER_STATE, Topic.CUTTING_WRENCH])
def test_a_message_logged_long_after_its_stamp_is_refused_and_compare_reads_that_bag_whole(long_bag, tmp_path, topic):
    late = _rewritten(long_bag, tmp_path / "late", topic, late=100)
    stamp = r"0\.(099|100)0+"  # message 100 of the topic: states are re-sent, so the 100th state message is at 0.099 s
    with pytest.raises(WindowOrderError, match=rf"a {topic} message stamped {stamp} s is logged after the window"):
        list(read_windows(late, 200))
    near = _rewritten(long_bag, tmp_path / "near", topic, late=len(bagio.read_run(long_bag).t) - HOLD_STEPS // 2)
    assert len(list(read_windows(near, 200))) >= 5  # within the held-back states: still read in windows
    with pytest.warns(UserWarning, match="reading it whole"):
        windowed = compare.compare_runs([late], tmp_path / "cmp", window_steps=200).runs[0]
    whole = compare.compare_runs([late], tmp_path / "cmp_whole", window_steps=10**6).runs[0]
    assert windowed.position_error_rms.tolist() == whole.position_error_rms.tolist()


def test_without_a_plan_windows_without_commands_evaluate_nothing(tmp_path):
    """q_d from the commands (no /millbot/trajectory): a window whose commands are all missing evaluates no state,
    as the whole run does not evaluate those states."""
    run = make_run("noplan", duration=3.0, law="fuzzy", error=_error)
    command = run.command
    keep = (np.arange(len(command.t)) % 3 != 0) & ((command.t < 0.4) | (command.t > 1.2))
    run = dataclasses.replace(
        run,
        trajectory=None,
        command=JointSeries(
            command.t[keep], command.position[keep], command.velocity[keep], command.effort[keep],
            command.joint_names, command.frame_ids,
        ),
    )  # fmt: skip
    bag = bagio.write_run(tmp_path / "noplan", run)
    whole = compare.compare_runs([bag], tmp_path / "whole", figures=False, window_steps=10**6).runs[0]
    windowed = compare.compare_runs([bag], tmp_path / "windowed", figures=False, window_steps=64).runs[0]
    assert windowed.samples == whole.samples == int(np.sum(keep))
    np.testing.assert_allclose(windowed.position_error_rms, whole.position_error_rms, rtol=1e-12)


def test_plan_times_that_do_not_increase_are_refused_beyond_the_run_too(tmp_path):
    run = make_run("backwards", duration=1.0, law="fuzzy")
    plan = run.trajectory
    t = np.append(plan.t, [plan.t[-1] + 0.002, plan.t[-1] + 0.001])  # two waypoints past the last state, swapped
    extend = lambda a: np.vstack([a, a[-1:], a[-1:]])  # noqa: E731
    run = dataclasses.replace(
        run, trajectory=dataclasses.replace(plan, t=t, q=extend(plan.q), qd=extend(plan.qd), qdd=extend(plan.qdd))
    )
    bag = bagio.write_run(tmp_path / "backwards", run)
    with pytest.raises(bagio.BagError, match="times are not increasing"):
        list(read_windows(bag, 200))
    with pytest.raises(bagio.BagError, match="times are not increasing"):
        compare.compare_runs([bag], tmp_path / "out", figures=False)


def test_compare_does_not_depend_on_the_window_size(long_bag, tmp_path):
    one = compare.compare_runs([long_bag], tmp_path / "one", window_steps=10**6)
    many = compare.compare_runs([long_bag], tmp_path / "many", window_steps=150)
    a, b = one.runs[0], many.runs[0]
    assert (a.label, a.law, a.samples, a.duration_s, a.complete) == (
        b.label,
        b.law,
        b.samples,
        b.duration_s,
        b.complete,
    )
    for name in ("position_error_rms", "position_error_max", "torque_peak", "torque_rms"):
        np.testing.assert_allclose(getattr(b, name), getattr(a, name), rtol=1e-12, err_msg=name)
    for name in ("tool_position_error_rms_m", "tool_position_error_max_m", "tool_orientation_error_rms_rad"):
        assert getattr(b, name) == pytest.approx(getattr(a, name), rel=1e-12), name
    assert b.settling_time_s == a.settling_time_s or (np.isnan(a.settling_time_s) and np.isnan(b.settling_time_s))
    assert [f.name for f in one.files] == [f.name for f in many.files]


def _traced_peak(bag: Path, out: Path) -> int:
    tracemalloc.start()
    try:
        compare.compare_runs([bag], out, window_steps=1000, max_plot_points=200)
        return tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()


def test_compare_memory_does_not_grow_with_the_run(tmp_path, monkeypatch):
    """A run 10 times longer: compare's peak of traced allocations within 20 % (windows of 1000 states). The figures'
    curves are gathered but not drawn (drawing ~200 points a curve costs the same for any run)."""
    monkeypatch.setattr(compare.Figures, "all", lambda self: [])
    peaks = []
    for duration in (5.0, 50.0):
        run = make_run(f"d{duration:g}", duration=duration, law="fuzzy", error=_error)
        run = dataclasses.replace(run, plan_info={**run.plan_info, "chunk_waypoints": 500})
        bag = bagio.write_run(tmp_path / f"d{duration:g}", run)
        if not peaks:
            compare.compare_runs([bag], tmp_path / "warm", window_steps=1000)  # imports and caches, once
        peaks.append(_traced_peak(bag, tmp_path / f"out{duration:g}"))
    assert peaks[1] < 1.2 * peaks[0], [p / 1e6 for p in peaks]


def test_animate_draws_the_frames_of_the_run_read_whole_in_windows_or_after_a_late_message(long_bag, tmp_path):
    """millbot animate in windows of 200 states (the trajectory in 9 chunks, states re-sent across window boundaries)
    and, for a bag with a state logged long after its stamp, read whole with a warning: both the Scene of read_run's
    Run."""
    near = _rewritten(long_bag, tmp_path / "near", Topic.JOINT_STATES, late=len(bagio.read_run(long_bag).t) - 10)
    late = _rewritten(long_bag, tmp_path / "late", Topic.JOINT_STATES, late=100)
    scenes = []
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(animation_video, "read_windows", lambda bag: read_windows(bag, 200))
        patch.setattr(animation_video, "write_video", lambda scene, *args: scenes.append(scene))
        with warnings.catch_warnings():
            warnings.simplefilter("error")  # in windows: no warning
            animation_video.animate(near, tmp_path / "near.gif", fps=10.0, speed=1.0)
        with pytest.warns(UserWarning, match="reading it whole"):
            animation_video.animate(late, tmp_path / "late.gif", fps=10.0, speed=1.0)
    for bag, scene in zip((near, late), scenes):
        run = bagio.read_run(bag)
        whole = animation.build_scene(run, animation.timing(run.t, fps=10.0, speed=1.0))
        assert scene.frames == 60 and len(scene.planned) == len(run.tool_path.t)  # 50 poses: all drawn
        for field in dataclasses.fields(animation.Scene):
            a, b = getattr(whole, field.name), getattr(scene, field.name)
            assert np.array_equal(a, b, equal_nan=True) if isinstance(a, np.ndarray) else a == b, field.name
