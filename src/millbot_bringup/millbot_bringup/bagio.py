"""Bag IO core (no rclpy): record millbot runs into one rosbag2 MCAP bag, and load them as numpy arrays.

Bag layout: a directory with ``<name>.mcap`` (one unsplit file, rosbags' MCAP storage, rosbag2 version
9) and ``metadata.yaml``. Custom metadata (``custom_data`` in metadata.yaml and in the MCAP metadata
record) holds ``millbot.complete`` ("true" only if the plant reported ``finished`` before the close),
``millbot.stop_reason``, ``millbot.scenario``, ``millbot.run_info`` and ``millbot.format``.

Crash safety: rosbags' MCAP writer keeps the current chunk (up to 1 MiB) in memory and writes the
summary, footer and metadata.yaml only on close. ``BagWriter`` therefore closes the chunk and flushes
the file to the OS every ``flush_period_s`` (and after run_info), so a SIGKILL loses at most that
much; the cut-off file (no summary, no footer, no metadata.yaml) is read back with ``recover``, which
walks the records sequentially like a streaming reader and reports what is missing. A clean stop
(SIGINT/SIGTERM handled by the caller, an exception inside ``with``) closes the bag completely.
"""

from __future__ import annotations

import dataclasses
import io
import struct
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from types import TracebackType
from typing import Any

import numpy as np
import yaml
from mcap.exceptions import EndOfFile, McapError
from mcap.records import Channel, Message, Metadata, Schema
from mcap.stream_reader import StreamReader
from rosbags.interfaces import Connection
from rosbags.rosbag2 import CompressionFormat, CompressionMode, Reader, StoragePlugin, Writer
from rosbags.rosbag2.errors import ReaderError, WriterError
from rosbags.rosbag2.storage_mcap import McapWriter

from millbot_common import cdr
from millbot_common.messages import (
    CONTROLLER_STATE_ROWS,
    JOINT_STATE,
    RUN_INFO_TOPIC,
    TOPIC_BY_NAME,
    TOPICS,
    TYPESTORE,
    TopicSpec,
    chunk_bounds,
    decode_string,
    encode_clock,
    encode_controller_state,
    encode_generalized_force,
    encode_joint_states,
    encode_path,
    encode_string,
    encode_trajectory,
    encode_wrenches,
    offered_qos,
    seconds_to_ns,
)

from .mcap_index import FOOTER_OPCODE, RECORD_HEADER, NotIndexedError, read_indexed

BAG_VERSION = 9
FORMAT = "1"
COMPLETE_KEY = "millbot.complete"
STOP_REASON_KEY = "millbot.stop_reason"
SCENARIO_KEY = "millbot.scenario"
RUN_INFO_KEY = "millbot.run_info"
FORMAT_KEY = "millbot.format"
REQUIRED_TOPICS = (RUN_INFO_TOPIC, "/joint_states")
MCAP_MAGIC = b"\x89MCAP0\r\n"


class BagError(ValueError):
    """A bag cannot be written or read as a millbot run; the message names the bag and the problem."""


class NotAMillbotBagError(BagError):
    """The bag lacks the topics every millbot run has (/millbot/run_info, /joint_states)."""


class TruncatedBagError(BagError):
    """The bag was not closed (recorder killed): no metadata.yaml or no MCAP summary/footer."""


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


# ---------------------------------------------------------------------------------------------- reading


@dataclass(frozen=True, eq=False)
class JointSeries:
    """A sensor_msgs/JointState stream: stamps t (N,) [s] and position/velocity/effort (N, n)."""

    t: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    effort: np.ndarray
    joint_names: tuple[str, ...]
    frame_ids: tuple[str, ...]


@dataclass(frozen=True, eq=False)
class Series:
    """A stamped numeric stream: t (N,) [s] and values (N, m)."""

    t: np.ndarray
    values: np.ndarray


@dataclass(frozen=True, eq=False)
class ControllerState:
    """/millbot/controller_state: t (K,) and the 9 × n block per message (rows of ``CONTROLLER_STATE_ROWS``)."""

    t: np.ndarray
    block: np.ndarray

    def row(self, name: str) -> np.ndarray:
        """One row of the block over time, (K, n): e, e_dot, u, tau_d, mu_NB … mu_PB."""
        return self.block[:, CONTROLLER_STATE_ROWS.index(name), :]

    @property
    def memberships(self) -> np.ndarray:
        """Output-term activations μ_NB, μ_NS, μ_Z, μ_PS, μ_PB, (K, 5, n) (seed 000 Eqs. 36–40, Fig. 17)."""
        return self.block[:, 4:, :]


