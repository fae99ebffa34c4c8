"""Bag reader (no rclpy): load a complete millbot bag as numpy arrays (``bag_types.Run``).

The messages of a closed bag are located through the MCAP indexes (``mcap_index``; rosbags' reader is the
fallback) and decoded in batches (``millbot_common.cdr``); ``build_run`` turns them into a Run, for
``bag_recovery`` too. ``bag_problems`` tells what a bag lacks to be complete: ``read_run`` refuses such a bag.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from rosbags.rosbag2 import Reader

from millbot_common import cdr
from millbot_common.messages import (
    CONTROLLER_STATE_ROWS,
    JOINT_STATE,
    RUN_INFO_TOPIC,
    TF_MESSAGE,
    TOPIC_BY_NAME,
    TOPICS,
    TYPESTORE,
    Topic,
    decode_string,
)

from .bag_types import (
    BagError,
    ControllerState,
    DamagedBagError,
    JointSeries,
    NotAMillbotBagError,
    Run,
    Series,
    ToolPathSeries,
    Trajectory,
    TransformSeries,
    TruncatedBagError,
)
from .mcap_index import NotIndexedError, read_indexed

REQUIRED_TOPICS = (RUN_INFO_TOPIC, Topic.JOINT_STATES)
STEP_TOPICS = tuple(spec.name for spec in TOPICS if not spec.latched)
"""The per-step streams (one message per step or per answered state)."""
MCAP_MAGIC = b"\x89MCAP0\r\n"


@dataclass
class RawBag:
    """Serialized messages per topic (log-time order; file order when recovered), and what was missing."""

    msgtypes: dict[str, str] = field(default_factory=dict)
    raws: dict[str, cdr.Records | list[bytes]] = field(default_factory=dict)
    custom: dict[str, str] = field(default_factory=dict)
    problems: list[str] = field(default_factory=list)

    def add(self, topic: str, raw: bytes) -> None:
        self.raws.setdefault(topic, []).append(raw)


def mcap_file(bag: Path) -> Path:
    """The bag directory's one .mcap file (BagError if it is not a directory or has none or several)."""
    if not bag.is_dir():
        raise BagError(f"{bag}: not a bag directory")
    files = sorted(bag.glob("*.mcap"))
    if len(files) != 1:
        raise BagError(f"{bag}: expected exactly one .mcap file, found {[f.name for f in files] or 'none'}")
    return files[0]


def yaml_custom_data(bag: Path) -> dict[str, str]:
    """custom_data of the bag's metadata.yaml ({} if there is none)."""
    path = bag / "metadata.yaml"
    meta = (yaml.safe_load(path.read_text()) or {}) if path.is_file() else {}
    return dict(meta.get("rosbag2_bagfile_information", {}).get("custom_data") or {})


def bag_problems(bag_dir: str | Path) -> tuple[str, ...]:
    """What a bag lacks to be complete: metadata.yaml, the MCAP footer/summary (empty when complete)."""
    bag = Path(bag_dir)
    mcap_path = mcap_file(bag)
    problems = []
    if not (bag / "metadata.yaml").is_file():
        problems.append("metadata.yaml is missing (the writer was never closed)")
    size = mcap_path.stat().st_size
    with mcap_path.open("rb") as f:
        f.seek(max(0, size - len(MCAP_MAGIC)))
        if size < 2 * len(MCAP_MAGIC) or f.read() != MCAP_MAGIC:
            problems.append(
                f"{mcap_path.name} has no summary/footer (file ends at byte {size} without the closing magic)"
            )
    return tuple(problems)


def _read_complete(bag: Path, vectorised: bool = True) -> RawBag:
    """All messages of a closed bag: through the MCAP indexes (vectorised), else rosbags' reader."""
    raw = RawBag()
    try:
        indexed = read_indexed(mcap_file(bag)) if vectorised else None
    except NotIndexedError:
        indexed = None
    if indexed is not None:
        raw.msgtypes, raw.raws = dict(indexed.msgtypes), dict(indexed.records)
    else:
        try:
            with Reader(bag) as reader:
                raw.msgtypes = {c.topic: c.msgtype for c in reader.connections}
                for connection, _, data in reader.messages():
                    raw.add(connection.topic, data)
        except Exception as exc:  # noqa: BLE001 (rosbags' reader on a damaged file raises many kinds: all unreadable)
            raise DamagedBagError(f"{bag}: unreadable bag: {type(exc).__name__}: {exc}") from exc
    raw.custom = yaml_custom_data(bag)
    return raw


