"""Node `controller` (ros2 run millbot_fuzzy_ctrl controller --ros-args --params-file config/controllers/X.yaml).

Thin shell around ControllerRun. The plan arrives in chunks on /millbot/trajectory (transient local, in order, ahead
of the plant: the planner's plan_lead_s; re-assembled by StreamedTrajectory, which drops the waypoints the states
have passed: a chunk out of order or after a gap ends the node with exit code 1, naming it; so do a state before the
waypoints kept and an invalid /millbot/plan_info, naming the key). For every new /joint_states message it samples
the plan at the state's stamp (quintic Hermite between waypoints), computes τ and publishes /millbot/command (stamp =
the state's stamp, effort = τ) and /millbot/controller_state (layout in docs/ARCHITECTURE.md), and every ``tf_rate``
of simulation time /millbot/tool_error (p − p_d in the jig frame). A repeated stamp is
answered with the cached command (the law is not stepped twice); a state beyond the waypoints received so far waits
for the chunk that covers it. ``controller.*`` parameters can be changed at run time through the standard parameter
services: the new set is validated as a whole and the law switches bumplessly at the next
step (laws.BumplessSwitch); a rejected change leaves the running law untouched and says why. If no state
arrives for ``state_timeout`` s while the plant has not finished, the node logs it and exits cleanly (code 0).
With ``wait_for_recorders`` = N > 0 the first state is answered only once N nodes named ``recorder``
subscribe to /millbot/command, /millbot/controller_state and /millbot/tool_error (the plant re-sends it
meanwhile; see plant_node).
"""

from __future__ import annotations

import time
from pathlib import Path

import yaml
from geometry_msgs.msg import Vector3Stamped
from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult
from rclpy.node import Node
from sensor_msgs.msg import JointState as JointStateMsg
from std_msgs.msg import Float64MultiArray, String
from trajectory_msgs.msg import JointTrajectory as JointTrajectoryMsg

from millbot_common.cdr import CdrError
from millbot_common.messages import PLANT_END_STATES, ControllerStepMessages, JointStateReader, Topic
from millbot_common.parameters import Parameter, ParameterError, non_negative, positive
from millbot_common.plan_info import PlanInfo
from millbot_common.ros_support import (
    WAIT_FOR_RECORDERS,
    params_file_lines,
    publisher,
    read_joint_state,
    read_parameters,
    recorders_subscribed,
    run,
    subscription,
)
from millbot_common.sampling import TF_RATE_DESCRIPTION
from millbot_dynamics.model import load_robot
from millbot_dynamics.plant_config import CUTTING_SCHEMA
from millbot_dynamics.trajectory import JointWaypoints, StreamedTrajectory, TrajectoryChunkError

from .controller_run import ControllerRun
from .parameters import PARAMETER_SCHEMA, parse_parameters

NODE_SCHEMA = (
    (
        Parameter("robot", "robot8", "robot description: robot6, robot8 or a YAML path"),
        Parameter("state_timeout", 5.0, "s without a state (plant not finished) before the node exits", positive),
        Parameter("tf_rate", 50.0, TF_RATE_DESCRIPTION, non_negative),
    )
    + (WAIT_FOR_RECORDERS,)
    + CUTTING_SCHEMA
)
COMMAND_TOPICS = (Topic.COMMAND, Topic.CONTROLLER_STATE, Topic.TOOL_ERROR)  # what recorders must subscribe first