@dataclass(frozen=True, eq=False)
class Trajectory:
    """The planned trajectory: time from start (P,) [s], q, q̇, q̈ (P, n) (seed 002 Fig. 4)."""

    joint_names: tuple[str, ...]
    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray


@dataclass(frozen=True, eq=False)
class ToolPathSeries:
    """Planned tool poses in the jig frame: stamps (P,) [s], positions (P, 3) [m], quaternions x y z w (P, 4)."""

    frame_id: str
    t: np.ndarray
    positions: np.ndarray
    quaternions: np.ndarray


@dataclass(frozen=True, eq=False)
class Run:
    """One recorded millbot run as numpy arrays (SI units, simulation time in seconds)."""

    bag: Path
    joint_states: JointSeries
    command: JointSeries
    controller_state: ControllerState
    cutting_wrench: Series
    generalized_force: Series
    clock: np.ndarray
    trajectory: Trajectory | None
    tool_path: ToolPathSeries | None
    plan_info: dict[str, Any]
    run_info: dict[str, Any]
    plant_status: tuple[dict[str, Any], ...]
    robot_description: str
    metadata: dict[str, str]
    message_counts: dict[str, int]
    missing: tuple[str, ...] = field(default=())

    @property
    def name(self) -> str:
        """The bag directory's name."""
        return self.bag.name

    @property
    def joint_names(self) -> tuple[str, ...]:
        """Joint names in q order."""
        return self.joint_states.joint_names

    @property
    def t(self) -> np.ndarray:
        """Stamps t_k of /joint_states [s]."""
        return self.joint_states.t

    @property
    def q(self) -> np.ndarray:
        """Measured q_k (N, n) [rad, m]."""
        return self.joint_states.position

    @property
    def qd(self) -> np.ndarray:
        """Measured q̇_k (N, n)."""
        return self.joint_states.velocity

    @property
    def applied_effort(self) -> np.ndarray:
        """τ applied over the period before t_k (N, n) [N·m, N] (zeros at k = 0)."""
        return self.joint_states.effort

    @property
    def law(self) -> str:
        """Control law: the commands' frame_id, else run_info's ``controller.law``, else ''."""
        laws = sorted(set(self.command.frame_ids) - {""})
        if laws:
            return "+".join(laws)
        controller = self.run_info.get("controller")
        return str(controller.get("law", "")) if isinstance(controller, Mapping) else ""

    @property
    def empty_topics(self) -> tuple[str, ...]:
        """Topics of the topic table without a single message in the bag."""
        return tuple(topic for topic in TOPIC_BY_NAME if not self.message_counts.get(topic))

    @property
    def complete(self) -> bool:
        """The bag was closed and marked complete (the plant reported ``finished``)."""
        return not self.missing and self.metadata.get(COMPLETE_KEY) == "true"


@dataclass
class _RawBag:
    """Serialized messages per topic (log-time order; file order when recovered), and what was missing."""

    msgtypes: dict[str, str] = field(default_factory=dict)
    raws: dict[str, cdr.Records | list[bytes]] = field(default_factory=dict)
    custom: dict[str, str] = field(default_factory=dict)
    problems: list[str] = field(default_factory=list)

    def add(self, topic: str, raw: bytes) -> None:
        self.raws.setdefault(topic, []).append(raw)


def _mcap_file(bag: Path) -> Path:
    if not bag.is_dir():
        raise BagError(f"{bag}: not a bag directory")
    files = sorted(bag.glob("*.mcap"))
    if len(files) != 1:
        raise BagError(f"{bag}: expected exactly one .mcap file, found {[f.name for f in files] or 'none'}")
    return files[0]


def bag_problems(bag_dir: str | Path) -> tuple[str, ...]:
    """What a bag lacks to be complete: metadata.yaml, the MCAP footer/summary (empty when complete)."""
    bag = Path(bag_dir)
    mcap_path = _mcap_file(bag)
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


def _read_complete(bag: Path, vectorised: bool = True) -> _RawBag:
    """All messages of a closed bag: through the MCAP indexes (vectorised), else rosbags' reader."""
    raw = _RawBag()
    try:
        indexed = read_indexed(_mcap_file(bag)) if vectorised else None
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
        except (ReaderError, OSError) as exc:
            raise BagError(f"{bag}: unreadable bag: {exc}") from exc
    raw.custom = _yaml_custom_data(bag)
    return raw


def _yaml_custom_data(bag: Path) -> dict[str, str]:
    """custom_data of the bag's metadata.yaml ({} if there is none)."""
    path = bag / "metadata.yaml"
    meta = (yaml.safe_load(path.read_text()) or {}) if path.is_file() else {}
    return dict(meta.get("rosbag2_bagfile_information", {}).get("custom_data") or {})


