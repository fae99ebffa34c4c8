"""Planner parameters → tool path → time law → joint trajectory (seed 002 §III–IV), a chunk at a time.

A plan is made in the planner's chunks (``chunk_bounds`` of ``chunk_waypoints``: consecutive pieces sharing their
boundary waypoint): each chunk is sampled from the time law (``TimeLaw.sample``), turned to the fixed heading if asked
(``fix_part_heading``) and solved by IK from where the chunk before ended (``solve_part``), so the chunks hold the
values of the plan made whole. ``plan_run`` keeps them all (a ``PlannedRun``); ``StreamedPlan`` keeps only where each
chunk starts (a few hundred bytes) after a first pass that gathers /millbot/plan_info, and makes any chunk again on
demand: what ``millbot sim`` streams, in memory that does not grow with the run.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from millbot_common.messages import chunk_bounds
from millbot_common.plan_info import PlanInfo
from millbot_common.units import MM
from millbot_dynamics.model import RobotModel
from millbot_dynamics.trajectory import JointWaypoints

from .ik import IKSettings, JointLimitError, PathStart, RedundancySettings, solve_part
from .planner_config import IK_TOLERANCE, PREFIX_EXTRA, PREFIX_MARGIN, WRIST_JOINTS, check_plan_rate, load_toolpath
from .planner_config import tool_spin as spin_of
from .scene import Workpiece, workpiece
from .spin import WIND_UP_HINT, ToolSpin, fix_part_heading, heading_breakpoints
from .timelaw import CuttingData, MotionLimits, Plan, PlanLaws, TimeLaw, TimeLawConfig


@dataclass(frozen=True)
class PlannedRun:
    """A planned run: tool motion (jig frame), joint trajectory, condition numbers and its /millbot/plan_info."""

    plan: Plan
    trajectory: JointWaypoints
    condition: np.ndarray
    info: PlanInfo
    workpiece: Workpiece


@dataclass(frozen=True)
class PlanChunk:
    """Chunk ``index`` of a plan: its tool motion, joint waypoints and condition numbers (rows of the whole plan)."""

    index: int
    plan: Plan
    trajectory: JointWaypoints
    condition: np.ndarray


@dataclass(frozen=True)
class _ChunkStart:
    """What making a chunk again needs: the IK state at its first sample and ψ's unwrapping correction there."""

    path: PathStart | None
    heading_correction: float


