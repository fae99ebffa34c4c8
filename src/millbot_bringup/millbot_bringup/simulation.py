"""`millbot sim`: the node graph's cores in one process, without DDS, in lockstep (no rclpy).

Planner (plan_run), plant (PlantRun) and controller (ControllerRun) are the very objects the nodes wrap, fed
with the very parameters and message-rounded values the nodes see (trajectory times in whole nanoseconds,
plan_info through YAML), so a lockstep `millbot run` and `millbot sim` of one scenario give the same numbers.
The result is written as a bag with the same topics as the recorder's, so `millbot compare` reads both.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from scipy.spatial.transform import Rotation

from millbot_common.messages import RUN_INFO_TOPIC, Topic, ns_to_seconds
from millbot_common.parameters import ParameterError
from millbot_common.plan_info import PlanInfo
from millbot_dynamics.frame_tree import FrameTree, Transforms
from millbot_dynamics.model import RobotModel, load_robot
from millbot_dynamics.plant_run import PlanSummary, PlantRun
from millbot_dynamics.trajectory import JointWaypoints
from millbot_dynamics.urdf import to_urdf
from millbot_fuzzy_ctrl.controller_run import STATE_ROWS, ControllerRun
from millbot_fuzzy_ctrl.parameters import parse_parameters
from millbot_planner.planning import PlannedRun, StreamedPlan, plan_run, plan_stream
from millbot_planner.timelaw import Plan

from .bag_types import (
    COMPLETE_KEY,
    ControllerState,
    JointSeries,
    Run,
    Series,
    ToolPathSeries,
    Trajectory,
    TransformSeries,
)
from .bag_writer import PlanMessages, tool_path_message, trajectory_message, write_run, write_runs
from .compiled_loop import CHUNK, CompiledLoop
from .scenario import Scenario

STREAM_STEPS = 16 * CHUNK  # steps of a part of simulate_to_bag (its series: about 1.1 KB a step)
WINDOW_MARGIN = 1e-9  # s: a plan chunk whose waypoints reach this close to a part's times is in its window


@dataclass(frozen=True)
class SimResult:
    """Time series of one simulated run (k = 0..n_steps) or of a part of it (Simulation.run), SI units."""

    planned: PlannedRun | StreamedPlan
    first_step: int  # the step of the first state
    stamps_ns: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    applied_torque: np.ndarray
    command: np.ndarray
    q_desired: np.ndarray
    qd_desired: np.ndarray
    controller_state: np.ndarray
    tool_wrench: np.ndarray
    generalized_force: np.ndarray
    law: str
    wall_time: float
    transforms: dict[int, Transforms]  # /tf by index into the series (PlantRun.transforms)
    tool_errors: dict[int, np.ndarray]  # /millbot/tool_error by index into the series (ControllerRun.tool_error)

    @property
    def simulated_time(self) -> float:
        """Simulated seconds."""
        return float(self.stamps_ns[-1]) / 1e9


def plan_key(planner_values: dict[str, Any]) -> str:
    """The key of a plan in Simulation's ``plans``: its planner parameters, as YAML."""
    return yaml.safe_dump(planner_values, sort_keys=True)


class WholePlan:
    """A PlannedRun as a Simulation's plan: its whole trajectory, as the nodes receive it, for every part."""

    def __init__(self, planned: PlannedRun) -> None:
        self.planned, self.info = planned, planned.info
        self.trajectory = planned.trajectory.as_transmitted()

    def window(self, first: float, last: float) -> JointWaypoints:
        """The waypoints the steps at times first..last [s] sample: all of them."""
        return self.trajectory


class PlanWindows:
    """A StreamedPlan as a Simulation's plan: for each part, only the chunks whose waypoints span its times, as the
    nodes receive them (made again; the chunks the part before made and this one still spans are kept)."""

    def __init__(self, planned: StreamedPlan) -> None:
        self.planned, self.info = planned, planned.info
        self.spans = planned.chunk_times
        self.kept: dict[int, JointWaypoints] = {}

    def window(self, first: float, last: float) -> JointWaypoints:
        """The waypoints the steps at times first..last [s] sample: the chunks that reach into [first, last], joined
        (the last chunk after the plan's end: the reference holds its last waypoint)."""
        spans = self.spans
        wanted = np.flatnonzero((spans[:, 1] >= first - WINDOW_MARGIN) & (spans[:, 0] <= last + WINDOW_MARGIN))
        indices = wanted.tolist() or [len(spans) - 1]
        self.kept = {
            i: self.kept[i] if i in self.kept else self.planned.chunk(i).trajectory.as_transmitted() for i in indices
        }
        chunks = [self.kept[i] for i in indices]
        joined = [
            np.concatenate([getattr(chunks[0], x), *(getattr(c, x)[1:] for c in chunks[1:])])
            for x in ("t", "q", "qd", "qdd")
        ]
        return JointWaypoints(chunks[0].joint_names, *joined)


