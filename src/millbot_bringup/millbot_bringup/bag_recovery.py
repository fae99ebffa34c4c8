"""Recovery of cut-off bags (no rclpy): read what a bag holds whose writer was never closed.

A SIGKILL leaves the cut-off file of a ``bag_writer.BagWriter`` (no summary, no footer, no metadata.yaml; every
chunk but the last flushed): ``recover`` reads it back, walking the records sequentially like a streaming
reader, and reports what is missing.
"""

from __future__ import annotations

import io
import struct
from pathlib import Path

import yaml
import zstandard
from mcap.exceptions import EndOfFile, McapError
from mcap.records import Channel, Message, Metadata, Schema
from mcap.stream_reader import StreamReader

from .bag_reader import MCAP_MAGIC, RawBag, bag_problems, build_run, mcap_file, yaml_custom_data
from .bag_types import BagError, Run
from .mcap_index import FOOTER_OPCODE, RECORD_HEADER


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


def _read_stream(bag: Path, mcap_path: Path) -> RawBag:
    """Read every whole record of a possibly cut-off MCAP file in file order (streaming, no index)."""
    raw = RawBag()
    data = mcap_path.read_bytes()
    usable, cut = _complete_prefix(data)
    if cut:
        raw.problems.append(f"{mcap_path.name}: {cut}")
    if usable == 0:
        raise BagError(f"{bag}: {mcap_path.name} is not an MCAP file ({cut})")
    schemas: dict[int, str] = {}
    channels: dict[int, str] = {}
    try:
        for record in StreamReader(io.BytesIO(data[:usable]), validate_crcs=True).records:  # CRC 0: none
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
    except (McapError, struct.error, ValueError, OverflowError, MemoryError, zstandard.ZstdError, RuntimeError) as exc:
        # damaged bytes: a record or chunk that does not parse, a size beyond memory, data that do not decompress (lz4
        # raises RuntimeError)
        raw.problems.append(f"{mcap_path.name}: reading stopped at a damaged record: {exc}")
    raw.custom = raw.custom or yaml_custom_data(bag)
    return raw


def recover(bag_dir: str | Path) -> Run:
    """Read whatever a bag holds (metadata.yaml or MCAP summary/footer missing, file cut off mid-record).

    Returns a Run whose ``missing`` lists what was missing or lost; ``complete`` is then False.
    """
    bag = Path(bag_dir)
    mcap_path = mcap_file(bag)
    raw = _read_stream(bag, mcap_path)
    missing = [*bag_problems(bag), *raw.problems]
    if not raw.custom:
        missing.append("custom metadata (millbot.complete, millbot.stop_reason) is missing")
    return build_run(bag, raw, missing, strict=False)
