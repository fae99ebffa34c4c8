"""Cutting load on the robot: milling wrench in the tool frame → generalized force Q_cut (seed 000 Eqs. 13–26).

The wrench is evaluated on the actual tool: the model frame of millbot_cutting is the feed frame (x along
the feed, z along the tool axis out of the part), which is the tool frame E turned by the plan's feed heading ψ
about z_E (ψ ≡ 0 when x_E follows the tangent, millbot_planner.spin), taken at the actual configuration q, so
the force turns with the actual tool. The spindle turns relative to the tool frame E by the plan's law θ(t)
(seed 000 Eq. 24, one piece per spindle speed), so a tooth sits at θ + ψ in F; the chip load is the planned one,
S_z = v_f/(n Z) of the programmed feed (Eq. 26; a G-code F word changes it) with the tool's own Z, or, without
a feed law, the Cut's S_z. Engagement only inside the plan's cutting intervals. The tilting moments Mx, My about the
tool tip are left out (seed 000 §6 and seed 004 §V
ignore them); Mz about the tool axis is kept. (Scaling S_z with the instantaneous tool velocity was tried and
rejected: a vibrating tool's velocity dwarfs the 3.3 mm/s feed, and the velocity-driven force then feeds the
vibration — an artefact, since a real chip depends on the surface left by the previous tooth, not on the tool's
velocity.) The same class serves the plant (true coefficients) and the ID+PD controller's prediction Q̂ (its own
coefficients), so PD1 predicts exactly what the plant applies when the disturbance is off.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np
from numpy.typing import ArrayLike

from millbot_common.plan_info import PlanInfo
from millbot_common.units import MM
from millbot_cutting import Coefficients, Cut, CuttingModel, Disturbance, cutting_model
from millbot_cutting.tools import Tool

from .articulated import ChainArrays, generalized_force_of_tool_wrench
from .model import RobotModel


def _pieces(pieces: tuple[tuple[float, ...], ...], scale: tuple[float, ...]) -> tuple[tuple[float, ...], ...]:
    """plan_info pieces, each column times its ``scale`` (units at the edge)."""
    return tuple(tuple(value * factor for value, factor in zip(piece, scale)) for piece in pieces)


@dataclass(frozen=True)
class CuttingSchedule:
    """The plan's side of a cut, all piecewise in time t [s] (SI):

    - spindle law: pieces (t_k, θ_k, Ω_k), θ(t) = θ_k + Ω_k (t − t_k) from t_k on (seed 000 Eq. 24), Ω in rad/s:
      the spindle's angle relative to the tool frame E (the motor turns the cutter relative to the flange);
    - cutting intervals [t0, t1);
    - feed law: pieces (t_k, v_f,k) [m/s] of the programmed feed, held from t_k on (none: the Cut's own S_z);
    - feed heading ψ(t): linear between (t, ψ) breakpoints, held at the ends (none: ψ ≡ 0).
    """

    spindle_law: tuple[tuple[float, float, float], ...]
    cutting_intervals: tuple[tuple[float, float], ...] = ()
    feed_law: tuple[tuple[float, float], ...] = ()
    feed_heading: tuple[tuple[float, float], ...] = ()

    def __post_init__(self) -> None:
        if not self.spindle_law:
            raise ValueError("cutting schedule: the spindle law needs at least one piece")
        for name in ("spindle_law", "feed_law", "feed_heading"):
            times = [piece[0] for piece in getattr(self, name)]
            bad = next((k for k in range(1, len(times)) if times[k] <= times[k - 1]), None)
            if bad is not None:
                raise ValueError(
                    f"cutting schedule: {name} times must increase, entry {bad} has t = {times[bad]:g} s "
                    f"after {times[bad - 1]:g} s"
                )
        for name, columns in (("spindle_law", 3), ("cutting_intervals", 2), ("feed_law", 2), ("feed_heading", 2)):
            object.__setattr__(self, f"_{name}", np.array(getattr(self, name), float).reshape(-1, columns))

    @classmethod
    def from_plan_info(cls, info: PlanInfo) -> CuttingSchedule:
        """From /millbot/plan_info (spindle_law in rpm, cutting_intervals, feed_mm_s, feed_heading)."""
        return cls(
            _pieces(info.spindle_law, (1.0, 1.0, 2.0 * math.pi / 60.0)),
            _pieces(info.cutting_intervals, (1.0, 1.0)),
            _pieces(info.feed_mm_s, (1.0, MM)),
            _pieces(info.feed_heading, (1.0, 1.0)),
        )

    @staticmethod
    def _piece(starts: np.ndarray, times: ArrayLike) -> np.ndarray:
        """Index of the piece that holds each time: the last start ≤ t (the first piece before it)."""
        return np.maximum(np.searchsorted(starts, times, side="right") - 1, 0)

    def spindle_piece(self, times: ArrayLike) -> np.ndarray:
        """Index of the spindle-law piece at each time."""
        return self._piece(self._spindle_law[:, 0], times)

    def spindle_angle(self, times: ArrayLike) -> np.ndarray:
        """θ(t) = θ_k + Ω_k (t − t_k) (seed 000 Eq. 24): the spindle's angle relative to the tool frame E."""
        t_k, theta_k, omega = self._spindle_law[self.spindle_piece(times)].T
        return theta_k + omega * (np.asarray(times, float) - t_k)

    def spindle_speed(self, times: ArrayLike) -> np.ndarray:
        """Ω(t) [rad/s] (negative: M4)."""
        return self._spindle_law[self.spindle_piece(times), 2]

    def engaged(self, times: ArrayLike) -> np.ndarray:
        """True inside one of the plan's cutting intervals [t0, t1)."""
        times = np.asarray(times, float)[..., np.newaxis]
        return ((self._cutting_intervals[:, 0] <= times) & (times < self._cutting_intervals[:, 1])).any(axis=-1)

    def feed_piece(self, times: ArrayLike) -> np.ndarray | None:
        """Index of the feed-law piece at each time (None without a feed law)."""
        return self._piece(self._feed_law[:, 0], times) if self.feed_law else None

    def feed_speed(self, times: ArrayLike) -> np.ndarray | None:
        """The programmed feed v_f [m/s] (None without a feed law)."""
        piece = self.feed_piece(times)
        return None if piece is None else self._feed_law[piece, 1]

    def heading(self, times: ArrayLike) -> np.ndarray:
        """ψ(t): angle about z_E from x_E to the feed direction (millbot_planner.spin), linear between breakpoints,
        held at the ends (0 without breakpoints)."""
        if not self.feed_heading:
            return np.zeros(np.shape(times))
        return np.interp(times, self._feed_heading[:, 0], self._feed_heading[:, 1])

    def reversed_cut(self) -> float | None:
        """The first time the plan cuts with the spindle stopped or reversed (Ω ≤ 0, e.g. M4), or None."""
        ends = [piece[0] for piece in self.spindle_law[1:]] + [math.inf]
        for (start, _, omega), end in zip(self.spindle_law, ends):
            cut = next((t0 for t0, t1 in self.cutting_intervals if t0 < end and t1 > start), None)
            if omega <= 0 and cut is not None:
                return max(cut, start)
        return None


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
    _models: dict[tuple[float | None, float], CuttingModel] = field(default_factory=dict, repr=False)  # per (v_f, Ω)

    def __post_init__(self) -> None:
        self._chain = ChainArrays.of_robot(self.robot)
        generalized_force_of_tool_wrench(self._chain, self.robot.home, np.zeros(6))  # load the kernel at start-up

    def tool_wrenches(self, times: ArrayLike) -> np.ndarray:
        """(N, 6) [F; M] the workpiece exerts on the tool, in frame E, at each of N times (seed 000 Eqs. 21–26);
        Mx = My = 0.

        Computed in the feed frame F = E·Rz(ψ) (ψ = the plan's feed heading, 0 when x_E is on the tangent): a
        tooth at angle θ from y_E sits at θ + ψ from y_F; S_z = v_f / (n Z) of the programmed feed; the force
        is then turned into E by Rz(ψ). The wrench depends on time only, so any set of times is one batch: one
        compiled cutting-model call per (feed, spindle speed) piece met."""
        schedule = self.setup.schedule
        times = np.asarray(times, float).reshape(-1)
        wrenches = np.zeros((times.size, 6))
        rows = np.flatnonzero(schedule.engaged(times))
        if not rows.size:
            return wrenches
        at = times[rows]
        psi, speed = schedule.heading(at), schedule.spindle_speed(at)
        angle = schedule.spindle_angle(at) + psi
        feed_piece = schedule.feed_piece(at)
        piece = schedule.spindle_piece(at)
        if feed_piece is not None:
            piece = piece * len(schedule.feed_law) + feed_piece
        forces = np.empty((rows.size, 4))
        for key in np.unique(piece):
            group = np.flatnonzero(piece == key)
            feed = None if feed_piece is None else float(schedule.feed_speed(at[group[0]]))
            forces[group] = self._model(feed, float(speed[group[0]])).forces(angle[group])
        turned = np.flatnonzero(psi)
        c, s = np.cos(psi[turned]), np.sin(psi[turned])
        fx, fy = forces[turned, 0], forces[turned, 1]
        forces[turned, 0], forces[turned, 1] = c * fx - s * fy, s * fx + c * fy
        wrenches[rows[:, np.newaxis], [0, 1, 2, 5]] = forces
        return wrenches

    def _model(self, feed: float | None, spindle_speed: float) -> CuttingModel:
        """The cutting model of one (programmed feed, spindle speed) piece, built once."""
        key = (feed, spindle_speed)
        model = self._models.get(key)
        if model is None:
            model = self._models[key] = cutting_model(self.setup.tool, self.setup.coefficients, self._cut(*key))
        return model

    def _cut(self, feed: float | None, spindle_speed: float) -> Cut:
        """The Cut at programmed feed v_f and spindle speed Ω: S_z = 2π v_f / (|Ω| Z) (the setup's without a feed)."""
        if feed is None:
            return self.setup.cut
        per_tooth = round(
            feed * 2.0 * math.pi / (abs(spindle_speed) * self.setup.tool.flutes), 15
        )  # drop v_f ↔ S_z rounding
        return replace(self.setup.cut, feed_per_tooth=per_tooth)

    def disturbed_wrenches(self, times: ArrayLike, disturbance: Disturbance | None = None) -> np.ndarray:
        """(N, 6) tool-frame wrenches at N times passed through ``disturbance`` (a function of time only, like the
        wrench)."""
        wrenches = self.tool_wrenches(times)
        return wrenches if disturbance is None else disturbance.apply_many(wrenches, times)

    def generalized_force(self, q: np.ndarray, wrench_tool: np.ndarray) -> np.ndarray:
        """Q_cut = J_relᵀ [R_E F; R_E M] of a tool-frame wrench at q (seed 000 Eq. 20), by the kernel the plant steps
        with (so an exact prediction equals the plant's load bit for bit)."""
        return generalized_force_of_tool_wrench(self._chain, q, wrench_tool)
