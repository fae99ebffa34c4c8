"""One plant run: the plant built from validated parameters and the plan, stepped in integer-nanosecond time.

Shared by the plant node and the in-process simulation (millbot sim), so both compute the very same numbers.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np

from millbot_common.plan_info import PlanInfo
from millbot_common.sampling import RateSampler

from .cutting_load import CuttingLoad, CuttingSchedule
from .frame_tree import FrameTree, Transforms
from .model import RobotModel
from .plant import Plant, PlantState
from .plant_config import cutting_setup, disturbance, initial_deviation, plant_settings

NANOSECONDS = 1_000_000_000


@dataclass(frozen=True)
class PlanSummary:
    """What the plant needs of a plan: start state, duration and the cutting schedule."""

    q_start: np.ndarray
    qd_start: np.ndarray
    duration: float
    schedule: CuttingSchedule

    @classmethod
    def from_info(cls, q_start: np.ndarray, qd_start: np.ndarray, info: PlanInfo) -> PlanSummary:
        """From the first trajectory point and /millbot/plan_info."""
        return cls(
            np.asarray(q_start, float),
            np.asarray(qd_start, float),
            info.duration,
            CuttingSchedule.from_plan_info(info),
        )


def start_state(
    robot: RobotModel, plan: PlanSummary, joint_offset: np.ndarray | None, tool_offset: np.ndarray | None
) -> np.ndarray:
    """q(0) = q_d(0) + Δq, Δq from a joint offset or Δq = J⁺[Δp; 0] for a tool offset in the jig frame."""
    q = plan.q_start.copy()
    if joint_offset is not None:
        q += joint_offset
    if tool_offset is not None:
        q += np.linalg.lstsq(robot.relative_jacobian(q), np.r_[tool_offset, 0.0, 0.0, 0.0], rcond=None)[0]
    return q


class PlantRun:
    """Plant + initial state + step clock of one run (steps k = 0..n_steps, t_k = k·period_ns)."""

    def __init__(self, robot: RobotModel, values: Mapping[str, Any], plan: PlanSummary) -> None:
        settings = plant_settings(values)
        setup = cutting_setup(values, plan.schedule)
        cutting = CuttingLoad(robot, setup) if setup is not None else None
        self.plant = Plant(robot, settings, cutting, disturbance(values))
        self.period_ns = settings.period_ns
        duration = values["duration"] or plan.duration
        self.n_steps = int(np.floor(min(duration, plan.duration) * NANOSECONDS / self.period_ns + 1e-9))
        joint_offset, tool_offset = initial_deviation(values)
        self.state: PlantState = self.plant.reset(start_state(robot, plan, joint_offset, tool_offset), plan.qd_start)
        self.frame_tree = FrameTree(robot)
        self.tf_sampler = RateSampler(values["tf_rate"])

    def time_ns(self, step: int) -> int:
        """Stamp of step k in integer nanoseconds."""
        return step * self.period_ns

    @property
    def finished(self) -> bool:
        """True once the last step has been reached."""
        return self.state.step >= self.n_steps

    def transforms(self) -> Transforms | None:
        """The moving transforms of the current state if /tf is due at its stamp (``tf_sampler``), else None; asked
        once per step (a re-sent state publishes nothing new)."""
        return self.frame_tree.moving(self.state.q) if self.tf_sampler.due(self.time_ns(self.state.step)) else None

    def transforms_of_states(self, first: int, q: np.ndarray) -> dict[int, Transforms]:
        """``transforms`` of consecutive states at once, q (K, n) of steps first..first + K − 1 (asked in order):
        {index into q: transforms} of the steps due."""
        due = self.tf_sampler.due_many(np.arange(first, first + len(q), dtype=np.int64) * self.period_ns)
        return {int(k): self.frame_tree.moving(q[k]) for k in np.flatnonzero(due)}

    def step(self, torque: np.ndarray) -> PlantState:
        """Advance one control period with τ (ZOH)."""
        self.state = self.plant.step(torque)
        return self.state
