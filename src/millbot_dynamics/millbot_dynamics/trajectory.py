"""Joint trajectory type shared by planner (producer), controller and plant (consumers), SI units.

The planner samples waypoints (q, q̇, q̈) at the plan rate; consumers evaluate the reference at any instant
by quintic Hermite interpolation of the two waypoints around it (the convention of ros2_controllers'
joint_trajectory_controller): q, q̇, q̈ are consistent derivatives of one quintic per interval, exact at the
waypoints, C² across them. The plan travels in chunks (``JointWaypoints.chunks``): consecutive pieces that
share their boundary waypoint; ``StreamedTrajectory`` re-assembles them in order, refuses gaps and drops the
waypoints its sampling has passed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numba
import numpy as np

from millbot_common.cdr import decode_joint_trajectory
from millbot_common.messages import chunk_bounds

# Quintic Hermite basis on s ∈ [0, 1]: rows d⁰/ds⁰, d/ds, d²/ds² of the weights of
# (q0, h·q̇0, h²·q̈0, q1, h·q̇1, h²·q̈1), as polynomial coefficients of (1, s, s², s³, s⁴, s⁵).
_BASIS = np.array(
    [
        [1, 0, 0, -10, 15, -6],
        [0, 1, 0, -6, 8, -3],
        [0, 0, 0.5, -1.5, 1.5, -0.5],
        [0, 0, 0, 10, -15, 6],
        [0, 0, 0, -4, 7, -3],
        [0, 0, 0, 0.5, -1, 0.5],
    ],
    dtype=float,
)
_POWERS = np.arange(6)
# rows (d, j): coefficients of s^0..s^5 in the d-th s-derivative of weight j (d = 0, 1, 2)
_DERIVED = np.vstack(
    [
        _BASIS,
        np.c_[_BASIS[:, 1:] * _POWERS[1:], np.zeros(6)],
        np.c_[_BASIS[:, 2:] * (_POWERS[2:] * (_POWERS[2:] - 1)), np.zeros((6, 2))],
    ]
)


@numba.njit(cache=True, nogil=True)
def _sample_one(t, q, qd, qdd, time, hint, out):  # pragma: no cover - compiled
    """out = (q_d, q̇_d, q̈_d) at ``time``: the waypoint itself at (1e-12 s of) a waypoint time, the quintic Hermite
    of the interval around it in between, held outside; hint[0]: the interval sampled last (−1: none), tried first."""
    last, n = t.size - 1, q.shape[1]
    index = -1  # a waypoint to return, or the interval to interpolate (hermite)
    hermite = False
    if last > 0:  # uniform waypoints (the planner's): guess the index, then correct it
        guess = min(max(int((time - t[0]) / (t[1] - t[0]) + 0.5), 0), last)
        if abs(time - t[guess]) < 1e-12:
            index = guess
    if index < 0:
        interval = hint[0]  # consecutive control steps fall into the interval sampled last
        if 0 <= interval < last and time < t[interval + 1] and time - t[interval] >= 1e-12:
            index, hermite = interval, True
        else:
            index = min(max(np.searchsorted(t, time, side="right") - 1, 0), last)
            hermite = not (index == last or time <= t[index] or abs(time - t[index]) < 1e-12)
    if not hermite:
        for j in range(n):
            out[0, j], out[1, j], out[2, j] = q[index, j], qd[index, j], qdd[index, j]
        return
    hint[0] = index
    h = t[index + 1] - t[index]
    s = (time - t[index]) / h
    s2 = s * s
    powers = (1.0, s, s2, s2 * s, s2 * s2, s2 * s2 * s)
    weights = np.empty(18)
    for r in range(18):  # weights of (q0, h q̇0, h² q̈0, q1, h q̇1, h² q̈1) in d⁰, d¹, d² (rows of _DERIVED)
        total = 0.0
        for c in range(6):
            total += _DERIVED[r, c] * powers[c]
        weights[r] = total
    for j in range(n):
        data = (
            q[index, j],
            h * qd[index, j],
            h * h * qdd[index, j],
            q[index + 1, j],
            h * qd[index + 1, j],
            h * h * qdd[index + 1, j],
        )
        for d in range(3):
            total = 0.0
            for c in range(6):
                total += weights[6 * d + c] * data[c]
            out[d, j] = total
        out[1, j] /= h
        out[2, j] /= h * h


@numba.njit(cache=True, nogil=True)
def _sample(t, q, qd, qdd, times, hint, out):  # pragma: no cover - compiled
    """out[m] = _sample_one at times[m]."""
    for m in range(times.size):
        _sample_one(t, q, qd, qdd, times[m], hint, out[m])


class TrajectoryChunkError(ValueError):
    """A plan chunk does not continue the plan received so far (out of order, gap, other joints)."""


@dataclass(frozen=True)
class JointWaypoints:
    """Joint trajectory waypoints q, q̇, q̈ at times t (seed 002 Eqs. 14–16; seed 000 Eq. 7)."""

    joint_names: tuple[str, ...]
    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    hint: np.ndarray = field(  # the interval sampled last (_sample_one): consecutive control steps fall into it
        default_factory=lambda: np.full(1, -1, np.int64), init=False, repr=False, compare=False
    )

    def __post_init__(self) -> None:
        count, n = len(self.t), len(self.joint_names)
        for name in ("q", "qd", "qdd"):
            if getattr(self, name).shape != (count, n):
                raise ValueError(f"trajectory.{name} must have shape ({count}, {n}), got {getattr(self, name).shape}")
        if count == 0 or np.any(np.diff(self.t) <= 0):
            raise ValueError("trajectory times must be non-empty and strictly increasing")

    @property
    def duration(self) -> float:
        """Time of the last waypoint (s)."""
        return float(self.t[-1])

    def sample(self, time: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(q_d, q̇_d, q̈_d) at ``time``: the waypoint itself at waypoint times, quintic Hermite in between, held
        outside."""
        out = np.empty((3, len(self.joint_names)))
        _sample_one(self.t, self.q, self.qd, self.qdd, float(time), self.hint, out)
        return out[0], out[1], out[2]

    def sample_many(self, times: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``sample`` at every time of ``times`` (K,) at once: arrays (K, n)."""
        times = np.asarray(times, float).reshape(-1)
        out = np.empty((times.size, 3, len(self.joint_names)))
        _sample(self.t, self.q, self.qd, self.qdd, times, self.hint, out)
        return out[:, 0], out[:, 1], out[:, 2]

    @classmethod
    def from_message(cls, raw: bytes | memoryview) -> JointWaypoints:
        """A serialized /millbot/trajectory message (one plan chunk), decoded by the vectorised codec, with the times
        of ``as_transmitted``."""
        arrays = decode_joint_trajectory(raw)
        return cls(
            arrays.joint_names, arrays.time_from_start, arrays.positions, arrays.velocities, arrays.accelerations
        ).as_transmitted()

    def as_transmitted(self) -> JointWaypoints:
        """The trajectory as a subscriber rebuilds it from the message: times rounded to whole nanoseconds."""
        return JointWaypoints(
            self.joint_names, np.round(self.t * 1e9).astype(np.int64) / 1e9, self.q, self.qd, self.qdd
        )

    def chunks(self, waypoints: int) -> list[JointWaypoints]:
        """Consecutive pieces of at most ``waypoints`` (≥ 2) waypoints; piece k+1 starts with the last waypoint of
        piece k."""
        bounds = chunk_bounds(len(self.t), waypoints)
        return [
            JointWaypoints(self.joint_names, self.t[a:b], self.q[a:b], self.qd[a:b], self.qdd[a:b]) for a, b in bounds
        ]


class StreamedTrajectory:
    """The plan re-assembled from its chunks in order (``JointWaypoints.chunks``); samples like the whole plan.

    Sampled in time order (a controller's states), it keeps only the waypoints from the interval sampled last on:
    each chunk appended drops those before it, so a plan that arrives chunk by chunk (the planner's ``plan_lead_s``)
    is held a few chunks at a time. Sampling before the waypoints kept is refused."""

    def __init__(self, joint_names: tuple[str, ...]) -> None:
        self.joint_names = tuple(joint_names)
        self.trajectory: JointWaypoints | None = None
        self.chunk_count = 0
        self.sampled = -math.inf  # the latest time sampled

    @property
    def end_time(self) -> float:
        """Time of the last waypoint received (−inf before the first chunk)."""
        return -math.inf if self.trajectory is None else self.trajectory.duration

    def append(self, chunk: JointWaypoints) -> None:
        """Add the next chunk; it must start at the last waypoint received (1 ns tolerance) with equal values."""
        where = f"plan chunk {self.chunk_count}"
        if tuple(chunk.joint_names) != self.joint_names:
            raise TrajectoryChunkError(
                f"{where}: joints {list(chunk.joint_names)} differ from {list(self.joint_names)}"
            )
        if self.trajectory is None:
            if abs(chunk.t[0]) > 1e-9:
                raise TrajectoryChunkError(
                    f"{where} starts at t = {chunk.t[0]:.9f} s, not at 0: chunks are missing "
                    "before it (out of order or lost)"
                )
            self.trajectory = chunk
        else:
            previous = self.trajectory
            gap = chunk.t[0] - previous.duration
            if abs(gap) > 1e-9 or not all(
                np.array_equal(getattr(chunk, x)[0], getattr(previous, x)[-1]) for x in ("q", "qd", "qdd")
            ):
                kind = "a gap" if gap > 1e-9 else "out of order" if gap < -1e-9 else "a different boundary waypoint"
                raise TrajectoryChunkError(
                    f"{where} starts at t = {chunk.t[0]:.9f} s but the plan received so far ends "
                    f"at t = {previous.duration:.9f} s: {kind}"
                )
            keep = max(int(np.searchsorted(previous.t, self.sampled, side="right")) - 1, 0)  # the interval sampled last
            self.trajectory = JointWaypoints(
                self.joint_names,
                *(
                    np.concatenate([getattr(previous, x)[keep:], getattr(chunk, x)[1:]])
                    for x in ("t", "q", "qd", "qdd")
                ),
            )
        self.chunk_count += 1

    def covers(self, time: float) -> bool:
        """True if the waypoints received so far reach ``time``."""
        return time <= self.end_time + 1e-12

    def sample(self, time: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``JointWaypoints.sample`` of the plan received so far."""
        if self.trajectory is None:
            raise TrajectoryChunkError("no plan chunk received yet")
        first = float(self.trajectory.t[0])
        if time < first - 1e-12:
            raise TrajectoryChunkError(
                f"t = {time:.9f} s is before the waypoints kept (from t = {first:.9f} s): "
                "the plan is sampled in time order"
            )
        self.sampled = max(self.sampled, time)
        return self.trajectory.sample(time)
