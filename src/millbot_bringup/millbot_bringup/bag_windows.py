"""A closed bag read window by window (no rclpy), so memory stays bounded whatever the run's length.

``read_windows`` yields a bag's run as consecutive ``Run`` s of ``WINDOW_STEPS`` states (the last one: the rest).
Each window holds:

- the per-step streams (``bag_reader.STEP_TOPICS``) of its stamps, read from the MCAP chunks that hold them
  (``mcap_index.read_chunks``, groups of chunks with at least that many states); the samples of the last
  ``HOLD_STEPS`` states read (at least) are held back to the next window, so a message logged a little after a
  later state (a recorder's race) still joins its step;
- the part of the plan (/millbot/trajectory, /millbot/tool_path) that spans its stamps, read from the file when
  needed through a ``PlanIndex`` (where each plan chunk is and which times it spans);
- the other latched topics (infos, status, description, scene, /tf_static), read once, and the whole bag's message
  counts (from the indexes).

Concatenating the windows gives ``read_run``'s series exactly (``test_bringup_bag_windows``).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, BinaryIO

import numpy as np
from mcap.records import ChunkIndex

from millbot_common import cdr
from millbot_common.messages import Topic

from .bag_reader import (
    PLAN_TOPICS,
    STEP_TOPICS,
    RawBag,
    check_continues,
    check_plan_joints,
    check_topics,
    joined_plan,
    latched_fields,
    mcap_file,
    read_run,
    require_complete,
    stamp_order,
    step_fields,
    yaml_custom_data,
)
from .bag_types import BagError, JointSeries, Run, WindowOrderError
from .mcap_index import McapSummary, NotIndexedError, chunk_message_counts, read_chunks, read_summary

WINDOW_STEPS = 8192
"""States per window: `millbot compare` of a 60 s and a 411 s bag peaked at 357 and 369 MB with it (16384: 412, 464)."""
HOLD_STEPS = 64
"""States read but kept back (at least) for the next window: late messages of their steps can still join them."""


@dataclass(frozen=True)
class PlanChunk:
    """Where one plan chunk (one message) is: its MCAP chunk, its place among the topic's messages there, its span."""

    chunk: ChunkIndex
    position: int
    start: float
    end: float
    waypoints: int


class PlanIndex:
    """Where a bag's plan chunks are and which times they span; each is read from the file when asked for."""

    def __init__(self, bag: Path, file: BinaryIO, summary: McapSummary, chunks: dict[str, list[PlanChunk]]) -> None:
        self.bag, self.file, self.summary, self.chunks = bag, file, summary, chunks
        self._decoded: dict[tuple[str, int], Any] = {}  # the chunks of the last part, reused by the next one

    @classmethod
    def build(cls, bag: Path, file: BinaryIO, summary: McapSummary, latched: RawBag) -> PlanIndex:
        """Read the latched topics' MCAP chunks one at a time: index the plan chunks (each decoded once, then
        dropped), keep the other latched messages in ``latched``."""
        path = mcap_file(bag)
        chunks: dict[str, list[PlanChunk]] = {topic: [] for topic in PLAN_TOPICS}
        topics = {t for t in summary.msgtypes if t not in STEP_TOPICS}
        ids = {cid for cid, ch in summary.summary.channels.items() if ch.topic in topics}
        for chunk in summary.summary.chunk_indexes:
            if not set(chunk.message_index_offsets) & ids:
                continue
            for topic, records in read_chunks(file, path, summary, [chunk], topics).records.items():
                spec = PLAN_TOPICS.get(topic)
                if spec is None:
                    latched.raws.setdefault(topic, []).extend(records)
                    continue
                for position, raw in enumerate(records):
                    times = spec.times(_decoded(bag, spec, raw))
                    found = chunks[topic]
                    if np.any(np.diff(times) <= 0):
                        raise BagError(f"{bag}: {topic} chunk {len(found)}: times are not increasing")
                    if found:
                        check_continues(bag, topic, len(found), found[-1].end, times[0] if len(times) else None)
                    start, end = (float(times[0]), float(times[-1])) if len(times) else (math.nan, math.nan)
                    found.append(PlanChunk(chunk, position, start, end, len(times)))
        return cls(bag, file, summary, chunks)

    def waypoints(self, topic: str) -> int:
        """Waypoints of the whole plan of ``topic`` (the shared ones once)."""
        found = self.chunks[topic]
        return sum(c.waypoints for c in found) - max(len(found) - 1, 0)

    def messages(self, topic: str) -> Iterator[Any]:
        """Every plan chunk of ``topic`` as a Run field (Trajectory, ToolPathSeries), in order, one at a time."""
        for k in range(len(self.chunks[topic])):
            yield PLAN_TOPICS[topic].as_field(self._load(topic, k))

    def part(self, topic: str, start: float, end: float) -> Any:
        """The plan of ``topic`` over [start, end] as a Run field: the chunks that overlap it, joined; None without
        a plan."""
        found = self.chunks[topic]
        if not found:
            return None
        wanted = [k for k, c in enumerate(found) if c.end >= start and c.start <= end] or [len(found) - 1]
        self._decoded = {key: v for key, v in self._decoded.items() if key[0] != topic or key[1] >= wanted[0]}
        return joined_plan(self.bag, topic, [self._read(topic, k) for k in range(wanted[0], wanted[-1] + 1)])

    def _read(self, topic: str, k: int) -> Any:
        """Plan chunk k, decoded, kept for the next ``part``."""
        key = (topic, k)
        if key not in self._decoded:
            self._decoded[key] = self._load(topic, k)
        return self._decoded[key]

    def _load(self, topic: str, k: int) -> Any:
        place = self.chunks[topic][k]
        records = read_chunks(self.file, mcap_file(self.bag), self.summary, [place.chunk], {topic}).records[topic]
        return _decoded(self.bag, PLAN_TOPICS[topic], records[place.position])