def _series(bag: Path, raw: RawBag, topic: str) -> cdr.Batch:
    try:
        return cdr.decode_rows(TOPIC_BY_NAME[topic].msgtype, raw.raws.get(topic, []))
    except cdr.CdrError as exc:
        raise BagError(f"{bag}: {topic}: {exc}") from exc


def stamp_order(t: np.ndarray) -> np.ndarray:
    """Indices of the messages in time order, one per stamp: a state re-sent while the plant waits for its
    first command (and the controller's repeated answer) is recorded twice; the last copy is kept."""
    order = np.argsort(t, kind="stable")
    last_of_stamp = np.append(t[order][1:] != t[order][:-1], True)
    return order[last_of_stamp]


def _joint_series(bag: Path, raw: RawBag, topic: str, joint_names: tuple[str, ...] | None) -> JointSeries:
    batch = _series(bag, raw, topic)
    if not batch.templates:
        n = len(joint_names or ())
        empty = np.zeros((0, n))
        return JointSeries(np.zeros(0), empty, empty, empty, joint_names or (), ())
    skeletons = [TYPESTORE.deserialize_cdr(t.skeleton, JOINT_STATE) for t in batch.templates]
    names = {tuple(s.name) for s in skeletons}
    if len(names) != 1 or (joint_names is not None and names != {joint_names}):
        raise BagError(
            f"{bag}: {topic}: joint names {sorted(names)} differ "
            f"{'between messages' if len(names) != 1 else f'from /joint_states {joint_names}'}"
        )
    (names_,) = names
    t = cdr.stamp_seconds(batch.arrays)
    order = stamp_order(t)
    arrays = {}
    for key in ("position", "velocity", "effort"):
        values = batch.arrays[key]
        if values.shape[1] not in (0, len(names_)):
            raise BagError(f"{bag}: {topic}: {values.shape[1]} {key} values for {len(names_)} joints")
        arrays[key] = values[order] if values.shape[1] else np.zeros((len(t), len(names_)))
    return JointSeries(
        t[order],
        arrays["position"],
        arrays["velocity"],
        arrays["effort"],
        names_,
        tuple(sorted({s.header.frame_id for s in skeletons})),
    )


def _data_series(bag: Path, raw: RawBag, topic: str, width: int) -> Series:
    batch = _series(bag, raw, topic)
    if not batch.templates:
        return Series(np.zeros(0), np.zeros((0, width)))
    data = batch.arrays["data"]
    if data.shape[1] != 1 + width:
        raise BagError(f"{bag}: {topic}: {data.shape[1]} values per message, expected 1 + {width} (t_k, then data)")
    for template in batch.templates:
        offset = TYPESTORE.deserialize_cdr(template.skeleton, "std_msgs/msg/Float64MultiArray").layout.data_offset
        if offset != 1:
            raise BagError(f"{bag}: {topic}: layout.data_offset = {offset}, expected 1 (data[0] = t_k)")
    order = stamp_order(data[:, 0])
    return Series(data[order, 0], data[order, 1:])


def _controller_state(bag: Path, raw: RawBag, n: int) -> ControllerState:
    rows = len(CONTROLLER_STATE_ROWS)
    series = _data_series(bag, raw, Topic.CONTROLLER_STATE, rows * n)
    return ControllerState(series.t, series.values.reshape(len(series.t), rows, n))


def _strings(bag: Path, raw: RawBag, topic: str) -> list[str]:
    try:
        return [decode_string(r) for r in raw.raws.get(topic, [])]
    except cdr.CdrError as exc:
        raise BagError(f"{bag}: {topic}: {exc}") from exc


def _yaml_mapping(bag: Path, topic: str, text: str | None) -> dict[str, Any]:
    if text is None:
        return {}
    try:
        value = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise BagError(f"{bag}: {topic}: not valid YAML: {exc}") from exc
    if value is None:
        return {}
    if not isinstance(value, dict):
        raise BagError(f"{bag}: {topic}: expected a YAML mapping, got {type(value).__name__}")
    return value


def _last(items: list[Any]) -> Any:
    return items[-1] if items else None


@dataclass(frozen=True)
class PlanTopic:
    """How a chunked plan topic decodes: the codec, its time field and per-waypoint fields, and the Run field."""

    decode: Callable[[bytes | memoryview], Any]
    time_field: str
    fields: tuple[str, ...]
    run_field: str

    def times(self, chunk: Any) -> np.ndarray:
        return getattr(chunk, self.time_field)

    def as_field(self, joined: Any) -> Trajectory | ToolPathSeries | None:
        """A joined message as the Run's field."""
        if joined is None:
            return None
        if self.run_field == "trajectory":
            return Trajectory(
                joined.joint_names, joined.time_from_start, joined.positions, joined.velocities, joined.accelerations
            )
        return ToolPathSeries(joined.frame_id, joined.stamps, joined.positions, joined.quaternions)


