"""Vectorised reading of an indexed MCAP file (no rclpy): every message of every channel at once.

A complete MCAP file ends with a summary (schemas, channels, one ChunkIndex per chunk) and, after each
chunk, one MessageIndex record per channel listing (log_time, offset) of that channel's messages in the
chunk. Reading those few records gives the byte offset of every message, so the messages themselves are
never walked one by one: the file is read chunk by chunk, each chunk's records (decompressed) into one buffer,
and the messages' sizes and bodies are sliced out of that buffer with numpy fancy indexing (``cdr.Records``).
Locating all 360 000 messages of a 97 MiB bag takes ~0.08 s this way versus ~1 s iterating rosbags' reader
(bench/bench_bringup_bags.py; measured before the chunk-by-chunk reading, which is faster still: 1.34 against
2.0 s for a whole 353 MB bag, 2026-12-21).

Record layouts (MCAP specification): Chunk = op 0x06, u64 length, u64 start, u64 end, u64
uncompressed size, u32 crc, string compression, u64 records length, records; Message = op 0x05, u64
length, u16 channel, u32 sequence, u64 log time, u64 publish time, data; MessageIndex = op 0x07, u64
length, u16 channel, u32 byte length, (u64 log time, u64 offset)*.
"""

from __future__ import annotations

import struct
import zlib
from collections.abc import Collection, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import BinaryIO

import numpy as np
from backports import zstd
from lz4.frame import decompress as lz4_decompress
from mcap.exceptions import McapError
from mcap.reader import make_reader
from mcap.records import ChunkIndex
from mcap.summary import Summary

from millbot_common.cdr import Records

from .bag_types import DamagedBagError

RECORD_HEADER = 1 + 8  # opcode u8, record length u64 (every MCAP record)
MESSAGE_OPCODE = 0x05
FOOTER_OPCODE = 0x02
MESSAGE_HEADER = RECORD_HEADER + 2 + 4 + 8 + 8  # + channel u16, sequence u32, log time u64, publish time u64
CHUNK_FIXED = 8 + 8 + 8 + 4  # after the record header: start u64, end u64, uncompressed size u64, crc u32
STRING_LENGTH = 4  # u32 before a string's bytes (the chunk's compression name)
RECORDS_LENGTH = 8  # u64 before a chunk's records
MESSAGE_INDEX_CHANNEL = 2  # after the record header: channel u16, then the entries' byte length u32
ENTRIES_LENGTH = 4
DECOMPRESS = {
    "": lambda data, size: data,
    "zstd": lambda data, size: zstd.decompress(data),
    "lz4": lambda data, size: lz4_decompress(data),
}
DECOMPRESS_ERRORS = (zstd.ZstdError, RuntimeError)  # what backports.zstd and lz4.frame raise on damaged data
MAX_CHUNK_BYTES = 1 << 30  # a chunk index claiming more decompressed bytes is damaged (rosbags' chunks: ~1 MiB)
SUMMARY_ERRORS = (McapError, ValueError, EOFError, struct.error, OverflowError, IndexError, KeyError)  # of mcap's
# reader on a summary that does not parse
CRC_AT = 8 + 8 + 8  # in a chunk record, after the header: start u64, end u64, uncompressed size u64, then crc u32


class NotIndexedError(ValueError):
    """The file has no usable summary/index (the caller falls back to a sequential reader)."""


@dataclass(frozen=True)
class IndexedMcap:
    """Messages per topic (in log-time order, ties in file order) and the topics' schema names."""

    msgtypes: dict[str, str]
    records: dict[str, Records]


@dataclass(frozen=True)
class McapSummary:
    """What an indexed file's summary says: its chunks in file order, the topics by channel, the message counts."""

    summary: Summary

    @property
    def msgtypes(self) -> dict[str, str]:
        """Schema name of every topic."""
        schemas = self.summary.schemas
        return {
            ch.topic: schemas[ch.schema_id].name if ch.schema_id in schemas else ""
            for ch in self.summary.channels.values()
        }

    def message_counts(self) -> dict[str, int]:
        """Messages per topic (from the message indexes' sizes, so without reading a chunk)."""
        counts: dict[str, int] = {}
        for chunk in self.summary.chunk_indexes:
            for channel_id, length in chunk_message_counts(chunk).items():
                topic = self.summary.channels[channel_id].topic
                counts[topic] = counts.get(topic, 0) + length
        return counts


