"""Node `plant` (ros2 run millbot_dynamics plant): the simulated robot on the ROS graph.

Thin shell around PlantRun (the plant) and PlantSupervisor (its rules). Waits for the plan (the first
/millbot/trajectory chunk, /millbot/plan_info, transient local; the plant needs only the first waypoint), then
publishes /joint_states, /clock, /millbot/cutting_wrench, /millbot/generalized_force per step, /tf every
``tf_rate`` (the moving transforms of the state, frame_tree.py) and /robot_description, /tf_static,
/millbot/plant_status (latched). Modes (docs/ARCHITECTURE.md, Timing):
- lockstep: step k+1 is computed only when the command stamped t_k arrives; no command within
  lockstep_timeout (startup_timeout for the first) ends the run with a fault status and exit code 1;
- realtime: like lockstep, the state of step 0 is (re)published until its command arrives (startup_timeout);
  then a wall-clock timer steps at the control rate with the latest command; a command older than
  command_timeout triggers the safe reaction (feed hold, gravity hold with damping).
The rules (command checks, deadlines, timeouts, safe reaction, counters) are PlantSupervisor's
(plant_supervisor.py, no rclpy); the node feeds it messages as arrays and time.monotonic() times.
A step that fails (non-finite state or torque) ends the run with a fault status instead of a crash.
With ``wait_for_recorders`` = N > 0 (set by `millbot run`) the state of step 0 is held back until N nodes
named ``recorder`` subscribe to each stream topic, so that no recorder misses the beginning of the run (DDS
discovery of a late participant can take seconds on a loaded machine); the controller does the same for
its two topics before it answers the first state.
Bad commands (wrong length, NaN/inf, unknown or old stamp) are rejected and counted. The counters
(rejected_commands, timeouts, missed_deadlines, stale_commands) are part of every /millbot/plant_status
message; when they change, the current state and message are re-published with them at most every
plant_supervisor.STATUS_PERIOD. Every status also says how many /tf stamps the plant published (``tf_stamps``)
and how many states the controller answered (``answered``: distinct accepted command stamps), so that a recorder
can tell at the end whether it has all of them.
Optional timing log (parameter ``latency_log``, for bench/bench_graph.py): when set to a file name, the node
records the CLOCK_MONOTONIC time (ns) at which it published each state and received each accepted command,
with their stamps, and writes them at exit as .npz arrays ``state`` and ``command`` (rows: stamp, time).
"""

from __future__ import annotations

import time
from dataclasses import asdict

import numpy as np
import yaml
from geometry_msgs.msg import WrenchStamped
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, String
from tf2_msgs.msg import TFMessage
from trajectory_msgs.msg import JointTrajectory as JointTrajectoryMsg

from millbot_common.cdr import CdrError
from millbot_common.messages import (
    PLANT_STREAMS,
    JointStateReader,
    PlantStepMessages,
    Topic,
    TransformMessages,
    encode_static_transforms,
)
from millbot_common.parameters import Schema
from millbot_common.plan_info import PlanInfo
from millbot_common.ros_support import (
    WAIT_FOR_RECORDERS,
    given_parameters,
    publisher,
    read_joint_state,
    recorders_subscribed,
    run,
    subscription,
)

from .frame_tree import FrameTree
from .model import load_robot
from .plant_config import PLANT_PARAMETERS, plant_parameters
from .plant_run import PlanSummary, PlantRun
from .plant_supervisor import Counters, PlantSupervisor, SupervisorSettings
from .trajectory import JointWaypoints
from .urdf import to_urdf

PROGRESS_PERIOD = 0.25  # s of simulated time between progress updates on /millbot/plant_status (deterministic)
NODE_SCHEMA = (WAIT_FOR_RECORDERS,)
RECORDED_STREAMS = (*PLANT_STREAMS, Topic.TF)  # what recorders must subscribe before step 0
SCHEMA = Schema(PLANT_PARAMETERS.parameters + NODE_SCHEMA)


