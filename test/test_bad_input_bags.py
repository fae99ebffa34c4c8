"""Bags that `millbot compare` must not take for a complete millbot run: truncated ones, foreign ones.

A short `millbot sim` bag is the source. Truncated copies (the MCAP file cut in the middle of a record,
with or without metadata.yaml) are refused with exit 2 and a message naming the bag, what is missing and
the --recover option, and no summary is written; with --recover the comparison runs, says on stderr which
bag is incomplete and what it lacks, marks it incomplete in the table and holds fewer messages than the
whole bag (the cut-off last chunk), the kept ones exact. A closed bag with a damaged chunk (bytes overwritten: it
no longer decompresses; or records that fail the chunk's CRC) is refused the same way, naming the chunk, by
`compare`, `animate` and ``read_run``; with --recover `compare` reads the messages before it. A well-formed rosbag2
bag with other topics, a directory without a bag and a file that is not MCAP are refused (exit 2, naming the bag),
with or without --recover.
"""

from __future__ import annotations

import re
import shutil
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
    """A complete millbot bag of 1 s (in-process simulation; about 2.4 MB, so several 1 MiB MCAP chunks)."""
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
    middle = chunk.chunk_start_offset + chunk.chunk_length // 2
    data[middle : middle + 64] = bytes(64)
    mcap.write_bytes(bytes(data))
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

    with pytest.warns(UserWarning, match="comparing the messages before it"):
        code, out, err = compare(capsys, str(bag), str(sim_bag), "-o", str(tmp_path / "recovered"), "--recover")
    assert code == 0, err
    assert any(line.startswith("| damaged") and "| no |" in line for line in out.splitlines()), out
    recovered, whole = bagio.recover(bag), bagio.read_run(sim_bag)
    assert any("damaged record" in m for m in recovered.missing), recovered.missing
    assert 0 < len(recovered.t) < len(whole.t)  # the states of the chunks before the damaged one
    np.testing.assert_array_equal(recovered.q, whole.q[: len(recovered.t)])


def test_a_chunk_crc_is_checked_when_the_writer_gave_one(sim_bag: Path, tmp_path: Path):
    """rosbags writes CRC 0 (none); another writer's CRC is checked: the right one reads, a wrong one is refused."""
    for label, crc_of in (("right", zlib.crc32), ("wrong", lambda records: zlib.crc32(records) ^ 1)):
        bag = tmp_path / label
        shutil.copytree(sim_bag, bag)
        (mcap,) = bag.glob("*.mcap")
        chunk = step_chunks(mcap)[0]
        with mcap.open("rb") as file:
            start = chunk.chunk_start_offset + mcap_index.RECORD_HEADER + mcap_index.CHUNK_FIXED
            start += mcap_index.STRING_LENGTH + len(chunk.compression) + mcap_index.RECORDS_LENGTH
            file.seek(start)
            records = mcap_index.DECOMPRESS[chunk.compression](file.read(chunk.compressed_size), None)
        data = bytearray(mcap.read_bytes())
        at = chunk.chunk_start_offset + mcap_index.RECORD_HEADER + mcap_index.CRC_AT
        assert data[at : at + 4] == bytes(4)  # as rosbags writes it
        data[at : at + 4] = crc_of(records).to_bytes(4, "little")
        mcap.write_bytes(bytes(data))
        if label == "right":
            np.testing.assert_array_equal(bagio.read_run(bag).q, bagio.read_run(sim_bag).q)
        else:
            with pytest.raises(bagio.DamagedBagError, match="fail the chunk's CRC"):
                bagio.read_run(bag)
