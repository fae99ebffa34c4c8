"""Joint trajectory type shared by planner (producer), controller and plant (consumers), SI units."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class JointTrajectory:
    """Joint trajectory q, q̇, q̈ sampled at times t (seed 002 Eqs. 14–16; seed 000 Eq. 7)."""

    joint_names: tuple[str, ...]
    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray

    def __post_init__(self) -> None:
        count, n = len(self.t), len(self.joint_names)
        for name in ("q", "qd", "qdd"):
            if getattr(self, name).shape != (count, n):
                raise ValueError(f"trajectory.{name} must have shape ({count}, {n}), got {getattr(self, name).shape}")
        if count == 0 or np.any(np.diff(self.t) <= 0):
            raise ValueError("trajectory times must be non-empty and strictly increasing")

    @property
    def duration(self) -> float:
        """Time of the last sample (s)."""
        return float(self.t[-1])

    def sample(self, time: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(q_d, q̇_d, q̈_d) at ``time``: exact at sample times, linear in between, held outside."""
        last = len(self.t) - 1
        if last > 0:  # uniform sampling (the planner's): guess the index, then correct it
            guess = min(max(int((time - self.t[0]) / (self.t[1] - self.t[0]) + 0.5), 0), last)
            if abs(time - self.t[guess]) < 1e-12:
                return self.q[guess], self.qd[guess], self.qdd[guess]
        index = min(max(int(np.searchsorted(self.t, time, side="right")) - 1, 0), last)
        if index == last or time <= self.t[index] or abs(time - self.t[index]) < 1e-12:
            return self.q[index], self.qd[index], self.qdd[index]
        w = (time - self.t[index]) / (self.t[index + 1] - self.t[index])
        return tuple((1 - w) * x[index] + w * x[index + 1] for x in (self.q, self.qd, self.qdd))

    def as_transmitted(self) -> JointTrajectory:
        """The trajectory as a subscriber rebuilds it from the message: times rounded to whole nanoseconds."""
        return JointTrajectory(self.joint_names, np.round(self.t * 1e9).astype(np.int64) / 1e9, self.q, self.qd, self.qdd)