def _u64(buffer: np.ndarray, offsets: np.ndarray) -> np.ndarray:
    return buffer[offsets[:, None] + np.arange(8)].view("<u8").ravel().astype(np.int64)


def chunk_message_counts(chunk: ChunkIndex) -> dict[int, int]:
    """Messages per channel in a chunk, from the lengths of its MessageIndex records (16 bytes an entry)."""
    ids = sorted(chunk.message_index_offsets, key=chunk.message_index_offsets.get)
    ends = [chunk.message_index_offsets[i] for i in ids[1:]] + [
        chunk.chunk_start_offset + chunk.chunk_length + chunk.message_index_length
    ]
    return {
        i: (end - chunk.message_index_offsets[i] - RECORD_HEADER - MESSAGE_INDEX_CHANNEL - ENTRIES_LENGTH) // 16
        for i, end in zip(ids, ends)
    }


def indexed(path: Path) -> bool:
    """True if the MCAP file ``path`` has a readable summary with a chunk index (``read_summary`` succeeds)."""
    with path.open("rb") as file:
        try:
            read_summary(file, path)
        except NotIndexedError:
            return False
    return True


def read_summary(file: BinaryIO, path: Path) -> McapSummary:
    """The file's summary; NotIndexedError if it has none, no chunk index, or one that cannot be the file's (a chunk
    or its message indexes beyond its end, more compressed bytes than the chunk holds, more than MAX_CHUNK_BYTES
    decompressed, a message index outside the chunk's, of a channel the summary lacks)."""
    try:
        summary = make_reader(file).get_summary()
    except SUMMARY_ERRORS as exc:
        raise NotIndexedError(f"{path}: no readable summary ({type(exc).__name__}: {exc})") from exc
    if summary is None or (not summary.chunk_indexes and summary.statistics and summary.statistics.message_count):
        raise NotIndexedError(f"{path}: no chunk index")
    size = file.seek(0, 2)
    for chunk in summary.chunk_indexes:
        indexes_start = chunk.chunk_start_offset + chunk.chunk_length  # the message indexes follow the chunk
        if (
            indexes_start + chunk.message_index_length > size
            or not 0 <= chunk.uncompressed_size <= MAX_CHUNK_BYTES
            or chunk.compressed_size > chunk.chunk_length
            or not set(chunk.message_index_offsets) <= set(summary.channels)
            or not all(
                indexes_start <= at < indexes_start + chunk.message_index_length
                for at in chunk.message_index_offsets.values()
            )
        ):
            raise NotIndexedError(f"{path}: the chunk index at byte {chunk.chunk_start_offset} is not the file's")
    return McapSummary(summary)


def read_indexed(path: Path) -> IndexedMcap:
    """Read every message of an indexed MCAP file via its chunk and message indexes.

    Why hand-written (measured 2026-12-18, 2 cores under load, medians of 5): on a 10 s ``millbot sim default
    --duration 10`` bag (11.1 MiB, zstd chunks, 60 016 messages) it takes 29 ms versus 268 ms for rosbags'
    ``Reader.messages()`` collecting the same payloads per topic: 9× faster, 0.48 instead of 4.5 µs per message.
    The file is read chunk by chunk, each chunk's records (decompressed) into one buffer sized from the chunk indexes
    and shared by every channel, so reading holds that buffer and one chunk, never the whole file beside it.
    """
    with path.open("rb") as file:
        summary = read_summary(file, path)
        return read_chunks(file, path, summary, summary.summary.chunk_indexes)