def _decoded(bag: Path, spec: Any, raw: bytes) -> Any:
    try:
        return spec.decode(raw)
    except cdr.CdrError as exc:
        raise BagError(f"{bag}: {exc}") from exc


class BagPlan:
    """A closed bag's plan index, with the file open (a context manager): ``PlanIndex`` for whoever draws the plan."""

    def __init__(self, bag_dir: str | Path) -> None:
        self.bag = Path(bag_dir)
        self._file = mcap_file(self.bag).open("rb")
        try:
            summary = read_summary(self._file, mcap_file(self.bag))
            self.index = PlanIndex.build(self.bag, self._file, summary, RawBag())
        except BaseException:
            self._file.close()
            raise

    def __enter__(self) -> PlanIndex:
        return self.index

    def __exit__(self, *exc: object) -> None:
        self._file.close()


def read_windows(bag_dir: str | Path, steps: int = WINDOW_STEPS) -> Iterator[Run]:
    """A complete bag as consecutive Runs of ``steps`` states each, the last one the rest (see the module docstring).

    A state or command logged after the states held back raises ``WindowOrderError`` (read such a bag whole,
    ``read_run``). A bag without indexes is read whole, as one window.
    """
    if steps < 1:
        raise ValueError(f"steps must be ≥ 1, got {steps}")
    bag = Path(bag_dir)
    require_complete(bag)
    path = mcap_file(bag)
    with path.open("rb") as file:
        try:
            summary = read_summary(file, path)
        except NotIndexedError:
            summary = None
        if summary is None:
            yield read_run(bag)
            return
        counts = summary.message_counts()
        check_topics(bag, summary.msgtypes, counts, strict=True)
        latched = RawBag(summary.msgtypes, custom=yaml_custom_data(bag))
        plan = PlanIndex.build(bag, file, summary, latched)
        plan_fields = {spec.run_field for spec in PLAN_TOPICS.values()}
        others = {k: v for k, v in latched_fields(bag, latched).items() if k not in plan_fields}
        channels = summary.summary.channels
        step_ids = {cid for cid, ch in channels.items() if ch.topic in STEP_TOPICS}
        state_ids = {cid for cid, ch in channels.items() if ch.topic == Topic.JOINT_STATES}
        groups = _chunk_groups(
            [c for c in summary.summary.chunk_indexes if set(c.message_index_offsets) & step_ids], state_ids, steps
        )
        held: dict[str, Any] | None = None
        emitted_until, last_state = -np.inf, -np.inf  # every sample stamped before emitted_until is yielded
        names: tuple[str, ...] | None = None
        for number, group in enumerate(groups, start=1):
            records = read_chunks(file, path, summary, group, STEP_TOPICS).records
            fields = step_fields(bag, RawBag(summary.msgtypes, dict(records)), names)
            del records
            names = names or fields["joint_states"].joint_names or None
            if held is not None:
                fields = _after_held(bag, held, fields, emitted_until)
            while True:  # windows of ``steps`` states while more than HOLD_STEPS stay; the last one: the rest
                t = fields["joint_states"].t
                if len(t) > steps + HOLD_STEPS:
                    cut = t[steps]
                elif number == len(groups):
                    cut = np.inf
                else:
                    break
                window = {name: _select(value, _stamps(value) < cut) for name, value in fields.items()}
                fields = {name: _select(value, _stamps(value) >= cut) for name, value in fields.items()}
                emitted_until = cut
                states = window["joint_states"].t
                span = (states[0], states[-1]) if len(states) else (last_state, last_state)
                last_state = span[1]
                parts = {spec.run_field: plan.part(topic, *span) for topic, spec in PLAN_TOPICS.items()}
                check_plan_joints(bag, parts["trajectory"], window["joint_states"].joint_names)
                yield Run(bag=bag, **window, **others, **parts, message_counts=counts)
                if cut == np.inf:
                    break
            held = fields