def _complete_prefix(data: bytes) -> tuple[int, str | None]:
    """Length of the leading whole MCAP records, and why the rest (if any) was dropped."""
    if not data.startswith(MCAP_MAGIC):
        return 0, "the file does not start with the MCAP magic"
    position = len(MCAP_MAGIC)
    while position < len(data):
        if position + RECORD_HEADER > len(data):
            break
        opcode, length = struct.unpack_from("<BQ", data, position)
        end = position + RECORD_HEADER + length
        if end > len(data):
            break
        position = end
        if opcode == FOOTER_OPCODE:  # only the closing magic may follow
            return position, None
    dropped = len(data) - position
    return position, (
        f"the last record is cut off at byte {position} of {len(data)} ({dropped} bytes dropped)" if dropped else None
    )


def _read_stream(bag: Path, mcap_path: Path) -> _RawBag:
    """Read every whole record of a possibly cut-off MCAP file in file order (streaming, no index)."""
    raw = _RawBag()
    data = mcap_path.read_bytes()
    usable, cut = _complete_prefix(data)
    if cut:
        raw.problems.append(f"{mcap_path.name}: {cut}")
    if usable == 0:
        raise BagError(f"{bag}: {mcap_path.name} is not an MCAP file ({cut})")
    schemas: dict[int, str] = {}
    channels: dict[int, str] = {}
    try:
        for record in StreamReader(io.BytesIO(data[:usable])).records:
            if isinstance(record, Schema):
                schemas[record.id] = record.name
            elif isinstance(record, Channel):
                channels[record.id] = record.topic
                raw.msgtypes[record.topic] = schemas.get(record.schema_id, "")
            elif isinstance(record, Message) and record.channel_id in channels:
                raw.add(channels[record.channel_id], record.data)
            elif isinstance(record, Metadata) and record.name == "rosbag2":
                info = yaml.safe_load(record.metadata.get("serialized_metadata", "")) or {}
                raw.custom = dict(info.get("custom_data") or {})
    except EndOfFile:
        pass  # no footer: every whole record has been read (the cut-off tail is reported above)
    except (McapError, struct.error, ValueError) as exc:
        raw.problems.append(f"{mcap_path.name}: reading stopped at a damaged record: {exc}")
    raw.custom = raw.custom or _yaml_custom_data(bag)
    return raw


def _series(bag: Path, raw: _RawBag, topic: str) -> cdr.Batch:
    try:
        return cdr.decode_rows(TOPIC_BY_NAME[topic].msgtype, raw.raws.get(topic, []))
    except cdr.CdrError as exc:
        raise BagError(f"{bag}: {topic}: {exc}") from exc


def _order(t: np.ndarray) -> np.ndarray:
    """Indices of the messages in time order, one per stamp: a state re-sent while the plant waits for its
    first command (and the controller's repeated answer) is recorded twice; the last copy is kept."""
    order = np.argsort(t, kind="stable")
    last_of_stamp = np.append(t[order][1:] != t[order][:-1], True)
    return order[last_of_stamp]


def _joint_series(bag: Path, raw: _RawBag, topic: str, joint_names: tuple[str, ...] | None) -> JointSeries:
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
    order = _order(t)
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


def _data_series(bag: Path, raw: _RawBag, topic: str, width: int) -> Series:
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
    order = _order(data[:, 0])
    return Series(data[order, 0], data[order, 1:])


def _controller_state(bag: Path, raw: _RawBag, n: int) -> ControllerState:
    rows = len(CONTROLLER_STATE_ROWS)
    series = _data_series(bag, raw, "/millbot/controller_state", rows * n)
    return ControllerState(series.t, series.values.reshape(len(series.t), rows, n))


def _strings(raw: _RawBag, topic: str) -> list[str]:
    return [decode_string(r) for r in raw.raws.get(topic, [])]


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


def _joined(bag: Path, topic: str, chunks: list[Any], time_field: str, fields: Sequence[str]) -> Any:
    """The plan chunks of a topic as one message: chunk k+1 must start at chunk k's last time (the shared
    waypoint, dropped once); None without chunks."""
    if len(chunks) <= 1:
        return chunks[0] if chunks else None
    for k, (before, after) in enumerate(zip(chunks[:-1], chunks[1:]), start=1):
        times = getattr(before, time_field), getattr(after, time_field)
        if not (len(times[0]) and len(times[1])) or abs(times[1][0] - times[0][-1]) > 1e-9:
            raise BagError(
                f"{bag}: {topic} chunk {k} does not start where chunk {k - 1} ends (out of order or a chunk is missing)"
            )
    joined = {
        name: np.concatenate([getattr(chunks[0], name)] + [getattr(c, name)[1:] for c in chunks[1:]])
        for name in (time_field, *fields)
    }
    return dataclasses.replace(chunks[0], **joined)


