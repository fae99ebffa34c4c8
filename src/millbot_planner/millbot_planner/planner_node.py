"""Node `planner` (ros2 run millbot_planner planner --ros-args --params-file …): plans once, publishes latched.

Publishes the joint trajectory's waypoints (sampled at ``plan_rate``) on /millbot/trajectory in chunks of
``chunk_waypoints`` (trajectory_msgs/JointTrajectory: positions, velocities, accelerations, time_from_start;
consecutive chunks share their boundary waypoint), the planned tool poses in the jig frame on /millbot/tool_path
(nav_msgs/Path, the same chunks), the workpiece on /millbot/scene (visualization_msgs/MarkerArray, scene.py) and
/millbot/plan_info (YAML: ``trajectory_chunks`` says how many chunks
there are). All reliable + transient local (the chunked topics keep PLAN_DEPTH messages), so late joiners get
every chunk. The plan is made twice a chunk at a time (``planning.plan_stream``): a first pass for plan_info, then
each chunk again as it is published, serialized from its arrays (millbot_common.messages) as bytes and dropped, so
the node holds its DDS history and one chunk, never the whole plan's arrays.
A planning failure (unreachable point, singularity, joint limit, branch jump, bad file or parameter) is logged
with the path point or parameter it concerns and the node exits with code 2 without publishing anything.
"""

from __future__ import annotations

from nav_msgs.msg import Path
from rclpy.node import Node
from scipy.spatial.transform import Rotation
from std_msgs.msg import String
from trajectory_msgs.msg import JointTrajectory
from visualization_msgs.msg import MarkerArray

from millbot_common.messages import PLAN_DEPTH, Topic, encode_path, encode_trajectory, seconds_to_ns
from millbot_common.ros_support import publisher, read_parameters, run
from millbot_dynamics.model import load_robot

from .planner_config import PLANNER_SCHEMA
from .planning import PlanChunk, plan_stream


def trajectory_message(chunk: PlanChunk) -> bytes:
    """A serialized trajectory_msgs/JointTrajectory of a plan chunk's joint motion."""
    waypoints = chunk.trajectory
    return encode_trajectory(
        waypoints.joint_names, waypoints.t, waypoints.q, waypoints.qd, waypoints.qdd, frame_id="base"
    )


def tool_path_message(chunk: PlanChunk) -> bytes:
    """A serialized nav_msgs/Path of a plan chunk's tool poses in the jig frame, stamped with the planned time."""
    plan = chunk.plan
    quaternions = Rotation.from_matrix(plan.rotation).as_quat()  # (x, y, z, w)
    return encode_path(seconds_to_ns(plan.t), plan.position, quaternions, "jig")


class PlannerNode(Node):
    """Plans from its parameters and latches the result."""

    def __init__(self) -> None:
        super().__init__("planner")
        values = read_parameters(self, PLANNER_SCHEMA)
        planned = plan_stream(load_robot(values["robot"]), values)
        chunks = planned.info.trajectory_chunks
        if chunks > PLAN_DEPTH:
            raise ValueError(
                f"parameter 'chunk_waypoints' ({values['chunk_waypoints']}) splits the plan into {chunks} "
                f"chunks, more than the {PLAN_DEPTH} a late joiner can get: raise it"
            )
        publisher(self, String, Topic.PLAN_INFO).publish(String(data=planned.info.to_yaml()))
        publisher(self, MarkerArray, Topic.SCENE).publish(planned.workpiece.message())
        trajectory = publisher(self, JointTrajectory, Topic.TRAJECTORY)
        tool_path = publisher(self, Path, Topic.TOOL_PATH)
        for index in range(chunks):  # each chunk made again (plan_stream kept where it starts) and dropped
            chunk = planned.chunk(index)
            trajectory.publish(trajectory_message(chunk))
            tool_path.publish(tool_path_message(chunk))
        self.get_logger().info(
            f"planned {planned.info.samples} waypoints at {values['plan_rate']:g} Hz in {chunks} "
            f"chunks, {planned.info.duration:.3f} s, max condition {planned.info.max_condition_number:.1f}"
        )


def main() -> None:
    """Entry point of `ros2 run millbot_planner planner`."""
    raise SystemExit(run(PlannerNode))
