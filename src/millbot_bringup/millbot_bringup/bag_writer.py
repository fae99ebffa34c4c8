"""Bag writer (no rclpy): record millbot runs into one rosbag2 MCAP bag (layout: ``bag_types``), crash-safely.

Crash safety: rosbags' MCAP writer keeps the current chunk (up to 1 MiB) in memory and writes the
summary, footer and metadata.yaml only on close. ``BagWriter`` therefore closes the chunk and flushes
the file to the OS every ``flush_period_s`` (and after run_info), so a SIGKILL loses at most that
much; the cut-off file (no summary, no footer, no metadata.yaml) is read back with
``bag_recovery.recover``. A clean stop (SIGINT/SIGTERM handled by the caller, an exception inside
``with``) closes the bag completely.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from types import TracebackType
from typing import Any

import numpy as np
import yaml
from rosbags.interfaces import Connection
from rosbags.rosbag2 import CompressionFormat, CompressionMode, StoragePlugin, Writer
from rosbags.rosbag2.errors import WriterError
from rosbags.rosbag2.storage_mcap import McapWriter

from millbot_common.messages import (
    RUN_INFO_TOPIC,
    TOPICS,
    TYPESTORE,
    Topic,
    TopicSpec,
    chunk_bounds,
    encode_clock,
    encode_controller_state,
    encode_generalized_force,
    encode_joint_states,
    encode_path,
    encode_static_transforms,
    encode_string,
    encode_tool_errors,
    encode_trajectory,
    encode_transforms,
    encode_wrenches,
    offered_qos,
    seconds_to_ns,
)

from .bag_types import (
    COMPLETE_KEY,
    FORMAT,
    FORMAT_KEY,
    RUN_INFO_KEY,
    SCENARIO_KEY,
    STOP_REASON_KEY,
    BagError,
    Run,
    ToolPathSeries,
    Trajectory,
)

BAG_VERSION = 9


def scenario_name(run_info: Any) -> str:
    """Scenario name in a run_info mapping: ``scenario`` (a string, or a mapping with ``name``), else ''."""
    scenario = run_info.get("scenario") if isinstance(run_info, Mapping) else None
    if isinstance(scenario, Mapping):
        scenario = scenario.get("name")
    return scenario if isinstance(scenario, str) else ""


COMPRESSIONS = ("zstd", "none")  # of the MCAP chunks a BagWriter writes


def close_pending_chunk(storage: object) -> None:
    """Write rosbags' pending MCAP chunk to the file now and flush it to the OS.

    The only use of rosbags' private API (``McapWriter.chunk.msgs``, ``close_chunk()``, ``bio``; rosbags 0.11.9):
    its writer keeps the current chunk (up to 1 MiB) in memory until it is full or the bag is closed, and offers
    no public flush. test_bringup_bag_io.py fails by name if a rosbags release changes these.
    """
    if isinstance(storage, McapWriter) and storage.chunk.msgs:
        storage.close_chunk()
        storage.bio.flush()


class BagWriter:
    """Writes serialized messages of the millbot topics into one new rosbag2 MCAP bag, crash-safely."""

    def __init__(
        self,
        bag_dir: str | Path,
        *,
        topics: Sequence[TopicSpec] = TOPICS,
        flush_period_s: float = 0.5,
        custom_data: Mapping[str, str] | None = None,
        compression: str = "zstd",
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.path = Path(bag_dir)
        if compression not in COMPRESSIONS:
            raise BagError(f"{self.path}: compression must be one of {list(COMPRESSIONS)}, got {compression!r}")
        try:
            self._writer = Writer(self.path, version=BAG_VERSION, storage_plugin=StoragePlugin.MCAP)
            if compression == "zstd":  # each MCAP chunk zstd-compressed (rosbag2's storage compression for MCAP)
                self._writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
            self._writer.open()
        except WriterError as exc:
            raise BagError(f"{self.path}: cannot create the bag ({exc}); bags are never overwritten") from exc
        self._topics = {spec.name: spec for spec in topics}
        self._connections: dict[str, Connection] = {}
        for key, value in {FORMAT_KEY: FORMAT, COMPLETE_KEY: "false", **(custom_data or {})}.items():
            self.set_custom_data(key, value)
        self._flush_period = flush_period_s
        self._clock = clock
        self._last_flush = clock()
        self.counts = {name: 0 for name in self._topics}

    @property
    def is_open(self) -> bool:
        """True until ``close``."""
        return self._writer.storage is not None

    def set_custom_data(self, key: str, value: str) -> None:
        """Store a string in the bag's custom metadata (written on close)."""
        if not isinstance(value, str):
            raise BagError(f"{self.path}: custom metadata '{key}' must be a string, got {type(value).__name__}")
        self._writer.set_custom_data(key, value)

    def write(self, topic: str, log_time_ns: int, raw: bytes | memoryview) -> None:
        """Append one serialized message with its log time [ns of simulation time]."""
        if topic not in self._topics:
            raise BagError(f"{self.path}: topic {topic} is not recorded (known: {sorted(self._topics)})")
        if not self.is_open:
            raise BagError(f"{self.path}: write to {topic} after close")
        if topic not in self._connections:  # topics appear with their first message: no empty channels
            spec = self._topics[topic]
            self._connections[topic] = self._writer.add_connection(
                topic, spec.msgtype, typestore=TYPESTORE, offered_qos_profiles=[offered_qos(spec)]
            )
        self._writer.write(self._connections[topic], int(log_time_ns), raw)
        self.counts[topic] += 1
        self.flush_if_due()

    def write_series(self, topic: str, log_times_ns: Sequence[int] | np.ndarray, raws: Sequence[bytes]) -> None:
        """Append many serialized messages of one topic (e.g. from ``messages.encode_*``)."""
        if len(log_times_ns) != len(raws):
            raise BagError(f"{self.path}: {topic}: {len(log_times_ns)} log times for {len(raws)} messages")
        for log_time, raw in zip(np.asarray(log_times_ns, dtype=np.int64).tolist(), raws):
            self.write(topic, log_time, raw)

    def write_run_info(self, run_info_yaml: str, log_time_ns: int = 0) -> None:
        """Record /millbot/run_info (scenario + resolved parameters) as a message and as custom metadata."""
        try:
            info = yaml.safe_load(run_info_yaml)
        except yaml.YAMLError as exc:
            raise BagError(f"{self.path}: run_info is not valid YAML: {exc}") from exc
        self.set_custom_data(RUN_INFO_KEY, run_info_yaml)
        self.set_custom_data(SCENARIO_KEY, scenario_name(info))
        self.write(RUN_INFO_TOPIC, log_time_ns, encode_string(run_info_yaml))
        self.flush()

    def flush(self) -> None:
        """Close the pending MCAP chunk and hand the file to the OS, so a killed process keeps it."""
        close_pending_chunk(self._writer.storage)
        self._last_flush = self._clock()

    def flush_if_due(self) -> None:
        """``flush`` if ``flush_period_s`` has passed since the last one (call it from a timer too)."""
        if self.is_open and self._clock() - self._last_flush >= self._flush_period:
            self.flush()

    def close(self, *, complete: bool, stop_reason: str) -> None:
        """Write summary, footer and metadata.yaml with ``millbot.complete``/``stop_reason``; idempotent."""
        if not self.is_open:
            return
        self.set_custom_data(COMPLETE_KEY, "true" if complete else "false")
        self.set_custom_data(STOP_REASON_KEY, stop_reason)
        self._writer.close()

    def __enter__(self) -> BagWriter:
        return self

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, traceback: TracebackType | None
    ) -> None:
        if exc is None:
            self.close(complete=True, stop_reason="closed")
        else:
            self.close(complete=False, stop_reason=f"error: {type(exc).__name__}: {exc}")