class Simulation:
    """A scenario's plan with its plant and controller cores, stepped in lockstep in this process (``run``): what
    ``simulate`` runs whole and ``simulate_to_bag`` part by part."""

    def __init__(
        self,
        scenario: Scenario,
        plans: dict[str, PlannedRun] | None = None,
        compiled: bool = True,
        streamed: bool = False,
    ) -> None:
        """``plans`` keeps the plans made, by planner parameters, for the next simulation (studies that run many
        scenarios on one plan); ``compiled`` False runs every law step by step, the nodes' path (CompiledLoop gives
        the same numbers for the laws it runs); ``streamed`` makes the plan a chunk at a time (StreamedPlan), so its
        memory does not grow with the run (the same numbers)."""
        params = scenario.node_parameters
        if params["plant"]["mode"] != "lockstep":
            raise ParameterError(
                f"{scenario.source}: millbot sim runs lockstep only (scenario.mode is {params['plant']['mode']!r})"
            )
        robot = load_robot(params["plant"]["robot"])
        if streamed:
            planner_robot = load_robot(params["planner"]["robot"])
            self.plan: WholePlan | PlanWindows = PlanWindows(plan_stream(planner_robot, params["planner"]))
        else:
            key = plan_key(params["planner"])
            planned = plans.get(key) if plans is not None else None
            if planned is None:  # the planner's robot is built only to plan
                planned = plan_run(load_robot(params["planner"]["robot"]), params["planner"])
                if plans is not None:
                    plans[key] = planned
            self.plan = WholePlan(planned)
        trajectory = self.plan.window(0.0, 0.0)
        info = PlanInfo.from_yaml(self.plan.info.to_yaml())  # what the nodes decode from the message
        plant = PlantRun(robot, params["plant"], PlanSummary.from_info(trajectory.q[0], trajectory.qd[0], info))
        controller_robot = load_robot(params["controller"]["robot"])  # its own Pinocchio Data, as in the node graph
        controller_values = params["controller"]
        config = parse_parameters(controller_values, joint_names=robot.joint_names, source=scenario.controller_file)
        self.planned, self.law, self.n_joints = self.plan.planned, config.kind, robot.n_joints
        self.plant, self.controller = (
            plant,
            ControllerRun(controller_robot, config, trajectory, controller_values, info),
        )
        self.steps, self.next_step = plant.n_steps + 1, 0
        self.loop = CompiledLoop.of(self.controller, plant) if compiled else None

    @property
    def simulated_time(self) -> float:
        """Simulated seconds of the whole run."""
        return (self.steps - 1) * self.plant.period_ns / 1e9

    def run(self, first: int, stop: int) -> SimResult:
        """Steps first..stop − 1 as a SimResult of their own (transforms and tool errors keyed by the index into its
        series); ``first`` is the step after the last one run."""
        if first != self.next_step or not first < stop <= self.steps:
            raise ValueError(f"Simulation.run({first}, {stop}): the next steps are {self.next_step}..{self.steps - 1}")
        count, n = stop - first, self.n_joints
        out = {name: np.zeros((count, n)) for name in ("q", "qd", "applied", "command", "q_d", "qd_d", "force")}
        out["block"], out["wrench"] = np.zeros((count, STATE_ROWS, n)), np.zeros((count, 6))
        stamps = np.arange(first, stop, dtype=np.int64) * self.plant.period_ns
        times = (stamps / 1e9).tolist()  # the seconds the nodes decode from each stamp
        self.controller.trajectory = self.plan.window(times[0], times[-1])
        started = time.perf_counter()
        if self.loop is None:
            for k in range(first, stop):
                _step(self.controller, self.plant, k, self.steps, times[k - first], out, k - first)
        else:
            for chunk in range(first, stop, CHUNK):
                self.loop.run(chunk, min(chunk + CHUNK, stop), self.steps, times, out, first)
        self.next_step = stop
        transforms = self.plant.transforms_of_states(first, out["q"])
        tool_errors = self.controller.tool_errors_of_states(stamps, out["q"], out["q_d"])
        wall_time = time.perf_counter() - started
        return SimResult(
            self.planned,
            first,
            stamps,
            out["q"],
            out["qd"],
            out["applied"],
            out["command"],
            out["q_d"],
            out["qd_d"],
            out["block"],
            out["wrench"],
            out["force"],
            self.law,
            wall_time,
            transforms,
            tool_errors,
        )


