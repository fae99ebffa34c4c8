"""Bag IO core: the vectorised CDR codec against rosbags' own (per-message) serializer, the round trip
write_run → read_run, cut-off bags (SIGKILL-style: never closed, bytes truncated) read by recover, and
bags that are not millbot runs."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest
import yaml
from rosbags.rosbag2 import CompressionFormat, CompressionMode, Reader, StoragePlugin, Writer

from bringup_synthetic import make_run
from millbot_bringup import bag_writer, bagio, mcap_index
from millbot_common import cdr, messages
from millbot_common.messages import TYPESTORE

T = TYPESTORE.types
RNG = np.random.default_rng(7)


def _header(sec: int, nanosec: int, frame_id: str):
    return T["std_msgs/msg/Header"](stamp=T["builtin_interfaces/msg/Time"](sec=sec, nanosec=nanosec), frame_id=frame_id)


# --------------------------------------------------------------------------------------------- codec


def test_joint_states_decode_like_rosbags_even_when_names_and_frames_change_within_a_batch():
    raws, truth = [], []
    for k in range(40):
        n = 6 if k < 25 else 8
        frame = ["", "fuzzy", "id_pd"][k % 3]
        position, velocity, effort = RNG.normal(size=(3, n))
        msg = T[messages.JOINT_STATE](
            header=_header(k, 1000 * k, frame),
            name=[f"j{i}" for i in range(n)],
            position=position,
            velocity=velocity,
            effort=effort,
        )
        raws.append(bytes(TYPESTORE.serialize_cdr(msg, messages.JOINT_STATE)))
        truth.append(msg)
    with pytest.raises(cdr.CdrError, match="length of .* changes"):
        cdr.decode_rows(messages.JOINT_STATE, raws)  # 6 and 8 joints cannot form one array
    batch = cdr.decode_rows(messages.JOINT_STATE, raws[:25])
    assert len(batch.templates) == 3  # one per frame id, decoded in input order
    for k, msg in enumerate(truth[:25]):
        assert np.array_equal(batch.arrays["position"][k], msg.position)
        assert np.array_equal(batch.arrays["effort"][k], msg.effort)
        assert cdr.stamp_nanoseconds(batch.arrays)[k] == k * 1_000_000_000 + 1000 * k


def test_the_per_message_decoder_reads_what_rosbags_wrote_and_retemplates_when_the_layout_changes():
    decoder = cdr.MessageDecoder(messages.JOINT_STATE)
    for k in range(30):
        n = 8 if k < 10 or k >= 20 else 6  # 8 joints, then 6, then 8 again
        names = [f"{'ab'[k % 2]}{i}" for i in range(n)]  # same lengths, other bytes: a skeleton change
        position, velocity, effort = RNG.normal(size=(3, n))
        msg = T[messages.JOINT_STATE](
            header=_header(k, 7 * k, ["", "fuzzy"][k % 2]),
            name=names,
            position=position,
            velocity=velocity,
            effort=effort,
        )
        fields = decoder.decode(bytes(TYPESTORE.serialize_cdr(msg, messages.JOINT_STATE)))
        for name in ("position", "velocity", "effort"):
            assert np.array_equal(fields[name], getattr(msg, name))
        assert int(cdr.stamp_nanoseconds(fields)[0]) == k * 1_000_000_000 + 7 * k
    raw = bytes(TYPESTORE.serialize_cdr(msg, messages.JOINT_STATE))
    for bad in (raw[:-3], raw[:20], b"\x01\x00" + raw[2:]):
        with pytest.raises(cdr.CdrError):
            decoder.decode(bad)
    with pytest.raises(cdr.CdrError, match="no vectorised layout"):
        cdr.MessageDecoder("std_msgs/msg/String")


def test_encoders_are_read_back_by_rosbags_deserializer():
    stamps = messages.seconds_to_ns(np.arange(5) * 1e-3 + 12.5)
    position, velocity, effort = RNG.normal(size=(3, 5, 2))
    for raw, k in zip(messages.encode_joint_states(stamps, ["a", "b"], position, velocity, effort, "id_pid"), range(5)):
        msg = TYPESTORE.deserialize_cdr(raw, messages.JOINT_STATE)
        assert msg.header.frame_id == "id_pid" and list(msg.name) == ["a", "b"]
        assert msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec == stamps[k]
        assert np.array_equal(msg.position, position[k]) and np.array_equal(msg.effort, effort[k])
    block = RNG.normal(size=(5, 9, 3))
    for raw, k in zip(messages.encode_controller_state(stamps * 1e-9, block), range(5)):
        msg = TYPESTORE.deserialize_cdr(raw, messages.FLOAT64_MULTI_ARRAY)
        assert msg.layout.data_offset == 1 and [d.label for d in msg.layout.dim] == ["rows", "joints"]
        assert msg.data[0] == stamps[k] * 1e-9 and np.array_equal(msg.data[1:], block[k].ravel())
    wrench = RNG.normal(size=(5, 6))
    msg = TYPESTORE.deserialize_cdr(messages.encode_wrenches(stamps, wrench)[3], "geometry_msgs/msg/WrenchStamped")
    assert msg.header.frame_id == "tool" and msg.wrench.torque.z == wrench[3, 5] and msg.wrench.force.x == wrench[3, 0]
    clock = TYPESTORE.deserialize_cdr(messages.encode_clock(stamps)[4], "rosgraph_msgs/msg/Clock").clock
    assert clock.sec * 10**9 + clock.nanosec == stamps[4]


@pytest.mark.parametrize("n_joints", [1, 2, 3, 6, 8])
@pytest.mark.parametrize("frame_id", ["", "a", "jig", "abcdefgh"])
@pytest.mark.parametrize("n_points", [1, 2, 3, 10])
def test_struct_sequences_decode_at_every_alignment_phase(n_joints, frame_id, n_points):
    q, qd, qdd = RNG.normal(size=(3, n_points, n_joints))
    t = np.arange(n_points) * 0.25
    raw = messages.encode_trajectory([f"j{i}" for i in range(n_joints)], t, q, qd, qdd)
    plan = cdr.decode_joint_trajectory(raw)
    reference = TYPESTORE.deserialize_cdr(raw, "trajectory_msgs/msg/JointTrajectory")
    assert np.array_equal(plan.positions, np.array([p.positions for p in reference.points]))
    assert np.array_equal(plan.velocities, qd) and np.array_equal(plan.accelerations, qdd)
    assert np.allclose(plan.time_from_start, t, atol=1e-12)
    positions, quaternions = RNG.normal(size=(n_points, 3)), RNG.normal(size=(n_points, 4))
    stamps = messages.seconds_to_ns(t)
    raw = messages.encode_path(stamps, positions, quaternions, frame_id)
    path = cdr.decode_path(raw)
    reference = TYPESTORE.deserialize_cdr(raw, "nav_msgs/msg/Path")
    assert path.frame_id == frame_id == reference.poses[0].header.frame_id
    assert np.array_equal(path.positions, positions) and np.array_equal(path.quaternions, quaternions)
    assert np.allclose(path.stamps, t, atol=1e-12)


def _rosbags_trajectory(names, stamps, q, qd, qdd, frame_id):
    points = [
        T["trajectory_msgs/msg/JointTrajectoryPoint"](
            positions=q[i],
            velocities=qd[i],
            accelerations=qdd[i],
            effort=np.zeros(0),
            time_from_start=T["builtin_interfaces/msg/Duration"](sec=int(s // 10**9), nanosec=int(s % 10**9)),
        )
        for i, s in enumerate(stamps)
    ]
    msg = T["trajectory_msgs/msg/JointTrajectory"](
        header=_header(0, 0, frame_id), joint_names=list(names), points=points
    )
    return bytes(TYPESTORE.serialize_cdr(msg, "trajectory_msgs/msg/JointTrajectory"))


def _rosbags_path(stamps, positions, quaternions, frame_id):
    poses = [
        T["geometry_msgs/msg/PoseStamped"](
            header=_header(int(s // 10**9), int(s % 10**9), frame_id),
            pose=T["geometry_msgs/msg/Pose"](
                position=T["geometry_msgs/msg/Point"](x=p[0], y=p[1], z=p[2]),
                orientation=T["geometry_msgs/msg/Quaternion"](x=o[0], y=o[1], z=o[2], w=o[3]),
            ),
        )
        for s, p, o in zip(stamps, positions, quaternions)
    ]
    return bytes(
        TYPESTORE.serialize_cdr(
            T["nav_msgs/msg/Path"](header=_header(0, 0, frame_id), poses=poses), "nav_msgs/msg/Path"
        )
    )


@pytest.mark.parametrize("n_joints", [1, 2, 3, 6, 8])
@pytest.mark.parametrize("frame_id", ["", "base", "abcdefg"])
@pytest.mark.parametrize("n_points", [0, 1, 2, 3, 15, 16, 17, 18, 33, 101])
def test_array_encoders_give_rosbags_serializer_bytes(n_joints, frame_id, n_points):
    """encode_trajectory / encode_path tile a short rosbags-serialized sample: byte for byte what rosbags
    serializes point by point, at every alignment phase and length around the sample size."""
    names = [f"joint_{i}" for i in range(n_joints)]
    stamps = messages.seconds_to_ns(np.arange(n_points) * 1.25e-3 + 7.0)
    q, qd, qdd = RNG.normal(size=(3, n_points, n_joints))
    assert messages.encode_trajectory(names, stamps * 1e-9, q, qd, qdd, frame_id) == _rosbags_trajectory(
        names, stamps, q, qd, qdd, frame_id
    )
    positions, quaternions = RNG.normal(size=(n_points, 3)), RNG.normal(size=(n_points, 4))
    assert messages.encode_path(stamps, positions, quaternions, frame_id) == _rosbags_path(
        stamps, positions, quaternions, frame_id
    )


def test_chunk_bounds_cover_every_sample_once_sharing_boundaries():
    for count in (1, 2, 3, 7, 10, 11, 1000):
        for waypoints in (2, 3, 5, 1000, 5000):
            bounds = messages.chunk_bounds(count, waypoints)
            assert bounds[0][0] == 0 and bounds[-1][1] == count
            assert all(b - a <= waypoints for a, b in bounds)
            assert all(after[0] == before[1] - 1 for before, after in zip(bounds[:-1], bounds[1:]))
    with pytest.raises(ValueError, match="at least 2 waypoints"):
        messages.chunk_bounds(10, 1)


@pytest.mark.parametrize(
    "frames", [("jig", "jig", "j", "jig", "jig"), ("ab", "xb", "ab", "xb"), ("a",) * 9 + ("abcde",)]
)
def test_path_poses_with_different_frames_are_decoded_one_by_one_not_misread(frames):
    poses = [
        T["geometry_msgs/msg/PoseStamped"](
            header=_header(i, 7 * i, f),
            pose=T["geometry_msgs/msg/Pose"](
                position=T["geometry_msgs/msg/Point"](x=float(i), y=2.0 * i, z=-1.0),
                orientation=T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.5 * i, w=1.0),
            ),
        )
        for i, f in enumerate(frames)
    ]
    raw = bytes(
        TYPESTORE.serialize_cdr(T["nav_msgs/msg/Path"](header=_header(0, 0, "jig"), poses=poses), "nav_msgs/msg/Path")
    )
    path = cdr.decode_path(raw)
    assert np.array_equal(path.positions[:, 0], np.arange(len(frames)))
    assert np.array_equal(path.quaternions[:, 2], 0.5 * np.arange(len(frames)))
    assert np.allclose(path.stamps, np.arange(len(frames)) * (1 + 7e-9), rtol=0, atol=1e-12)


def test_truncated_messages_raise_cdr_errors():
    raw = messages.encode_trajectory(["a", "b"], np.arange(4.0), np.ones((4, 2)), np.ones((4, 2)), np.ones((4, 2)))
    with pytest.raises(cdr.CdrError):
        cdr.decode_joint_trajectory(raw[:-40])
    state = messages.encode_joint_states(
        np.zeros(1, np.int64), ["a"], np.ones((1, 1)), np.ones((1, 1)), np.ones((1, 1))
    )[0]
    with pytest.raises(cdr.CdrError):
        cdr.decode_rows(messages.JOINT_STATE, [state[:-3]])
    with pytest.raises(cdr.CdrError, match="trailing"):
        cdr.decode_rows(messages.JOINT_STATE, [state + b"\0" * 8])


# ------------------------------------------------------------------------------------------ round trip


@pytest.fixture(scope="module")
def synthetic(tmp_path_factory) -> tuple[bagio.Run, Path]:
    run = make_run("synthetic", duration=0.5, law="fuzzy", error=lambda t: np.outer(np.sin(t), np.arange(6)) * 1e-3)
    bag = tmp_path_factory.mktemp("bags") / "synthetic"
    bagio.write_run(bag, run)
    return run, bag


def test_write_run_then_read_run_gives_back_every_array(synthetic):
    run, bag = synthetic
    back = bagio.read_run(bag)
    assert back.complete and not back.missing and back.empty_topics == ()
    assert np.array_equal(messages.seconds_to_ns(back.t), messages.seconds_to_ns(run.t))
    for got, want in (
        (back.q, run.q),
        (back.qd, run.qd),
        (back.applied_effort, run.applied_effort),
        (back.command.position, run.command.position),
        (back.command.effort, run.command.effort),
        (back.controller_state.block, run.controller_state.block),
        (back.cutting_wrench.values, run.cutting_wrench.values),
        (back.generalized_force.values, run.generalized_force.values),
        (back.trajectory.q, run.trajectory.q),
        (back.trajectory.qdd, run.trajectory.qdd),
        (back.tool_path.quaternions, run.tool_path.quaternions),
        (messages.seconds_to_ns(back.tf.t), messages.seconds_to_ns(run.tf.t)),
        (back.tf.translations, run.tf.translations),
        (back.tf.quaternions, run.tf.quaternions),
        (back.tf_static.quaternions, run.tf_static.quaternions),
    ):
        assert np.array_equal(got, want)
    assert back.law == "fuzzy" and back.joint_names == run.joint_names
    assert (back.tf.parents, back.tf.children) == (run.tf.parents, run.tf.children)
    assert back.tf_static.children == run.tf_static.children
    assert back.controller_state.memberships.shape == (len(run.t), 5, 6)
    assert back.plan_info == run.plan_info and back.run_info == run.run_info
    assert back.plant_status == run.plant_status and back.robot_description == run.robot_description
    assert back.metadata[bagio.SCENARIO_KEY] == "synthetic-synthetic"
    assert yaml.safe_load(back.metadata[bagio.RUN_INFO_KEY]) == run.run_info
    assert back.message_counts["/joint_states"] == len(run.t)


def test_write_run_writes_the_same_messages_in_the_same_order_window_by_window(synthetic, tmp_path, monkeypatch):
    """write_run encodes WINDOW_STEPS joint states' worth of messages at a time: with windows of 7 steps (72 of them
    here) the file holds the very messages, log times and order of one window over the whole run."""
    from mcap.reader import make_reader

    run, whole = synthetic
    monkeypatch.setattr(bag_writer, "WINDOW_STEPS", 7)
    windowed = bagio.write_run(tmp_path / "windowed", run)

    def sequence(bag: Path) -> list[tuple[str, int, bytes]]:
        with (bag / f"{bag.name}.mcap").open("rb") as handle:
            return [
                (c.topic, m.log_time, m.data) for _, c, m in make_reader(handle).iter_messages(log_time_order=False)
            ]

    assert len(run.t) > 70 * 7 and sequence(windowed) == sequence(whole)


def test_write_runs_refuses_no_part_and_parts_out_of_order(synthetic, tmp_path):
    run, _ = synthetic
    with pytest.raises(bagio.BagError, match="no part"):
        bag_writer.write_runs(tmp_path / "none", [])
    with pytest.raises(bagio.BagError, match="not after the last one's"):
        bag_writer.write_runs(tmp_path / "twice", [run, run])
    assert not bagio.read_run(tmp_path / "twice").complete  # closed, incomplete, with the first part


def test_bag_is_one_mcap_plus_metadata_and_log_times_are_stamps_in_order(synthetic):
    run, bag = synthetic
    assert sorted(p.name for p in bag.iterdir()) == ["metadata.yaml", "synthetic.mcap"]
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["storage_identifier"] == "mcap" and meta["relative_file_paths"] == ["synthetic.mcap"]
    assert meta["custom_data"][bagio.COMPLETE_KEY] == "true"
    with Reader(bag) as reader:
        latched = {c.topic: c.ext.offered_qos_profiles[0].durability.name for c in reader.connections}
        previous = -1
        for connection, log_time, raw in reader.messages():
            assert log_time >= previous
            previous = log_time
            stamp = messages.message_time_ns(messages.TOPIC_BY_NAME[connection.topic], raw)
            assert stamp is None or stamp == log_time
    assert latched["/millbot/trajectory"] == "TRANSIENT_LOCAL" and latched["/joint_states"] == "VOLATILE"


def test_bags_are_zstd_chunked_unless_asked_otherwise_with_the_same_messages(synthetic, tmp_path):
    """Issue 13 item 4: MCAP chunks compressed with zstd (rosbag2's storage compression), read by rosbags, the mcap
    library and the vectorised index reader alike; ``compression="none"`` writes the same messages uncompressed."""
    from mcap.reader import make_reader

    _, bag = synthetic
    reference = bagio.raw_messages(bag, vectorised=False)
    plain = tmp_path / "plain"
    with bagio.BagWriter(plain, compression="none") as writer:
        for topic, raws in reference.items():
            for k, raw in enumerate(raws):
                writer.write(topic, k, raw)

    def compressions(directory: Path) -> set[str]:
        with (directory / f"{directory.name}.mcap").open("rb") as handle:
            return {chunk.compression for chunk in make_reader(handle).get_summary().chunk_indexes}

    assert compressions(bag) == {"zstd"} and compressions(plain) == {""}
    assert (
        bagio.raw_messages(plain) == bagio.raw_messages(plain, vectorised=False) == reference == bagio.raw_messages(bag)
    )
    assert (bag / "synthetic.mcap").stat().st_size < (plain / "plain.mcap").stat().st_size
    with pytest.raises(bagio.BagError, match="compression must be one of"):
        bagio.BagWriter(tmp_path / "lz5", compression="lz5")
    assert not (tmp_path / "lz5").exists()


def test_vectorised_index_reader_returns_what_rosbags_reader_returns(synthetic, tmp_path):
    _, bag = synthetic
    fast, reference = bagio.raw_messages(bag), bagio.raw_messages(bag, vectorised=False)
    assert fast.keys() == reference.keys() and all(fast[t] == reference[t] for t in reference)
    compressed = tmp_path / "zstd"  # chunks compressed by the storage: decompressed, then sliced the same way
    writer = Writer(compressed, version=9, storage_plugin=StoragePlugin.MCAP)
    writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
    with writer:
        connections = {
            t: writer.add_connection(t, messages.TOPIC_BY_NAME[t].msgtype, typestore=TYPESTORE) for t in reference
        }
        order = sorted(
            ((t, k) for t in reference for k in range(len(reference[t]))), key=lambda tk: (tk[1] % 97, tk[0])
        )
        for topic, k in order:  # interleaved, log times out of order across chunks
            writer.write(connections[topic], 10_000 - k, reference[topic][k])
    indexed = mcap_index.read_indexed(compressed / "zstd.mcap")  # no fallback hidden in raw_messages
    assert isinstance(indexed.records["/joint_states"], cdr.Records)
    fast, slow = bagio.raw_messages(compressed), bagio.raw_messages(compressed, vectorised=False)
    assert fast.keys() == slow.keys() and all(fast[t] == slow[t] for t in slow)
    assert fast["/joint_states"] == reference["/joint_states"][::-1]  # log time 10 000 - k


def test_a_chunk_that_decompresses_to_another_size_than_its_index_says_is_not_read_by_the_index(synthetic, monkeypatch):
    """read_indexed decompresses into one buffer sized from the chunk indexes: a chunk that does not fit is refused
    (NotIndexedError, so raw_messages falls back to rosbags' reader) instead of landing beside its neighbours."""
    _, bag = synthetic
    mcap = next(bag.glob("*.mcap"))
    zstd_chunks = mcap_index.DECOMPRESS["zstd"]
    monkeypatch.setitem(mcap_index.DECOMPRESS, "zstd", lambda data, size: zstd_chunks(data, size) + b"\0")
    with pytest.raises(mcap_index.NotIndexedError, match=r"decompressed to \d+ bytes, its index says \d+"):
        mcap_index.read_indexed(mcap)
    assert bagio.raw_messages(bag) == bagio.raw_messages(bag, vectorised=False)  # the fallback reads it all


def test_writer_refuses_existing_bags_unknown_topics_and_writes_after_close(tmp_path):
    writer = bagio.BagWriter(tmp_path / "bag")
    with pytest.raises(bagio.BagError, match="not recorded"):
        writer.write("/chatter", 0, b"")
    writer.close(complete=False, stop_reason="test")
    writer.close(complete=True, stop_reason="again")  # idempotent: the first close stands
    with pytest.raises(bagio.BagError, match="after close"):
        writer.write("/clock", 0, messages.encode_clock(np.zeros(1, dtype=np.int64))[0])
    with pytest.raises(bagio.BagError, match="never overwritten"):
        bagio.BagWriter(tmp_path / "bag")
    meta = yaml.safe_load((tmp_path / "bag" / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["custom_data"][bagio.STOP_REASON_KEY] == "test"


def test_an_exception_inside_with_still_closes_the_bag_marked_incomplete(tmp_path):
    with pytest.raises(RuntimeError):
        with bagio.BagWriter(tmp_path / "bag") as writer:
            writer.write_run_info("scenario: crash\n")
            raise RuntimeError("boom")
    meta = yaml.safe_load((tmp_path / "bag" / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["custom_data"][bagio.COMPLETE_KEY] == "false"
    assert meta["custom_data"][bagio.STOP_REASON_KEY] == "error: RuntimeError: boom"


# ----------------------------------------------------------------------------------- cut-off bags


class FakeClock:
    """Monotonic clock the test advances by hand (flushes happen when it says so)."""

    def __init__(self) -> None:
        self.now = 0.0

    def __call__(self) -> float:
        return self.now


def killed_bag(directory: Path, steps: int, flush_every: int) -> tuple[Path, int]:
    """A bag whose writer was never closed (what SIGKILL leaves); returns it and the messages flushed."""
    clock = FakeClock()
    writer = bagio.BagWriter(directory, flush_period_s=1.0, clock=clock)
    writer.write_run_info("scenario: killed\n")
    stamps = messages.seconds_to_ns(np.arange(steps) * 1e-3)
    q = np.arange(steps, dtype=float)[:, None] * [1.0, -1.0]
    raws = messages.encode_joint_states(stamps, ["a", "b"], q, 2 * q, 3 * q)
    flushed = 0
    for k in range(steps):
        writer.write("/joint_states", stamps[k], raws[k])
        if (k + 1) % flush_every == 0:
            clock.now += 1.0
            writer.flush_if_due()
            flushed = k + 1
    # no close(): the process is gone; what flush() handed to the OS is in the file
    return directory, flushed


def test_the_private_rosbags_api_behind_close_pending_chunk_is_still_there(tmp_path):
    """bagio.close_pending_chunk is the one use of rosbags' private McapWriter API: if a rosbags release renames or
    changes it, this test names what broke (the crash safety of every recording depends on it)."""
    from rosbags.rosbag2.storage_mcap import McapWriter

    writer = Writer(tmp_path / "private", version=9, storage_plugin=StoragePlugin.MCAP)
    writer.open()
    storage = writer.storage
    assert isinstance(storage, McapWriter), f"rosbags' MCAP storage is now {type(storage).__name__}"
    for name in ("chunk", "close_chunk", "bio"):
        assert hasattr(storage, name), f"rosbags' McapWriter has no '{name}' any more (bagio.close_pending_chunk)"
    connection = writer.add_connection("/clock", "rosgraph_msgs/msg/Clock", typestore=TYPESTORE)
    writer.write(connection, 1, messages.encode_clock(np.array([1]))[0])
    assert storage.chunk.msgs, "rosbags' McapWriter.chunk.msgs no longer holds the pending messages"
    size = (tmp_path / "private" / "private.mcap").stat().st_size
    bagio.close_pending_chunk(storage)
    assert not storage.chunk.msgs and (tmp_path / "private" / "private.mcap").stat().st_size > size
    writer.close()


def test_recover_reads_a_never_closed_bag_up_to_the_last_flush(tmp_path):
    bag, flushed = killed_bag(tmp_path / "killed", steps=1050, flush_every=100)
    with pytest.raises(bagio.TruncatedBagError, match=r"metadata.yaml is missing.*recover\("):
        bagio.read_run(bag)
    run = bagio.recover(bag)
    assert flushed == 1000 and len(run.t) == flushed  # the 50 unflushed messages are lost, no more
    assert np.array_equal(run.q[:, 0], np.arange(flushed)) and np.array_equal(run.applied_effort, 3 * run.q)
    assert run.run_info == {"scenario": "killed"} and not run.complete
    assert any("metadata.yaml" in m for m in run.missing)
    assert any("no summary/footer" in m for m in run.missing)
    assert any("custom metadata" in m for m in run.missing)
    assert "/millbot/command" in run.empty_topics


def test_recover_of_a_live_bag_holding_commands_before_any_state(tmp_path):
    """A recorder can get the controller's first command before the plant's first state (two writers, delivered
    independently) and flush in between: recover reads that prefix instead of refusing its joint names (seen once
    in 208 soak runs of the recorder-kill test, which polls its live bags with recover)."""
    clock = FakeClock()
    writer = bagio.BagWriter(tmp_path / "live", flush_period_s=1.0, clock=clock)
    writer.write_run_info("scenario: live\n")
    stamps = messages.seconds_to_ns(np.zeros(1))
    writer.write(
        "/millbot/command", 0, messages.encode_joint_states(stamps, ["a", "b"], *np.ones((3, 1, 2)), "fuzzy")[0]
    )
    clock.now += 1.0
    writer.flush_if_due()
    run = bagio.recover(tmp_path / "live")
    assert run.command.joint_names == ("a", "b") and len(run.command.t) == 1 and len(run.t) == 0
    assert not run.complete


def test_recover_reads_every_whole_record_of_a_file_cut_anywhere(tmp_path):
    bag, flushed = killed_bag(tmp_path / "source", steps=400, flush_every=40)
    data = (bag / "source.mcap").read_bytes()
    counts = []
    for cut in np.linspace(len(data) // 10, len(data) - 1, 23).astype(int):
        target = tmp_path / f"cut{cut}"
        target.mkdir()
        (target / f"cut{cut}.mcap").write_bytes(data[:cut])
        run = bagio.recover(target)
        counts.append(len(run.t))
        first_joint = run.q[:, 0] if len(run.t) else np.zeros(0)
        assert np.array_equal(first_joint, np.arange(len(run.t)))  # a prefix, every value intact
        assert any("cut off at byte" in m or "no summary/footer" in m for m in run.missing)
    assert counts == sorted(counts) and counts[-1] == flushed and counts[-1] > counts[0]


def test_recover_of_a_complete_bag_equals_read_run_and_uses_the_mcap_metadata_without_yaml(synthetic, tmp_path):
    _, bag = synthetic
    run = bagio.recover(bag)
    assert not run.missing and run.complete
    copy = tmp_path / "no_yaml"
    shutil.copytree(bag, copy)
    (copy / "metadata.yaml").unlink()
    (copy / "synthetic.mcap").rename(copy / "no_yaml.mcap")
    partial = bagio.recover(copy)
    assert partial.metadata[bagio.COMPLETE_KEY] == "true"  # the MCAP metadata record survived
    assert partial.missing == ("metadata.yaml is missing (the writer was never closed)",)
    assert np.array_equal(partial.controller_state.block, run.controller_state.block)


def test_a_file_that_is_not_mcap_is_refused_by_name(tmp_path):
    (tmp_path / "bad").mkdir()
    (tmp_path / "bad" / "bad.mcap").write_bytes(b"not an mcap file at all")
    with pytest.raises(bagio.BagError, match=r"bad.mcap is not an MCAP file"):
        bagio.recover(tmp_path / "bad")
    with pytest.raises(bagio.BagError, match="expected exactly one .mcap"):
        bagio.read_run(tmp_path)


# ------------------------------------------------------------------------------- not a millbot run


def test_bags_that_are_not_millbot_runs_are_refused_naming_bag_and_topics(tmp_path):
    chatter = tmp_path / "chatter"
    with Writer(chatter, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        connection = writer.add_connection("/chatter", messages.STRING, typestore=TYPESTORE)
        writer.write(connection, 0, messages.encode_string("hello"))
    with pytest.raises(
        bagio.NotAMillbotBagError, match=r"chatter is not a millbot run.*/millbot/run_info and no /joint_states"
    ):
        bagio.read_run(chatter)
    only_info = tmp_path / "only_info"
    with bagio.BagWriter(only_info) as writer:
        writer.write_run_info("scenario: empty\n")
    with pytest.raises(
        bagio.NotAMillbotBagError, match=r"only_info is not a millbot run: it has no /joint_states messages"
    ):
        bagio.read_run(only_info)
    assert len(bagio.recover(only_info).t) == 0  # recover still shows what there is


def test_a_topic_with_the_wrong_type_is_refused(tmp_path):
    bag = tmp_path / "wrong"
    with Writer(bag, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        info = writer.add_connection(messages.RUN_INFO_TOPIC, messages.STRING, typestore=TYPESTORE)
        writer.write(info, 0, messages.encode_string("{}"))
        states = writer.add_connection("/joint_states", messages.STRING, typestore=TYPESTORE)
        writer.write(states, 0, messages.encode_string("q"))
    with pytest.raises(
        bagio.BagError, match="/joint_states has type std_msgs/msg/String, expected sensor_msgs/msg/JointState"
    ):
        bagio.read_run(bag)
