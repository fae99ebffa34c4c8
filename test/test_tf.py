"""/tf and /tf_static (frame_tree.py): the recorded transforms compose to the forward kinematics of the recorded q."""

import xml.etree.ElementTree as ET

import numpy as np
import pinocchio as pin
import pytest

from millbot_bringup.bag_reader import read_run
from millbot_bringup.compare_metrics import analyse_run
from millbot_bringup.scenario import load_scenario
from millbot_bringup.simulation import simulate, write_bag
from millbot_common import messages
from millbot_common.sampling import RateSampler
from millbot_dynamics.frame_tree import BASE_FRAME, FrameTree
from millbot_dynamics.model import load_robot

DURATION = 0.3
SCENARIOS = {"robot8": "default", "robot6": "seed002_trajectory"}


@pytest.fixture(scope="module", params=sorted(SCENARIOS))
def recorded(request, tmp_path_factory):
    """(robot name, the Run read back from a `millbot sim` bag of its scenario)."""
    scenario = load_scenario(SCENARIOS[request.param], {"duration": DURATION})
    bag = write_bag(simulate(scenario), scenario, tmp_path_factory.mktemp(request.param) / "bag")
    return request.param, read_run(bag)


def placements(run, k: int) -> dict[str, pin.SE3]:
    """Every frame's placement in base_link, composed from /tf message k and /tf_static."""
    edges = {}
    for series, row in ((run.tf, k), (run.tf_static, 0)):
        for i, (parent, child) in enumerate(zip(series.parents, series.children)):
            x, y, z, w = series.quaternions[row, i]
            edges[child] = (parent, pin.SE3(pin.Quaternion(w, x, y, z).matrix(), series.translations[row, i]))
    resolved = {BASE_FRAME: pin.SE3.Identity()}

    def resolve(frame: str) -> pin.SE3:
        if frame not in resolved:
            parent, placement = edges[frame]
            resolved[frame] = resolve(parent) * placement
        return resolved[frame]

    return {frame: resolve(frame) for frame in edges}


def test_tf_composes_to_the_forward_kinematics_of_the_recorded_q(recorded):
    """At every /tf stamp: tool, jig and each DH link frame from the transforms equal Pinocchio's FK of the recorded
    q_k (the model's own frame placements oMf, and RobotModel.tool_pose / jig_pose) within 1e-9 m and 1e-9 rad."""
    name, run = recorded
    robot = load_robot(name)
    data = robot.model.createData()
    assert len(run.tf.t) == int(round(DURATION * 50)) + 1
    worst = 0.0
    for k, stamp in enumerate(run.tf.t):
        q = run.q[np.flatnonzero(run.t == stamp)[0]]
        composed = placements(run, k)
        pin.framesForwardKinematics(robot.model, data, q)
        for frame_id, frame in enumerate(robot.model.frames):
            if frame.name in composed:
                error = pin.log6(composed[frame.name].inverse() * data.oMf[frame_id]).vector
                worst = max(worst, np.abs(error).max())
        for frame, pose in (("tool", robot.tool_pose(q)), ("jig", robot.jig_pose(q))):
            np.testing.assert_allclose(composed[frame].homogeneous, pose, rtol=0, atol=1e-9)
    assert worst < 1e-9, worst


def test_every_urdf_frame_is_in_tf(recorded):
    name, run = recorded
    links = {link.get("name") for link in ET.fromstring(run.robot_description).iter("link")}
    tf_frames = {BASE_FRAME, *run.tf.children, *run.tf_static.children}
    assert links == tf_frames
    assert {*run.tf.parents, *run.tf_static.parents} <= tf_frames
    assert set(FrameTree(load_robot(name)).frame_names) == links
    assert "tool" in run.tf_static.children and "jig" in run.tf_static.children


def test_tf_stamps_are_simulation_time_every_tf_period(recorded):
    _, run = recorded
    assert set(run.tf.t) <= set(run.t)
    np.testing.assert_allclose(np.diff(run.tf.t), 1 / 50, rtol=0, atol=1e-12)
    assert run.tf.t[0] == 0.0 and run.tf_static.t.tolist() == [0.0]