WINDOW_STEPS = 4096  # joint states of a part per window (_write_windows): one window's messages are encoded at a time

Encoder = Callable[[int, int], list[bytes]]  # messages a..b − 1 of a series, serialized
HEAD_TOPICS = frozenset(
    {Topic.ROBOT_DESCRIPTION, Topic.PLAN_INFO, Topic.TRAJECTORY, Topic.TOOL_PATH, Topic.SCENE, Topic.TF_STATIC}
)
"""The latched topics, written once at the run's start by its first part; encoded one message at a time as they are
written (the plan's chunks are 1.1 MB each), the streams a window at a time."""


def trajectory_message(trajectory: Trajectory) -> bytes:
    """A /millbot/trajectory message of (a chunk of) a bag's trajectory."""
    p = trajectory
    return encode_trajectory(p.joint_names, p.t, p.q, p.qd, p.qdd)


def tool_path_message(tool_path: ToolPathSeries) -> bytes:
    """A /millbot/tool_path message of (a chunk of) a bag's planned tool poses."""
    tp = tool_path
    return encode_path(seconds_to_ns(tp.t), tp.positions, tp.quaternions, tp.frame_id)


@dataclass(frozen=True)
class PlanMessages:
    """A bag's plan chunks: (count, encoder of message i) for /millbot/trajectory and for /millbot/tool_path, each
    message encoded when it is written (None: the bag has no such topic)."""

    trajectory: tuple[int, Callable[[int], bytes]] | None
    tool_path: tuple[int, Callable[[int], bytes]] | None

    @classmethod
    def of_run(cls, run: Run) -> PlanMessages:
        """The chunks of a Run's whole trajectory and tool path, in its plan_info's chunk_waypoints (none: one)."""
        waypoints = int(run.plan_info.get("chunk_waypoints", 0)) or None  # the planner's chunks (whole plan: one)
        p, tp = run.trajectory, run.tool_path

        def chunks(count: int) -> list[tuple[int, int]]:
            return chunk_bounds(count, waypoints or max(count, 2))

        trajectory = tool_path = None
        if p is not None:
            bounds = chunks(len(p.t))
            trajectory = (
                len(bounds),
                lambda i: trajectory_message(
                    Trajectory(p.joint_names, *(x[slice(*bounds[i])] for x in (p.t, p.q, p.qd, p.qdd)))
                ),
            )
        if tp is not None:
            path_bounds = chunks(len(tp.t))
            tool_path = (
                len(path_bounds),
                lambda i: tool_path_message(
                    ToolPathSeries(
                        tp.frame_id, *(x[slice(*path_bounds[i])] for x in (tp.t, tp.positions, tp.quaternions))
                    )
                ),
            )
        return cls(trajectory, tool_path)


