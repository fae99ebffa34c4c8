"""Cutting load on the robot: milling wrench in the tool frame → generalized force Q_cut (seed 000 Eqs. 13–26).

The wrench is evaluated on the actual tool: the model frame of millbot_cutting is the tool frame E (x_E along
the feed, z_E along the tool axis out of the part) taken at the actual configuration q, so the force turns with
the actual tool; the spindle angle follows the planned law θ(t) = Ω t (seed 000 Eq. 24); the chip load is the
planned one (S_z of the cutting data, Eq. 26), as in the seeds. Engagement only inside the plan's cutting
intervals. The tilting moments Mx, My about the tool tip are left out (seed 000 §6 and seed 004 §V ignore them);
Mz about the tool axis is kept. (Scaling S_z with the instantaneous tool velocity was tried and rejected: a vibrating tool's velocity
dwarfs the 3.3 mm/s feed, and the velocity-driven force then feeds the vibration — an artefact, since a real
chip depends on the surface left by the previous tooth, not on the tool's velocity.) The same class serves the plant (true coefficients) and the ID+PD controller's prediction Q̂
(its own coefficients), so PD1 predicts exactly what the plant applies when the disturbance is off.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable, Mapping

import numpy as np

from millbot_cutting import Coefficients, Cut, cutting_wrench
from millbot_cutting.tools import Tool

from .model import RobotModel


@dataclass(frozen=True)
class CuttingSchedule:
    """The plan's side of a cut: spindle law θ = Ω t (Ω in rad/s), cutting intervals [t0, t1) and the feed
    heading ψ(t) (piecewise linear through (t, ψ) breakpoints, held at the ends; none: ψ ≡ 0)."""

    spindle_speed: float
    cutting_intervals: tuple[tuple[float, float], ...] = ()
    feed_heading: tuple[tuple[float, float], ...] = ()

    def __post_init__(self) -> None:
        times = [t for t, _ in self.feed_heading]
        if any(b <= a for a, b in zip(times, times[1:])):
            raise ValueError(f"feed_heading breakpoint times must increase, got {times[:5]}…")
        object.__setattr__(self, "_heading_t", np.array(times, float))
        object.__setattr__(self, "_heading_psi", np.array([psi for _, psi in self.feed_heading], float))

    @classmethod
    def from_plan_info(cls, info: Mapping[str, Any]) -> CuttingSchedule:
        """From the /millbot/plan_info mapping (spindle_rpm, cutting_intervals, feed_heading)."""
        pairs = lambda key: tuple(tuple(map(float, pair)) for pair in info.get(key, []))  # noqa: E731
        return cls(float(info["spindle_rpm"]) * 2.0 * math.pi / 60.0, pairs("cutting_intervals"), pairs("feed_heading"))

    def spindle_angle(self, t: float) -> float:
        """θ(t) = 2πn t / 60 (seed 000 Eq. 24), the tooth angle in the feed frame."""
        return self.spindle_speed * t

    def engaged(self, t: float) -> bool:
        """True inside one of the plan's cutting intervals [t0, t1)."""
        return any(t0 <= t < t1 for t0, t1 in self.cutting_intervals)

    def heading(self, t: float) -> float:
        """ψ(t): angle about z_E from x_E to the feed direction (millbot_planner.spin)."""
        return float(np.interp(t, self._heading_t, self._heading_psi)) if len(self._heading_t) else 0.0


@dataclass(frozen=True)
class CuttingSetup:
    """Tool, coefficients and engagement of a milling run with the plan's CuttingSchedule (SI)."""

    tool: Tool
    coefficients: Coefficients
    cut: Cut
    schedule: CuttingSchedule


@dataclass
class CuttingLoad:
    """Evaluates W_cut (tool frame) and Q_cut = J_relᵀ W_cut (base frame) for a robot and a CuttingSetup."""

    robot: RobotModel
    setup: CuttingSetup

    def tool_wrench(self, t: float) -> np.ndarray:
        """[F; M] the workpiece exerts on the tool, in frame E, at time t (seed 000 Eqs. 21–26); Mx = My = 0.

        Computed in the feed frame F and turned into E by Rz(ψ) (ψ = the plan's feed heading, 0 when x_E is
        on the tangent)."""
        setup, schedule = self.setup, self.setup.schedule
        wrench = cutting_wrench(setup.tool, setup.coefficients, setup.cut, schedule.spindle_angle(t), schedule.engaged(t))
        psi = schedule.heading(t)
        if psi:
            c, s = math.cos(psi), math.sin(psi)
            wrench[[0, 1]] = c * wrench[0] - s * wrench[1], s * wrench[0] + c * wrench[1]
            wrench[[3, 4]] = c * wrench[3] - s * wrench[4], s * wrench[3] + c * wrench[4]
        return wrench

    def evaluate(self, t: float, q: np.ndarray,
                 disturbance: Callable[[np.ndarray], np.ndarray] | None = None) -> tuple[np.ndarray, np.ndarray]:
        """(Q_cut, W_E): generalized cutting force (seed 000 Eq. 20) and the (disturbed) tool-frame wrench."""
        wrench_tool = self.tool_wrench(t)
        if not wrench_tool.any() and disturbance is None:
            return np.zeros(self.robot.n_joints), wrench_tool
        jacobian = self.robot.relative_jacobian(q, in_jig=False)  # base frame, also updates placements
        tool_rotation = self.robot.data.oMf[self.robot.frames.tool].rotation
        if disturbance is not None:
            wrench_tool = disturbance(wrench_tool)
        wrench_base = np.concatenate((tool_rotation @ wrench_tool[:3], tool_rotation @ wrench_tool[3:]))
        return jacobian.T @ wrench_base, wrench_tool