@dataclass(frozen=True)
class _Setup:
    """Everything before sampling: the time law, the tool spin and heading, the IK settings, the workpiece."""

    robot: RobotModel
    values: Mapping[str, Any]
    law: TimeLaw
    spin: ToolSpin
    heading: np.ndarray | None  # the fixed heading h (x_F at the first sample), None for the tangent spin
    settings: IKSettings
    workpiece: Workpiece
    source: str
    bounds: list[tuple[int, int]]

    @classmethod
    def of(cls, robot: RobotModel, values: Mapping[str, Any]) -> _Setup:
        """The setup of the planner parameters ``values`` (PLANNER_SCHEMA)."""
        check_plan_rate(values["plan_rate"], values["control_rate"])
        toolpath = load_toolpath(values)
        part = workpiece(values, toolpath)  # of the whole path, before a duration shortens it
        cutting = _cutting(values)
        limits = MotionLimits(
            max_acceleration=values["limits.max_acceleration"],
            max_jerk=values["limits.max_jerk"],
            rapid_speed=values["limits.rapid_speed_mm_s"] * MM,
        )
        config = TimeLawConfig(
            cutting=cutting, limits=limits, control_rate=values["plan_rate"], max_samples=values["max_waypoints"]
        )
        if values["duration"] > 0:  # time-law only the part of the path reachable in the duration (+ stopping margin)
            top = max(cutting.feed_speed, limits.rapid_speed, float(np.nanmax(toolpath.segment_feed, initial=0.0)))
            toolpath = toolpath.prefix(top * values["duration"] * PREFIX_MARGIN + PREFIX_EXTRA)
        law = TimeLaw.of(toolpath, config, until=values["duration"])
        spin = spin_of(values)
        heading = law.sample(0, 1).rotation[0, :, 0].copy() if spin is ToolSpin.FIXED else None
        settings = IKSettings(
            position_tolerance=IK_TOLERANCE,
            orientation_tolerance=IK_TOLERANCE,
            max_condition=values["ik.max_condition"],
            max_joint_step=values["ik.max_joint_step"],
            redundancy=RedundancySettings(tuple(values["redundancy.platform_share"])),
        )
        bounds = chunk_bounds(law.count, values["chunk_waypoints"])
        return cls(robot, values, law, spin, heading, settings, part, toolpath.source, bounds)

    def motion(self, index: int, start: _ChunkStart) -> tuple[Plan, float]:
        """The tool motion of chunk ``index`` from ``start``: (its Plan, ψ's unwrapping correction at its end)."""
        plan = self.law.sample(*self.bounds[index])
        if self.heading is None:
            return plan, start.heading_correction
        return fix_part_heading(plan, self.heading, start.heading_correction)

    def chunk(self, index: int, start: _ChunkStart) -> tuple[PlanChunk, _ChunkStart]:
        """Chunk ``index`` made from ``start`` (the chunk before's end): (the chunk, where the next one starts)."""
        plan, correction = self.motion(index, start)
        try:
            solved = solve_part(self.robot, plan, self.settings, start.path)
        except JointLimitError as error:
            if self.spin is ToolSpin.TANGENT and error.joint in WRIST_JOINTS:
                raise JointLimitError(f"{error} ({WIND_UP_HINT})", error.joint) from None
            raise
        return PlanChunk(index, plan, solved.trajectory, solved.condition), _ChunkStart(solved.end, correction)

    def chunks(self) -> Iterator[tuple[PlanChunk, _ChunkStart]]:
        """Every chunk in order, each with where it started."""
        start = _ChunkStart(None, 0.0)
        for index in range(len(self.bounds)):
            chunk, following = self.chunk(index, start)
            yield chunk, start
            start = following


def _cutting(values: Mapping[str, Any]) -> CuttingData:
    """The cutting data of the planner parameters."""
    return CuttingData(values["spindle_rpm"], values["flutes"], values["feed_per_tooth_mm"] * MM)


class _InfoPass:
    """/millbot/plan_info gathered from the chunks in order (``add``, then ``info``)."""

    def __init__(self, setup: _Setup) -> None:
        self.setup, self.laws = setup, PlanLaws()
        self.max_condition, self.max_rpm, self.spinning = -np.inf, -np.inf, False  # rpm < 0: M4
        self.headings: list[np.ndarray] = []  # ψ of a fixed heading, whole: heading_breakpoints is a global fit

    def add(self, chunk: PlanChunk) -> None:
        """Take the next chunk."""
        plan = chunk.plan
        self.laws.add(plan)
        self.max_condition = max(self.max_condition, float(chunk.condition.max()))
        self.max_rpm = max(self.max_rpm, float(np.max(plan.spindle_speed_rpm)))
        self.spinning = self.spinning or bool(np.any(plan.spindle_speed_rpm))
        if self.setup.heading is not None:  # ψ ≡ 0 on the tangent
            self.headings.append(plan.feed_heading[1 if chunk.index else 0 :])

    def info(self) -> PlanInfo:
        """The plan's PlanInfo."""
        setup, values, law = self.setup, self.setup.values, self.setup.law
        self.laws.finish()
        period = 1.0 / law.config.control_rate
        psi = np.concatenate(self.headings) if self.headings else np.zeros(0)
        breakpoints = heading_breakpoints(np.arange(law.count) * period, psi) if psi.size else []
        return PlanInfo(
            robot=values["robot"],
            joint_names=tuple(setup.robot.joint_names),
            duration=(law.count - 1) * period,  # t[-1] of TimeLaw.sample
            control_rate=float(values["control_rate"]),
            plan_rate=float(values["plan_rate"]),
            spindle_rpm=self.max_rpm if self.spinning else float(values["spindle_rpm"]),
            feed_speed_mm_s=float(_cutting(values).feed_speed / MM),
            spindle_law=tuple((t, theta, n) for t, theta, n in self.laws.spindle),
            cutting_intervals=tuple(self.laws.intervals),
            feed_mm_s=tuple((t, feed / MM) for t, feed in self.laws.feed),
            tool_spin=setup.spin.value,
            feed_heading=tuple((t, psi) for t, psi in breakpoints),
            toolpath=setup.source,
            samples=int(law.count),
            chunk_waypoints=int(values["chunk_waypoints"]),
            trajectory_chunks=len(setup.bounds),
            max_condition_number=self.max_condition,
        )


