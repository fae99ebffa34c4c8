"""Bags that `millbot compare` must not take for a complete millbot run: truncated ones, foreign ones.

A short `millbot sim` bag is the source. Truncated copies (the MCAP file cut in the middle of a record,
with or without metadata.yaml) are refused with exit 2 and a message naming the bag, what is missing and
the --recover option, and no summary is written; with --recover the comparison runs, says on stderr which
bag is incomplete and what it lacks, marks it incomplete in the table and holds fewer messages than the
whole bag (the cut-off last chunk), the kept ones exact. A closed bag with a damaged chunk (bytes overwritten: it
no longer decompresses; or records that fail the chunk's CRC) is refused the same way, naming the chunk, by
`compare`, `animate` and ``read_run``; with --recover `compare` reads all the others. A well-formed rosbag2
bag with other topics, a directory without a bag and a file that is not MCAP are refused (exit 2, naming the bag),
with or without --recover.
"""

from __future__ import annotations

import io
import re
import shutil
import warnings
import zlib
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from rosbags.rosbag2 import StoragePlugin, Writer

from millbot_bringup import bagio, mcap_index
from millbot_bringup.cli import main as millbot
from millbot_common.messages import TYPESTORE
from millbot_graph import write_scenario


@pytest.fixture(scope="module")
def sim_bag(tmp_path_factory) -> Path:
    """A complete millbot bag of 1 s (in-process simulation; about 1.2 MB in zstd chunks of about 0.5 MB)."""
    root = tmp_path_factory.mktemp("sim")
    assert millbot(["sim", str(write_scenario(root / "bags.yaml", duration=1.0)), "-o", str(root / "run")]) == 0
    return root / "run" / "bag"


def truncated_copy(bag: Path, target: Path, keep_metadata: bool) -> Path:
    """A copy of ``bag`` whose .mcap ends in the middle of its last chunk (at 75 % of its size)."""
    shutil.copytree(bag, target)
    (mcap,) = target.glob("*.mcap")
    data = mcap.read_bytes()
    mcap.write_bytes(data[: int(len(data) * 0.75)])
    if not keep_metadata:
        (target / "metadata.yaml").unlink()
    return target


def compare(capsys, *args: str) -> tuple[int, str, str]:
    code = millbot(["compare", *args, "--no-figures"])
    captured = capsys.readouterr()
    return code, captured.out, captured.err


@pytest.mark.parametrize("keep_metadata", [False, True], ids=["no_metadata", "metadata_kept"])
def test_a_truncated_bag_is_refused_and_recovered_only_on_request(
    sim_bag: Path, tmp_path: Path, capsys, keep_metadata: bool
) -> None:
    bag = truncated_copy(sim_bag, tmp_path / "cut", keep_metadata)
    code, _, err = compare(capsys, str(bag), "-o", str(tmp_path / "refused"))
    assert code == 2 and f"{bag}: incomplete bag" in err and "recover" in err, err
    assert ("metadata.yaml is missing" in err) != keep_metadata and "has no summary/footer" in err, err
    assert not (tmp_path / "refused" / "summary.md").exists()

    code, out, err = compare(capsys, str(bag), str(sim_bag), "-o", str(tmp_path / "recovered"), "--recover")
    assert code == 0, err
    assert re.search(rf"{re.escape(str(bag))} is incomplete \(.*has no summary/footer", err), err
    rows = [line for line in out.splitlines() if line.startswith("| cut") or line.startswith("| bag")]
    assert any(row.startswith("| cut") and "| no |" in row for row in rows), out
    recovered, whole = bagio.recover(bag), bagio.read_run(sim_bag)
    assert any("cut off" in m for m in recovered.missing), recovered.missing
    assert 0 < sum(recovered.message_counts.values()) < sum(whole.message_counts.values())  # the last chunk is lost
    np.testing.assert_array_equal(recovered.q, whole.q[: len(recovered.t)])  # what is kept is exact