def _series(
    run: Run, start: int, head: bool = True, tail: bool = True, plan: PlanMessages | None = None
) -> list[tuple[str, np.ndarray, Encoder]]:
    """Every topic of a Run as (topic, log times ns, encoder of a range of its messages), in the order ties are
    written: latched topics at ``start`` (the run's first stamp), plant_status messages at ``start`` but the last one,
    at the last stamp. A part of a run (write_runs) has the latched topics and the first statuses only as the ``head``,
    the last status only as the ``tail``. The plan's chunks are ``plan``'s, by default the Run's own."""
    js = run.joint_states
    end = int(seconds_to_ns(js.t[-1])) if len(js.t) else 0
    series: list[tuple[str, np.ndarray, Encoder]] = []

    def add(topic: str, stamps: Any, encode: Encoder) -> None:
        if head or topic not in HEAD_TOPICS:
            series.append((topic, np.asarray(stamps, dtype=np.int64).reshape(-1), encode))

    def each(encode_one: Callable[[int], bytes]) -> Encoder:
        return lambda a, b: [encode_one(i) for i in range(a, b)]

    add(Topic.ROBOT_DESCRIPTION, start, each(lambda i: encode_string(run.robot_description)))
    add(Topic.PLAN_INFO, start, each(lambda i: encode_string(yaml.safe_dump(run.plan_info, sort_keys=False))))
    if plan is None:
        plan = PlanMessages.of_run(run)
    for topic, messages in ((Topic.TRAJECTORY, plan.trajectory), (Topic.TOOL_PATH, plan.tool_path)):
        if messages is not None:
            add(topic, [start] * messages[0], each(messages[1]))
    statuses = run.plant_status
    chosen = [i for i in range(len(statuses)) if (tail if i == len(statuses) - 1 else head)]
    add(
        Topic.PLANT_STATUS,
        [end if i == len(statuses) - 1 else start for i in chosen],
        each(lambda i: encode_string(yaml.safe_dump(statuses[chosen[i]], sort_keys=False))),
    )
    clock = seconds_to_ns(run.clock)
    add(Topic.CLOCK, clock, lambda a, b: encode_clock(clock[a:b]))
    for topic, joints in ((Topic.JOINT_STATES, js), (Topic.COMMAND, run.command)):
        stamps = seconds_to_ns(joints.t)

        def joint_states(a: int, b: int, joints=joints, stamps=stamps) -> list[bytes]:
            return encode_joint_states(
                stamps[a:b],
                joints.joint_names or js.joint_names,
                joints.position[a:b],
                joints.velocity[a:b],
                joints.effort[a:b],
                joints.frame_ids[0] if joints.frame_ids else "",
            )

        add(topic, stamps, joint_states)
    cs, wr, gf = run.controller_state, run.cutting_wrench, run.generalized_force
    add(Topic.CONTROLLER_STATE, seconds_to_ns(cs.t), lambda a, b: encode_controller_state(cs.t[a:b], cs.block[a:b]))
    wrench_stamps = seconds_to_ns(wr.t)
    add(Topic.CUTTING_WRENCH, wrench_stamps, lambda a, b: encode_wrenches(wrench_stamps[a:b], wr.values[a:b]))
    add(Topic.GENERALIZED_FORCE, seconds_to_ns(gf.t), lambda a, b: encode_generalized_force(gf.t[a:b], gf.values[a:b]))
    if run.scene is not None:
        add(Topic.SCENE, start, each(lambda i: run.scene))
    if run.tool_error is not None:
        error_stamps, errors = seconds_to_ns(run.tool_error.t), run.tool_error.values
        add(Topic.TOOL_ERROR, error_stamps, lambda a, b: encode_tool_errors(error_stamps[a:b], errors[a:b]))
    if run.tf_static is not None:
        fixed = run.tf_static
        add(
            Topic.TF_STATIC,
            start,
            each(
                lambda i: encode_static_transforms(
                    fixed.parents, fixed.children, fixed.translations[0], fixed.quaternions[0]
                )
            ),
        )
    if run.tf is not None:
        tf, tf_stamps = run.tf, seconds_to_ns(run.tf.t)
        add(
            Topic.TF,
            tf_stamps,
            lambda a, b: encode_transforms(
                tf_stamps[a:b], tf.parents, tf.children, tf.translations[a:b], tf.quaternions[a:b]
            ),
        )
    return series


