"""Node `plant` (ros2 run millbot_dynamics plant): the simulated robot on the ROS graph.

Thin shell around PlantRun. Waits for the plan (the first /millbot/trajectory chunk, /millbot/plan_info, transient
local; the plant needs only the first waypoint),
then publishes /joint_states, /clock, /millbot/cutting_wrench, /millbot/generalized_force per step and
/robot_description, /millbot/plant_status (latched). Modes (docs/ARCHITECTURE.md, Timing):
- lockstep: step k+1 is computed only when the command stamped t_k arrives; no command within
  lockstep_timeout (startup_timeout for the first) ends the run with a fault status and exit code 1;
- realtime: like lockstep, the state of step 0 is (re)published until its command arrives (startup_timeout);
  then a wall-clock timer steps at the control rate with the latest command; a command older than
  command_timeout triggers the safe reaction: a feed hold (the feed stops, so does the chip: no cutting load)
  and τ = G(q) − D_j q̇ (hold against gravity with damping), reported when it starts and when commands
  resume. D_j = min(D, M_jj(q)/(2·dt)): damping held over a period diverges for D·dt/M_jj > 2 (the wrist, M_66 ≈ 0.49 kg
  m², at 200 Hz with D = 200), so it is capped per joint.
A step that fails (non-finite state or torque) ends the run with a fault status instead of a crash.
With ``wait_for_recorders`` = N > 0 (set by `millbot run`) the state of step 0 is held back until N nodes
named ``recorder`` subscribe to each stream topic, so that no recorder misses the beginning of the run (DDS
discovery of a late participant can take seconds on a loaded machine); the controller does the same for
its two topics before it answers the first state.
Bad commands (wrong length, NaN/inf, unknown or old stamp) are rejected and counted. The counters
(rejected_commands, timeouts, missed_deadlines, stale_commands) are part of every /millbot/plant_status
message; when they change, the current state and message are re-published with them at most every
STATUS_PERIOD. A lockstep command stamped for an earlier step (a duplicate answer to a republished state)
is ignored without counting; in realtime a command older than the one in use (out of order) is rejected.
Optional timing log (parameter ``latency_log``, for bench/bench_graph.py): when set to a file name, the node
records the CLOCK_MONOTONIC time (ns) at which it published each state and received each accepted command,
with their stamps, and writes them at exit as .npz arrays ``state`` and ``command`` (rows: stamp, time).
"""

from __future__ import annotations

import time

import numpy as np
import yaml
from geometry_msgs.msg import WrenchStamped
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, String
from trajectory_msgs.msg import JointTrajectory as JointTrajectoryMsg

from millbot_common.cdr import CdrError
from millbot_common.messages import PlantStepMessages
from millbot_common.plan_info import PlanInfo

from .model import load_robot
from .plant_config import CUTTING_SCHEMA, DISTURBANCE_SCHEMA, PLANT_SCHEMA, check_joint_vectors
from .plant_run import PlanSummary, PlantRun
from .ros_support import (
    WAIT_FOR_RECORDERS,
    ns_from_stamp,
    publisher,
    read_parameters,
    recorders_subscribed,
    run,
    subscription,
    trajectory_chunk,
)
from .trajectory import JointTrajectory
from .urdf import to_urdf

PROGRESS_PERIOD = 0.25  # s of simulated time between progress updates on /millbot/plant_status (deterministic)
REPUBLISH_PERIOD = 0.2  # s: re-send the waiting state so late-discovered controllers get it
STREAM_TOPICS = ("/joint_states", "/clock", "/millbot/cutting_wrench", "/millbot/generalized_force")
NODE_SCHEMA = (WAIT_FOR_RECORDERS,)


STATUS_PERIOD = 0.5  # s: changed counters are re-reported on /millbot/plant_status at most this often


