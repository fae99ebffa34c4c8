"""The millbot topics (docs/ARCHITECTURE.md) as data, and fast encoders of their messages (no rclpy).

Types come from rosbags' typestore (ROS 2 Jazzy definitions and RIHS01 hashes), so bags written here
carry the same type descriptions ``ros2 bag`` would. The ``encode_*`` functions serialize whole time
series at once (one template message, numbers filled in with numpy); they are what the in-process
simulation and the tests use to write bags without DDS.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime
from rosbags.serde import SerdeError
from rosbags.typesys import Stores, get_typestore

from . import cdr

TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
NANOSECONDS = 1_000_000_000
CONTROLLER_STATE_ROWS = ("e", "e_dot", "u", "tau_d", "mu_NB", "mu_NS", "mu_Z", "mu_PS", "mu_PB")
MEMBERSHIP_TERMS = ("NB", "NS", "Z", "PS", "PB")

JOINT_STATE = "sensor_msgs/msg/JointState"
FLOAT64_MULTI_ARRAY = "std_msgs/msg/Float64MultiArray"
STRING = "std_msgs/msg/String"
TF_MESSAGE = "tf2_msgs/msg/TFMessage"
VECTOR3_STAMPED = "geometry_msgs/msg/Vector3Stamped"
MARKER_ARRAY = "visualization_msgs/msg/MarkerArray"
PLAN_DEPTH = 10_000  # plan chunks kept for late joiners (5000 waypoints each: 13.9 h of plan at 1 kHz)
PLANT_END_STATES = ("finished", "fault", "stopped")  # the plant's end states on /millbot/plant_status
# Stream samples a reliable writer and reader keep: a reader (the recorder) that stops taking messages for longer than
# STREAM_DEPTH / rate loses the oldest silently (1000 lost 212-403 per topic in a loaded whole-pocket run); 20 000 is
# 10-20 s of a lockstep graph (scripts/reader_stall_probe.py: 0 of 20 000 lost after an 8 s stall, +7 MiB RSS).
STREAM_DEPTH = 20_000
STATUS_DEPTH = 10  # /millbot/plant_status: a late subscriber still gets the whole story


@dataclass(frozen=True)
class TopicSpec:
    """One row of the topic table: name, rosbags type name, latched (transient local), time source.

    ``stamp`` says where a message's simulation time is: ``header`` (header.stamp), ``clock``
    (Clock.clock), ``data0`` (Float64MultiArray data[0]), ``transforms`` (the first transform's header.stamp)
    or ``none`` (the recorder uses the latest simulation time it has seen).
    """

    name: str
    msgtype: str
    latched: bool
    stamp: str
    depth: int = STREAM_DEPTH  # history of every publisher and subscriber of the topic (keep last)
    chunked: bool = False  # the plan in chunks: transient local, keep the last PLAN_DEPTH messages


class Topic:
    """The topic names of the topic table (one definition each; docs/ARCHITECTURE.md, "Topics")."""

    CLOCK = "/clock"
    JOINT_STATES = "/joint_states"
    COMMAND = "/millbot/command"
    CONTROLLER_STATE = "/millbot/controller_state"
    CUTTING_WRENCH = "/millbot/cutting_wrench"
    GENERALIZED_FORCE = "/millbot/generalized_force"
    TRAJECTORY = "/millbot/trajectory"
    TOOL_PATH = "/millbot/tool_path"
    PLAN_INFO = "/millbot/plan_info"
    PLANT_STATUS = "/millbot/plant_status"
    ROBOT_DESCRIPTION = "/robot_description"
    RUN_INFO = "/millbot/run_info"
    TOOL_ERROR = "/millbot/tool_error"
    SCENE = "/millbot/scene"
    TF = "/tf"
    TF_STATIC = "/tf_static"


PLANT_STREAMS = (Topic.CLOCK, Topic.JOINT_STATES, Topic.CUTTING_WRENCH, Topic.GENERALIZED_FORCE)
"""The plant's stamped streams: one message per step each."""
CONTROLLER_STREAMS = (Topic.COMMAND, Topic.CONTROLLER_STATE)
"""The controller's stamped streams: one message of each per answered state."""

TOPICS: tuple[TopicSpec, ...] = (
    TopicSpec(Topic.CLOCK, "rosgraph_msgs/msg/Clock", False, "clock"),
    TopicSpec(Topic.JOINT_STATES, JOINT_STATE, False, "header"),
    TopicSpec(Topic.COMMAND, JOINT_STATE, False, "header"),
    TopicSpec(Topic.CONTROLLER_STATE, FLOAT64_MULTI_ARRAY, False, "data0"),
    TopicSpec(Topic.CUTTING_WRENCH, "geometry_msgs/msg/WrenchStamped", False, "header"),
    TopicSpec(Topic.GENERALIZED_FORCE, FLOAT64_MULTI_ARRAY, False, "data0"),
    TopicSpec(Topic.TRAJECTORY, "trajectory_msgs/msg/JointTrajectory", True, "none", PLAN_DEPTH, chunked=True),
    TopicSpec(Topic.TOOL_PATH, "nav_msgs/msg/Path", True, "none", PLAN_DEPTH, chunked=True),
    TopicSpec(Topic.PLAN_INFO, STRING, True, "none", 1),
    TopicSpec(Topic.PLANT_STATUS, STRING, True, "none", STATUS_DEPTH),
    TopicSpec(Topic.ROBOT_DESCRIPTION, STRING, True, "none", 1),
    TopicSpec(Topic.RUN_INFO, STRING, True, "none", 1),
    TopicSpec(Topic.TOOL_ERROR, VECTOR3_STAMPED, False, "header"),
    TopicSpec(Topic.SCENE, MARKER_ARRAY, True, "none", 1),
    TopicSpec(Topic.TF, TF_MESSAGE, False, "transforms"),
    TopicSpec(Topic.TF_STATIC, TF_MESSAGE, True, "none", 1),
)
TOPIC_BY_NAME = {spec.name: spec for spec in TOPICS}
RUN_INFO_TOPIC = Topic.RUN_INFO
RECORDED_TOPICS = tuple(spec for spec in TOPICS if spec.name != RUN_INFO_TOPIC)  # run_info is bag-only

_UNSET = QosTime(0, 0)


def offered_qos(spec: TopicSpec) -> Qos:
    """The publisher QoS of the topic table: reliable, keep last ``spec.depth``, transient local if latched."""
    return Qos(
        QosHistory.KEEP_LAST,
        spec.depth,
        QosReliability.RELIABLE,
        QosDurability.TRANSIENT_LOCAL if spec.latched else QosDurability.VOLATILE,
        _UNSET,
        _UNSET,
        QosLiveliness.AUTOMATIC,
        _UNSET,
        False,
    )


def seconds_to_ns(seconds: Any) -> np.ndarray:
    """Integer nanoseconds of simulation times in seconds (rounded to the nearest ns)."""
    return np.rint(np.asarray(seconds, dtype=float) * NANOSECONDS).astype(np.int64)


def ns_to_seconds(stamps_ns: Any) -> np.ndarray:
    """Seconds of integer nanosecond stamps, computed as a decoded Time field is (sec + nanosec · 1e-9)."""
    sec, nanosec = np.divmod(np.asarray(stamps_ns, dtype=np.int64), NANOSECONDS)
    return sec + nanosec * 1e-9


def message_time_ns(spec: TopicSpec, raw: bytes | memoryview) -> int | None:
    """Simulation time [ns] carried by one serialized message of ``spec``, or None (``stamp == none``)."""
    if spec.stamp in ("header", "clock"):
        if len(raw) < 12:
            raise cdr.CdrError(f"{spec.name}: message of {len(raw)} bytes has no stamp")
        return int.from_bytes(raw[4:8], "little", signed=True) * NANOSECONDS + int.from_bytes(raw[8:12], "little")
    if spec.stamp == "transforms":  # 4-byte sequence length, then the first TransformStamped's header
        if len(raw) < 16 or int.from_bytes(raw[4:8], "little") == 0:
            raise cdr.CdrError(f"{spec.name}: message of {len(raw)} bytes has no transform")
        return int.from_bytes(raw[8:12], "little", signed=True) * NANOSECONDS + int.from_bytes(raw[12:16], "little")
    if spec.stamp == "data0":
        data = cdr.template_of(spec.msgtype, raw).fields["data"]
        if data.count == 0:
            raise cdr.CdrError(f"{spec.name}: empty data, no t_k in data[0]")
        return int(seconds_to_ns(np.frombuffer(raw, "<f8", 1, data.offset)[0]))
    return None


def _time_arrays(stamps_ns: np.ndarray, name: str) -> dict[str, np.ndarray]:
    stamps_ns = np.asarray(stamps_ns, dtype=np.int64)
    return {f"{name}_sec": stamps_ns // NANOSECONDS, f"{name}_nanosec": stamps_ns % NANOSECONDS}


def _header(frame_id: str) -> Any:
    t = TYPESTORE.types
    return t["std_msgs/msg/Header"](stamp=t["builtin_interfaces/msg/Time"](sec=0, nanosec=0), frame_id=frame_id)


def _template(msg: Any, msgtype: str) -> cdr.Template:
    return cdr.template_of(msgtype, TYPESTORE.serialize_cdr(msg, msgtype))


def joint_state_template(names: Sequence[str], frame_id: str = "") -> cdr.Template:
    """sensor_msgs/JointState with these joint names and frame_id (fields stamp_*, position, velocity, effort)."""
    zeros = np.zeros(len(names))
    msg = TYPESTORE.types[JOINT_STATE](
        header=_header(frame_id), name=list(names), position=zeros, velocity=zeros, effort=zeros
    )
    return _template(msg, JOINT_STATE)


def float64_multi_array_template(dims: Sequence[tuple[str, int, int]], data_offset: int, length: int) -> cdr.Template:
    """std_msgs/Float64MultiArray of one fixed layout (dims = (label, size, stride)) with ``length`` data values."""
    t = TYPESTORE.types
    layout = t["std_msgs/msg/MultiArrayLayout"](
        dim=[
            t["std_msgs/msg/MultiArrayDimension"](label=label, size=size, stride=stride) for label, size, stride in dims
        ],
        data_offset=data_offset,
    )
    return _template(t[FLOAT64_MULTI_ARRAY](layout=layout, data=np.zeros(length)), FLOAT64_MULTI_ARRAY)


def controller_state_template(n: int) -> cdr.Template:
    """/millbot/controller_state for n joints: data[0] = t_k, then the 9 × n block (e, ė, u, τ_d, μ_NB..μ_PB)."""
    rows = len(CONTROLLER_STATE_ROWS)
    return float64_multi_array_template([("rows", rows, rows * n), ("joints", n, n)], 1, 1 + rows * n)


def generalized_force_template(n: int) -> cdr.Template:
    """/millbot/generalized_force for n joints: data[0] = t_k, then Q_cut = Jᵀ W_cut (seed 000 Eq. 18)."""
    return float64_multi_array_template([("rows", 1, n), ("joints", n, n)], 1, 1 + n)


def wrench_template(frame_id: str = "tool") -> cdr.Template:
    """geometry_msgs/WrenchStamped (fields stamp_*, wrench = [Fx Fy Fz Mx My Mz])."""
    t = TYPESTORE.types
    zero = t["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=0.0)
    msg = t["geometry_msgs/msg/WrenchStamped"](
        header=_header(frame_id), wrench=t["geometry_msgs/msg/Wrench"](force=zero, torque=zero)
    )
    return _template(msg, "geometry_msgs/msg/WrenchStamped")


def tool_error_template() -> cdr.Template:
    """/millbot/tool_error: geometry_msgs/Vector3Stamped in the jig frame (fields stamp_*, vector)."""
    t = TYPESTORE.types
    msg = t[VECTOR3_STAMPED](header=_header("jig"), vector=t["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=0.0))
    return _template(msg, VECTOR3_STAMPED)


def encode_tool_errors(stamps_ns: np.ndarray, errors: np.ndarray) -> list[bytes]:
    """/millbot/tool_error series: tool position error p − p_d in the jig frame [m] (N, 3)."""
    return cdr.encode_rows(
        tool_error_template(), {**_time_arrays(stamps_ns, "stamp"), "vector": np.asarray(errors, float)}
    )


def clock_template() -> cdr.Template:
    """rosgraph_msgs/Clock (fields clock_sec, clock_nanosec)."""
    t = TYPESTORE.types
    msg = t["rosgraph_msgs/msg/Clock"](clock=t["builtin_interfaces/msg/Time"](sec=0, nanosec=0))
    return _template(msg, "rosgraph_msgs/msg/Clock")


def _tf_message(parents: Sequence[str], children: Sequence[str], poses: np.ndarray, stamp_ns: int = 0) -> Any:
    """tf2_msgs/TFMessage of transforms parent → child, poses (m, 7) = translation x y z, rotation x y z w."""
    t = TYPESTORE.types
    sec, nanosec = divmod(int(stamp_ns), NANOSECONDS)
    transforms = [
        t["geometry_msgs/msg/TransformStamped"](
            header=t["std_msgs/msg/Header"](
                stamp=t["builtin_interfaces/msg/Time"](sec=sec, nanosec=nanosec), frame_id=p
            ),
            child_frame_id=c,
            transform=t["geometry_msgs/msg/Transform"](
                translation=t["geometry_msgs/msg/Vector3"](x=pose[0], y=pose[1], z=pose[2]),
                rotation=t["geometry_msgs/msg/Quaternion"](x=pose[3], y=pose[4], z=pose[5], w=pose[6]),
            ),
        )
        for p, c, pose in zip(parents, children, np.asarray(poses, float).reshape(len(children), 7))
    ]
    return t[TF_MESSAGE](transforms=transforms)


def tf_template(parents: Sequence[str], children: Sequence[str]) -> cdr.Template:
    """tf2_msgs/TFMessage of these transforms parent → child (fields ``i/stamp_*``, ``i/transform`` per transform)."""
    return _template(_tf_message(parents, children, np.zeros((len(children), 7))), TF_MESSAGE)


def tf_fields(template: cdr.Template, stamps_ns: Any, translations: np.ndarray, quaternions: np.ndarray) -> dict:
    """The fields of ``tf_template`` rows: every transform stamped ``stamps_ns`` (N,), poses (N, m, 3) and (N, m, 4)."""
    stamps_ns = np.asarray(stamps_ns, np.int64).reshape(-1)
    poses = np.concatenate(
        (
            np.asarray(translations, float).reshape(len(stamps_ns), -1, 3),
            np.asarray(quaternions, float).reshape(len(stamps_ns), -1, 4),
        ),
        axis=2,
    )
    fields = {}
    for i in range(poses.shape[1]):
        fields.update(_time_arrays(stamps_ns, f"{i}/stamp"))
        fields[f"{i}/transform"] = poses[:, i]
    return fields


def encode_transforms(
    stamps_ns: np.ndarray,
    parents: Sequence[str],
    children: Sequence[str],
    translations: np.ndarray,
    quaternions: np.ndarray,
) -> list[bytes]:
    """/tf: one tf2_msgs/TFMessage per stamp, transforms parent → child (translations (N, m, 3), x y z w (N, m, 4))."""
    template = tf_template(parents, children)
    return cdr.encode_rows(template, tf_fields(template, stamps_ns, translations, quaternions))


class TransformMessages:
    """/tf messages of one set of transforms parent → child, one stamp at a time (a node's per-step path): the bytes
    ``encode_transforms`` writes for the same numbers."""

    def __init__(self, parents: Sequence[str], children: Sequence[str]) -> None:
        self._template = tf_template(parents, children)
        self._encoder = cdr.MessageEncoder(self._template)

    def encode(self, stamp_ns: int, translations: np.ndarray, quaternions: np.ndarray) -> bytes:
        """The TFMessage stamped ``stamp_ns`` with translations (m, 3) and quaternions x y z w (m, 4)."""
        return self._encoder.encode(**tf_fields(self._template, [stamp_ns], translations, quaternions))


def encode_static_transforms(
    parents: Sequence[str], children: Sequence[str], translations: np.ndarray, quaternions: np.ndarray
) -> bytes:
    """/tf_static: one tf2_msgs/TFMessage of the fixed transforms, stamped 0 (simulation time)."""
    poses = np.hstack((np.asarray(translations, float).reshape(-1, 3), np.asarray(quaternions, float).reshape(-1, 4)))
    return bytes(TYPESTORE.serialize_cdr(_tf_message(parents, children, poses), TF_MESSAGE))


def encode_triangle_marker(
    triangles: np.ndarray, namespace: str, rgba: Sequence[float], frame_id: str = "jig"
) -> bytes:
    """/millbot/scene: a visualization_msgs/MarkerArray of one TRIANGLE_LIST marker (triangles (T, 3, 3) [m])."""
    t = TYPESTORE.types
    marker_type = t["visualization_msgs/msg/Marker"]
    point = t["geometry_msgs/msg/Point"]
    zero = t["builtin_interfaces/msg/Duration"](sec=0, nanosec=0)
    marker = marker_type(
        header=_header(frame_id),
        ns=namespace,
        id=0,
        type=marker_type.TRIANGLE_LIST,
        action=marker_type.ADD,
        pose=t["geometry_msgs/msg/Pose"](
            position=point(x=0.0, y=0.0, z=0.0),
            orientation=t["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0),
        ),
        scale=t["geometry_msgs/msg/Vector3"](x=1.0, y=1.0, z=1.0),
        color=t["std_msgs/msg/ColorRGBA"](r=rgba[0], g=rgba[1], b=rgba[2], a=rgba[3]),
        lifetime=zero,
        frame_locked=True,
        points=[point(x=x, y=y, z=z) for x, y, z in np.asarray(triangles, float).reshape(-1, 3)],
        colors=[],
        texture_resource="",
        texture=t["sensor_msgs/msg/CompressedImage"](header=_header(""), format="", data=np.zeros(0, np.uint8)),
        uv_coordinates=[],
        text="",
        mesh_resource="",
        mesh_file=t["visualization_msgs/msg/MeshFile"](filename="", data=np.zeros(0, np.uint8)),
        mesh_use_embedded_materials=False,
    )
    return bytes(TYPESTORE.serialize_cdr(t[MARKER_ARRAY](markers=[marker]), MARKER_ARRAY))


def decode_triangle_marker(raw: bytes | memoryview) -> tuple[np.ndarray, str, str]:
    """/millbot/scene read back (``encode_triangle_marker``'s inverse): the first marker's triangles (T, 3, 3) [m],
    namespace and frame_id; no triangles and empty names for a MarkerArray without markers."""
    markers = TYPESTORE.deserialize_cdr(raw, MARKER_ARRAY).markers
    if not markers:
        return np.zeros((0, 3, 3)), "", ""
    marker = markers[0]
    points = np.array([(p.x, p.y, p.z) for p in marker.points], float).reshape(-1, 3, 3)
    return points, marker.ns, marker.header.frame_id


def stamp_fields(stamp_ns: int, name: str = "stamp") -> dict[str, int]:
    """The ``<name>_sec`` and ``<name>_nanosec`` fields of a template for one stamp [ns]."""
    return {f"{name}_sec": stamp_ns // NANOSECONDS, f"{name}_nanosec": stamp_ns % NANOSECONDS}


@dataclass(frozen=True)
class JointStateNumbers:
    """The numbers of one JointState message: stamp [ns], position, velocity, effort (arrays of their own)."""

    stamp_ns: int
    position: np.ndarray
    velocity: np.ndarray
    effort: np.ndarray


class JointStateReader:
    """Serialized JointStates (a raw subscription's bytes) → their numbers, one message at a time (cdr.MessageDecoder):
    the nodes' per-step path for /joint_states and /millbot/command, without rclpy's message objects."""

    def __init__(self) -> None:
        self._decoder = cdr.MessageDecoder(JOINT_STATE)

    def read(self, raw: bytes) -> JointStateNumbers:
        """The numbers of one message; raises cdr.CdrError if it is malformed."""
        fields = self._decoder.decode(raw)
        stamp_ns = int(fields["stamp_sec"][0]) * NANOSECONDS + int(fields["stamp_nanosec"][0])
        return JointStateNumbers(  # copies: writable arrays (numba compiles read-only ones as another type)
            stamp_ns, fields["position"].copy(), fields["velocity"].copy(), fields["effort"].copy()
        )


class PlantStepMessages:
    """The plant's four stream messages of one step, serialized from templates (cdr.MessageEncoder): /joint_states,
    /clock, /millbot/cutting_wrench (frame ``tool``), /millbot/generalized_force; the bytes the series encoders
    write for the same numbers."""

    def __init__(self, joint_names: Sequence[str]) -> None:
        self._state = cdr.MessageEncoder(joint_state_template(joint_names))
        self._clock = cdr.MessageEncoder(clock_template())
        self._wrench = cdr.MessageEncoder(wrench_template("tool"))
        self._force = cdr.MessageEncoder(generalized_force_template(len(joint_names)))
        self._data = np.empty(1 + len(joint_names))

    def encode(
        self,
        stamp_ns: int,
        q: np.ndarray,
        qd: np.ndarray,
        effort: np.ndarray,
        wrench: np.ndarray,
        generalized_force: np.ndarray,
    ) -> tuple[bytes, bytes, bytes, bytes]:
        """(joint state, clock, wrench, generalized force) of the step stamped ``stamp_ns``."""
        stamp = stamp_fields(stamp_ns)
        self._data[0], self._data[1:] = stamp_ns / 1e9, generalized_force
        return (
            self._state.encode(**stamp, position=q, velocity=qd, effort=effort),
            self._clock.encode(**stamp_fields(stamp_ns, "clock")),
            self._wrench.encode(**stamp, wrench=wrench),
            self._force.encode(data=self._data),
        )


class ControllerStepMessages:
    """The controller's messages of one step, serialized from templates: /millbot/command (JointState, frame_id
    = the law's name) and /millbot/controller_state; every tf_rate also /millbot/tool_error."""

    def __init__(self, joint_names: Sequence[str]) -> None:
        self._names = tuple(joint_names)
        self._tool_error = cdr.MessageEncoder(tool_error_template())
        self._commands: dict[str, cdr.MessageEncoder] = {}  # per law name (the frame_id sets the layout)
        self._state = cdr.MessageEncoder(controller_state_template(len(joint_names)))
        self._data = np.empty(1 + len(CONTROLLER_STATE_ROWS) * len(joint_names))

    def encode(
        self, stamp_ns: int, law: str, q_d: np.ndarray, qd_d: np.ndarray, tau: np.ndarray, block: np.ndarray
    ) -> tuple[bytes, bytes]:
        """(command, controller state) answering the state stamped ``stamp_ns``; block: the 9 × n rows."""
        encoder = self._commands.get(law)
        if encoder is None:
            encoder = self._commands[law] = cdr.MessageEncoder(joint_state_template(self._names, law))
        self._data[0], self._data[1:] = stamp_ns / 1e9, np.asarray(block, float).ravel()
        return encoder.encode(**stamp_fields(stamp_ns), position=q_d, velocity=qd_d, effort=tau), self._state.encode(
            data=self._data
        )

    def encode_tool_error(self, stamp_ns: int, error: np.ndarray) -> bytes:
        """/millbot/tool_error stamped ``stamp_ns``: p − p_d in the jig frame [m]."""
        return self._tool_error.encode(**stamp_fields(stamp_ns), vector=error)


def encode_joint_states(
    stamps_ns: np.ndarray,
    names: Sequence[str],
    position: np.ndarray,
    velocity: np.ndarray,
    effort: np.ndarray,
    frame_id: str = "",
) -> list[bytes]:
    """sensor_msgs/JointState series (/joint_states or /millbot/command, frame_id = law name)."""
    arrays = {
        "position": np.asarray(position, float),
        "velocity": np.asarray(velocity, float),
        "effort": np.asarray(effort, float),
    }
    for key, values in arrays.items():
        if values.shape != (len(stamps_ns), len(names)):
            raise ValueError(f"JointState {key} must have shape ({len(stamps_ns)}, {len(names)}), got {values.shape}")
    return cdr.encode_rows(joint_state_template(names, frame_id), {**_time_arrays(stamps_ns, "stamp"), **arrays})


def float64_multi_array(data_rows: np.ndarray, dims: Sequence[tuple[str, int, int]], data_offset: int) -> list[bytes]:
    """std_msgs/Float64MultiArray series with one fixed layout (dims = (label, size, stride))."""
    data_rows = np.asarray(data_rows, float)
    return cdr.encode_rows(float64_multi_array_template(dims, data_offset, data_rows.shape[1]), {"data": data_rows})


def encode_controller_state(t: np.ndarray, block: np.ndarray) -> list[bytes]:
    """/millbot/controller_state: data[0] = t_k, then the 9 × n block (e, ė, u, τ_d, μ_NB..μ_PB)."""
    block = np.asarray(block, float)
    if block.ndim != 3 or block.shape[:2] != (len(t), len(CONTROLLER_STATE_ROWS)):
        raise ValueError(f"controller-state block must have shape ({len(t)}, 9, n), got {block.shape}")
    rows = np.column_stack([np.asarray(t, float), block.reshape(len(t), -1)])
    return cdr.encode_rows(controller_state_template(block.shape[2]), {"data": rows})


def encode_generalized_force(t: np.ndarray, generalized_force: np.ndarray) -> list[bytes]:
    """/millbot/generalized_force: data[0] = t_k, then Q_cut = Jᵀ W_cut (seed 000 Eq. 18)."""
    values = np.asarray(generalized_force, float)
    rows = np.column_stack([np.asarray(t, float), values])
    return cdr.encode_rows(generalized_force_template(values.shape[1]), {"data": rows})


def encode_wrenches(stamps_ns: np.ndarray, wrench: np.ndarray, frame_id: str = "tool") -> list[bytes]:
    """/millbot/cutting_wrench: geometry_msgs/WrenchStamped, wrench = [Fx Fy Fz Mx My Mz] in frame E."""
    return cdr.encode_rows(
        wrench_template(frame_id), {**_time_arrays(stamps_ns, "stamp"), "wrench": np.asarray(wrench, float)}
    )


def encode_clock(stamps_ns: np.ndarray) -> list[bytes]:
    """/clock: rosgraph_msgs/Clock series."""
    return cdr.encode_rows(clock_template(), _time_arrays(stamps_ns, "clock"))


def encode_string(text: str) -> bytes:
    """std_msgs/String (plan_info, plant_status, robot_description, run_info)."""
    return bytes(TYPESTORE.serialize_cdr(TYPESTORE.types[STRING](data=text), STRING))


def decode_string(raw: bytes | memoryview) -> str:
    """Text of a serialized std_msgs/String; CdrError if the bytes are not one."""
    try:
        return TYPESTORE.deserialize_cdr(raw, STRING).data
    except SerdeError as exc:
        raise cdr.CdrError(f"not a serialized std_msgs/String ({exc})") from exc


def chunk_bounds(count: int, waypoints: int) -> list[tuple[int, int]]:
    """Slices [a, b) of ``count`` samples in pieces of at most ``waypoints`` that share their boundary sample."""
    if waypoints < 2:
        raise ValueError(f"a chunk needs at least 2 waypoints, got {waypoints}")
    starts = list(range(0, max(count - 1, 1), waypoints - 1))
    return [(a, min(a + waypoints, count)) for a in starts]


def _sample_count(count: int) -> int:
    return min(count, cdr.SAMPLE_ELEMENTS)


def encode_trajectory(
    joint_names: Sequence[str],
    time_from_start: np.ndarray,
    positions: np.ndarray,
    velocities: np.ndarray,
    accelerations: np.ndarray,
    frame_id: str = "",
) -> bytes:
    """/millbot/trajectory: trajectory_msgs/JointTrajectory of waypoints (one plan chunk), built from the arrays.

    rosbags serializes a sample of at most cdr.SAMPLE_ELEMENTS zero points, ``cdr.encode_sequence`` tiles it: the
    same bytes as rosbags' serializer (tested) at about 1 µs per point instead of about 60."""
    t = TYPESTORE.types
    stamps = seconds_to_ns(time_from_start).reshape(-1)
    n = len(joint_names)
    zeros = np.zeros(n)
    point = t["trajectory_msgs/msg/JointTrajectoryPoint"](
        positions=zeros,
        velocities=zeros,
        accelerations=zeros,
        effort=np.zeros(0),
        time_from_start=t["builtin_interfaces/msg/Duration"](sec=0, nanosec=0),
    )
    msg = t["trajectory_msgs/msg/JointTrajectory"](
        header=_header(frame_id), joint_names=list(joint_names), points=[point] * _sample_count(len(stamps))
    )
    sample = bytes(TYPESTORE.serialize_cdr(msg, "trajectory_msgs/msg/JointTrajectory"))
    arrays = {
        "positions": positions,
        "velocities": velocities,
        "accelerations": accelerations,
        "time_from_start_sec": stamps // NANOSECONDS,
        "time_from_start_nanosec": stamps % NANOSECONDS,
    }
    return cdr.encode_sequence(sample, cdr.trajectory_prefix, cdr.trajectory_point, len(stamps), arrays)


def encode_path(stamps_ns: np.ndarray, positions: np.ndarray, quaternions: np.ndarray, frame_id: str = "jig") -> bytes:
    """/millbot/tool_path: nav_msgs/Path of planned tool poses (quaternions x y z w) in the jig frame, from the
    arrays (like ``encode_trajectory``)."""
    t = TYPESTORE.types
    stamps = np.asarray(stamps_ns, np.int64).reshape(-1)
    pose = t["geometry_msgs/msg/PoseStamped"](
        header=_header(frame_id),
        pose=t["geometry_msgs/msg/Pose"](
            position=t["geometry_msgs/msg/Point"](x=0.0, y=0.0, z=0.0),
            orientation=t["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0),
        ),
    )
    msg = t["nav_msgs/msg/Path"](header=_header(frame_id), poses=[pose] * _sample_count(len(stamps)))
    sample = bytes(TYPESTORE.serialize_cdr(msg, "nav_msgs/msg/Path"))
    arrays = {
        "stamp_sec": stamps // NANOSECONDS,
        "stamp_nanosec": stamps % NANOSECONDS,
        "pose": np.hstack([np.asarray(positions, float).reshape(-1, 3), np.asarray(quaternions, float).reshape(-1, 4)]),
    }
    return cdr.encode_sequence(sample, cdr.path_prefix, cdr.pose_stamped, len(stamps), arrays)