PLAN_TOPICS = {
    Topic.TRAJECTORY: PlanTopic(
        cdr.decode_joint_trajectory,
        "time_from_start",
        ("positions", "velocities", "accelerations"),
        "trajectory",
    ),
    Topic.TOOL_PATH: PlanTopic(cdr.decode_path, "stamps", ("positions", "quaternions"), "tool_path"),
}
"""The plan, published in chunks: chunk k+1 starts at chunk k's last time (that waypoint is sent twice)."""


def check_continues(bag: Path, topic: str, k: int, previous_end: float, start: float | None) -> None:
    """Plan chunk ``k`` (``start``: its first time, None if empty) starts where chunk k − 1 ended."""
    if start is None or math.isnan(previous_end) or abs(start - previous_end) > 1e-9:
        raise BagError(
            f"{bag}: {topic} chunk {k} does not start where chunk {k - 1} ends (out of order or a chunk is missing)"
        )


def joined_plan(bag: Path, topic: str, chunks: Sequence[Any]) -> Any:
    """The plan chunks of a topic as one Run field (the shared waypoints once); None without chunks."""
    spec = PLAN_TOPICS[topic]
    for k, (before, after) in enumerate(zip(chunks[:-1], chunks[1:]), start=1):
        end, first = spec.times(before), spec.times(after)
        check_continues(bag, topic, k, end[-1] if len(end) else math.nan, first[0] if len(first) else None)
    if len(chunks) <= 1:
        return spec.as_field(chunks[0] if chunks else None)
    joined = {
        name: np.concatenate([getattr(chunks[0], name)] + [getattr(c, name)[1:] for c in chunks[1:]])
        for name in (spec.time_field, *spec.fields)
    }
    return spec.as_field(dataclasses.replace(chunks[0], **joined))


def check_topics(bag: Path, msgtypes: dict[str, str], counts: dict[str, int], strict: bool) -> None:
    """A millbot run has /millbot/run_info (and, ``strict``, /joint_states) messages, every topic its table's type."""
    absent = [t for t in REQUIRED_TOPICS if not counts.get(t)]
    if absent and (strict or RUN_INFO_TOPIC in absent):
        raise NotAMillbotBagError(
            f"{bag} is not a millbot run: it has no {' and no '.join(absent)} messages "
            f"(topics: {sorted(msgtypes) or 'none'})"
        )
    for topic, msgtype in msgtypes.items():
        spec = TOPIC_BY_NAME.get(topic)
        if spec is not None and msgtype != spec.msgtype:
            raise BagError(f"{bag}: {topic} has type {msgtype}, expected {spec.msgtype}")


def latched_fields(bag: Path, raw: RawBag) -> dict[str, Any]:
    """The Run fields of the latched topics (plan, plan and run info, status, description, scene, /tf_static)."""
    try:
        plan = {
            spec.run_field: joined_plan(bag, topic, [spec.decode(r) for r in raw.raws.get(topic, [])])
            for topic, spec in PLAN_TOPICS.items()
        }
    except cdr.CdrError as exc:
        raise BagError(f"{bag}: {exc}") from exc
    return {
        **plan,
        "plan_info": _yaml_mapping(bag, Topic.PLAN_INFO, _last(_strings(bag, raw, Topic.PLAN_INFO))),
        "run_info": _yaml_mapping(bag, RUN_INFO_TOPIC, _last(_strings(bag, raw, RUN_INFO_TOPIC))),
        "plant_status": tuple(
            _yaml_mapping(bag, Topic.PLANT_STATUS, s) for s in _strings(bag, raw, Topic.PLANT_STATUS)
        ),
        "robot_description": _last(_strings(bag, raw, Topic.ROBOT_DESCRIPTION)) or "",
        "metadata": raw.custom,
        "scene": _last(list(raw.raws.get(Topic.SCENE, []))),
        "tf_static": _transforms(bag, raw, Topic.TF_STATIC),
    }


