"""Vectorised CDR codec for millbot's fixed-layout ROS 2 messages (no rclpy).

ROS 2 serializes messages as XCDR1: a 4-byte encapsulation header (``00 01 00 00`` = little endian),
then the fields, each aligned to its own size relative to the first byte after the header. A run of
messages of one type whose strings and sequence lengths do not change (joint names, frame ids, the
controller-state layout) therefore have identical bytes except the numbers, at identical offsets.

``Template`` records where the numbers of one message are; ``decode_rows`` checks that every message
of a batch has the template's non-numeric bytes (its "skeleton") and then slices the numbers of all
messages at once with numpy. Batches that do not match are re-templated (never guessed). Sequences of
structs inside one message (trajectory points, path poses) are decoded the same way: their elements
repeat with a fixed stride once the 8-byte alignment phase repeats (after one or two elements).
rosbags' own (per-message) deserializer is the independent reference in the tests.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

HEADER_SIZE = 4
SAMPLE_ELEMENTS = 16  # elements of the sample message encode_sequence tiles (the phase repeats within 8)
LITTLE_ENDIAN_HEADER = b"\x00\x01"


class CdrError(ValueError):
    """A serialized message is malformed or not in the layout its type requires."""


@dataclass(frozen=True)
class Field:
    """One numeric field of a serialized message: byte offset, element count and numpy dtype."""

    offset: int
    count: int
    dtype: str

    @property
    def nbytes(self) -> int:
        """Bytes the field occupies."""
        return self.count * np.dtype(self.dtype).itemsize


class Cursor:
    """Walks one CDR buffer, recording where the numeric fields are (their values are not read)."""

    def __init__(self, buffer: bytes | memoryview, position: int = HEADER_SIZE, prefix: str = "") -> None:
        self.buffer = buffer
        self.position = position
        self.prefix = prefix
        self.fields: dict[str, Field] = {}

    def align(self, size: int) -> None:
        """Advance to the next multiple of ``size`` counted from the end of the encapsulation header."""
        self.position += -(self.position - HEADER_SIZE) % size

    def uint32(self) -> int:
        """Read a uint32 (sequence length, string length)."""
        self.align(4)
        end = self.position + 4
        if end > len(self.buffer):
            raise CdrError(f"message ends at byte {len(self.buffer)} inside a length field at byte {self.position}")
        value = int.from_bytes(self.buffer[self.position : end], "little")
        self.position = end
        return value

    def string(self) -> str:
        """Read a string (uint32 length including the terminating NUL, then the bytes)."""
        size = self.uint32()
        end = self.position + size
        if size == 0 or end > len(self.buffer):
            raise CdrError(f"bad string of length {size} at byte {self.position}")
        text = bytes(self.buffer[self.position : end - 1]).decode()
        self.position = end
        return text

    def numbers(self, name: str, dtype: str, count: int) -> None:
        """Record ``count`` numbers of ``dtype`` at the (aligned) current position as field ``name``."""
        size = np.dtype(dtype).itemsize
        if count:
            self.align(size)
        end = self.position + count * size
        if end > len(self.buffer):
            raise CdrError(f"message ends at byte {len(self.buffer)} inside field '{self.prefix}{name}'")
        self.fields[self.prefix + name] = Field(self.position, count, dtype)
        self.position = end

    def float64_sequence(self, name: str) -> None:
        """Record a float64[] (uint32 count, then the values)."""
        self.numbers(name, "<f8", self.uint32())

    def stamp(self, name: str) -> None:
        """Record a builtin_interfaces/Time or Duration (int32 sec, uint32 nanosec)."""
        self.numbers(name + "_sec", "<i4", 1)
        self.numbers(name + "_nanosec", "<u4", 1)

    def header(self) -> None:
        """Record a std_msgs/Header: stamp, then the frame_id string."""
        self.stamp("stamp")
        self.string()


@dataclass(frozen=True)
class Template:
    """Where the numbers are in one serialized message (or one period of a struct sequence)."""

    skeleton: bytes
    fields: Mapping[str, Field]
    start: int = 0

    @property
    def size(self) -> int:
        """Bytes per row."""
        return len(self.skeleton)

    def numeric_mask(self) -> np.ndarray:
        """Boolean mask of the bytes that hold numbers (True) versus the skeleton (False)."""
        mask = np.zeros(self.size, dtype=bool)
        for f in self.fields.values():
            mask[f.offset - self.start : f.offset - self.start + f.nbytes] = True
        return mask


def _check_header(raw: bytes | memoryview, what: str) -> None:
    if len(raw) < HEADER_SIZE or bytes(raw[:2]) != LITTLE_ENDIAN_HEADER:
        raise CdrError(f"{what}: not a little-endian CDR message (header {bytes(raw[:4]).hex()})")


def _joint_state(c: Cursor) -> None:
    c.header()
    for _ in range(c.uint32()):
        c.string()
    for name in ("position", "velocity", "effort"):
        c.float64_sequence(name)


def _float64_multi_array(c: Cursor) -> None:
    for _ in range(c.uint32()):  # layout.dim[]: label, size, stride
        c.string()
        c.uint32()
        c.uint32()
    c.uint32()  # data_offset
    c.float64_sequence("data")


def _wrench_stamped(c: Cursor) -> None:
    c.header()
    c.numbers("wrench", "<f8", 6)  # force x y z, torque x y z


def _clock(c: Cursor) -> None:
    c.stamp("clock")


def trajectory_point(c: Cursor) -> None:
    """One trajectory_msgs/JointTrajectoryPoint."""
    for name in ("positions", "velocities", "accelerations", "effort"):
        c.float64_sequence(name)
    c.stamp("time_from_start")


def trajectory_prefix(c: Cursor) -> None:
    """The fields of a trajectory_msgs/JointTrajectory before its points: header, joint names."""
    c.header()
    for _ in range(c.uint32()):
        c.string()


def path_prefix(c: Cursor) -> None:
    """The fields of a nav_msgs/Path before its poses: the header."""
    c.header()


def pose_stamped(c: Cursor) -> None:
    """One geometry_msgs/PoseStamped."""
    c.header()
    c.numbers("pose", "<f8", 7)  # position x y z, orientation x y z w


def _vector3_stamped(c: Cursor) -> None:
    c.header()
    c.numbers("vector", "<f8", 3)


def _tf_message(c: Cursor) -> None:
    """tf2_msgs/TFMessage: per transform i, fields ``i/stamp_sec``, ``i/stamp_nanosec``, ``i/transform`` (7)."""
    for i in range(c.uint32()):
        c.prefix = f"{i}/"
        c.header()
        c.string()  # child_frame_id
        c.numbers("transform", "<f8", 7)  # translation x y z, rotation x y z w
    c.prefix = ""


ROW_LAYOUTS: dict[str, Callable[[Cursor], None]] = {
    "sensor_msgs/msg/JointState": _joint_state,
    "std_msgs/msg/Float64MultiArray": _float64_multi_array,
    "geometry_msgs/msg/WrenchStamped": _wrench_stamped,
    "rosgraph_msgs/msg/Clock": _clock,
    "tf2_msgs/msg/TFMessage": _tf_message,
    "geometry_msgs/msg/Vector3Stamped": _vector3_stamped,
}


def template_of(msgtype: str, raw: bytes | memoryview) -> Template:
    """Template of one serialized message of a fixed-layout type (``ROW_LAYOUTS``)."""
    if msgtype not in ROW_LAYOUTS:
        raise CdrError(f"no vectorised layout for message type {msgtype}")
    _check_header(raw, msgtype)
    cursor = Cursor(raw)
    ROW_LAYOUTS[msgtype](cursor)
    if cursor.position != len(raw):
        raise CdrError(f"{msgtype}: {len(raw) - cursor.position} unexpected trailing bytes")
    return Template(bytes(raw), cursor.fields)


class MessageEncoder:
    """One message of a template's layout at a time (a node's per-step path): the skeleton with its fields set.

    Same bytes as ``encode_rows`` for one row, at a few µs per message: the fields are numpy views into one
    reused buffer (rclpy's message building and conversion cost ~40 µs more per publish of an 8-joint JointState).
    """

    def __init__(self, template: Template) -> None:
        self._buffer = bytearray(template.skeleton)
        self._views = {
            name: np.frombuffer(self._buffer, f.dtype, f.count, f.offset) for name, f in template.fields.items()
        }

    def encode(self, **values: Any) -> bytes:
        """The serialized message with the named fields set (the others keep the template's values)."""
        for name, value in values.items():
            self._views[name][:] = value
        return bytes(self._buffer)


class MessageDecoder:
    """One message of a fixed-layout type at a time (a node's per-step path, the mirror of ``MessageEncoder``).

    The numbers are read-only numpy views into the message's bytes at the offsets of the template of the last
    layout seen; a message whose length or non-numeric bytes differ (other joint names, another number of joints)
    is templated afresh, and a malformed one raises CdrError. rclpy's deserialization of an 8-joint JointState into
    its message class, with q and q̇ as arrays, costs ~20-36 µs here; this ~2-3 µs.
    """

    def __init__(self, msgtype: str) -> None:
        if msgtype not in ROW_LAYOUTS:
            raise CdrError(f"no vectorised layout for message type {msgtype}")
        self.msgtype = msgtype
        self._template: Template | None = None
        self._skeleton_spans: tuple[tuple[int, int], ...] = ()

    def decode(self, raw: bytes) -> dict[str, np.ndarray]:
        """The numeric fields of one serialized message, each of shape (count,)."""
        template = self._template
        if (
            template is None
            or len(raw) != template.size
            or any(raw[a:b] != template.skeleton[a:b] for a, b in self._skeleton_spans)
        ):
            template = self._template = template_of(self.msgtype, raw)
            numeric = sorted((f.offset, f.offset + f.nbytes) for f in template.fields.values())
            edges = [0, *(edge for span in numeric for edge in span), template.size]
            self._skeleton_spans = tuple((a, b) for a, b in zip(edges[::2], edges[1::2]) if b > a)
        return {name: np.frombuffer(raw, f.dtype, f.count, f.offset) for name, f in template.fields.items()}


def _gather(rows: np.ndarray, template: Template) -> dict[str, np.ndarray]:
    """Numbers of every row (rows: (N, template.size) uint8) as arrays of shape (N, count)."""
    out = {}
    for name, f in template.fields.items():
        begin = f.offset - template.start
        block = np.ascontiguousarray(rows[:, begin : begin + f.nbytes])
        out[name] = block.view(f.dtype).reshape(len(rows), f.count)
    return out


def _skeleton_matches(rows: np.ndarray, template: Template) -> np.ndarray:
    """Per-row flag: the row's non-numeric bytes equal the template's."""
    keep = ~template.numeric_mask()
    reference = np.frombuffer(template.skeleton, dtype=np.uint8)[keep]
    return (rows[:, keep] == reference).all(axis=1)


@dataclass(frozen=True, eq=False)
class Records:
    """Serialized messages as slices of one byte buffer: start offsets and sizes, in message order."""

    buffer: np.ndarray
    starts: np.ndarray
    sizes: np.ndarray

    @classmethod
    def from_list(cls, raws: Sequence[bytes | memoryview]) -> Records:
        """Records of separate byte strings (concatenated once)."""
        sizes = np.fromiter((len(r) for r in raws), dtype=np.int64, count=len(raws))
        starts = np.concatenate([[0], np.cumsum(sizes)[:-1]]).astype(np.int64) if len(raws) else np.zeros(0, np.int64)
        return cls(np.frombuffer(b"".join(raws), dtype=np.uint8), starts, sizes)

    def __len__(self) -> int:
        return len(self.starts)

    def __iter__(self):
        return (self[i] for i in range(len(self)))

    def __getitem__(self, i: int) -> bytes:
        start = int(self.starts[i])
        return self.buffer[start : start + int(self.sizes[i])].tobytes()

    def rows(self, index: np.ndarray, size: int) -> np.ndarray:
        """The messages ``index`` (all of ``size`` bytes) as a (len(index), size) uint8 matrix."""
        return np.lib.stride_tricks.sliding_window_view(self.buffer, size)[self.starts[index]]


@dataclass(frozen=True)
class Batch:
    """Numbers of a batch of messages, in input order, and the distinct templates they matched."""

    arrays: dict[str, np.ndarray]
    templates: tuple[Template, ...]


def decode_rows(msgtype: str, raws: Records | Sequence[bytes]) -> Batch:
    """Decode many messages of one fixed-layout type at once; raises CdrError on a malformed one.

    Why hand-written (measured 2026-12-18, 2 cores under load, medians of 5): 60 000 JointStates of 8 joints
    (348 bytes each, a 60 s run at 1 kHz) take 33 ms as ``Records`` (52 ms from a list of bytes) versus 1.33 s
    with rosbags' ``deserialize_cdr`` per message (1.49 s with q, q̇, τ stacked into arrays): 40× faster,
    0.55 instead of 22 µs per message.
    """
    records = raws if isinstance(raws, Records) else Records.from_list(raws)
    pending = [(np.flatnonzero(records.sizes == size), int(size)) for size in np.unique(records.sizes)]
    pieces: list[tuple[np.ndarray, dict[str, np.ndarray]]] = []
    templates: list[Template] = []
    while pending:
        index, size = pending.pop()
        rows = records.rows(index, size)
        template = template_of(msgtype, rows[0].tobytes())
        ok = _skeleton_matches(rows, template)
        matched = ok.all()  # the usual case: no copy of the rows that match
        pieces.append((index, _gather(rows, template)) if matched else (index[ok], _gather(rows[ok], template)))
        templates.append(template)
        if not matched:
            pending.append((index[~ok], size))
        del rows
    if not pieces:
        return Batch({}, ())
    names = [set(arrays) for _, arrays in pieces]
    if any(n != names[0] for n in names):
        raise CdrError(f"{msgtype}: fields differ between messages")
    order = np.concatenate([index for index, _ in pieces])
    counts = {name: {a[name].shape[1] for _, a in pieces} for name in names[0]}
    if any(len(c) > 1 for c in counts.values()):
        bad = sorted(name for name, c in counts.items() if len(c) > 1)
        raise CdrError(f"{msgtype}: the length of {bad} changes between messages")
    if len(pieces) == 1 and len(order) == len(records.sizes):  # one layout: the rows are in input order already
        return Batch(pieces[0][1], tuple(templates))
    arrays = {}
    for name in names[0]:
        stacked = np.concatenate([a[name] for _, a in pieces])
        result = np.empty_like(stacked)
        result[order] = stacked
        arrays[name] = result
    return Batch(arrays, tuple(templates))


def encode_rows(template: Template, arrays: Mapping[str, np.ndarray]) -> list[bytes]:
    """Serialize N messages: the template's bytes with its numeric fields replaced row by row."""
    lengths = {len(np.asarray(a)) for a in arrays.values()}
    if len(lengths) != 1:
        raise CdrError(f"arrays of different lengths {sorted(lengths)}")
    (n_rows,) = lengths
    unknown = set(arrays) - set(template.fields)
    if unknown:
        raise CdrError(f"fields {sorted(unknown)} not in the template (has {sorted(template.fields)})")
    rows = np.tile(np.frombuffer(template.skeleton, dtype=np.uint8), (n_rows, 1))
    for name, values in arrays.items():
        f = template.fields[name]
        values = np.asarray(values, dtype=f.dtype).reshape(n_rows, -1)
        if values.shape[1] != f.count:
            raise CdrError(f"field '{name}' needs {f.count} values per message, got {values.shape[1]}")
        rows[:, f.offset : f.offset + f.nbytes] = values.view(np.uint8).reshape(n_rows, f.nbytes)
    flat = rows.tobytes()
    size = template.size
    return [flat[i * size : (i + 1) * size] for i in range(n_rows)]


def _single(buffer: bytes | memoryview, fields: Mapping[str, Field]) -> dict[str, np.ndarray]:
    """The numbers of one struct, each of shape (1, count)."""
    return {name: np.frombuffer(buffer, f.dtype, f.count, f.offset).reshape(1, f.count) for name, f in fields.items()}


def _one_by_one(cursor: Cursor, count: int, element: Callable[[Cursor], None]) -> list[dict[str, np.ndarray]]:
    """Decode ``count`` structs at the cursor individually (any layout), advancing the cursor."""
    pieces = []
    for _ in range(count):
        sub = Cursor(cursor.buffer, cursor.position)
        element(sub)
        pieces.append(_single(cursor.buffer, sub.fields))
        cursor.position = sub.position
    return pieces


def _sequence(cursor: Cursor, count: int, element: Callable[[Cursor], None], what: str) -> dict[str, np.ndarray]:
    """Decode ``count`` >= 1 structs starting at the cursor into arrays of shape (count, field count).

    An element's byte layout depends only on the 8-byte alignment phase it starts at (if its strings
    and sequence lengths repeat), so the phases of successive elements become periodic after at most
    8 elements: the elements before the period and the leftover tail are decoded one by one, the
    periodic part as rows of one template. Elements whose skeleton differs (e.g. other frame ids) make
    the whole rest be decoded one by one.
    """
    buffer = cursor.buffer
    starts: list[int] = []
    parsed: list[dict[str, Field]] = []
    first_at_phase: dict[int, int] = {}
    period_start = None
    while len(parsed) < count:
        phase = (cursor.position - HEADER_SIZE) % 8
        if phase in first_at_phase:
            period_start = first_at_phase[phase]
            break
        first_at_phase[phase] = len(parsed)
        sub = Cursor(buffer, cursor.position)
        element(sub)
        starts.append(cursor.position)
        parsed.append(sub.fields)
        cursor.position = sub.position
    pieces = [_single(buffer, fields) for fields in parsed[:period_start]]
    if period_start is not None:
        base = starts[period_start]
        period = parsed[period_start:]
        stride = cursor.position - base
        n_groups = min((count - period_start) // len(period), (len(buffer) - base) // stride)
        template = Template(
            bytes(buffer[base : base + stride]),
            {f"{j}.{k}": f for j, fields in enumerate(period) for k, f in fields.items()},
            base,
        )
        rows = np.frombuffer(buffer, dtype=np.uint8, count=n_groups * stride, offset=base).reshape(n_groups, stride)
        if _skeleton_matches(rows, template).all():
            gathered = _gather(rows, template)
            pieces.append(
                {
                    name: np.stack([gathered[f"{j}.{name}"] for j in range(len(period))], axis=1).reshape(
                        n_groups * len(period), -1
                    )
                    for name in period[0]
                }
            )
            cursor.position = base + n_groups * stride
            pieces += _one_by_one(cursor, count - period_start - n_groups * len(period), element)
        else:
            cursor.position = base
            pieces += _one_by_one(cursor, count - period_start, element)
    try:
        return {name: np.concatenate([p[name] for p in pieces]) for name in pieces[0]}
    except ValueError as exc:
        raise CdrError(f"{what}: elements have different sequence lengths") from exc


def encode_sequence(
    sample: bytes,
    prefix: Callable[[Cursor], None],
    element: Callable[[Cursor], None],
    count: int,
    arrays: Mapping[str, np.ndarray],
) -> bytes:
    """A message whose last field is a sequence of ``count`` structs, from ``sample``: the same message serialized
    (e.g. by rosbags) with min(count, SAMPLE_ELEMENTS) elements; element numbers from ``arrays`` (count, width).

    The inverse of ``_sequence``: elements repeat with a fixed stride once the 8-byte alignment phase repeats, so
    the sample's elements before the period are kept, one period is tiled and the numbers are written in place
    through strided views (no per-element Python objects)."""
    cursor = Cursor(sample)
    prefix(cursor)
    n_sample = cursor.uint32()
    count_at = cursor.position - 4
    starts, fields = [], []
    for _ in range(n_sample):
        sub = Cursor(sample, cursor.position)
        element(sub)
        starts.append(cursor.position)
        fields.append({name: Field(f.offset - cursor.position, f.count, f.dtype) for name, f in sub.fields.items()})
        cursor.position = sub.position
    if cursor.position != len(sample):
        raise CdrError(f"{len(sample) - cursor.position} bytes after the sequence: not its message's last field")
    if n_sample != min(count, SAMPLE_ELEMENTS):
        raise CdrError(f"the sample has {n_sample} elements, expected {min(count, SAMPLE_ELEMENTS)}")
    layout = [(j, 0) for j in range(n_sample)]  # (element of the sample, byte stride of the elements it stands for)
    buffer = bytearray(sample)
    if count > n_sample:
        phases = [(start - HEADER_SIZE) % 8 for start in starts]
        first = next(i for i, phase in enumerate(phases) if phase in phases[i + 1 :])
        length = phases.index(phases[first], first + 1) - first
        base, stride = starts[first], starts[first + length] - starts[first]
        groups, rest = divmod(count - first, length)
        buffer = bytearray(sample[:base] + sample[base : base + stride] * groups + sample[base : starts[first + rest]])
        layout = [(j, 0) for j in range(first)] + [(j, stride) for j in range(first, first + length)]
    buffer[count_at : count_at + 4] = count.to_bytes(4, "little")
    index = np.arange(count)
    period = sum(1 for _, stride in layout if stride)
    for j, stride in layout:
        members = index[j::period] if stride else index[j : j + 1]
        for name, f in fields[j].items():
            if f.count == 0:
                continue
            values = np.asarray(arrays[name], dtype=f.dtype).reshape(count, -1)[members]
            if values.shape[1] != f.count:
                raise CdrError(f"field '{name}' needs {f.count} values per element, got {values.shape[1]}")
            itemsize = np.dtype(f.dtype).itemsize
            view = np.ndarray((len(members), f.count), f.dtype, buffer, starts[j] + f.offset, (stride, itemsize))
            view[:] = values
    return bytes(buffer)


@dataclass(frozen=True)
class JointTrajectoryArrays:
    """trajectory_msgs/JointTrajectory as arrays: joint names, times (s), q, q̇, q̈ of every point."""

    joint_names: tuple[str, ...]
    time_from_start: np.ndarray
    positions: np.ndarray
    velocities: np.ndarray
    accelerations: np.ndarray


def _seconds(sec: np.ndarray, nanosec: np.ndarray) -> np.ndarray:
    return sec.astype(np.int64).ravel() + nanosec.astype(np.int64).ravel() * 1e-9


def stamp_seconds(arrays: Mapping[str, np.ndarray], name: str = "stamp") -> np.ndarray:
    """Seconds (float64, exact to the ns for |t| < 2^53 ns) of a decoded Time field."""
    return _seconds(arrays[name + "_sec"], arrays[name + "_nanosec"])


def stamp_nanoseconds(arrays: Mapping[str, np.ndarray], name: str = "stamp") -> np.ndarray:
    """Integer nanoseconds of a decoded Time field."""
    return (
        arrays[name + "_sec"].astype(np.int64).ravel() * 1_000_000_000
        + arrays[name + "_nanosec"].astype(np.int64).ravel()
    )


def decode_joint_trajectory(raw: bytes | memoryview) -> JointTrajectoryArrays:
    """Decode a trajectory_msgs/JointTrajectory with all its points vectorised.

    Why hand-written (measured 2026-12-18, 2 cores under load, medians of 5): one message of 10 000 points of
    8 joints (2.2 MB) takes 1.1 ms versus 73 ms with rosbags' ``deserialize_cdr`` (83 ms with the positions
    and times as arrays): 67× faster, 0.11 instead of 7.3 µs per point.
    """
    _check_header(raw, "trajectory_msgs/msg/JointTrajectory")
    c = Cursor(raw)
    c.header()
    names = tuple(c.string() for _ in range(c.uint32()))
    n_points = c.uint32()
    if n_points == 0:
        return JointTrajectoryArrays(names, np.zeros(0), *(np.zeros((0, len(names))) for _ in range(3)))
    points = _sequence(c, n_points, trajectory_point, "trajectory points")

    def joint_array(name: str) -> np.ndarray:
        values = points[name]
        return values if values.shape[1] else np.zeros((n_points, len(names)))

    return JointTrajectoryArrays(
        names,
        _seconds(points["time_from_start_sec"], points["time_from_start_nanosec"]),
        joint_array("positions"),
        joint_array("velocities"),
        joint_array("accelerations"),
    )


@dataclass(frozen=True)
class PathArrays:
    """nav_msgs/Path as arrays: frame, pose stamps (s), positions (P, 3), quaternions x y z w (P, 4)."""

    frame_id: str
    stamps: np.ndarray
    positions: np.ndarray
    quaternions: np.ndarray


def decode_path(raw: bytes | memoryview) -> PathArrays:
    """Decode a nav_msgs/Path with all its poses vectorised.

    Why hand-written (measured 2026-12-18, 2 cores under load, medians of 5): one message of 10 000 poses
    (0.7 MB) takes 0.7 ms versus 126 ms with rosbags' ``deserialize_cdr`` (fastest of 5: 59 ms): over 100×
    faster, 0.07 instead of 6–13 µs per pose.
    """
    _check_header(raw, "nav_msgs/msg/Path")
    c = Cursor(raw)
    c.stamp("stamp")
    frame_id = c.string()
    n_poses = c.uint32()
    if n_poses == 0:
        return PathArrays(frame_id, np.zeros(0), np.zeros((0, 3)), np.zeros((0, 4)))
    poses = _sequence(c, n_poses, pose_stamped, "path poses")
    pose = poses["pose"].reshape(-1, 7)
    return PathArrays(frame_id, _seconds(poses["stamp_sec"], poses["stamp_nanosec"]), pose[:, :3], pose[:, 3:])
