"""Node `planner` (ros2 run millbot_planner planner --ros-args --params-file …): plans once, publishes latched.

Publishes the joint trajectory's waypoints (sampled at ``plan_rate``) on /millbot/trajectory in chunks of
``chunk_waypoints`` (trajectory_msgs/JointTrajectory: positions, velocities, accelerations, time_from_start;
consecutive chunks share their boundary waypoint), the planned tool poses in the jig frame on /millbot/tool_path
(nav_msgs/Path, the same chunks), the workpiece on /millbot/scene (visualization_msgs/MarkerArray, scene.py) and
/millbot/plan_info (YAML: ``trajectory_chunks`` says how many chunks
there are). All reliable + transient local (the chunked topics keep PLAN_DEPTH messages), so late joiners get
every chunk. The messages are serialized from the arrays (millbot_common.messages) and published as bytes, one
chunk at a time (the node never holds a second copy of the plan's messages beside its DDS history).
A planning failure (unreachable point, singularity, joint limit, branch jump, bad file or parameter) is logged
with the path point or parameter it concerns and the node exits with code 2 without publishing anything.
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
from nav_msgs.msg import Path
from rclpy.node import Node
from scipy.spatial.transform import Rotation
from std_msgs.msg import String
from trajectory_msgs.msg import JointTrajectory
from visualization_msgs.msg import MarkerArray

from millbot_common.messages import PLAN_DEPTH, Topic, chunk_bounds, encode_path, encode_trajectory, seconds_to_ns
from millbot_common.ros_support import publisher, read_parameters, run
from millbot_dynamics.model import load_robot

from .planner_config import PLANNER_SCHEMA
from .planning import PlannedRun, plan_run


def trajectory_messages(planned: PlannedRun, waypoints: int) -> Iterator[bytes]:
    """Serialized trajectory_msgs/JointTrajectory chunks of the planned joint motion, one at a time."""
    for chunk in planned.trajectory.chunks(waypoints):
        yield encode_trajectory(chunk.joint_names, chunk.t, chunk.q, chunk.qd, chunk.qdd, frame_id="base")


def tool_path_messages(planned: PlannedRun, waypoints: int) -> Iterator[bytes]:
    """Serialized nav_msgs/Path chunks of the planned tool poses in the jig frame, stamped with the planned time, one
    at a time."""
    plan = planned.plan
    stamps = seconds_to_ns(plan.t)
    for a, b in chunk_bounds(len(plan.t), waypoints):
        quaternions = Rotation.from_matrix(plan.rotation[a:b]).as_quat()  # (x, y, z, w)
        yield encode_path(stamps[a:b], plan.position[a:b], quaternions, "jig")


class PlannerNode(Node):
    """Plans from its parameters and latches the result."""

    def __init__(self) -> None:
        super().__init__("planner")
        values = read_parameters(self, PLANNER_SCHEMA)
        planned = plan_run(load_robot(values["robot"]), values)
        chunks = planned.info.trajectory_chunks
        if chunks > PLAN_DEPTH:
            raise ValueError(
                f"parameter 'chunk_waypoints' ({values['chunk_waypoints']}) splits the plan into {chunks} "
                f"chunks, more than the {PLAN_DEPTH} a late joiner can get: raise it"
            )
        publisher(self, String, Topic.PLAN_INFO).publish(String(data=planned.info.to_yaml()))
        trajectory = publisher(self, JointTrajectory, Topic.TRAJECTORY)
        for message in trajectory_messages(planned, values["chunk_waypoints"]):
            trajectory.publish(message)
        publisher(self, MarkerArray, Topic.SCENE).publish(planned.workpiece.message())
        tool_path = publisher(self, Path, Topic.TOOL_PATH)
        for message in tool_path_messages(planned, values["chunk_waypoints"]):
            tool_path.publish(message)
        self.get_logger().info(
            f"planned {planned.info.samples} waypoints at {values['plan_rate']:g} Hz in {chunks} "
            f"chunks, {planned.info.duration:.3f} s, max condition {np.max(planned.condition):.1f}"
        )


def main() -> None:
    """Entry point of `ros2 run millbot_planner planner`."""
    raise SystemExit(run(PlannerNode))