def write_run(bag_dir: str | Path, run: Run, *, complete: bool = True, stop_reason: str = "finished") -> Path:
    """Write a Run's arrays as a millbot bag, the inverse of ``read_run`` (tests, benchmarks, conversions)."""
    return write_runs(bag_dir, [run], complete=complete, stop_reason=stop_reason)


def write_runs(
    bag_dir: str | Path,
    parts: Iterable[Run],
    *,
    complete: bool = True,
    stop_reason: str = "finished",
    plan: PlanMessages | None = None,
) -> Path:
    """Write a run given as consecutive parts as one millbot bag: the bag of the whole run. Each part is a Run whose
    stream series follow the previous part's in time; the plan, metadata and run_info are taken from the first part,
    the final status (the last of plant_status) from the last; ``plan`` gives the plan's chunks instead of the first
    part's arrays (a plan made again chunk by chunk as it is written).

    Messages are written in log-time order (ties in the order of ``_series``), the streams encoded a window of
    WINDOW_STEPS joint states at a time and the latched messages one at a time, so the messages held at once do not
    grow with the run (a part whose series' times do not increase is one window). Two parts are held at a time (one
    ahead, to know the last); an exception while the next part is made closes the bag incomplete (BagWriter), with the
    parts written so far.
    """
    parts = iter(parts)
    part = next(parts, None)
    if part is None:
        raise BagError(f"{bag_dir}: no part of a run to write")
    extra = {
        k: v
        for k, v in part.metadata.items()
        if k not in (FORMAT_KEY, COMPLETE_KEY, STOP_REASON_KEY, SCENARIO_KEY, RUN_INFO_KEY)
    }
    start = int(seconds_to_ns(part.joint_states.t[0])) if len(part.joint_states.t) else 0
    with BagWriter(bag_dir, custom_data=extra) as writer:
        writer.write_run_info(yaml.safe_dump(part.run_info, sort_keys=False), start)
        head, written_to = True, None
        while part is not None:
            following = next(parts, None)
            stamps = seconds_to_ns(part.joint_states.t)
            if written_to is not None and len(stamps) and stamps[0] <= written_to:
                raise BagError(f"{bag_dir}: a part starts at {stamps[0]} ns, not after the last one's {written_to} ns")
            _write_windows(writer, part, _series(part, start, head=head, tail=following is None, plan=plan))
            written_to = int(stamps[-1]) if len(stamps) else written_to
            part, head = following, False
        writer.close(complete=complete, stop_reason=stop_reason)
    return Path(bag_dir)


def _write_windows(writer: BagWriter, run: Run, series: list[tuple[str, np.ndarray, Encoder]]) -> None:
    """The messages of ``series`` in log-time order (ties in series order), WINDOW_STEPS of the run's joint states at
    a time: each window's stream messages encoded at once, the HEAD_TOPICS messages one at a time."""
    js_stamps = np.asarray(seconds_to_ns(run.joint_states.t), np.int64).reshape(-1)
    ordered = all(np.all(np.diff(stamps) >= 0) for _, stamps, _ in series)
    inner = js_stamps[WINDOW_STEPS::WINDOW_STEPS] if ordered else js_stamps[:0]
    low = np.iinfo(np.int64).min
    for high in np.append(inner, np.iinfo(np.int64).max).tolist():  # window: log times [low, high)
        times, owners, indices, encoded = [], [], [], {}
        for number, (topic, stamps, encode) in enumerate(series):
            a, b = np.searchsorted(stamps, [low, high]) if ordered else (0, stamps.size)
            if b > a:
                times.append(stamps[a:b])
                owners.append(np.full(b - a, number))
                indices.append(np.arange(a, b))
                if topic not in HEAD_TOPICS:
                    encoded[number] = (int(a), encode(int(a), int(b)))
        if not times:
            low = high
            continue
        window, owner, index = np.concatenate(times), np.concatenate(owners), np.concatenate(indices)
        for k in np.argsort(window, kind="stable").tolist():
            number, i = int(owner[k]), int(index[k])
            topic, _, encode = series[number]
            if number in encoded:
                first, raws = encoded[number]
                raw = raws[i - first]
            else:
                (raw,) = encode(i, i + 1)
            writer.write(topic, int(window[k]), raw)
        low = high