def read_chunks(
    file: BinaryIO,
    path: Path,
    summary: McapSummary,
    chunks: Sequence[ChunkIndex],
    topics: Collection[str] | None = None,
) -> IndexedMcap:
    """The messages of ``chunks`` (of ``topics``, default all), decompressed into one buffer (see ``read_indexed``)."""
    channels = summary.summary.channels
    wanted = {cid for cid, ch in channels.items() if topics is None or ch.topic in topics}
    contents = np.empty(sum(chunk.uncompressed_size for chunk in chunks), dtype=np.uint8)
    filled = 0
    per_channel: dict[int, list[tuple[np.ndarray, int]]] = {}  # (entries, offset of the chunk's records)
    for chunk in chunks:
        start = (
            chunk.chunk_start_offset
            + RECORD_HEADER
            + CHUNK_FIXED
            + STRING_LENGTH
            + len(chunk.compression)
            + RECORDS_LENGTH
        )  # the chunk's first record
        if chunk.compression not in DECOMPRESS:
            raise NotIndexedError(f"{path}: unsupported chunk compression {chunk.compression!r}")
        content = _chunk_records(file, path, chunk, start)
        if len(content) != chunk.uncompressed_size:
            raise NotIndexedError(
                f"{path}: a chunk at byte {chunk.chunk_start_offset} decompressed to {len(content)} bytes, "
                f"its index says {chunk.uncompressed_size}"
            )
        contents[filled : filled + len(content)] = np.frombuffer(content, dtype=np.uint8)
        for channel_id, index_offset in chunk.message_index_offsets.items():
            if channel_id not in wanted:
                continue
            entries_at = index_offset + RECORD_HEADER + MESSAGE_INDEX_CHANNEL
            length = int(np.frombuffer(_read_at(file, path, entries_at, ENTRIES_LENGTH), "<u4")[0])
            entries = np.frombuffer(_read_at(file, path, entries_at + ENTRIES_LENGTH, length), "<u8")
            per_channel.setdefault(channel_id, []).append((entries.reshape(-1, 2).astype(np.int64), filled))
        filled += len(content)
    records: dict[str, Records] = {}
    for channel_id, parts in per_channel.items():
        entries = np.concatenate([e for e, _ in parts])  # (log time, offset in the chunk's records)
        offsets = entries[:, 1] + np.concatenate([np.full(len(e), base) for e, base in parts])
        order = np.lexsort((offsets, entries[:, 0]))  # log time, then file order
        offsets = offsets[order]
        if offsets.size and (
            offsets.min() < 0
            or offsets.max() + MESSAGE_HEADER > len(contents)
            or np.any(contents[offsets] != MESSAGE_OPCODE)
        ):
            raise NotIndexedError(f"{path}: the message index of channel {channel_id} does not point at messages")
        sizes = _u64(contents, offsets + 1) - (MESSAGE_HEADER - RECORD_HEADER)  # record length minus the fixed fields
        if np.any(sizes < 0) or np.any(offsets + MESSAGE_HEADER + sizes > len(contents)):
            raise NotIndexedError(f"{path}: a message of channel {channel_id} is longer than its chunk")
        records[channels[channel_id].topic] = Records(contents, offsets + MESSAGE_HEADER, sizes)
    return IndexedMcap(summary.msgtypes, records)


def _chunk_records(file: BinaryIO, path: Path, chunk: ChunkIndex, start: int) -> bytes:
    """The decompressed records of one chunk (they start at byte ``start``); DamagedBagError if they do not
    decompress or fail the CRC the chunk record gives (0: none, as rosbags writes)."""
    where = (
        f"{path}: the chunk at byte {chunk.chunk_start_offset} (messages logged "
        f"{chunk.message_start_time / 1e9:.3f}–{chunk.message_end_time / 1e9:.3f} s) is damaged"
    )
    remedy = "the rest can be read with --recover (millbot compare) or millbot_bringup.bagio.recover"
    crc_at = chunk.chunk_start_offset + RECORD_HEADER + CRC_AT
    record = _read_at(file, path, crc_at, start - crc_at + chunk.compressed_size)  # the CRC, ..., the records
    crc = int.from_bytes(record[:4], "little")
    try:
        content = DECOMPRESS[chunk.compression](record[start - crc_at :], chunk.uncompressed_size)
    except DECOMPRESS_ERRORS as exc:
        raise DamagedBagError(f"{where}: it does not decompress ({chunk.compression}: {exc}); {remedy}") from exc
    if crc and zlib.crc32(content) != crc:
        raise DamagedBagError(f"{where}: its records fail the chunk's CRC; {remedy}")
    return content


def _read_at(file: BinaryIO, path: Path, offset: int, size: int) -> bytes:
    """``size`` bytes of the file at ``offset``; NotIndexedError if the file ends first (an index past a cut)."""
    file.seek(offset)
    data = file.read(size)
    if len(data) != size:
        raise NotIndexedError(f"{path}: the index points past the end of the file (byte {offset + size})")
    return data
