"""Benchmark: bag size of the seed scenarios, zstd chunks against uncompressed, and what bounds the ratio (issue 13).

Each scenario runs as `millbot sim` does (``simulation.simulate_to_bag``: zstd chunks, level 3 as rosbags writes
them), for ``--duration`` simulated seconds. The same messages are then written again, in file order, to a bag
without compression (``BagWriter(compression="none")``): the ratio of the two files is the figure of issue 13
item 4 (goal ≥ 3×).

What bounds it: each bag's message payloads, grouped by topic (more favourable to a compressor than
the bag's chunks, where topics interleave), compressed by
- zstd at level 3 (the bags' level) and 19, and xz at its strongest preset (LZMA2 -9e);
- "shuffle + delta", a lossless coder that knows the data are fixed-size records of float64: for a topic whose
  messages all have one size, the 8-byte words at each alignment (the best of the 8 kept) are differenced from
  one message to the next as integers, their bytes transposed into planes (byte k of every word together), then
  zstd level 19. It is what float-array compressors (Blosc's shuffle, Gorilla-style deltas) exploit; no MCAP
  reader could undo it, so it shows what is within reach, not an option;
- and the best of these for each topic.
zstd and lz4, the chunk codecs MCAP readers accept, see only bytes in order; where even the best of the coders
tried stays below 3×, that is the float64 values' low mantissa bytes (noise), which no coder here compresses.
Prints tables; asserts nothing.
"""

from __future__ import annotations

import lzma
import tempfile
from collections import defaultdict
from pathlib import Path

import numpy as np
import zstandard
from benchlib import machine_note, parser, print_table, record
from mcap.reader import make_reader

from millbot_bringup.bag_writer import BagWriter
from millbot_bringup.scenario import load_scenario
from millbot_bringup.simulation import simulate_to_bag

SCENARIOS = ("seed000_fuzzy", "seed000_fuzzy_noise", "seed000_pd1", "seed004_id_pd", "default")
RATIO_GOAL = 3.0  # issue 13 item 4
BAG_LEVEL = 3  # rosbags' zstd level (the library default)
CODECS = ("zstd 3 (the bags' level)", "zstd 19", "xz -9e", "shuffle + delta + zstd 19")


def messages(bag_file: Path) -> list[tuple[str, int, bytes]]:
    """(topic, log time ns, payload) of every message, in file order."""
    with open(bag_file, "rb") as stream:
        return [
            (channel.topic, message.log_time, message.data)
            for _, channel, message in make_reader(stream).iter_messages(log_time_order=False)
        ]


def zstd_size(data: bytes, level: int) -> int:
    """Bytes of ``data`` compressed by zstd at ``level``."""
    return len(zstandard.ZstdCompressor(level=level).compress(data))


def shuffle_delta_size(payloads: list[bytes]) -> int:
    """Bytes of the float-aware lossless coder of the module docstring (zstd 19 of the raw bytes if the payloads
    differ in size)."""
    if len({len(p) for p in payloads}) != 1 or len(payloads) < 2:
        return zstd_size(b"".join(payloads), 19)
    records = np.frombuffer(b"".join(payloads), np.uint8).reshape(len(payloads), -1)
    best = None
    for offset in range(8):
        words = (records.shape[1] - offset) // 8
        body = np.ascontiguousarray(records[:, offset : offset + 8 * words]).view(np.int64)
        delta = body.copy()
        delta[1:] -= body[:-1]  # wraps modulo 2^64: invertible
        planes = delta.view(np.uint8).reshape(len(payloads), words, 8).transpose(2, 1, 0).tobytes()
        rest = np.concatenate([records[:, :offset], records[:, offset + 8 * words :]], axis=1).T.tobytes()
        size = zstd_size(planes, 19) + zstd_size(rest, 19)
        best = size if best is None else min(best, size)
    return best


