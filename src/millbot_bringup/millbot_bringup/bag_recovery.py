"""Recovery of cut-off or damaged bags (no rclpy): read what a bag holds whose writer was never closed, or whose file
was damaged since.

A SIGKILL leaves the cut-off file of a ``bag_writer.BagWriter`` (no summary, no footer, no metadata.yaml; every
chunk but the last flushed): ``recover`` reads it back, walking the records sequentially like a streaming
reader, and reports what is missing. A chunk that does not decompress or fails its CRC is skipped and reported.
"""

from __future__ import annotations

import io
import struct
from pathlib import Path

import yaml
import zstandard
from mcap.exceptions import EndOfFile, McapError
from mcap.reader import make_reader
from mcap.records import Channel, Chunk, Message, Metadata, Schema
from mcap.stream_reader import StreamReader, breakup_chunk

from .bag_reader import MCAP_MAGIC, RawBag, bag_problems, build_run, mcap_file, yaml_custom_data
from .bag_types import BagError, Run
from .mcap_index import FOOTER_OPCODE, RECORD_HEADER, SUMMARY_ERRORS

DAMAGED = (McapError, struct.error, ValueError, OverflowError, MemoryError, zstandard.ZstdError, RuntimeError)
# what damaged bytes raise in mcap's reader: a record or chunk that does not parse (ValueError includes a failed
# CRC), a size beyond memory, data that do not decompress (lz4 raises RuntimeError)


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


def _summary_channels(data: bytes) -> dict[int, tuple[str, str]]:
    """Channel id → (topic, schema name) from the summary of a closed file; empty if it has none or it is damaged."""
    try:
        summary = make_reader(io.BytesIO(data)).get_summary()
    except (*DAMAGED, *SUMMARY_ERRORS):
        return {}
    if summary is None:
        return {}
    schemas = summary.schemas
    return {
        cid: (ch.topic, schemas[ch.schema_id].name if ch.schema_id in schemas else "")
        for cid, ch in summary.channels.items()
    }


def _read_stream(bag: Path, mcap_path: Path) -> RawBag:
    """Read every whole record of a possibly cut-off or damaged MCAP file in file order (streaming, no index).

    A chunk that does not decompress or fails its CRC is skipped (its messages are lost, the problems say which log
    times); damage that breaks the records' framing ends the reading there."""
    raw = RawBag()
    data = mcap_path.read_bytes()
    usable, cut = _complete_prefix(data)
    if cut:
        raw.problems.append(f"{mcap_path.name}: {cut}")
    if usable == 0:
        raise BagError(f"{bag}: {mcap_path.name} is not an MCAP file ({cut})")
    schemas: dict[int, str] = {}
    channels: dict[int, str] = {}
    summarised = _summary_channels(data)  # a closed file's channels, in case a skipped chunk defined one

    def take(record: object) -> None:
        if isinstance(record, Schema):
            schemas[record.id] = record.name
        elif isinstance(record, Channel):
            channels[record.id] = record.topic
            raw.msgtypes[record.topic] = schemas.get(record.schema_id, "")
        elif isinstance(record, Message):
            if record.channel_id not in channels and record.channel_id in summarised:
                topic, msgtype = summarised[record.channel_id]
                channels[record.channel_id] = topic
                raw.msgtypes[topic] = msgtype
            if record.channel_id in channels:
                raw.add(channels[record.channel_id], record.data)
        elif isinstance(record, Metadata) and record.name == "rosbag2":
            info = yaml.safe_load(record.metadata.get("serialized_metadata", "")) or {}
            raw.custom = dict(info.get("custom_data") or {})

    try:
        for record in StreamReader(io.BytesIO(data[:usable]), emit_chunks=True, validate_crcs=True).records:
            if not isinstance(record, Chunk):
                take(record)
                continue
            try:
                records = breakup_chunk(record, validate_crc=True)  # CRC 0: none
            except DAMAGED as exc:
                raw.problems.append(
                    f"{mcap_path.name}: a damaged chunk was skipped, its messages (logged "
                    f"{record.message_start_time / 1e9:.3f}–{record.message_end_time / 1e9:.3f} s) lost: {exc}"
                )
                continue
            for inner in records:
                take(inner)
    except EndOfFile:
        pass  # no footer: every whole record has been read (the cut-off tail is reported above)
    except DAMAGED as exc:
        raw.problems.append(f"{mcap_path.name}: reading stopped at a damaged record: {exc}")
    raw.custom = raw.custom or yaml_custom_data(bag)
    return raw


def recover(bag_dir: str | Path) -> Run:
    """Read whatever a bag holds (metadata.yaml or MCAP summary/footer missing, file cut off mid-record, bad chunks).

    Returns a Run whose ``missing`` lists what was missing or lost; ``complete`` is then False.
    """
    bag = Path(bag_dir)
    mcap_path = mcap_file(bag)
    raw = _read_stream(bag, mcap_path)
    missing = [*bag_problems(bag), *raw.problems]
    if not raw.custom:
        missing.append("custom metadata (millbot.complete, millbot.stop_reason) is missing")
    return build_run(bag, raw, missing, strict=False)