def _build_run(bag: Path, raw: _RawBag, missing: Sequence[str], strict: bool) -> Run:
    absent = [t for t in REQUIRED_TOPICS if not raw.raws.get(t)]
    if absent and (strict or RUN_INFO_TOPIC in absent):
        raise NotAMillbotBagError(
            f"{bag} is not a millbot run: it has no {' and no '.join(absent)} messages "
            f"(topics: {sorted(raw.msgtypes) or 'none'})"
        )
    for topic, msgtype in raw.msgtypes.items():
        spec = TOPIC_BY_NAME.get(topic)
        if spec is not None and msgtype != spec.msgtype:
            raise BagError(f"{bag}: {topic} has type {msgtype}, expected {spec.msgtype}")
    joint_states = _joint_series(bag, raw, "/joint_states", None)
    names = joint_states.joint_names
    n = len(names)
    clock = _series(bag, raw, "/clock")
    try:
        plan = _joined(
            bag,
            "/millbot/trajectory",
            [cdr.decode_joint_trajectory(r) for r in raw.raws.get("/millbot/trajectory", [])],
            "time_from_start",
            ("positions", "velocities", "accelerations"),
        )
        path = _joined(
            bag,
            "/millbot/tool_path",
            [cdr.decode_path(r) for r in raw.raws.get("/millbot/tool_path", [])],
            "stamps",
            ("positions", "quaternions"),
        )
    except cdr.CdrError as exc:
        raise BagError(f"{bag}: {exc}") from exc
    if plan is not None and names and plan.joint_names != names:
        raise BagError(f"{bag}: /millbot/trajectory joint names {plan.joint_names} differ from /joint_states {names}")
    counts = {topic: len(raws) for topic, raws in raw.raws.items()}
    return Run(
        bag=bag,
        joint_states=joint_states,
        command=_joint_series(bag, raw, "/millbot/command", names or None),  # a cut bag may hold commands, no state
        controller_state=_controller_state(bag, raw, n),
        cutting_wrench=_wrench(bag, raw),
        generalized_force=_data_series(bag, raw, "/millbot/generalized_force", n),
        clock=np.sort(cdr.stamp_seconds(clock.arrays, "clock")) if clock.templates else np.zeros(0),
        trajectory=None
        if plan is None
        else Trajectory(plan.joint_names, plan.time_from_start, plan.positions, plan.velocities, plan.accelerations),
        tool_path=None
        if path is None
        else ToolPathSeries(path.frame_id, path.stamps, path.positions, path.quaternions),
        plan_info=_yaml_mapping(bag, "/millbot/plan_info", _last(_strings(raw, "/millbot/plan_info"))),
        run_info=_yaml_mapping(bag, RUN_INFO_TOPIC, _last(_strings(raw, RUN_INFO_TOPIC))),
        plant_status=tuple(
            _yaml_mapping(bag, "/millbot/plant_status", s) for s in _strings(raw, "/millbot/plant_status")
        ),
        robot_description=_last(_strings(raw, "/robot_description")) or "",
        metadata=raw.custom,
        message_counts=counts,
        missing=tuple(missing),
    )


def _wrench(bag: Path, raw: _RawBag) -> Series:
    batch = _series(bag, raw, "/millbot/cutting_wrench")
    if not batch.templates:
        return Series(np.zeros(0), np.zeros((0, 6)))
    t = cdr.stamp_seconds(batch.arrays)
    order = _order(t)
    return Series(t[order], batch.arrays["wrench"][order])


def raw_messages(bag_dir: str | Path, *, vectorised: bool = True) -> dict[str, list[bytes]]:
    """Serialized messages per topic of a closed bag, in log-time order (``vectorised``: via the indexes)."""
    raw = _read_complete(Path(bag_dir), vectorised)
    return {topic: list(records) for topic, records in raw.raws.items()}


def read_run(bag_dir: str | Path) -> Run:
    """Load a complete millbot bag; refuses other bags and cut-off ones (use ``recover`` for those)."""
    bag = Path(bag_dir)
    problems = bag_problems(bag)
    if problems:
        raise TruncatedBagError(
            f"{bag}: incomplete bag: {'; '.join(problems)}. "
            f"Read what it holds with millbot_bringup.bagio.recover('{bag}')"
        )
    return _build_run(bag, _read_complete(bag), [], strict=True)


