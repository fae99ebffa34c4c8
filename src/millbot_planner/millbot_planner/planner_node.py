"""Node `planner` (ros2 run millbot_planner planner --ros-args --params-file …): plans once, publishes latched.

Publishes the whole joint trajectory on /millbot/trajectory (trajectory_msgs/JointTrajectory: positions,
velocities, accelerations, time_from_start), the planned tool poses in the jig frame on /millbot/tool_path
(nav_msgs/Path) and /millbot/plan_info (YAML), all reliable + transient local so late joiners get them.
A planning failure (unreachable point, singularity, joint limit, branch jump, bad file) is logged with the
path point it concerns and the node exits with code 2 without publishing anything.
"""
from __future__ import annotations

import numpy as np
import yaml
from builtin_interfaces.msg import Duration
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Path
from rclpy.node import Node
from scipy.spatial.transform import Rotation
from std_msgs.msg import String
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from millbot_dynamics.model import load_robot
from millbot_dynamics.ros_support import LATCHED_QOS, read_parameters, run, stamp_from_ns

from .planner_config import PLANNER_SCHEMA, PlannedRun, plan_run


def trajectory_message(planned: PlannedRun) -> JointTrajectory:
    """trajectory_msgs/JointTrajectory of the planned joint motion."""
    trajectory = planned.trajectory
    message = JointTrajectory(joint_names=list(trajectory.joint_names))
    message.header.frame_id = "base"
    for k, t in enumerate(trajectory.t):
        ns = int(round(t * 1e9))
        point = JointTrajectoryPoint(positions=trajectory.q[k].tolist(), velocities=trajectory.qd[k].tolist(),
                                     accelerations=trajectory.qdd[k].tolist())
        point.time_from_start = Duration(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)
        message.points.append(point)
    return message


def tool_path_message(planned: PlannedRun) -> Path:
    """nav_msgs/Path of the planned tool poses in the jig frame, stamped with the planned time."""
    plan = planned.plan
    message = Path()
    message.header.frame_id = "jig"
    quaternions = Rotation.from_matrix(plan.rotation).as_quat()  # (x, y, z, w)
    for k, t in enumerate(plan.t):
        pose = PoseStamped()
        pose.header.frame_id, pose.header.stamp = "jig", stamp_from_ns(int(round(t * 1e9)))
        pose.pose.position.x, pose.pose.position.y, pose.pose.position.z = plan.position[k].tolist()
        pose.pose.orientation.x, pose.pose.orientation.y, pose.pose.orientation.z, pose.pose.orientation.w = quaternions[k].tolist()
        message.poses.append(pose)
    return message


class PlannerNode(Node):
    """Plans from its parameters and latches the result."""

    def __init__(self) -> None:
        super().__init__("planner")
        values = read_parameters(self, PLANNER_SCHEMA)
        planned = plan_run(load_robot(values["robot"]), values)
        self.create_publisher(JointTrajectory, "/millbot/trajectory", LATCHED_QOS).publish(trajectory_message(planned))
        self.create_publisher(Path, "/millbot/tool_path", LATCHED_QOS).publish(tool_path_message(planned))
        self.create_publisher(String, "/millbot/plan_info", LATCHED_QOS).publish(String(data=yaml.safe_dump(planned.info)))
        self.get_logger().info(f"planned {planned.info['samples']} samples, {planned.info['duration']:.3f} s, "
                               f"max condition {np.max(planned.condition):.1f}")


def main() -> None:
    """Entry point of `ros2 run millbot_planner planner`."""
    raise SystemExit(run(PlannerNode))