def simulate(scenario: Scenario, plans: dict[str, PlannedRun] | None = None, compiled: bool = True) -> SimResult:
    """Run the scenario's planner, plant and controller cores in lockstep in this process (Simulation), whole."""
    simulation = Simulation(scenario, plans, compiled)
    return simulation.run(0, simulation.steps)


@dataclass(frozen=True)
class StreamedSim:
    """What ``simulate_to_bag`` did: the bag, simulated seconds, wall seconds of its stepping."""

    bag: Path
    simulated_time: float
    wall_time: float


def simulate_to_bag(scenario: Scenario, bag_dir: str | Path, compiled: bool = True) -> StreamedSim:
    """``write_bag(simulate(...))`` STREAM_STEPS steps at a time, the same bag message for message: the run's series
    and messages are held two parts at a time (bag_writer.write_runs), the plan a few chunks at a time (a
    StreamedPlan: its chunks are made again as the bag's plan messages are written and as the parts step), so the
    memory does not grow with the run. An error (a refused torque) in the first part writes no bag, in a later one it
    closes the bag incomplete, naming the error, with the parts before the one ahead."""
    simulation = Simulation(scenario, compiled=compiled, streamed=True)
    wall_time = 0.0

    def parts() -> Iterator[Run]:
        nonlocal wall_time
        head = None
        for first in range(0, simulation.steps, STREAM_STEPS):
            part = simulation.run(first, min(first + STREAM_STEPS, simulation.steps))
            wall_time += part.wall_time
            head = as_run(part, scenario, head)
            yield head

    bag = write_runs(bag_dir, parts(), plan=plan_messages(simulation.plan.planned))
    return StreamedSim(bag, simulation.simulated_time, wall_time)


def plan_messages(planned: StreamedPlan) -> PlanMessages:
    """The bag's plan chunks of a StreamedPlan, each made again when it is written (the tool path without IK)."""
    count = planned.chunk_count

    def trajectory(index: int) -> bytes:
        chunk = planned.chunk(index)
        return trajectory_message(trajectory_series(chunk.plan, chunk.trajectory))

    return PlanMessages(
        (count, trajectory), (count, lambda index: tool_path_message(tool_path_series(planned.motion(index))))
    )


def trajectory_series(plan: Plan, trajectory: JointWaypoints) -> Trajectory:
    """The planned trajectory (or a chunk of it) as its bag holds it: times in whole nanoseconds."""
    return Trajectory(tuple(trajectory.joint_names), _bag_times(plan), trajectory.q, trajectory.qd, trajectory.qdd)


def tool_path_series(plan: Plan) -> ToolPathSeries:
    """The planned tool poses (or a chunk of them) as their bag holds them: jig frame, times in whole nanoseconds."""
    return ToolPathSeries("jig", _bag_times(plan), plan.position, Rotation.from_matrix(plan.rotation).as_quat())


def _bag_times(plan: Plan) -> np.ndarray:
    """The plan's times as a bag holds them: rounded to whole nanoseconds, in seconds."""
    return ns_to_seconds(np.round(plan.t * 1e9).astype(np.int64))


def _step(
    controller: ControllerRun, plant: PlantRun, k: int, steps: int, t: float, out: dict[str, np.ndarray], row: int
) -> None:
    """Step k of the per-step path, the nodes' own, into ``row`` of ``out``: store the plant state, the controller's
    answer, step the plant."""
    state = plant.state
    tau, out["q_d"][row], out["qd_d"][row], _ = controller.compute(t, state.q, state.qd, out["block"][row])
    out["q"][row], out["qd"][row], out["applied"][row], out["force"][row] = (
        state.q,
        state.qd,
        state.applied_torque,
        state.generalized_force,
    )
    out["command"][row], out["wrench"][row] = tau, state.tool_wrench
    if k + 1 < steps:
        plant.step(tau)