def test_tf_message_bytes_equal_rosbags_serializer():
    """The vectorised TFMessage encoder writes the bytes rosbags' own serializer writes for the same message."""
    tree = FrameTree(load_robot("robot8"))
    q = load_robot("robot8").home + 0.1
    moving = tree.moving(q)
    (raw,) = messages.encode_transforms(
        np.array([1_234_567_890]), moving.parents, moving.children, moving.translations[None], moving.quaternions[None]
    )
    store = messages.TYPESTORE
    decoded = store.deserialize_cdr(raw, messages.TF_MESSAGE)
    assert bytes(store.serialize_cdr(decoded, messages.TF_MESSAGE)) == raw
    assert [t.child_frame_id for t in decoded.transforms] == list(moving.children)
    assert decoded.transforms[3].header.stamp.sec == 1 and decoded.transforms[3].header.stamp.nanosec == 234_567_890
    step = messages.TransformMessages(moving.parents, moving.children)
    assert step.encode(1_234_567_890, moving.translations, moving.quaternions) == raw


@pytest.mark.parametrize(
    ("control_rate", "tf_rate", "steps"),
    [
        (1000.0, 50.0, [0, 20, 40, 60]),
        (16000.0, 50.0, [0, 320, 640, 960]),
        (333.0, 50.0, [0, 7, 14, 20, 27]),
        (1000.0, 2000.0, [0, 1, 2, 3]),
        (1000.0, 0.0, []),
    ],
)
def test_tf_is_published_at_the_first_step_of_each_tf_period(control_rate, tf_rate, steps):
    """RateSampler: the first stamp at or after each multiple of 1/tf_rate (any control rate); 0: none."""
    period_ns = round(1e9 / control_rate)
    sampler = RateSampler(tf_rate)
    due = [k for k in range(steps[-1] + 1 if steps else 100) if sampler.due(k * period_ns)]
    assert due == steps and sampler.count == len(steps)
    assert not sampler.due(0)  # a re-sent state of step 0 publishes nothing new
    at_once, stamps = RateSampler(tf_rate), np.arange(steps[-1] + 1 if steps else 100) * period_ns
    assert np.flatnonzero(at_once.due_many(stamps[:5])).tolist() + (
        5 + np.flatnonzero(at_once.due_many(stamps[5:]))
    ).tolist() == steps and at_once.count == len(steps)  # due_many: the same, in two batches


def test_tf_rate_zero_writes_only_tf_static(tmp_path):
    scenario = load_scenario("default", {"duration": 0.05}, ["tf_rate=0"])
    run = read_run(write_bag(simulate(scenario), scenario, tmp_path / "bag"))
    assert run.tf is None and run.tool_error is None and run.tf_static is not None
    assert not {messages.Topic.TF, messages.Topic.TOOL_ERROR} & set(run.message_counts)


def test_tool_error_is_the_tool_path_error_of_compare_at_the_tf_stamps(recorded):
    """/millbot/tool_error (the controller's p(q) − p(q_d) in the jig frame, every tf_rate) equals the tool-path
    error `millbot compare` computes from the recorded q and the commands' q_d, within 1e-12 m."""
    _, run = recorded
    analysis = analyse_run(run, "run")
    index = np.searchsorted(analysis.t, run.tool_error.t)
    np.testing.assert_array_equal(analysis.t[index], run.tool_error.t)
    np.testing.assert_allclose(run.tool_error.values, analysis.tool_position_error[index], rtol=0, atol=1e-12)
    assert np.abs(run.tool_error.values).max() > 1e-7  # the tool really deviates


def test_tf_reads_back_with_the_mcap_library(recorded):
    """The independent reader (mcap + mcap_ros2, decoding with the bag's own schema text) gets the same transforms."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    _, run = recorded
    (path,) = run.bag.glob("*.mcap")
    decoded = {}
    for topic in ("/tf", "/tf_static"):
        with path.open("rb") as stream:
            reader = make_reader(stream, decoder_factories=[DecoderFactory()])
            decoded[topic] = [message for *_, message in reader.iter_decoded_messages(topics=[topic])]
    assert len(decoded["/tf"]) == len(run.tf.t) and len(decoded["/tf_static"]) == 1
    last = decoded["/tf"][-1].transforms
    assert [t.child_frame_id for t in last] == list(run.tf.children)
    got = np.array([[t.transform.translation.x, t.transform.translation.y, t.transform.translation.z] for t in last])
    np.testing.assert_array_equal(got, run.tf.translations[-1])
    assert [t.child_frame_id for t in decoded["/tf_static"][0].transforms] == list(run.tf_static.children)
