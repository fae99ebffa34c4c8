"""Node `planner` (ros2 run millbot_planner planner --ros-args --params-file …): plans once, publishes latched.

Publishes /millbot/plan_info (YAML: ``trajectory_chunks`` says how many chunks there are) and the workpiece on
/millbot/scene (visualization_msgs/MarkerArray, scene.py) at once, then the joint trajectory's waypoints (sampled at
``plan_rate``) on /millbot/trajectory in chunks of ``chunk_waypoints`` (trajectory_msgs/JointTrajectory: positions,
velocities, accelerations, time_from_start; consecutive chunks share their boundary waypoint) with the planned tool
poses in the jig frame on /millbot/tool_path (nav_msgs/Path, the same chunks), chunk by chunk ahead of the plant:
a chunk goes out once the plant's time (``t`` on /millbot/plant_status, every 0.25 sim s) is within ``plan_lead_s``
of its first waypoint (those within it of t = 0 at once; the rest when the plant reports its end; 0: all at once),
so the subscribers never take the whole plan in one burst (a plant killed without reporting its end leaves the
chunks after its last report unpublished). A chunk must be made and sent within the lead: about 8 µs a waypoint
here (5000: 38 ms; the whole pocket, 411,267 waypoints, planned in 3.2 s on 2026-12-21). All reliable + transient
local (the chunked topics keep PLAN_DEPTH messages), so late joiners get every chunk published so far. The plan is
made twice a chunk at a time (``planning.plan_stream``): a first pass for plan_info, then each chunk again as it is
published, serialized from its arrays (millbot_common.messages) as bytes and dropped: the node holds no plan arrays
but one chunk, while its DDS history grows to every message published (1.4 MB a chunk of 5000 waypoints on 8
joints; 126 MB for the whole seed-000 pocket).
A planning failure (unreachable point, singularity, joint limit, branch jump, bad file or parameter) is logged
with the path point or parameter it concerns and the node exits with code 2 without publishing anything.
"""

from __future__ import annotations

import math

import yaml
from nav_msgs.msg import Path
from rclpy.node import Node
from scipy.spatial.transform import Rotation
from std_msgs.msg import String
from trajectory_msgs.msg import JointTrajectory
from visualization_msgs.msg import MarkerArray

from millbot_common.messages import PLAN_DEPTH, PLANT_END_STATES, Topic, encode_path, encode_trajectory, seconds_to_ns
from millbot_common.ros_support import publisher, read_parameters, run, subscription
from millbot_dynamics.model import load_robot

from .planner_config import PLANNER_SCHEMA
from .planning import PlanChunk, plan_stream


def chunk_trajectory_message(chunk: PlanChunk) -> bytes:
    """A serialized trajectory_msgs/JointTrajectory of a plan chunk's joint motion."""
    waypoints = chunk.trajectory
    return encode_trajectory(
        waypoints.joint_names, waypoints.t, waypoints.q, waypoints.qd, waypoints.qdd, frame_id="base"
    )


def chunk_tool_path_message(chunk: PlanChunk) -> bytes:
    """A serialized nav_msgs/Path of a plan chunk's tool poses in the jig frame, stamped with the planned time."""
    plan = chunk.plan
    quaternions = Rotation.from_matrix(plan.rotation).as_quat()  # (x, y, z, w)
    return encode_path(seconds_to_ns(plan.t), plan.position, quaternions, "jig")


class PlannerNode(Node):
    """Plans from its parameters, latches plan_info and the scene, then the plan's chunks ahead of the plant."""

    def __init__(self) -> None:
        super().__init__("planner")
        values = read_parameters(self, PLANNER_SCHEMA)
        self.planned = plan_stream(load_robot(values["robot"]), values)
        chunks = self.planned.info.trajectory_chunks
        if chunks > PLAN_DEPTH:
            raise ValueError(
                f"parameter 'chunk_waypoints' ({values['chunk_waypoints']}) splits the plan into {chunks} "
                f"chunks, more than the {PLAN_DEPTH} a late joiner can get: raise it"
            )
        self.lead = values["plan_lead_s"] if values["plan_lead_s"] > 0 else math.inf
        self.starts = self.planned.chunk_times[:, 0]
        publisher(self, String, Topic.PLAN_INFO).publish(String(data=self.planned.info.to_yaml()))
        publisher(self, MarkerArray, Topic.SCENE).publish(self.planned.workpiece.message())
        self.trajectory = publisher(self, JointTrajectory, Topic.TRAJECTORY)
        self.tool_path = publisher(self, Path, Topic.TOOL_PATH)
        self.published, self.status = 0, None
        self.publish_until(0.0)
        if self.published < chunks:
            self.status = subscription(self, String, Topic.PLANT_STATUS, self.on_plant_status)
        rest = f", the rest {self.lead:g} s ahead of the plant" if self.published < chunks else ""
        self.get_logger().info(
            f"planned {self.planned.info.samples} waypoints at {values['plan_rate']:g} Hz in {chunks} chunks, "
            f"{self.planned.info.duration:.3f} s, max condition {self.planned.info.max_condition_number:.1f}; "
            f"{self.published} chunk(s) published{rest}"
        )

    def publish_until(self, now: float) -> None:
        """Publish the chunks not yet published whose first waypoint is at most plan_lead_s after sim time ``now``,
        each made again (plan_stream kept where it starts), serialized and dropped."""
        while self.published < len(self.starts) and self.starts[self.published] <= now + self.lead:
            chunk = self.planned.chunk(self.published)
            self.trajectory.publish(chunk_trajectory_message(chunk))
            self.tool_path.publish(chunk_tool_path_message(chunk))
            self.published += 1
        if self.published == len(self.starts) and self.status is not None:  # the whole plan is out
            self.destroy_subscription(self.status)
            self.status = None

    def on_plant_status(self, message: String) -> None:
        """The plant's progress (t, sim s) paces the chunks; at its end (finished, fault, stopped) the rest follow."""
        status = yaml.safe_load(message.data)
        if not isinstance(status, dict):
            return
        if status.get("state") in PLANT_END_STATES:
            self.publish_until(math.inf)
        elif isinstance(status.get("t"), (int, float)):
            self.publish_until(float(status["t"]))


def main() -> None:
    """Entry point of `ros2 run millbot_planner planner`."""
    raise SystemExit(run(PlannerNode))