class PlantNode(Node):
    """The plant's ROS adapter (see module docstring)."""

    def __init__(self) -> None:
        super().__init__("plant")
        self.values = read_parameters(self, PLANT_SCHEMA + CUTTING_SCHEMA + DISTURBANCE_SCHEMA + NODE_SCHEMA)
        self.recorders_ready = self.values["wait_for_recorders"] == 0
        self.robot = load_robot(self.values["robot"])
        check_joint_vectors(self.values, self.robot.n_joints, f"node '{self.get_name()}'")  # at start, not at the plan
        self.exit_code, self.done = 0, False
        self.run: PlantRun | None = None
        self.first_chunk: JointTrajectory | None = None
        self.plan_info: PlanInfo | None = None
        self.counters = {"rejected_commands": 0, "timeouts": 0, "missed_deadlines": 0, "stale_commands": 0}
        self.timing = {"state": [], "command": []} if self.values["latency_log"] else None
        self.latest_command: tuple[int, np.ndarray] | None = None
        self.progress_steps = max(int(round(PROGRESS_PERIOD * self.values["control_rate"])), 1)
        self.safe_reaction = False  # realtime: commands timed out, the safe torque is applied
        self.realtime_timer = None  # realtime: created when the command for step 0 arrives
        self.last_publish = time.monotonic()
        self.started = time.monotonic()
        self.step_messages = PlantStepMessages(self.robot.joint_names)  # serialized once per step, published as bytes
        self.pub_state = publisher(self, JointState, "/joint_states")
        self.pub_clock = publisher(self, Clock, "/clock")
        self.pub_wrench = publisher(self, WrenchStamped, "/millbot/cutting_wrench")
        self.pub_force = publisher(self, Float64MultiArray, "/millbot/generalized_force")
        self.pub_status = publisher(self, String, "/millbot/plant_status")
        publisher(self, String, "/robot_description").publish(String(data=to_urdf(self.robot)))
        subscription(self, JointTrajectoryMsg, "/millbot/trajectory", self.on_trajectory, raw=True)
        subscription(self, String, "/millbot/plan_info", self.on_plan_info)
        subscription(self, JointState, "/millbot/command", self.on_command)
        self.watchdog = self.create_timer(0.05, self.on_watchdog)
        self.status("waiting", "waiting for the plan")

    # --- plan -------------------------------------------------------------------------------------------
    def on_trajectory(self, raw: bytes) -> None:
        if self.first_chunk is None:
            try:
                self.first_chunk = trajectory_chunk(raw)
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
        if not self.recorders_ready and recorders_subscribed(self, STREAM_TOPICS, self.values["wait_for_recorders"]):
            self.recorders_ready = True
            self.get_logger().info(f"{self.values['wait_for_recorders']} recorder(s) subscribed: publishing step 0")
        if self.recorders_ready:
            self.publish_state()

    def start_realtime(self) -> None:
        """Start the wall-clock steps (once the command for step 0 is there)."""
        self.next_deadline = time.monotonic() + 1.0 / self.values["control_rate"]
        self.realtime_timer = self.create_timer(1.0 / self.values["control_rate"], self.on_realtime_tick)
        self.status("running", "realtime clock started by the command for t = 0")

    # --- publishing -------------------------------------------------------------------------------------
    def status(self, state: str, message: str, log: bool = True) -> None:
        step = self.run.state.step if self.run is not None else 0
        timing = (
            {"t": self.run.state.t, "duration": self.run.n_steps / self.values["control_rate"]}
            if self.run is not None
            else {}
        )
        self.pub_status.publish(
            String(data=yaml.safe_dump({"state": state, "step": step, "message": message, **timing, **self.counters}))
        )
        self.reported = (state, message, dict(self.counters), time.monotonic())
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
        self.last_publish = time.monotonic()
        if self.timing is not None:
            self.timing["state"].append((stamp_ns, time.monotonic_ns()))

    # --- commands ---------------------------------------------------------------------------------------
    def on_command(self, message: JointState) -> None:
        if self.run is None or self.done:
            return
        torque = np.asarray(message.effort, float)
        stamp_ns = ns_from_stamp(message.header.stamp)
        expected = self.run.time_ns(self.run.state.step)
        problem = None
        if torque.shape != (self.robot.n_joints,):
            problem = f"{torque.size} efforts, expected {self.robot.n_joints}"
        elif not np.all(np.isfinite(torque)):
            problem = "non-finite effort"
        elif stamp_ns > expected or (self.values["mode"] == "lockstep" and stamp_ns != expected):
            problem = f"stamp {stamp_ns / 1e9:.6f} s does not answer the state at {expected / 1e9:.6f} s"
        elif self.latest_command is not None and stamp_ns < self.latest_command[0]:  # realtime: arrived out of order
            problem = (
                f"stamp {stamp_ns / 1e9:.6f} s is older than the command in use ({self.latest_command[0] / 1e9:.6f} s)"
            )
        if problem:
            if not (self.values["mode"] == "lockstep" and stamp_ns < expected and torque.size == self.robot.n_joints):
                self.counters["rejected_commands"] += 1  # a duplicate answer to a republished old state is not an error
                self.get_logger().warn(f"rejected command ({self.counters['rejected_commands']} so far): {problem}")
            return
        self.latest_command = (stamp_ns, torque)
        if self.timing is not None:
            self.timing["command"].append((stamp_ns, time.monotonic_ns()))
        if self.values["mode"] == "lockstep":
            self.advance(torque)
        elif self.realtime_timer is None:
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
            if now - self.started > self.values["startup_timeout"]:
                self.fail(f"no plan within startup_timeout = {self.values['startup_timeout']} s")
            return
        state, message, counters, published = self.reported
        if counters != self.counters and now - published >= STATUS_PERIOD:
            self.status(state, message, log=False)
        first = self.run.state.step == 0
        if self.values["mode"] != "lockstep" and not (first and self.realtime_timer is None):
            return
        timeout = self.values["startup_timeout"] if first else self.values["lockstep_timeout"]
        if now - self.last_publish > timeout:
            self.counters["timeouts"] += 1
            missing = (
                "" if self.recorders_ready else f" ({self.values['wait_for_recorders']} recorder(s) never subscribed)"
            )
            self.fail(
                f"no command for the state at t = {self.run.state.t:.6f} s within {timeout} s "
                f"({self.values['mode']}){missing}"
            )
        elif first and now - self.last_publish > REPUBLISH_PERIOD:
            self.publish_first_state()

    def on_realtime_tick(self) -> None:
        if self.done:
            return
        if self.run.finished:  # nothing to step: no deadline, command or timeout to count
            self.finish()
            return
        now = time.monotonic()
        if now - self.next_deadline > 1.0 / self.values["control_rate"]:
            self.counters["missed_deadlines"] += 1
            self.next_deadline = now  # resync: the timer skips missed periods, so one late tick is one miss
        self.next_deadline += 1.0 / self.values["control_rate"]
        state = self.run.state
        expected = self.run.time_ns(state.step)
        if (
            self.latest_command is not None
            and expected - self.latest_command[0] <= self.values["command_timeout"] * 1e9
        ):
            if self.latest_command[0] != expected:
                self.counters["stale_commands"] += 1
            if self.safe_reaction:
                self.safe_reaction = self.run.plant.feed_hold = False
                self.status("running", f"commands resumed at t = {state.t:.6f} s")
            torque = self.latest_command[1]
        else:
            if self.latest_command is not None or state.step > 0:
                if not self.safe_reaction:
                    last = "none" if self.latest_command is None else f"t = {self.latest_command[0] / 1e9:.6f} s"
                    self.status(
                        "running",
                        f"command timeout at t = {state.t:.6f} s (last command received: {last}): "
                        "safe reaction (feed hold, gravity hold with damping)",
                    )
                self.safe_reaction = self.run.plant.feed_hold = True
                self.counters["timeouts"] += 1
            torque = self.safe_torque()
        self.advance(torque)

    def safe_torque(self) -> np.ndarray:
        """τ = G(q) − D_j q̇ with D_j = min(safe_damping, M_jj(q)/(2·dt)) (see module docstring)."""
        q, qd = self.run.state.q, self.run.state.qd
        damping = np.minimum(
            self.values["safe_damping"], 0.5 * self.values["control_rate"] * np.diag(self.robot.mass_matrix(q))
        )
        return self.robot.gravity(q) - damping * qd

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
