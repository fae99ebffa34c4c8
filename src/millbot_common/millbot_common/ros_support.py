"""ROS shell helpers shared by the millbot nodes: parameters from a schema, publishers and subscriptions with the topic
table's QoS, stamps, main loop.

Quirks of the PyPI Jazzy wheels handled here: the MultiThreadedExecutor stalls, so nodes spin rclpy's
EventsExecutor (single-threaded, C++; measured about 2× the lockstep throughput of the SingleThreadedExecutor
on this machine under load; MILLBOT_EXECUTOR=single selects the SingleThreadedExecutor); and parameters in a
params file that no node declares are silently ignored by rclpy — we refuse them instead, naming them. Errors in
the values name the node and, when the one ``--params-file`` of the command line gave them, its file and line.
"""

from __future__ import annotations

import os
import signal
import sys
from typing import Any, Callable, Sequence

import rclpy
from builtin_interfaces.msg import Time
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.experimental import EventsExecutor
from rclpy.node import Node
from rclpy.publisher import Publisher
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from rclpy.subscription import Subscription

from millbot_common.cdr import CdrError
from millbot_common.messages import NANOSECONDS, TOPIC_BY_NAME, JointStateNumbers, JointStateReader
from millbot_common.parameters import Parameter, ParameterError, Schema, Source, at_least, read_parameters_file

WAIT_FOR_RECORDERS = Parameter(
    "wait_for_recorders",
    0,
    "hold step 0 until this many 'recorder' nodes subscribe to every stream topic",
    at_least(0),
)  # of the plant and the controller (`recorders_subscribed`)


def topic_qos(topic: str) -> QoSProfile:
    """The QoS of every publisher and subscriber of ``topic`` (the topic table): reliable, keep last ``depth``,
    transient local if latched (a late joiner gets the plan chunks and the status history)."""
    spec = TOPIC_BY_NAME[topic]
    return QoSProfile(
        depth=spec.depth,
        reliability=ReliabilityPolicy.RELIABLE,
        history=HistoryPolicy.KEEP_LAST,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if spec.latched else DurabilityPolicy.VOLATILE,
    )


def publisher(node: Node, msg_type: type, topic: str) -> Publisher:
    """A publisher of ``topic`` with the topic table's QoS (`topic_qos`)."""
    return node.create_publisher(msg_type, topic, topic_qos(topic))


def subscription(
    node: Node, msg_type: type, topic: str, callback: Callable[[Any], None], raw: bool = False
) -> Subscription:
    """A subscription to ``topic`` with the topic table's QoS (`topic_qos`); ``raw``: the callback gets CDR bytes."""
    return node.create_subscription(msg_type, topic, callback, topic_qos(topic), raw=raw)


