"""A stand-in for planner + plant + controller that publishes known messages on every millbot topic.

Run as a process (``python bringup_fake_graph.py --steps N --subscribers K --finish-file F``): waits until
K subscribers match every topic, publishes the latched plan topics and a ``running`` status, then N
steps of the stamped streams (values from ``expected``), prints "published N steps", and publishes
``state: finished`` once the file F exists. The test compares the recorded bags with ``expected``.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

JOINTS = ("joint_1", "joint_2", "joint_3")
DT = 1e-3
LAW = "fuzzy"


def expected(steps: int) -> dict[str, np.ndarray]:
    """The numbers the fake graph publishes at steps k = 0..steps-1."""
    k = np.arange(steps, dtype=float)[:, None]
    j = np.arange(len(JOINTS), dtype=float)[None, :]
    block = np.arange(9 * len(JOINTS), dtype=float).reshape(1, 9, -1) + 0.5 * k[:, :, None]
    return {
        "t": k[:, 0] * DT,
        "q": 0.1 * j + 0.001 * k,
        "qd": j + k,
        "effort": k * j,
        "q_d": 0.1 * j + 0.001 * k - 1e-4,
        "qd_d": j - k,
        "tau": 2.0 * k * j,
        "block": block,
        "wrench": k * np.array([1.0, 2.0, 3.0, 0.1, 0.2, 0.3]),
        "generalized_force": 3.0 * k * j,
    }


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--steps", type=int, required=True)
    parser.add_argument("--subscribers", type=int, default=1)
    parser.add_argument("--finish-file", type=Path, required=True)
    args = parser.parse_args()

    import rclpy
    from builtin_interfaces.msg import Duration, Time
    from geometry_msgs.msg import PoseStamped, TransformStamped, WrenchStamped
    from nav_msgs.msg import Path as PathMsg
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray, MultiArrayDimension, String
    from tf2_msgs.msg import TFMessage
    from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint
    from visualization_msgs.msg import Marker, MarkerArray

    from millbot_common.ros_support import publisher

    rclpy.init()
    node = rclpy.create_node("fake_graph")
    topics = {
        "/clock": Clock,
        "/joint_states": JointState,
        "/millbot/command": JointState,
        "/millbot/controller_state": Float64MultiArray,
        "/millbot/cutting_wrench": WrenchStamped,
        "/millbot/generalized_force": Float64MultiArray,
        "/millbot/trajectory": JointTrajectory,
        "/millbot/tool_path": PathMsg,
        "/millbot/plan_info": String,
        "/millbot/plant_status": String,
        "/robot_description": String,
        "/tf_static": TFMessage,
        "/millbot/scene": MarkerArray,
    }
    pub = {name: publisher(node, cls, name) for name, cls in topics.items()}  # the topic table's QoS
    deadline = time.monotonic() + 30.0
    while any(p.get_subscription_count() < args.subscribers for p in pub.values()):
        if time.monotonic() > deadline:
            raise SystemExit("subscribers did not appear")
        rclpy.spin_once(node, timeout_sec=0.05)
    values = expected(args.steps)
    n = len(JOINTS)

    def stamp(k: int) -> Time:
        ns = k * 1_000_000
        return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)

    def array(t: float, row: np.ndarray, rows: int) -> Float64MultiArray:
        msg = Float64MultiArray()
        msg.layout.dim = [
            MultiArrayDimension(label="rows", size=rows, stride=rows * n),
            MultiArrayDimension(label="joints", size=n, stride=n),
        ]
        msg.layout.data_offset = 1
        msg.data = [float(t)] + row.ravel().tolist()
        return msg

    plan = JointTrajectory(
        joint_names=list(JOINTS),
        points=[
            JointTrajectoryPoint(
                positions=values["q_d"][k].tolist(),
                velocities=values["qd_d"][k].tolist(),
                accelerations=[0.0] * n,
                time_from_start=Duration(sec=0, nanosec=k * 1_000_000),
            )
            for k in range(args.steps)
        ],
    )
    path = PathMsg()
    path.header.frame_id = "jig"
    for k in range(3):
        pose = PoseStamped()
        pose.header.frame_id, pose.header.stamp = "jig", stamp(k)
        pose.pose.position.x, pose.pose.orientation.w = float(k), 1.0
        path.poses.append(pose)
    pub["/millbot/trajectory"].publish(plan)
    pub["/millbot/tool_path"].publish(path)
    pub["/millbot/plan_info"].publish(String(data="robot: fake\nduration: 1.0\n"))
    pub["/robot_description"].publish(String(data="<robot name='fake'/>"))
    fixed = TransformStamped(child_frame_id="tool")
    fixed.header.frame_id = "base_link"
    pub["/tf_static"].publish(TFMessage(transforms=[fixed]))
    pub["/millbot/scene"].publish(MarkerArray(markers=[Marker(ns="workpiece", type=Marker.TRIANGLE_LIST)]))
    pub["/millbot/plant_status"].publish(String(data="state: running\nstep: 0\nmessage: ''\n"))
    for k in range(args.steps):
        t = float(values["t"][k])
        pub["/clock"].publish(Clock(clock=stamp(k)))
        state = JointState(
            name=list(JOINTS),
            position=values["q"][k].tolist(),
            velocity=values["qd"][k].tolist(),
            effort=values["effort"][k].tolist(),
        )
        state.header.stamp = stamp(k)
        pub["/joint_states"].publish(state)
        command = JointState(
            name=list(JOINTS),
            position=values["q_d"][k].tolist(),
            velocity=values["qd_d"][k].tolist(),
            effort=values["tau"][k].tolist(),
        )
        command.header.stamp, command.header.frame_id = stamp(k), LAW
        pub["/millbot/command"].publish(command)
        pub["/millbot/controller_state"].publish(array(t, values["block"][k], 9))
        wrench = WrenchStamped()
        wrench.header.stamp, wrench.header.frame_id = stamp(k), "tool"
        w = values["wrench"][k]
        (
            wrench.wrench.force.x,
            wrench.wrench.force.y,
            wrench.wrench.force.z,
            wrench.wrench.torque.x,
            wrench.wrench.torque.y,
            wrench.wrench.torque.z,
        ) = w.tolist()
        pub["/millbot/cutting_wrench"].publish(wrench)
        pub["/millbot/generalized_force"].publish(array(t, values["generalized_force"][k], 1))
    print(f"published {args.steps} steps", flush=True)
    while not args.finish_file.exists():
        rclpy.spin_once(node, timeout_sec=0.05)
    pub["/millbot/plant_status"].publish(String(data=f"state: finished\nstep: {args.steps - 1}\nmessage: done\n"))
    print("published finished", flush=True)
    end = time.monotonic() + 3.0
    while time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.05)
    node.destroy_node()
    rclpy.try_shutdown()


if __name__ == "__main__":
    main()