class PlantNode(Node):
    """The plant's ROS adapter (see module docstring)."""

    def __init__(self) -> None:
        super().__init__("plant")
        # every parameter and the per-joint arrays' lengths or joint names are checked at start, not at the plan
        self.values = plant_parameters(*given_parameters(self, SCHEMA), SCHEMA)
        self.recorders_ready = self.values["wait_for_recorders"] == 0
        self.robot = load_robot(self.values["robot"])
        self.exit_code, self.done = 0, False
        self.run: PlantRun | None = None
        self.first_chunk: JointWaypoints | None = None
        self.plan_info: PlanInfo | None = None
        self.supervisor = PlantSupervisor(self.robot, SupervisorSettings.from_values(self.values), time.monotonic())
        self.timing = {"state": [], "command": []} if self.values["latency_log"] else None
        self.progress_steps = max(int(round(PROGRESS_PERIOD * self.values["control_rate"])), 1)
        self.step_messages = PlantStepMessages(self.robot.joint_names)  # serialized once per step, published as bytes
        self.command_reader = JointStateReader()  # /millbot/command decoded from its bytes (a raw subscription)
        self.pub_state = publisher(self, JointState, Topic.JOINT_STATES)
        self.pub_clock = publisher(self, Clock, Topic.CLOCK)
        self.pub_wrench = publisher(self, WrenchStamped, Topic.CUTTING_WRENCH)
        self.pub_force = publisher(self, Float64MultiArray, Topic.GENERALIZED_FORCE)
        self.pub_status = publisher(self, String, Topic.PLANT_STATUS)
        self.pub_tf = publisher(self, TFMessage, Topic.TF)
        frames = FrameTree(self.robot)
        self.tf_messages = TransformMessages(frames.moving_parents, frames.moving_children)
        publisher(self, String, Topic.ROBOT_DESCRIPTION).publish(String(data=to_urdf(self.robot)))
        static = frames.static
        publisher(self, TFMessage, Topic.TF_STATIC).publish(
            encode_static_transforms(static.parents, static.children, static.translations, static.quaternions)
        )
        subscription(self, JointTrajectoryMsg, Topic.TRAJECTORY, self.on_trajectory, raw=True)
        subscription(self, String, Topic.PLAN_INFO, self.on_plan_info)
        subscription(self, JointState, Topic.COMMAND, self.on_command, raw=True)
        self.create_timer(0.05, self.on_watchdog)  # the node keeps its timers
        self.status("waiting", "waiting for the plan")

    # --- plan -------------------------------------------------------------------------------------------
    def on_trajectory(self, raw: bytes) -> None:
        if self.first_chunk is None:
            try:
                self.first_chunk = JointWaypoints.from_message(raw)
            except (CdrError, ValueError) as exc:
                self.fail(f"cannot start from the plan: /millbot/trajectory chunk: {exc}")
                return
            self.try_start()

    def on_plan_info(self, message: String) -> None:
        try:
            self.plan_info = PlanInfo.from_yaml(message.data)
        except ValueError as exc:
            self.fail(f"cannot start from the plan: {exc}")
            return
        self.try_start()

    def try_start(self) -> None:
        if self.run is not None or self.first_chunk is None or self.plan_info is None:
            return
        if list(self.first_chunk.joint_names) != list(self.robot.joint_names):
            self.fail(
                f"trajectory joints {list(self.first_chunk.joint_names)} do not match robot "
                f"{list(self.robot.joint_names)}"
            )
            return
        try:
            if self.first_chunk.t[0] != 0.0:
                raise ValueError(f"the first chunk received starts at t = {self.first_chunk.t[0]:.9f} s, not at 0")
            plan = PlanSummary.from_info(self.first_chunk.q[0], self.first_chunk.qd[0], self.plan_info)
            self.run = PlantRun(self.robot, self.values, plan)
        except (IndexError, KeyError, TypeError, ValueError) as exc:
            self.fail(f"cannot start from the plan (/millbot/trajectory, /millbot/plan_info): {exc!r}")
            return
        self.status(
            "running", f"{self.run.n_steps} steps at {self.values['control_rate']} Hz, mode {self.values['mode']}"
        )
        self.publish_first_state()

    def publish_first_state(self) -> None:
        """Publish (again) the state of step 0, once the expected recorders subscribe to every stream topic."""
        if not self.recorders_ready and recorders_subscribed(self, RECORDED_STREAMS, self.values["wait_for_recorders"]):
            self.recorders_ready = True
            self.get_logger().info(f"{self.values['wait_for_recorders']} recorder(s) subscribed: publishing step 0")
        if self.recorders_ready:
            self.publish_state()

    def start_realtime(self) -> None:
        """Start the wall-clock steps (once the command for step 0 is there)."""
        self.supervisor.start_clock(time.monotonic())
        self.create_timer(1.0 / self.values["control_rate"], self.on_realtime_tick)
        self.status("running", "realtime clock started by the command for t = 0")

    # --- publishing -------------------------------------------------------------------------------------
    def status(self, state: str, message: str, log: bool = True, counters: Counters | None = None) -> None:
        """Publish /millbot/plant_status with the counters (the current ones unless given) and log it."""
        counters = self.supervisor.counters if counters is None else counters
        step = self.run.state.step if self.run is not None else 0
        timing = (
            {"t": self.run.state.t, "duration": self.run.n_steps / self.values["control_rate"]}
            if self.run is not None
            else {}
        )
        report = {
            "state": state,
            "step": step,
            "message": message,
            **timing,
            "tf_stamps": self.run.tf_sampler.count if self.run is not None else 0,  # the recorder checks it has all
            "answered": self.supervisor.answered,  # states answered: the recorder expects as many controller messages
            **asdict(counters),
        }
        self.pub_status.publish(String(data=yaml.safe_dump(report)))
        self.supervisor.reported(state, message, counters, time.monotonic())
        if not log:
            return
        if state == "fault":
            self.get_logger().error(f"{state}: {message}")
        else:
            self.get_logger().info(f"{state}: {message}")

    def publish_state(self) -> None:
        state = self.run.state
        stamp_ns = self.run.time_ns(state.step)
        joint_state, clock, wrench, force = self.step_messages.encode(
            stamp_ns, state.q, state.qd, state.applied_torque, state.tool_wrench, state.generalized_force
        )
        self.pub_state.publish(joint_state)  # first: the controller computes while the plant publishes the rest
        self.pub_clock.publish(clock)
        self.pub_wrench.publish(wrench)
        self.pub_force.publish(force)
        transforms = self.run.transforms()
        if transforms is not None:
            self.pub_tf.publish(self.tf_messages.encode(stamp_ns, transforms.translations, transforms.quaternions))
        self.supervisor.published(time.monotonic())
        if self.timing is not None:
            self.timing["state"].append((stamp_ns, time.monotonic_ns()))

    # --- commands ---------------------------------------------------------------------------------------
    def on_command(self, raw: bytes) -> None:
        if self.run is None or self.done:
            return
        command = read_joint_state(self, self.command_reader, raw, Topic.COMMAND)
        if command is None:
            return
        stamp_ns = command.stamp_ns
        verdict = self.supervisor.receive(command.effort, stamp_ns, self.run.time_ns(self.run.state.step))
        if verdict.warning is not None:
            self.get_logger().warn(verdict.warning)
        if not verdict.accepted:
            return
        if self.timing is not None:
            self.timing["command"].append((stamp_ns, time.monotonic_ns()))
        if self.supervisor.lockstep:
            self.advance(self.supervisor.command.torque)
        elif not self.supervisor.clock_started:
            self.start_realtime()

    def advance(self, torque: np.ndarray) -> None:
        if self.run.finished:
            self.finish()
            return
        try:
            self.run.step(torque)
        except ValueError as exc:
            self.fail(f"step {self.run.state.step} (t = {self.run.state.t:.6f} s) failed: {exc}")
            return
        self.publish_state()
        if self.run.state.step % self.progress_steps == 0:  # progress for `millbot run`, every 0.25 s of sim time
            self.status("running", f"t = {self.run.state.t:.3f} s", log=False)

    def finish(self) -> None:
        if not self.done:
            self.done = True
            self.status("finished", f"t = {self.run.state.t:.6f} s after {self.run.state.step} steps")

    def fail(self, message: str) -> None:
        self.done, self.exit_code = True, 1
        self.status("fault", message)

    # --- timing -----------------------------------------------------------------------------------------
    def on_watchdog(self) -> None:
        now = time.monotonic()
        if self.done:
            return
        if self.run is None:
            fault = self.supervisor.plan_fault(now)
            if fault is not None:
                self.fail(fault)
            return
        report = self.supervisor.report_due(now)
        if report is not None:
            self.status(report.state, report.message, log=False)
        watch = self.supervisor.watch(now, self.run.state)
        if watch.fault is not None:
            missing = (
                "" if self.recorders_ready else f" ({self.values['wait_for_recorders']} recorder(s) never subscribed)"
            )
            self.fail(watch.fault + missing)
        elif watch.republish:
            self.publish_first_state()

    def on_realtime_tick(self) -> None:
        if self.done:
            return
        if self.run.finished:  # nothing to step: no deadline, command or timeout to count
            self.finish()
            return
        tick = self.supervisor.tick(time.monotonic(), self.run.state, self.run.time_ns(self.run.state.step))
        self.run.plant.feed_hold = tick.feed_hold
        if tick.event is not None:
            self.status("running", tick.event.message, counters=tick.event.counters)
        self.advance(tick.torque)

    def close(self) -> None:
        if self.timing is not None:
            np.savez(
                self.values["latency_log"], **{k: np.array(v, np.int64).reshape(-1, 2) for k, v in self.timing.items()}
            )
        if self.run is not None and not self.done:
            self.status("stopped", f"stopped at t = {self.run.state.t:.6f} s before the end of the plan")


def main() -> None:
    """Entry point of `ros2 run millbot_dynamics plant`."""
    raise SystemExit(run(PlantNode))