def _chunk_groups(chunks: Sequence[ChunkIndex], state_ids: set[int], steps: int) -> list[list[ChunkIndex]]:
    """Consecutive chunks, grouped until each group holds at least ``steps`` /joint_states messages."""
    groups: list[list[ChunkIndex]] = [[]]
    states = 0
    for chunk in chunks:
        if states >= steps:
            groups.append([])
            states = 0
        groups[-1].append(chunk)
        states += sum(n for cid, n in chunk_message_counts(chunk).items() if cid in state_ids)
    return groups


def _stamps(series: Any) -> np.ndarray:
    """The stamps of a per-step field (the clock is its stamps; a missing stream has none)."""
    if series is None:
        return np.zeros(0)
    return series if isinstance(series, np.ndarray) else series.t


def _sample_arrays(series: Any) -> list[str]:
    """The fields of a per-step series that hold one row per sample (t included)."""
    n = len(series.t)
    return [
        f.name
        for f in dataclasses.fields(series)
        if isinstance(getattr(series, f.name), np.ndarray) and len(getattr(series, f.name)) == n
    ]


def _select(series: Any, index: np.ndarray) -> Any:
    """A per-step field at ``index`` (mask or indices) of its samples."""
    if series is None or isinstance(series, np.ndarray):
        return None if series is None else series[index]
    return dataclasses.replace(series, **{name: getattr(series, name)[index] for name in _sample_arrays(series)})


FIELD_TOPICS = {
    "joint_states": Topic.JOINT_STATES,
    "command": Topic.COMMAND,
    "controller_state": Topic.CONTROLLER_STATE,
    "cutting_wrench": Topic.CUTTING_WRENCH,
    "generalized_force": Topic.GENERALIZED_FORCE,
    "clock": Topic.CLOCK,
    "tool_error": Topic.TOOL_ERROR,
    "tf": Topic.TF,
}
"""The Run field of every per-step topic."""


def _after_held(bag: Path, held: dict[str, Any], fields: dict[str, Any], emitted_until: float) -> dict[str, Any]:
    """The held-back samples followed by a window's: in stamp order, one per stamp (the later copy). A message of
    the window stamped before ``emitted_until`` (its step was yielded already) raises WindowOrderError."""
    for name, value in fields.items():
        stamps = _stamps(value)
        if len(stamps) and stamps.min() < emitted_until:
            raise WindowOrderError(
                f"{bag}: a {FIELD_TOPICS[name]} message stamped {stamps.min():.9f} s is logged after the window "
                f"that ends before {emitted_until:.9f} s was read: read the bag whole (read_run)"
            )
    return {name: concatenated(held[name], value) for name, value in fields.items()}


def concatenated(before: Any, after: Any) -> Any:
    """Two pieces of a per-step field, in stamp order, one sample per stamp (the later copy)."""
    if before is None or after is None:
        return after if before is None else before
    if isinstance(after, np.ndarray):
        return np.sort(np.concatenate([before, after]))
    arrays: dict[str, Any] = {
        name: np.concatenate([getattr(before, name), getattr(after, name)]) for name in _sample_arrays(after)
    }
    if isinstance(after, JointSeries):
        arrays["joint_names"] = after.joint_names or before.joint_names
        arrays["frame_ids"] = tuple(sorted(set(before.frame_ids) | set(after.frame_ids)))
    whole = dataclasses.replace(after, **arrays)
    return _select(whole, stamp_order(whole.t))