def recover(bag_dir: str | Path) -> Run:
    """Read whatever a bag holds (metadata.yaml or MCAP summary/footer missing, file cut off mid-record).

    Returns a Run whose ``missing`` lists what was missing or lost; ``complete`` is then False.
    """
    bag = Path(bag_dir)
    mcap_path = _mcap_file(bag)
    raw = _read_stream(bag, mcap_path)
    missing = [*bag_problems(bag), *raw.problems]
    if not raw.custom:
        missing.append("custom metadata (millbot.complete, millbot.stop_reason) is missing")
    return _build_run(bag, raw, missing, strict=False)


def write_run(bag_dir: str | Path, run: Run, *, complete: bool = True, stop_reason: str = "finished") -> Path:
    """Write a Run's arrays as a millbot bag, the inverse of ``read_run`` (tests, benchmarks, conversions).

    Messages are written in log-time order; latched topics at the first stamp, plant_status messages at
    the first stamp except the last one, at the last stamp.
    """
    js = run.joint_states
    start = int(seconds_to_ns(js.t[0])) if len(js.t) else 0
    end = int(seconds_to_ns(js.t[-1])) if len(js.t) else 0
    series: list[tuple[str, np.ndarray, list[bytes]]] = []

    def add(topic: str, stamps: Any, raws: list[bytes]) -> None:
        series.append((topic, np.asarray(stamps, dtype=np.int64).reshape(-1), raws))

    add("/robot_description", start, [encode_string(run.robot_description)])
    add("/millbot/plan_info", start, [encode_string(yaml.safe_dump(run.plan_info, sort_keys=False))])
    waypoints = int(run.plan_info.get("chunk_waypoints", 0)) or None  # the planner's chunks (whole plan: one)
    if run.trajectory is not None:
        p = run.trajectory
        bounds = chunk_bounds(len(p.t), waypoints or max(len(p.t), 2))
        add(
            "/millbot/trajectory",
            [start] * len(bounds),
            [encode_trajectory(p.joint_names, p.t[a:b], p.q[a:b], p.qd[a:b], p.qdd[a:b]) for a, b in bounds],
        )
    if run.tool_path is not None:
        tp = run.tool_path
        bounds = chunk_bounds(len(tp.t), waypoints or max(len(tp.t), 2))
        add(
            "/millbot/tool_path",
            [start] * len(bounds),
            [
                encode_path(seconds_to_ns(tp.t[a:b]), tp.positions[a:b], tp.quaternions[a:b], tp.frame_id)
                for a, b in bounds
            ],
        )
    statuses = run.plant_status
    add(
        "/millbot/plant_status",
        [start] * (len(statuses) - 1) + [end] * bool(statuses),
        [encode_string(yaml.safe_dump(status, sort_keys=False)) for status in statuses],
    )
    add("/clock", seconds_to_ns(run.clock), encode_clock(seconds_to_ns(run.clock)))
    for topic, joints in (("/joint_states", js), ("/millbot/command", run.command)):
        stamps = seconds_to_ns(joints.t)
        add(
            topic,
            stamps,
            encode_joint_states(
                stamps,
                joints.joint_names or js.joint_names,
                joints.position,
                joints.velocity,
                joints.effort,
                joints.frame_ids[0] if joints.frame_ids else "",
            ),
        )
    cs, wr, gf = run.controller_state, run.cutting_wrench, run.generalized_force
    add("/millbot/controller_state", seconds_to_ns(cs.t), encode_controller_state(cs.t, cs.block))
    add("/millbot/cutting_wrench", seconds_to_ns(wr.t), encode_wrenches(seconds_to_ns(wr.t), wr.values))
    add("/millbot/generalized_force", seconds_to_ns(gf.t), encode_generalized_force(gf.t, gf.values))

    times = np.concatenate([stamps for _, stamps, _ in series])
    which = np.concatenate([np.full(len(stamps), i) for i, (_, stamps, _) in enumerate(series)])
    position = np.concatenate([np.arange(len(stamps)) for _, stamps, _ in series])
    extra = {
        k: v
        for k, v in run.metadata.items()
        if k not in (FORMAT_KEY, COMPLETE_KEY, STOP_REASON_KEY, SCENARIO_KEY, RUN_INFO_KEY)
    }
    with BagWriter(bag_dir, custom_data=extra) as writer:
        writer.write_run_info(yaml.safe_dump(run.run_info, sort_keys=False), start)
        for k in np.argsort(times, kind="stable").tolist():
            topic, _, raws = series[which[k]]
            writer.write(topic, int(times[k]), raws[position[k]])
        writer.close(complete=complete, stop_reason=stop_reason)
    return Path(bag_dir)