def static_transforms(robot: RobotModel) -> TransformSeries:
    """/tf_static as the plant node publishes it: the robot's fixed transforms, stamped 0."""
    fixed = FrameTree(robot).static
    return TransformSeries(
        np.zeros(1), fixed.parents, fixed.children, fixed.translations[None], fixed.quaternions[None]
    )


def transform_series(t: np.ndarray, moving: list[Transforms]) -> TransformSeries | None:
    """/tf messages at times t of the moving transforms (FrameTree.moving), None without any."""
    if not moving:
        return None
    return TransformSeries(
        np.asarray(t, float),
        moving[0].parents,
        moving[0].children,
        np.array([m.translations for m in moving]),
        np.array([m.quaternions for m in moving]),
    )


def as_run(result: SimResult, scenario: Scenario, static: Run | None = None) -> Run:
    """The simulated run as the ``Run`` that ``read_run`` gives for its bag (analysis without writing a bag); with
    ``static`` (a Run of the same simulation), that Run's plan, description and scene with the series, message counts
    and final status of ``result``, a part of the run (Simulation.run)."""
    planned, stamps = result.planned, result.stamps_ns
    names = tuple(planned.info.joint_names)
    t = ns_to_seconds(stamps)
    t_data = stamps / 1e9  # data[0] of the Float64MultiArray streams, as the nodes write it (messages.*StepMessages)
    steps = len(stamps)
    counts = {
        topic: steps
        for topic in (
            Topic.CLOCK,
            Topic.JOINT_STATES,
            Topic.COMMAND,
            Topic.CONTROLLER_STATE,
            Topic.CUTTING_WRENCH,
            Topic.GENERALIZED_FORCE,
        )
    }
    counts.update(
        {topic: 1 for topic in (Topic.PLAN_INFO, Topic.ROBOT_DESCRIPTION, Topic.PLANT_STATUS, RUN_INFO_TOPIC)}
    )
    counts.update({topic: planned.info.trajectory_chunks for topic in (Topic.TRAJECTORY, Topic.TOOL_PATH)})
    tf = transform_series(t[list(result.transforms)], list(result.transforms.values()))
    error_steps = list(result.tool_errors)
    sampled = {Topic.TF: len(result.transforms), Topic.TOOL_ERROR: len(error_steps)}
    counts.update({Topic.TF_STATIC: 1, Topic.SCENE: 1, **{topic: count for topic, count in sampled.items() if count}})
    series = {
        "joint_states": JointSeries(t, result.q, result.qd, result.applied_torque, names, ("",)),
        "command": JointSeries(t, result.q_desired, result.qd_desired, result.command, names, (result.law,)),
        "controller_state": ControllerState(t_data, result.controller_state),
        "cutting_wrench": Series(t, result.tool_wrench),
        "generalized_force": Series(t_data, result.generalized_force),
        "clock": t,
        # the step of the last state: the run's last step in its last part
        "plant_status": ({"state": "finished", "step": result.first_step + steps - 1, "message": "millbot sim"},),
        "message_counts": counts,
        "tool_error": Series(t[error_steps], np.array(list(result.tool_errors.values()))) if error_steps else None,
        "tf": tf,
    }
    if static is not None:
        return dataclasses.replace(static, **series)
    whole = isinstance(planned, PlannedRun)  # a StreamedPlan's chunks are written by plan_messages
    robot = load_robot(scenario.node_parameters["plant"]["robot"])
    return Run(
        bag=Path(f"{scenario.name} (millbot sim)"),
        trajectory=trajectory_series(planned.plan, planned.trajectory) if whole else None,
        tool_path=tool_path_series(planned.plan) if whole else None,
        plan_info=planned.info.to_mapping(),
        run_info=yaml.safe_load(scenario.to_yaml()),
        robot_description=to_urdf(robot),
        metadata={"millbot.source": "millbot sim", COMPLETE_KEY: "true"},
        scene=planned.workpiece.message(),
        tf_static=static_transforms(robot),
        **series,
    )


def write_bag(result: SimResult, scenario: Scenario, bag_dir: str | Path) -> Path:
    """Write a simulated run as a millbot bag (same topics and layouts as the recorder's)."""
    return write_run(bag_dir, as_run(result, scenario))