def codec_sizes(payloads: list[bytes]) -> list[int]:
    """Compressed bytes of one topic's payloads, per codec of CODECS, then the smallest of them."""
    joined = b"".join(payloads)
    sizes = [
        zstd_size(joined, BAG_LEVEL),
        zstd_size(joined, 19),
        len(lzma.compress(joined, preset=9 | lzma.PRESET_EXTREME)),
        shuffle_delta_size(payloads),
    ]
    return [*sizes, min(sizes)]


def bag_sizes(name: str, duration: float, directory: Path) -> tuple[tuple, dict[str, list[bytes]]]:
    """(table row, payloads by topic) of one scenario: its `millbot sim` bag, and the same messages uncompressed."""
    compressed_file = next(
        simulate_to_bag(load_scenario(name, {"duration": duration}), directory / "zstd").bag.glob("*.mcap")
    )
    payloads = defaultdict(list)
    writer = BagWriter(directory / "none", compression="none")
    for topic, log_time, data in messages(compressed_file):
        writer.write(topic, log_time, data)
        payloads[topic].append(data)
    writer.close(complete=True, stop_reason="finished")
    plain = next((directory / "none").glob("*.mcap")).stat().st_size
    size = compressed_file.stat().st_size
    steps = len(payloads["/joint_states"])
    return (name, steps, plain / 1e6, size / 1e6, plain / size, size / steps, plain / steps), payloads


def main() -> int:
    p = parser(__doc__.splitlines()[0])
    p.add_argument("--duration", type=float, default=None, help="simulated seconds per scenario (default 5, quick 1)")
    p.add_argument("--scenarios", nargs="+", default=list(SCENARIOS))
    args = p.parse_args()
    duration = args.duration or (1.0 if args.quick else 5.0)
    print(f"{__doc__.splitlines()[0]}\n{machine_note()}\n{duration:g} s simulated per scenario")
    rows, bound_rows, topic_rows = [], [], []
    with tempfile.TemporaryDirectory() as tmp_name:
        for name in args.scenarios:
            row, payloads = bag_sizes(name, duration, Path(tmp_name) / name)
            rows.append(row)
            record(
                args.summary,
                f"bag size, uncompressed ÷ zstd, {name}",
                row[4],
                "×",
                f"≥ {RATIO_GOAL:g}×",
                row[4] >= RATIO_GOAL,
            )
            sizes = {topic: codec_sizes(values) for topic, values in payloads.items()}
            raw = {topic: sum(map(len, values)) for topic, values in payloads.items()}
            total = sum(raw.values())
            bound_rows.append(
                (name, total / 1e6, *(total / sum(s[k] for s in sizes.values()) for k in range(len(CODECS) + 1)))
            )
            if not topic_rows:
                for topic in sorted(raw, key=raw.get, reverse=True):
                    topic_rows.append(
                        (topic, f"{raw[topic] / total:.1%}", *(raw[topic] / size for size in sizes[topic]))
                    )
    print_table(
        "Bag files (`millbot sim`): uncompressed and zstd chunks, the same messages",
        ("scenario", "steps", "uncompressed MB", "zstd MB", "ratio", "zstd B / step", "uncompressed B / step"),
        rows,
    )
    print_table(
        "What bounds the ratio: each bag's message payloads grouped by topic, uncompressed ÷ compressed",
        ("scenario", "payload MB", *CODECS, "best per topic"),
        bound_rows,
    )
    print_table(
        f"By topic, {args.scenarios[0]}: uncompressed ÷ compressed",
        ("topic", "share", *CODECS, "best"),
        topic_rows,
    )
    best = max(row[-1] for row in bound_rows)
    print(
        f"\nThe best lossless coding per topic reaches at most {best:.2f}× on one bag's payload "
        f"({'≥' if best >= RATIO_GOAL else '<'} the {RATIO_GOAL:g}× goal)."
    )
    record(args.summary, "bag payload, best lossless coding per topic (largest over the scenarios)", best, "×")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