def step_fields(bag: Path, raw: RawBag, joint_names: tuple[str, ...] | None) -> dict[str, Any]:
    """The Run fields of the per-step streams (``STEP_TOPICS``), in stamp order, one sample per stamp."""
    joint_states = _joint_series(bag, raw, Topic.JOINT_STATES, joint_names)
    names = joint_states.joint_names
    clock = _series(bag, raw, Topic.CLOCK)
    return {
        "joint_states": joint_states,
        "command": _joint_series(bag, raw, Topic.COMMAND, names or None),  # a cut bag may hold commands, no state
        "controller_state": _controller_state(bag, raw, len(names)),
        "cutting_wrench": _wrench(bag, raw),
        "generalized_force": _data_series(bag, raw, Topic.GENERALIZED_FORCE, len(names)),
        "clock": np.sort(cdr.stamp_seconds(clock.arrays, "clock")) if clock.templates else np.zeros(0),
        "tool_error": _tool_error(bag, raw),
        "tf": _transforms(bag, raw, Topic.TF),
    }


def check_plan_joints(bag: Path, plan: Trajectory | None, names: tuple[str, ...]) -> None:
    if plan is not None and names and plan.joint_names != names:
        raise BagError(f"{bag}: /millbot/trajectory joint names {plan.joint_names} differ from /joint_states {names}")


def build_run(bag: Path, raw: RawBag, missing: Sequence[str], strict: bool) -> Run:
    """The Run of every message of a bag (``strict``: refuse a bag without /joint_states)."""
    counts = {topic: len(raws) for topic, raws in raw.raws.items()}
    check_topics(bag, raw.msgtypes, counts, strict)
    steps = step_fields(bag, raw, None)
    plan = latched_fields(bag, raw)
    check_plan_joints(bag, plan["trajectory"], steps["joint_states"].joint_names)
    return Run(bag=bag, **steps, **plan, message_counts=counts, missing=tuple(missing))


def _tool_error(bag: Path, raw: RawBag) -> Series | None:
    """/millbot/tool_error in stamp order, None without messages."""
    batch = _series(bag, raw, Topic.TOOL_ERROR)
    if not batch.templates:
        return None
    t = cdr.stamp_seconds(batch.arrays)
    order = stamp_order(t)
    return Series(t[order], batch.arrays["vector"][order])


def _transforms(bag: Path, raw: RawBag, topic: str) -> TransformSeries | None:
    """/tf or /tf_static in stamp order (every message with the first one's transforms), None without messages."""
    raws = raw.raws.get(topic)
    if not raws:
        return None
    try:
        batch = cdr.decode_rows(TF_MESSAGE, raws)
    except cdr.CdrError as exc:
        raise BagError(f"{bag}: {topic}: {exc}") from exc
    if len(batch.templates) != 1:
        raise BagError(f"{bag}: {topic}: the transforms' frames change between messages")
    first = TYPESTORE.deserialize_cdr(batch.templates[0].skeleton, TF_MESSAGE).transforms
    if not first:
        raise BagError(f"{bag}: {topic}: a message without transforms")
    t = cdr.stamp_seconds(batch.arrays, "0/stamp")
    poses = np.stack([batch.arrays[f"{i}/transform"] for i in range(len(first))], axis=1)
    order = stamp_order(t)
    return TransformSeries(
        t[order],
        tuple(transform.header.frame_id for transform in first),
        tuple(transform.child_frame_id for transform in first),
        poses[order, :, :3],
        poses[order, :, 3:],
    )


def _wrench(bag: Path, raw: RawBag) -> Series:
    batch = _series(bag, raw, Topic.CUTTING_WRENCH)
    if not batch.templates:
        return Series(np.zeros(0), np.zeros((0, 6)))
    t = cdr.stamp_seconds(batch.arrays)
    order = stamp_order(t)
    return Series(t[order], batch.arrays["wrench"][order])


def raw_messages(bag_dir: str | Path, *, vectorised: bool = True) -> dict[str, list[bytes]]:
    """Serialized messages per topic of a closed bag, in log-time order (``vectorised``: via the indexes)."""
    raw = _read_complete(Path(bag_dir), vectorised)
    return {topic: list(records) for topic, records in raw.raws.items()}


def read_run(bag_dir: str | Path) -> Run:
    """Load a complete millbot bag; refuses other bags and cut-off ones (use ``recover`` for those)."""
    bag = Path(bag_dir)
    require_complete(bag)
    return build_run(bag, _read_complete(bag), [], strict=True)


def require_complete(bag: Path) -> None:
    """TruncatedBagError (saying what is missing, and how to read the rest) unless the bag was closed."""
    problems = bag_problems(bag)
    if problems:
        raise TruncatedBagError(
            f"{bag}: incomplete bag: {'; '.join(problems)}. "
            f"Read what it holds with millbot_bringup.bagio.recover('{bag}')"
        )
