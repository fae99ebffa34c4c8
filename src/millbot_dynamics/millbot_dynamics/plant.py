"""Plant simulator core: M q̈ + C q̇ + G = τ + Q_cut integrated with a zero-order-hold drive torque.

Seed 004 Eq. 18 / seed 000 Eq. 8 (sign convention: see model.py). The drive torque τ_k is held constant over
each control period [t_k, t_k+1); the period is split into ``substeps`` fixed RK4 steps; the cutting load of a
substep is Q_cut = J_relᵀ W_E at its start: the tool-frame wrench W_E at that time mapped through the actual state
there, held over the substep. W_E is a function of time only (the plan's spindle, feed and heading; the disturbance —
scale, seeded noise held over its own period, or a replayed series — too), so runs are reproducible and the same at
every control rate, and it is read from a tape computed TAPE_STEPS periods at a time.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from millbot_cutting.disturbance import Disturbance

from .articulated import ChainArrays, generalized_force_of_tool_wrench, plant_step
from .cutting_load import CuttingLoad
from .model import RobotModel


@dataclass(frozen=True)
class PlantSettings:
    """Integration settings: control rate (Hz), RK4 substeps per period, optional |τ| limits."""

    control_rate: float = 1000.0
    substeps: int = 1
    torque_limit: tuple[float, ...] | None = None

    def __post_init__(self) -> None:
        if not np.isfinite(self.control_rate) or self.control_rate <= 0:
            raise ValueError(f"plant.control_rate must be positive, got {self.control_rate}")
        if abs(1e9 / self.control_rate - round(1e9 / self.control_rate)) > 1e-6:
            raise ValueError(
                f"plant.control_rate {self.control_rate} Hz: the period must be a whole number of nanoseconds"
            )
        if int(self.substeps) != self.substeps or self.substeps < 1:
            raise ValueError(f"plant.substeps must be an integer >= 1, got {self.substeps}")
        if self.torque_limit is not None and any(not np.isfinite(v) or v <= 0 for v in self.torque_limit):
            raise ValueError(f"plant.torque_limit entries must be positive, got {self.torque_limit}")

    @property
    def period_ns(self) -> int:
        """Control period in whole nanoseconds (the stamps on the wire are k · period_ns)."""
        return int(round(1e9 / self.control_rate))

    @property
    def period(self) -> float:
        """Control period dt (s), = period_ns / 1e9."""
        return self.period_ns / 1e9


@dataclass(frozen=True)
class PlantState:
    """State after a control step: time, q, q̇, the applied τ and the cutting load of the last substep."""

    step: int
    t: float
    q: np.ndarray
    qd: np.ndarray
    applied_torque: np.ndarray
    generalized_force: np.ndarray
    tool_wrench: np.ndarray


TAPE_STEPS = 64  # control periods of cutting wrench computed in one batch (a few hundred µs at the seeds' tool)


class Plant:
    """Fixed-step simulator of the robot under drive torques and the cutting load."""

    def __init__(
        self,
        robot: RobotModel,
        settings: PlantSettings,
        cutting: CuttingLoad | None = None,
        disturbance: Disturbance | None = None,
    ) -> None:
        self.robot, self.settings, self.cutting, self.disturbance = robot, settings, cutting, disturbance
        n = robot.n_joints
        if settings.torque_limit is not None and len(settings.torque_limit) != n:
            raise ValueError(f"plant.torque_limit must have {n} entries, got {len(settings.torque_limit)}")
        self.limit = None if settings.torque_limit is None else np.asarray(settings.torque_limit, float)  # |τ| ≤
        self.chain: ChainArrays = ChainArrays.of_robot(robot)  # the compiled kernels' copy of the model
        self.state = PlantState(0, 0.0, robot.home, np.zeros(n), np.zeros(n), np.zeros(n), np.zeros(6))
        # numba loads (or, with a cold cache, compiles) a kernel at its first call: at start-up, not at the first step,
        # where a lockstep peer waits only its state timeout
        zeros = np.zeros(n)
        plant_step(self.chain, robot.home, zeros, zeros, zeros, 0.0, np.zeros((1, 6)))
        generalized_force_of_tool_wrench(self.chain, robot.home, np.zeros(6))
        self._no_load = np.zeros((settings.substeps, 6))
        self._tape_first, self._tape = 0, self._no_load[:0]  # wrenches of periods _tape_first.. (_substep_wrenches)
        self.feed_hold = False  # True: the feed is stopped (a safe reaction), so is the chip: no cutting load

    def reset(self, q: np.ndarray, qd: np.ndarray) -> PlantState:
        """Start from (q, q̇) at t = 0 (step 0)."""
        q, qd = np.array(q, float), np.array(qd, float)
        wrench = self._no_load[0] if self.cutting is None or self.feed_hold else self._wrenches(np.zeros(1))[0]
        load = generalized_force_of_tool_wrench(self.chain, q, wrench)
        self.state = PlantState(0, 0.0, q, qd, np.zeros(self.robot.n_joints), load, wrench)
        self._tape_first, self._tape = 0, self._no_load[:0]
        return self.state

    def _wrenches(self, times: np.ndarray) -> np.ndarray:
        """(N, 6) W_E at N times, disturbed: a function of time only (the plan's spindle and feed)."""
        return self.cutting.disturbed_wrenches(times, self.disturbance)

    def period_wrenches(self, first: int, count: int) -> np.ndarray:
        """(count, substeps, 6) W_E at the substep ends of the periods that end at steps first..first + count − 1, at
        the very times Plant.step uses, in one batch; zero without cutting or in a feed hold."""
        substeps, period_ns = self.settings.substeps, self.settings.period_ns
        if self.cutting is None or self.feed_hold:
            return np.zeros((count, substeps, 6))
        steps = np.arange(first, first + count)
        times = np.empty((count, substeps))
        starts = (steps - 1) * period_ns / 1e9  # the state times t_k−1 of Plant.step, as it computes them
        times[:, :-1] = starts[:, np.newaxis] + np.arange(1, substeps) * (self.settings.period / substeps)
        times[:, -1] = steps * period_ns / 1e9
        return self._wrenches(times).reshape(count, substeps, 6)

    def _substep_wrenches(self, step: int) -> np.ndarray:
        """(substeps, 6) W_E at the substep ends of the period that ends at ``step`` (zero without cutting or in a
        feed hold), read from the tape, which holds the next TAPE_STEPS periods' wrenches (period_wrenches)."""
        if self.cutting is None or self.feed_hold:
            return self._no_load
        row = step - self._tape_first
        if not 0 <= row < len(self._tape):
            self._tape_first, self._tape, row = step, self.period_wrenches(step, TAPE_STEPS), 0
        return self._tape[row]

    def step(self, torque: np.ndarray) -> PlantState:
        """Advance one control period with τ held constant (ZOH) and return the new state."""
        torque = np.asarray(torque, float)
        n = self.robot.n_joints
        if torque.shape != (n,) or not np.isfinite(torque).all():
            raise ValueError(f"torque must be {n} finite values, got {torque!r}")
        if self.limit is not None:
            torque = np.clip(torque, -self.limit, self.limit)
        state = self.state
        step = state.step + 1
        t = step * self.settings.period_ns / 1e9  # the very time of the stamp on the wire
        wrenches = self._substep_wrenches(step)
        h = self.settings.period / self.settings.substeps
        q, qd, load = plant_step(self.chain, state.q, state.qd, torque, state.generalized_force, h, wrenches)
        self.state = PlantState(step, t, q, qd, torque, load, wrenches[-1])
        return self.state
