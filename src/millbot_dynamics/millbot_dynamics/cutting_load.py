"""Cutting load on the robot: milling wrench in the tool frame → generalized force Q_cut (seed 000 Eqs. 13–26).

The wrench is evaluated from the actual tool motion: the model frame of millbot_cutting is the tool frame E
(x_E along the feed, z_E along the tool axis out of the part), the spindle angle follows the planned law
θ(t) = Ω t (seed 000 Eq. 24), and the chip thickness scales with the actual feed speed along x_E relative to
the workpiece (a = S_z sin θ sin κ with S_z = v_feed / (Z n), Eq. 26): since the cutting terms are linear in
S_z, F(v) = F_edge + (v / v_nominal) · F_cutting(S_z,nominal). Engagement only inside the plan's cutting
intervals. The same class serves the plant (true coefficients) and the ID+PD controller's prediction Q̂
(its own coefficients), so PD1 predicts exactly what the plant applies when the disturbance is off.
"""
from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Callable

import numpy as np

from millbot_cutting import Coefficients, Cut, cutting_model
from millbot_cutting.tools import Tool

from .model import RobotModel


@dataclass(frozen=True)
class CuttingSetup:
    """Tool, coefficients, engagement and spindle law of a milling run (SI; Ω in rad/s)."""

    tool: Tool
    coefficients: Coefficients
    cut: Cut
    spindle_speed: float
    cutting_intervals: tuple[tuple[float, float], ...] = ()
    max_feed_ratio: float = 3.0

    @property
    def nominal_feed_speed(self) -> float:
        """v_f = S_z · Z · n (seed 000 Table 4), in m/s."""
        return self.cut.feed_per_tooth * self.tool.flutes * self.spindle_speed / (2 * np.pi)

    def spindle_angle(self, t: float) -> float:
        """θ(t) = 2πn t / 60 (seed 000 Eq. 24)."""
        return self.spindle_speed * t

    def engaged(self, t: float) -> bool:
        """True inside one of the plan's cutting intervals [t0, t1)."""
        return any(t0 <= t < t1 for t0, t1 in self.cutting_intervals)


@dataclass
class CuttingLoad:
    """Evaluates W_cut (tool frame) and Q_cut = J_relᵀ W_cut (base frame) for a robot and a CuttingSetup."""

    robot: RobotModel
    setup: CuttingSetup
    _models: tuple = field(init=False, repr=False)

    def __post_init__(self) -> None:
        cutting_only = replace(self.setup.coefficients, tangential_edge=0.0, radial_edge=0.0, axial_edge=0.0)
        self._models = (cutting_model(self.setup.tool, self.setup.coefficients, self.setup.cut),
                        cutting_model(self.setup.tool, cutting_only, self.setup.cut))

    def tool_wrench(self, t: float, feed_speed: float) -> np.ndarray:
        """[F; M] the workpiece exerts on the tool, in frame E, at time t and actual feed speed (m/s)."""
        wrench = np.zeros(6)
        if not self.setup.engaged(t):
            return wrench
        (full, full_ws), (cutting, cutting_ws) = self._models
        angle = self.setup.spindle_angle(t)
        ratio = float(np.clip(feed_speed / self.setup.nominal_feed_speed, 0.0, self.setup.max_feed_ratio))
        force = full.force_at(angle, full_ws) - (1.0 - ratio) * cutting.force_at(angle, cutting_ws)
        wrench[:3], wrench[5] = force[:3], force[3]
        return wrench

    def evaluate(self, t: float, q: np.ndarray, qd: np.ndarray,
                 disturbance: Callable[[np.ndarray], np.ndarray] | None = None) -> tuple[np.ndarray, np.ndarray]:
        """(Q_cut, W_E): generalized cutting force (seed 000 Eq. 20) and the (disturbed) tool-frame wrench."""
        jacobian = self.robot.relative_jacobian(q, in_jig=False)  # base frame, also updates placements
        tool_rotation = self.robot.data.oMf[self.robot.frames.tool].rotation
        feed_speed = float(tool_rotation[:, 0] @ (jacobian[:3] @ qd))
        wrench_tool = self.tool_wrench(t, feed_speed)
        if disturbance is not None:
            wrench_tool = disturbance(wrench_tool)
        wrench_base = np.concatenate((tool_rotation @ wrench_tool[:3], tool_rotation @ wrench_tool[3:]))
        return jacobian.T @ wrench_base, wrench_tool