def stamp_from_ns(nanoseconds: int) -> Time:
    """builtin_interfaces/Time of an integer number of nanoseconds (exact)."""
    return Time(sec=nanoseconds // NANOSECONDS, nanosec=nanoseconds % NANOSECONDS)


def read_joint_state(node: Node, reader: JointStateReader, raw: bytes, topic: str) -> JointStateNumbers | None:
    """The numbers of a raw JointState of ``topic``, or None after a warning naming the topic if it is malformed."""
    try:
        return reader.read(raw)
    except CdrError as exc:
        node.get_logger().warn(f"ignored a malformed {topic} message: {exc}")
        return None


def ns_from_stamp(stamp: Time) -> int:
    """Integer nanoseconds of a builtin_interfaces/Time (exact, for lockstep matching)."""
    return stamp.sec * NANOSECONDS + stamp.nanosec


def recorders_subscribed(node: Node, topics: tuple[str, ...], count: int) -> bool:
    """At least ``count`` nodes named ``recorder`` subscribe to each of ``topics`` (as discovered by ``node``), and
    every discovered subscription is matched by this node's publisher of the topic (graph discovery runs ahead of
    endpoint matching: a reliable message published before the match is never delivered to that reader)."""
    publishers = {publisher.topic_name: publisher for publisher in node.publishers}
    for topic in topics:
        subscriptions = node.get_subscriptions_info_by_topic(topic)
        if sum(info.node_name == "recorder" for info in subscriptions) < count:
            return False
        if topic in publishers and publishers[topic].get_subscription_count() < len(subscriptions):
            return False
    return True


def params_file_lines(node_name: str) -> tuple[str | None, dict[str, int]]:
    """The one --params-file of the command line and the line of each of its parameters (for error messages)."""
    files = [sys.argv[i + 1] for i, arg in enumerate(sys.argv[:-1]) if arg == "--params-file"]
    if len(files) != 1:
        return None, {}
    try:
        return files[0], read_parameters_file(files[0], node_name)[1]
    except ParameterError:  # rclpy reads the file itself; only the line numbers are missing then
        return files[0], {}


def given_parameters(node: Node, schema: Schema) -> tuple[dict[str, Any], Source]:
    """Declare the schema and the by-name entries the overrides give, refuse the others: (given values, source)."""
    descriptor = ParameterDescriptor(dynamic_typing=True)
    # rclpy keeps the params-file entries for this node in _parameter_overrides; unknown ones are ignored otherwise.
    overrides = node._parameter_overrides
    names = [*schema, *(name for name in overrides if name not in schema and schema.base_name(name))]
    for name in names:
        if not node.has_parameter(name):
            node.declare_parameter(name, schema[name].default if name in schema else None, descriptor)
    where = f"node '{node.get_name()}'"
    unknown = sorted(set(overrides) - set(names) - {"use_sim_time"} - set(node._parameters))
    if unknown:
        raise ParameterError(f"{where}: unknown parameter(s) {unknown} in the parameter file")
    file, lines = params_file_lines(node.get_name())
    source = Source(where if file is None else f"{where}: {file}", lines)
    return {name: node.get_parameter(name).value for name in names if name in overrides}, source


def read_parameters(node: Node, schema: Sequence[Parameter]) -> dict[str, Any]:
    """Declare every schema parameter, refuse undeclared overrides, return validated values."""
    schema = Schema(tuple(schema))
    return schema.validate(*given_parameters(node, schema))


REALTIME_PRIORITY_ENV = "MILLBOT_REALTIME_PRIORITY"


def request_realtime_priority() -> None:
    """SCHED_FIFO at priority $MILLBOT_REALTIME_PRIORITY (1–99) for this process, before rclpy starts its DDS
    threads (they inherit it). Unset: nothing; without the privilege (CAP_SYS_NICE): a warning, the run goes on."""
    value = os.environ.get(REALTIME_PRIORITY_ENV, "")
    if not value:
        return
    if not value.isdigit() or not 1 <= int(value) <= 99:
        raise ValueError(f"{REALTIME_PRIORITY_ENV}={value!r}: expected a SCHED_FIFO priority 1-99")
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(int(value)))
    except PermissionError:
        print(
            f"[WARN] {REALTIME_PRIORITY_ENV}={value}: no permission for SCHED_FIFO (needs CAP_SYS_NICE); "
            "running at normal priority",
            file=sys.stderr,
            flush=True,
        )


def run(make_node: Callable[[], Node], until: Callable[[Node], bool] | None = None) -> int:
    """rclpy main: build the node, spin single-threaded until SIGINT/SIGTERM or ``until(node)``, then close.

    A ValueError raised while building the node (bad parameter, bad file) is printed and exits with 2.
    """
    try:
        request_realtime_priority()
    except ValueError as exc:
        print(f"[ERROR] {exc}", file=sys.stderr, flush=True)
        return 2
    rclpy.init(args=sys.argv, signal_handler_options=SignalHandlerOptions.NO)
    stop = []
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, lambda number, _frame: stop.append(number))
    node = None
    try:
        node = make_node()
        executor = SingleThreadedExecutor() if os.environ.get("MILLBOT_EXECUTOR") == "single" else EventsExecutor()
        executor.add_node(node)
        while rclpy.ok() and not stop and not (until is not None and until(node)):
            executor.spin_once(timeout_sec=0.05)
        return int(getattr(node, "exit_code", 0))
    except ValueError as exc:
        print(f"[ERROR] {exc}", file=sys.stderr, flush=True)
        return 2
    except (KeyboardInterrupt, ExternalShutdownException):
        return int(getattr(node, "exit_code", 0)) if node is not None else 0
    finally:
        if node is not None:
            close = getattr(node, "close", None)
            if close is not None:
                close()
            node.destroy_node()
        rclpy.try_shutdown()
