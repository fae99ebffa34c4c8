"""A test process on the millbot graph (run inside a rosproc.RosGraph), printing one JSON object per line.

``listen TOPIC...``: subscribe (with the topic table's QoS) and print {"topic", "type", "text", "children"} per
message ("type": the received message's ROS type name; "text" for std_msgs/String topics; "children": the child
frames of a tf2_msgs/TFMessage); prints {"listening": true} once subscribed.

``bad-chunks``: act as a planner whose /millbot/trajectory chunks skip one (chunk 0, then chunk 2 of a plan of
the 8 robot8 joints in 3 chunks), with a plan_info; prints {"published": 2} and stays until interrupted.

``bad-commands``: act as the controller of a lockstep plant with a short plan. For the state of step 0 it
sends, in this order, a command with one effort too few, one with a NaN, one with an inf and one stamped
for a later step (5 ms), prints every /millbot/plant_status it receives, waits until the status reports
those four rejections, then answers step 0 properly (zero torque), sends that answer a second time (a
duplicate for an old step) and answers every further state until the plant reports ``finished``; with
``--out-of-order-at N`` it answers the previous state once more right after its N-th answer.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from typing import Any

import numpy as np
import rclpy
import yaml
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from trajectory_msgs.msg import JointTrajectory as JointTrajectoryMsg

from millbot_bringup.recorder_node import message_class
from millbot_common.messages import TOPIC_BY_NAME, encode_trajectory
from millbot_common.plan_info import PlanInfo
from millbot_common.ros_support import ns_from_stamp, publisher, stamp_from_ns, subscription
from millbot_dynamics.model import load_robot
from millbot_dynamics.trajectory import JointWaypoints


def emit(**fields) -> None:
    print(json.dumps(fields), flush=True)


def received(topic: str, message: Any) -> None:
    """Print what arrived on ``topic``."""
    package, name = type(message).__module__.split(".")[0], type(message).__name__
    emit(
        topic=topic,
        type=f"{package}/msg/{name}",
        text=getattr(message, "data", None) if name == "String" else None,
        children=[t.child_frame_id for t in message.transforms] if name == "TFMessage" else None,
        stamp_ns=ns_from_stamp(message.transforms[0].header.stamp) if name == "TFMessage" else None,
    )


def listen(node: Node, topics: list[str]) -> None:
    for topic in topics:
        spec = TOPIC_BY_NAME[topic]
        subscription(node, message_class(spec.msgtype), topic, lambda m, t=topic: received(t, m))
    emit(listening=True)
    while rclpy.ok():
        rclpy.spin_once(node, timeout_sec=0.1)


MALFORMED_COMMAND = b"\x00\x01\x00\x00\x07\x00"  # CDR header + 2 bytes (4 on the wire): a JointState stamp needs 8


def bad_commands(node: Node, out_of_order_at: int) -> None:
    states: list[JointState] = []
    statuses: list[dict] = []
    subscription(node, JointState, "/joint_states", states.append)
    subscription(node, String, "/millbot/plant_status", lambda m: statuses.append(yaml.safe_load(m.data)))
    commands = publisher(node, JointState, "/millbot/command")

    def spin_until(condition, timeout: float, what: str) -> None:
        deadline = time.monotonic() + timeout
        while not condition():
            if time.monotonic() > deadline:
                emit(error=f"timeout waiting for {what}", statuses=statuses)
                sys.exit(1)
            rclpy.spin_once(node, timeout_sec=0.05)

    def send(stamp_ns: int, effort: list[float]) -> None:
        command = JointState(name=list(states[0].name), effort=effort)
        command.header.stamp = stamp_from_ns(stamp_ns)
        commands.publish(command)

    spin_until(lambda: states and commands.get_subscription_count() > 0, 60, "the state of step 0")
    n = len(states[0].name)
    commands.publish(MALFORMED_COMMAND)  # not CDR of a JointState: a warning, not a command
    for stamp_ns, effort in (
        (0, [0.0] * (n - 1)),
        (0, [math.nan] + [0.0] * (n - 1)),
        (0, [0.0] * (n - 1) + [math.inf]),
        (5_000_000, [0.0] * n),
    ):
        send(stamp_ns, effort)
    emit(sent_bad=4)
    spin_until(lambda: statuses and statuses[-1].get("rejected_commands") == 4, 10, "the four rejections in the status")
    emit(status=statuses[-1])
    send(0, [0.0] * n)
    spin_until(lambda: ns_from_stamp(states[-1].header.stamp) > 0, 10, "the state of step 1")
    send(0, [0.0] * n)  # the same answer again: for a step that is over
    answered = [0]
    while statuses[-1].get("state") != "finished":
        stamp = ns_from_stamp(states[-1].header.stamp)
        if stamp > answered[-1]:
            send(stamp, [0.0] * n)
            answered.append(stamp)
            if len(answered) == out_of_order_at:
                send(answered[-2], [0.0] * n)  # an answer to the previous state, after the newer one
        spin_until(
            lambda: statuses[-1].get("state") == "finished" or ns_from_stamp(states[-1].header.stamp) > answered[-1],
            10,
            f"the state after {answered[-1]} ns",
        )

    def distinct_states() -> int:
        return len({ns_from_stamp(s.header.stamp) for s in states})

    # the executor takes one message per subscription at a time: states still queued behind the finished status
    spin_until(lambda: distinct_states() >= statuses[-1]["step"] + 1, 10, "the last states")
    emit(final=statuses[-1], answered=len(answered), states=distinct_states())


def bad_chunks(node: Node) -> None:
    robot = load_robot("robot8")
    t = np.arange(9) * 1e-3
    q = np.tile(robot.home, (9, 1))
    plan = JointWaypoints(robot.joint_names, t, q, np.zeros_like(q), np.zeros_like(q))
    info = PlanInfo(
        robot="robot8",
        joint_names=robot.joint_names,
        duration=float(t[-1]),
        control_rate=1000.0,
        plan_rate=1000.0,
        spindle_rpm=0.0,
        feed_speed_mm_s=0.0,
        spindle_law=((0.0, 0.0, 0.0),),
        cutting_intervals=(),
        feed_mm_s=(),
        tool_spin="tangent",
        feed_heading=((0.0, 0.0),),
        toolpath="ros_probe",
        samples=9,
        chunk_waypoints=4,
        trajectory_chunks=3,
        max_condition_number=1.0,
    )
    publisher(node, String, "/millbot/plan_info").publish(String(data=info.to_yaml()))
    chunk_publisher = publisher(node, JointTrajectoryMsg, "/millbot/trajectory")
    chunks = plan.chunks(4)
    for chunk in (chunks[0], chunks[2]):
        chunk_publisher.publish(encode_trajectory(chunk.joint_names, chunk.t, chunk.q, chunk.qd, chunk.qdd))
    emit(published=2)
    while True:
        rclpy.spin_once(node, timeout_sec=0.1)


def main() -> None:
    parser = argparse.ArgumentParser()
    sub = parser.add_subparsers(dest="mode", required=True)
    sub.add_parser("listen").add_argument("topics", nargs="+")
    sub.add_parser("bad-chunks")
    sub.add_parser("bad-commands").add_argument(
        "--out-of-order-at", type=int, default=0, help="after the N-th answer, answer the previous state again"
    )
    args = parser.parse_args()
    rclpy.init()
    node = rclpy.create_node("ros_probe")
    try:
        if args.mode == "listen":
            listen(node, args.topics)
        elif args.mode == "bad-chunks":
            bad_chunks(node)
        else:
            bad_commands(node, args.out_of_order_at)
    except KeyboardInterrupt:
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()
