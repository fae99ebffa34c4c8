"""One controller run: the configured law (behind a bumpless switch) tracking a joint trajectory.

Shared by the controller node and the in-process simulation, so both compute the very same torques. The
controller-state block follows docs/ARCHITECTURE.md: rows e = q − q_d, ė = q̇ − q̇_d, u = τ − τ_d, τ_d (inverse
dynamics of the desired motion without cutting, seed 000 Eq. 34), then the output-term activations μ_NB..μ_PB.
"""

from __future__ import annotations

import math
from typing import Any, Mapping

import numpy as np

from millbot_common.messages import CONTROLLER_STATE_ROWS
from millbot_common.plan_info import PlanInfo
from millbot_common.sampling import RateSampler
from millbot_dynamics.cutting_load import CuttingLoad, CuttingSchedule
from millbot_dynamics.frame_tree import FrameTree
from millbot_dynamics.model import RobotModel
from millbot_dynamics.plant_config import cutting_setup
from millbot_dynamics.trajectory import JointWaypoints, StreamedTrajectory

from .laws import BumplessSwitch, JointReference, MeasuredState
from .parameters import ControllerConfig

STATE_ROWS = len(CONTROLLER_STATE_ROWS)  # e, ė, u, τ_d, μ_NB..μ_PB (the /millbot/controller_state layout)


PREDICTION_TAPE = 64  # stamps' wrenches of the cutting prediction computed in one batch


class CuttingPrediction:
    """Q̂_cut(t, q, q̇) of an ID law: its own CuttingLoad (the configured coefficient set) at the measured q.

    The wrench depends on time only, so it is read ahead: at a time not on the tape, the wrenches of the next
    PREDICTION_TAPE stamps on the grid of the last two times asked for are computed in one batch."""

    def __init__(self, load: CuttingLoad) -> None:
        self.load = load
        self._tape: dict[float, np.ndarray] = {}
        self._last: float | None = None

    def __call__(self, t: float, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """The predicted generalized cutting force (seed 000 Eq. 27's Q)."""
        wrench = self._tape.get(t)
        if wrench is None:
            wrench = self._read_ahead(t) if math.isfinite(t) else self.load.tool_wrenches(t)[0]
        self._last = t
        return self.load.generalized_force(q, wrench)

    def _read_ahead(self, t: float) -> np.ndarray:
        """W_E at t, with the tape refilled from t on the stamp grid (whole nanoseconds) of the last step."""
        step_ns = round((t - self._last) * 1e9) if self._last is not None and t > self._last else 0
        times = (round(t * 1e9) + step_ns * np.arange(PREDICTION_TAPE if step_ns > 0 else 1)) / 1e9
        times[0] = t
        self._tape = dict(zip(times.tolist(), self.load.tool_wrenches(times)))
        return self._tape[t]


class ControllerRun:
    """Law + reference trajectory + cutting-load predictor of one run."""

    def __init__(
        self,
        robot: RobotModel,
        config: ControllerConfig,
        trajectory: JointWaypoints | StreamedTrajectory,
        cutting_values: Mapping[str, Any],
        plan_info: PlanInfo,
    ) -> None:
        """``cutting_values``: the node's values (cutting.*, tf_rate)."""
        self.robot, self.trajectory = robot, trajectory
        self.cutting_values, self.plan_info = cutting_values, plan_info
        self.switch = BumplessSwitch(self.build_law(config), config.blend_time)
        self.config = config
        self.started = False
        self.frame_tree = FrameTree(robot)  # its own Pinocchio Data
        self.tool_error_sampler = RateSampler(cutting_values["tf_rate"])
        # numba loads (or compiles) the sampler's and the RNEA's kernels now, not at the first step, where a lockstep
        # peer waits only its state timeout
        still = np.tile(robot.home, (2, 1))
        JointWaypoints(robot.joint_names, np.array([0.0, 1.0]), still, 0.0 * still, 0.0 * still).sample(0.5)
        robot.inverse_dynamics(robot.home, 0.0 * robot.home, 0.0 * robot.home)

    def build_law(self, config: ControllerConfig):
        """The law of ``config``; ID laws get their own cutting-load prediction Q̂ (PD1: case 1, PD2: case 2)."""
        predictor = None
        if config.cutting_coefficients is not None:
            setup = cutting_setup(
                {**self.cutting_values, "cutting.enabled": True},
                CuttingSchedule.from_plan_info(self.plan_info),
                coefficient_set=config.cutting_coefficients,
            )
            predictor = CuttingPrediction(CuttingLoad(self.robot, setup))
        return config.build(self.robot, predictor)

    def switch_law(self, config: ControllerConfig, q: np.ndarray, qd: np.ndarray) -> None:
        """Switch to the law of ``config`` at the next step, bumplessly (see laws.BumplessSwitch)."""
        self.switch.switch_to(self.build_law(config), MeasuredState(q, qd))
        self.switch.blend_time, self.config = config.blend_time, config

    def tool_error(self, stamp_ns: int, q: np.ndarray, q_d: np.ndarray) -> np.ndarray | None:
        """Tool position error p(q) − p(q_d) in the jig frame [m] if /millbot/tool_error is due at ``stamp_ns``
        (every tf_rate of simulation time, the stamps of /tf), else None; asked once per answered state."""
        return self.frame_tree.tool_position_error(q, q_d) if self.tool_error_sampler.due(stamp_ns) else None

    def tool_errors_of_states(self, stamps_ns: np.ndarray, q: np.ndarray, q_d: np.ndarray) -> dict[int, np.ndarray]:
        """``tool_error`` of consecutive states at once (asked in order), from their stamps, q and q_d: {index: error}
        of the stamps due."""
        due = self.tool_error_sampler.due_many(stamps_ns)
        return {int(k): self.frame_tree.tool_position_error(q[k], q_d[k]) for k in np.flatnonzero(due)}

    def compute(
        self, t: float, q: np.ndarray, qd: np.ndarray, block: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(τ, q_d, q̇_d, controller-state block 9 × n) for the measured state at time t; the block is written into
        ``block`` when given."""
        state = MeasuredState(q, qd)
        if not self.started:
            self.switch.reset(state)
            self.started = True
        reference = JointReference(*self.trajectory.sample(t))
        tau = self.switch.compute(t, state, reference)
        law = self.switch.law
        tau_d = getattr(law, "last_tau_d", None)  # the fuzzy laws computed it already this step
        if tau_d is None:
            tau_d = self.robot.inverse_dynamics(*reference)
        if block is None:
            block = np.empty((STATE_ROWS, self.robot.n_joints))
        np.subtract(q, reference.q, out=block[0])
        np.subtract(qd, reference.qd, out=block[1])
        np.subtract(tau, tau_d, out=block[2])
        block[3] = tau_d
        output = getattr(law, "last_output", None)
        block[4:] = 0.0 if output is None else output.activation.T
        return tau, reference.q, reference.qd, block