class ControllerNode(Node):
    """The controller's ROS adapter (see module docstring)."""

    def __init__(self) -> None:
        super().__init__("controller")
        # unset (None) unless the params file sets them; defaults live in the schema. The file's by-name entries
        # (controller.kp.joint_1) are declared as they are, for the schema to judge their joint names.
        self.controller_names: list[str] = []
        self.declare_controller([*PARAMETER_SCHEMA, *filter(PARAMETER_SCHEMA.base_name, self._parameter_overrides)])
        self.values = read_parameters(self, NODE_SCHEMA)
        self.robot = load_robot(self.values["robot"])
        self.declare_controller(PARAMETER_SCHEMA.joint_entries(self.robot.joint_names))  # settable by joint name
        file, lines = params_file_lines(self.get_name())
        try:
            self.config = parse_parameters(
                self.controller_parameters(),
                joint_names=self.robot.joint_names,
                source=file,
                lines=lines,
                base_dir=Path(file).parent if file else None,
            )
        except ParameterError as exc:
            raise ParameterError(f"node '{self.get_name()}': {exc}") from exc
        self.exit_code, self.finished = 0, False
        self.run: ControllerRun | None = None
        self.trajectory = StreamedTrajectory(self.robot.joint_names)
        self.waiting_state: bytes | None = None  # a state beyond the waypoints received so far
        self.state_reader = JointStateReader()
        self.plan_info: PlanInfo | None = None
        self.pending_config = None
        self.last_stamp: int | None = None
        self.cached: tuple[bytes, bytes] | None = None  # the serialized answer to the last state
        self.last_state_time: float | None = None
        self.plant_finished = False
        self.recorders_ready = self.values["wait_for_recorders"] == 0
        self.step_messages = ControllerStepMessages(self.robot.joint_names)  # serialized per step, published as bytes
        self.pub_command = publisher(self, JointStateMsg, Topic.COMMAND)
        self.pub_state = publisher(self, Float64MultiArray, Topic.CONTROLLER_STATE)
        self.pub_tool_error = publisher(self, Vector3Stamped, Topic.TOOL_ERROR)
        subscription(self, JointTrajectoryMsg, Topic.TRAJECTORY, self.on_trajectory, raw=True)
        subscription(self, String, Topic.PLAN_INFO, self.on_plan_info)
        subscription(self, String, Topic.PLANT_STATUS, self.on_plant_status)
        subscription(self, JointStateMsg, Topic.JOINT_STATES, self.on_state, raw=True)
        self.add_on_set_parameters_callback(self.on_set_parameters)
        self.create_timer(0.2, self.on_watchdog)
        self.get_logger().info(f"law {self.config.kind} on {self.values['robot']} ({self.robot.n_joints} joints)")

    def declare_controller(self, names: list[str]) -> None:
        """Declare the controller.* parameters ``names`` not declared yet, without a value (dynamic type)."""
        descriptor = ParameterDescriptor(dynamic_typing=True)
        for name in names:
            if not self.has_parameter(name):
                self.declare_parameter(name, None, descriptor)
                self.controller_names.append(name)

    def controller_parameters(self, changes: dict | None = None) -> dict:
        flat = {name: self.get_parameter(name).value for name in self.controller_names}
        return (
            PARAMETER_SCHEMA.used({**flat, **(changes or {})})
            if changes
            else {k: v for k, v in flat.items() if v is not None}
        )

    # --- plan -------------------------------------------------------------------------------------------
    def on_trajectory(self, raw: bytes) -> None:
        try:
            self.trajectory.append(JointWaypoints.from_message(raw))
        except (CdrError, ValueError) as exc:  # TrajectoryChunkError is a ValueError
            self.stop_on_error(f"/millbot/trajectory: {exc}")
            return
        self.try_start()
        if self.waiting_state is not None and self.trajectory.covers(
            self.state_reader.read(self.waiting_state).stamp_ns / 1e9
        ):
            state, self.waiting_state = self.waiting_state, None
            self.on_state(state)

    def on_plan_info(self, message: String) -> None:
        try:
            self.plan_info = PlanInfo.from_yaml(message.data)
        except ValueError as exc:  # names the key and /millbot/plan_info
            self.stop_on_error(str(exc))
            return
        self.try_start()

    def stop_on_error(self, message: str) -> None:
        """Log a plan error and end the node with exit code 1."""
        self.get_logger().error(f"{message}; exiting")
        self.exit_code, self.finished = 1, True

    def on_plant_status(self, message: String) -> None:
        status = yaml.safe_load(message.data)
        self.plant_finished = isinstance(status, dict) and status.get("state") in PLANT_END_STATES

    def try_start(self) -> None:
        if self.run is None and self.trajectory.chunk_count and self.plan_info is not None:
            self.run = ControllerRun(self.robot, self.config, self.trajectory, self.values, self.plan_info)

    # --- control ----------------------------------------------------------------------------------------
    def on_state(self, raw: bytes) -> None:
        if self.run is None:
            return
        self.last_state_time = time.monotonic()
        state = read_joint_state(self, self.state_reader, raw, Topic.JOINT_STATES)
        if state is None:
            return
        stamp = state.stamp_ns
        if stamp == self.last_stamp and self.cached is not None:
            self.pub_command.publish(self.cached[0])
            self.pub_state.publish(self.cached[1])
            return
        if not self.trajectory.covers(stamp / 1e9):
            self.waiting_state = raw  # answered when the chunk that covers it arrives
            return
        if not self.recorders_ready:
            if not recorders_subscribed(self, COMMAND_TOPICS, self.values["wait_for_recorders"]):
                return  # not answered yet: the plant re-sends the state of step 0
            self.recorders_ready = True
            self.get_logger().info(f"{self.values['wait_for_recorders']} recorder(s) subscribed: answering the states")
        q, qd = state.position, state.velocity
        if q.shape != (self.robot.n_joints,) or qd.shape != q.shape:
            self.get_logger().warn(f"ignored a state with {q.size} positions (expected {self.robot.n_joints})")
            return
        if self.pending_config is not None:
            self.run.switch_law(self.pending_config, q, qd)
            self.get_logger().info(f"switched to law {self.pending_config.kind} at t = {stamp / 1e9:.6f} s")
            self.pending_config = None
        try:
            tau, q_d, qd_d, block = self.run.compute(stamp / 1e9, q, qd)
        except TrajectoryChunkError as exc:  # a state before the waypoints kept (StreamedTrajectory)
            self.stop_on_error(f"/joint_states: {exc}")
            return
        command, state = self.step_messages.encode(stamp, self.run.config.kind, q_d, qd_d, tau, block)
        self.last_stamp, self.cached = stamp, (command, state)
        self.pub_command.publish(command)
        self.pub_state.publish(state)
        error = self.run.tool_error(stamp, q, q_d)
        if error is not None:
            self.pub_tool_error.publish(self.step_messages.encode_tool_error(stamp, error))

    def on_set_parameters(self, parameters) -> SetParametersResult:
        changes = {p.name: p.value for p in parameters if p.name.startswith("controller.")}
        if not changes:
            return SetParametersResult(successful=True)
        try:
            config = parse_parameters(
                self.controller_parameters(changes), joint_names=self.robot.joint_names, source="parameter change"
            )
        except (ParameterError, ValueError) as exc:
            self.get_logger().warn(f"rejected parameter change, law unchanged: {exc}")
            return SetParametersResult(successful=False, reason=str(exc))
        self.pending_config = config
        self.get_logger().info(f"law {config.kind} accepted; it takes over at the next step (bumpless)")
        return SetParametersResult(successful=True)

    def on_watchdog(self) -> None:
        if self.last_state_time is None or self.plant_finished:
            return
        silence = time.monotonic() - self.last_state_time
        if silence > self.values["state_timeout"]:
            self.get_logger().error(f"no state for {silence:.1f} s (> state_timeout): plant gone? exiting")
            self.finished = True


def main() -> None:
    """Entry point of `ros2 run millbot_fuzzy_ctrl controller`."""
    raise SystemExit(run(ControllerNode, until=lambda node: node.finished))