class StreamedPlan:
    """A plan kept as where each chunk starts (``plan_stream``): its PlanInfo, its first waypoint and any chunk made
    again (``chunk``), with the values of the whole plan (plan_run)."""

    def __init__(self, setup: _Setup, starts: list[_ChunkStart], info: PlanInfo, first: PlanChunk) -> None:
        self._setup, self._starts, self.info, self.first = setup, starts, info, first
        self.workpiece = setup.workpiece

    @property
    def chunk_count(self) -> int:
        """Chunks of the plan (= info.trajectory_chunks)."""
        return len(self._starts)

    @property
    def chunk_times(self) -> np.ndarray:
        """(chunks, 2): the times of each chunk's first and last waypoint [s]."""
        ends = np.array([(a, b - 1) for a, b in self._setup.bounds], float)
        return ends * (1.0 / self._setup.law.config.control_rate)

    def chunk(self, index: int) -> PlanChunk:
        """Chunk ``index``, made again from where it starts."""
        return self.first if index == 0 else self._setup.chunk(index, self._starts[index])[0]

    def motion(self, index: int) -> Plan:
        """The tool motion of chunk ``index`` alone (no IK), made again."""
        return self.first.plan if index == 0 else self._setup.motion(index, self._starts[index])[0]


def plan_stream(robot: RobotModel, values: Mapping[str, Any]) -> StreamedPlan:
    """The plan of the planner parameters ``values`` as a StreamedPlan: every chunk made once (its errors raised, its
    plan_info gathered) and dropped but the first. A plan that fails is refused with the first error of the first
    chunk that fails (as plan_run)."""
    setup = _Setup.of(robot, values)
    gathered, starts, first = _InfoPass(setup), [], None
    for chunk, start in setup.chunks():
        gathered.add(chunk)
        starts.append(start)
        first = chunk if first is None else first
    return StreamedPlan(setup, starts, gathered.info(), first)


def plan_run(robot: RobotModel, values: Mapping[str, Any]) -> PlannedRun:
    """Tool path → jerk-limited time law sampled at the plan rate → IK (seed 002 Eqs. 10–23), the whole plan, its
    chunks copied into the whole arrays as they are made. A plan that fails is refused with the first error of the
    first chunk that fails (heading, IK, condition number, branch jump, joint limit, in that order in a chunk)."""
    setup = _Setup.of(robot, values)
    count, n = setup.law.count, robot.n_joints
    plan_fields = {name: None for name in Plan.__dataclass_fields__ if name not in ("metadata", "first")}
    whole: dict[str, np.ndarray] = {}
    q, qd, qdd, condition = np.empty((count, n)), np.empty((count, n)), np.empty((count, n)), np.empty(count)
    gathered = _InfoPass(setup)
    for chunk, _ in setup.chunks():
        gathered.add(chunk)
        a, b = setup.bounds[chunk.index]
        for name in plan_fields:
            part = getattr(chunk.plan, name)
            if name not in whole:
                whole[name] = np.empty((count, *part.shape[1:]), part.dtype)
            whole[name][a:b] = part
        q[a:b], qd[a:b], qdd[a:b] = chunk.trajectory.q, chunk.trajectory.qd, chunk.trajectory.qdd
        condition[a:b] = chunk.condition
    for value in whole.values():
        value.setflags(write=False)
    plan = Plan(metadata=setup.law.metadata, **whole)
    trajectory = JointWaypoints(robot.joint_names, whole["t"], q, qd, qdd)
    return PlannedRun(plan, trajectory, condition, gathered.info(), setup.workpiece)