def test_a_bag_that_is_not_a_millbot_run_is_refused(tmp_path: Path, capsys) -> None:
    foreign = tmp_path / "chatter"
    with Writer(foreign, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        connection = writer.add_connection("/chatter", "std_msgs/msg/String", typestore=TYPESTORE)
        string = TYPESTORE.types["std_msgs/msg/String"]
        for k in range(3):
            writer.write(connection, k, TYPESTORE.serialize_cdr(string(data=f"hello {k}"), "std_msgs/msg/String"))
    for extra in ((), ("--recover",)):
        code, _, err = compare(capsys, str(foreign), "-o", str(tmp_path / "out"), *extra)
        assert code == 2 and f"{foreign} is not a millbot run" in err and "/chatter" in err, err
    assert not (tmp_path / "out" / "summary.md").exists()


def test_a_directory_without_a_bag_and_a_file_that_is_not_mcap_are_refused(tmp_path: Path, capsys) -> None:
    empty = tmp_path / "empty"
    empty.mkdir()
    garbage = tmp_path / "garbage"
    garbage.mkdir()
    (garbage / "garbage.mcap").write_bytes(b"this is not an MCAP file" * 10)
    for bag, pattern in (
        (empty, "expected exactly one .mcap file, found none"),
        (garbage, "not an MCAP file|incomplete bag"),
        (tmp_path / "missing", "not a bag directory"),
    ):
        for extra in ((), ("--recover",)):
            code, _, err = compare(capsys, str(bag), "-o", str(tmp_path / "out"), *extra)
            assert code == 2 and str(bag) in err and re.search(pattern, err), (bag, extra, err)
    assert not (tmp_path / "out" / "summary.md").exists()


def records_start(chunk) -> int:
    """Byte of the file where a chunk's (compressed) records start."""
    header = mcap_index.RECORD_HEADER + mcap_index.CHUNK_FIXED + mcap_index.STRING_LENGTH
    return chunk.chunk_start_offset + header + len(chunk.compression) + mcap_index.RECORDS_LENGTH


def step_chunks(mcap: Path) -> list:
    """The chunk indexes of the per-step messages (after the latched ones at t = 0), in file order."""
    with mcap.open("rb") as file:
        chunks = make_reader(file).get_summary().chunk_indexes
    return sorted((c for c in chunks if c.message_end_time > 0), key=lambda c: c.chunk_start_offset)


def test_a_bag_with_a_damaged_chunk_is_refused_naming_it_and_recovered_up_to_it(sim_bag: Path, tmp_path: Path, capsys):
    bag = tmp_path / "damaged"
    shutil.copytree(sim_bag, bag)
    (mcap,) = bag.glob("*.mcap")
    chunk = step_chunks(mcap)[1]
    data = bytearray(mcap.read_bytes())
    records = records_start(chunk)
    data[records : records + 4] = bytes(4)  # the zstd frame's magic number: never decompresses (bytes further in
    mcap.write_bytes(bytes(data))  # may: the frames carry no checksum and rosbags writes CRC 0)
    where = f"the chunk at byte {chunk.chunk_start_offset} (messages logged"
    with pytest.raises(bagio.DamagedBagError, match=re.escape(where) + r".*is damaged: it does not decompress"):
        bagio.read_run(bag)
    with pytest.raises(bagio.BagError, match="unreadable bag: .*decompress"):  # rosbags' reader, the fallback
        bagio.raw_messages(bag, vectorised=False)
    code, _, err = compare(capsys, str(bag), "-o", str(tmp_path / "refused"))
    assert code == 2 and where in err and "--recover" in err, err
    assert not (tmp_path / "refused" / "summary.md").exists()
    code = millbot(["animate", str(bag), "-o", str(tmp_path / "a.gif"), "--width", "64", "--height", "48"])
    assert code == 2 and where in capsys.readouterr().err and not (tmp_path / "a.gif").exists()

    with pytest.warns(UserWarning, match="comparing what the rest of the bag holds"):
        code, out, err = compare(capsys, str(bag), str(sim_bag), "-o", str(tmp_path / "recovered"), "--recover")
    assert code == 0, err
    assert any(line.startswith("| damaged") and "| no |" in line for line in out.splitlines()), out
    recovered, whole = bagio.recover(bag), bagio.read_run(sim_bag)
    assert any("a damaged chunk was skipped" in m for m in recovered.missing), recovered.missing
    assert_the_states_but_one_chunk(recovered, whole)


def assert_the_states_but_one_chunk(recovered, whole) -> None:
    """The recovered states are the whole run's but a stretch (one chunk's), exact, up to the run's last one."""
    kept = np.isin(whole.t, recovered.t)
    assert 0 < len(recovered.t) < len(whole.t) and recovered.t[-1] == whole.t[-1]  # the states after it kept
    assert np.count_nonzero(np.diff(np.r_[0, (~kept).astype(int)]) == 1) == 1  # one stretch lost
    np.testing.assert_array_equal(recovered.q, whole.q[kept])


def test_a_chunk_crc_is_checked_when_the_writer_gave_one(sim_bag: Path, tmp_path: Path):
    """rosbags writes CRC 0 (none); another writer's CRC is checked: the right one reads, a wrong one is refused."""
    for label, crc_of in (("right", zlib.crc32), ("wrong", lambda records: zlib.crc32(records) ^ 1)):
        bag = tmp_path / label
        shutil.copytree(sim_bag, bag)
        (mcap,) = bag.glob("*.mcap")
        chunk = step_chunks(mcap)[0]
        with mcap.open("rb") as file:
            file.seek(records_start(chunk))
            records = mcap_index.DECOMPRESS[chunk.compression](file.read(chunk.compressed_size), None)
        data = bytearray(mcap.read_bytes())
        at = chunk.chunk_start_offset + mcap_index.RECORD_HEADER + mcap_index.CRC_AT
        assert data[at : at + 4] == bytes(4)  # as rosbags writes it
        data[at : at + 4] = crc_of(records).to_bytes(4, "little")
        mcap.write_bytes(bytes(data))
        whole = bagio.read_run(sim_bag)
        if label == "right":
            np.testing.assert_array_equal(bagio.read_run(bag).q, whole.q)
            np.testing.assert_array_equal(bagio.recover(bag).q, whole.q)
        else:
            with pytest.raises(bagio.DamagedBagError, match="fail the chunk's CRC"):
                bagio.read_run(bag)
            recovered = bagio.recover(bag)  # --recover: all but the chunk
            assert any("crc validation failed" in m for m in recovered.missing), recovered.missing
            assert_the_states_but_one_chunk(recovered, whole)


def uncompressed_copy(bag: Path, target: Path) -> Path:
    """The messages of ``bag`` written again without chunk compression (so their bytes can be damaged in place)."""
    (mcap,) = bag.glob("*.mcap")
    writer = bagio.BagWriter(target, compression="none")
    with mcap.open("rb") as file:
        for _, channel, message in make_reader(file).iter_messages(log_time_order=False):
            writer.write(channel.topic, message.log_time, message.data)
    writer.close(complete=True, stop_reason="finished")
    return target


def damage_message_index(data: bytearray) -> None:
    """The first /joint_states entry of the first chunk's message index points 2^64 - 1 bytes on."""
    summary = make_reader(io.BytesIO(bytes(data))).get_summary()
    (channel,) = [cid for cid, c in summary.channels.items() if c.topic == "/joint_states"]
    chunk = next(c for c in summary.chunk_indexes if channel in c.message_index_offsets)
    entries = chunk.message_index_offsets[channel] + mcap_index.RECORD_HEADER + 2 + 4
    data[entries + 8 : entries + 16] = b"\xff" * 8


def damage_summary(data: bytearray) -> None:
    """64 bytes of the summary section (where the footer says it starts) set to 0xff."""
    footer = len(data) - 8 - (1 + 8 + 8 + 8 + 4)  # before the closing magic: op, length, 2 offsets, crc
    start = int.from_bytes(data[footer + 9 : footer + 17], "little")
    data[start + 40 : start + 104] = b"\xff" * 64


def damage_plan_info(data: bytearray) -> None:
    """/millbot/plan_info's string claims 2^32 - 16 bytes (an uncompressed bag: its payload is in the file as is)."""
    payload = next(
        m.data for _, c, m in make_reader(io.BytesIO(bytes(data))).iter_messages() if c.topic == "/millbot/plan_info"
    )
    at = bytes(data).index(payload)
    data[at + 4 : at + 8] = (2**32 - 16).to_bytes(4, "little")


def damage_compressed_size(data: bytearray) -> None:
    """The first chunk index of the summary claims 2^62 compressed bytes."""
    footer = len(data) - 8 - (1 + 8 + 8 + 8 + 4)
    at = int.from_bytes(data[footer + 9 : footer + 17], "little")  # the summary's first record
    while data[at] != 0x08:  # ChunkIndex
        at += mcap_index.RECORD_HEADER + int.from_bytes(data[at + 1 : at + 9], "little")
    at += mcap_index.RECORD_HEADER + 4 * 8  # start, end, chunk offset, chunk length
    at += 4 + int.from_bytes(data[at : at + 4], "little") + 8  # the message index offsets, their length
    at += 4 + int.from_bytes(data[at : at + 4], "little")  # the compression's name
    data[at : at + 8] = (2**62).to_bytes(8, "little")


def damage_message_length(data: bytearray) -> None:
    """The last /joint_states message record claims 100 000 bytes more than it has (an uncompressed bag)."""
    payload = [
        m.data for _, c, m in make_reader(io.BytesIO(bytes(data))).iter_messages() if c.topic == "/joint_states"
    ][-1]
    length_at = bytes(data).rindex(payload) - mcap_index.MESSAGE_HEADER + 1
    length = int.from_bytes(data[length_at : length_at + 8], "little")
    data[length_at : length_at + 8] = (length + 100_000).to_bytes(8, "little")


@pytest.mark.parametrize(
    "damage",
    [damage_message_index, damage_summary, damage_plan_info, damage_compressed_size, damage_message_length],
)
def test_a_bag_with_a_damaged_index_summary_or_string_is_refused_or_read_never_a_traceback(
    sim_bag: Path, tmp_path: Path, capsys, damage
):
    """Each once ended in a traceback (IndexError of a message index offset past 2^63, struct.error of a summary
    that does not parse, rosbags' SerdeError of a String, MemoryError of a chunk index's compressed size, IndexError
    of a message longer than its chunk): now `compare` reads the bag (through rosbags' reader when the indexes cannot
    be trusted) or exits 2 naming it, with and without --recover."""
    bag = uncompressed_copy(sim_bag, tmp_path / "bag")
    (mcap,) = bag.glob("*.mcap")
    data = bytearray(mcap.read_bytes())
    damage(data)
    mcap.write_bytes(bytes(data))
    for extra in ((), ("--recover",)):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # --recover warns about what it reads instead
            code, _, err = compare(capsys, str(bag), "-o", str(tmp_path / f"out{len(extra)}"), *extra)
        assert code == 0 or (code == 2 and str(bag) in err), (extra, err)


def test_compare_never_crashes_on_a_bag_with_random_bytes_overwritten(sim_bag: Path, tmp_path: Path, capsys):
    """Bytes overwritten at random places (anywhere, or in the summary at the end): `compare` exits 0 (the damage hit
    bytes no reader checks) or 2 with its error line, with and without --recover, and never raises. Before, 6 of 40
    such cases of a seed-004 bag ended in a traceback (a message index pointing before its chunk, a summary that
    does not parse, a String that does not decode)."""
    (mcap,) = sim_bag.glob("*.mcap")
    data = mcap.read_bytes()
    rng = np.random.default_rng(7)
    codes = []
    for case in range(40):
        bag = tmp_path / f"case{case}"
        shutil.copytree(sim_bag, bag)
        damaged = bytearray(data)
        low = len(data) - 20_000 if case % 2 else 0  # odd cases: the summary and its offsets
        at = int(rng.integers(low, len(data) - 64))
        count = int(rng.choice([1, 4, 16, 64]))
        damaged[at : at + count] = rng.integers(0, 256, count, dtype=np.uint8).tobytes()
        (bag / mcap.name).write_bytes(bytes(damaged))
        for extra in ((), ("--recover",)):
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")  # --recover warns about what it reads instead
                code, _, err = compare(capsys, str(bag), "-o", str(tmp_path / f"out{case}{len(extra)}"), *extra)
            assert code in (0, 2) and (code == 0 or "millbot compare: error:" in err), (case, at, count, extra, err)
            codes.append(code)
    assert 2 in codes  # some damage is found (the CRC-less chunks let other bytes pass unseen)
