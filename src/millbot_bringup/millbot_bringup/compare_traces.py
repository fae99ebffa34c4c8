"""What the compare figures draw of a run, gathered window by window (no rclpy): bounded whatever the run's length.

A curve keeps at most about ``max_points`` samples: each bucket's minimum and maximum (``Envelope``, so peaks stay
visible) or every k-th sample (``Stride``, for the tool path drawn as a line in space). The bucket size is fixed
from the number of samples the bag's index announces, so the samples can come in windows (``bag_windows.read_windows``)
and the memory stays that of ``max_points`` samples per curve.
"""

from __future__ import annotations

import hashlib
import math
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from millbot_common.messages import Topic

from .bag_types import ToolPathSeries, Trajectory
from .compare_metrics import RunAnalysis, applied_torque


@dataclass
class _Extremes:
    """The best value per (bucket, column) so far, its sample index and stamp (index −1: none yet)."""

    pick: Callable[..., np.ndarray]  # np.argmin or np.argmax
    better: Callable[..., np.ndarray]  # np.less or np.greater
    padding: float
    value: np.ndarray
    index: np.ndarray
    t: np.ndarray

    @classmethod
    def empty(cls, pick: Callable[..., np.ndarray], better: Callable[..., np.ndarray], padding: float, columns: int):
        return cls(
            pick, better, padding, np.zeros((0, columns)), np.zeros((0, columns), np.int64), np.zeros((0, columns))
        )

    def grow(self, buckets: int) -> None:
        extra = buckets - len(self.value)
        if extra > 0:
            columns = self.value.shape[1]
            self.value = np.vstack([self.value, np.full((extra, columns), self.padding)])
            self.index = np.vstack([self.index, np.full((extra, columns), -1, np.int64)])
            self.t = np.vstack([self.t, np.zeros((extra, columns))])

    def update(self, first_bucket: int, start: int, size: int, t: np.ndarray, y: np.ndarray, offset: int) -> None:
        """Merge samples start … (t, y), the first at position ``offset`` of bucket ``first_bucket``."""
        n, columns = y.shape
        buckets = math.ceil((offset + n) / size)
        self.grow(first_bucket + buckets)
        padded = np.full((buckets * size, columns), self.padding)
        padded[offset : offset + n] = y
        local = self.pick(padded.reshape(buckets, size, columns), axis=1)  # (buckets, columns), first extreme
        position = np.arange(buckets)[:, None] * size + local - offset  # in this window
        inside = (position >= 0) & (position < n)
        position = np.clip(position, 0, n - 1)
        values = y[position, np.arange(columns)]
        rows = slice(first_bucket, first_bucket + buckets)
        stored = self.value[rows]
        beats = self.better(values, stored) | (np.isnan(values) & ~np.isnan(stored))  # argmin/argmax: the first NaN
        replace = inside & ((self.index[rows] < 0) | beats)
        self.value[rows] = np.where(replace, values, stored)
        self.index[rows] = np.where(replace, start + position, self.index[rows])
        self.t[rows] = np.where(replace, t[position], self.t[rows])


PLANNED_POSES = 100
"""Poses of /millbot/tool_path marked in the tool-path figure."""


class Envelope:
    """Each bucket's min and max of the columns of (t, y), buckets over the sample count; first and last kept too.

    With ``expected`` ≤ ``max_points`` every sample is kept. Else the buckets hold ⌈expected / (max_points // 2)⌉
    samples, so at most about ``max_points`` + 2 samples per column come out for up to ``expected`` samples (more
    samples than expected make more buckets; far fewer use fewer, coarser ones than their own count would).
    """

    def __init__(self, expected: int, max_points: int, columns: int) -> None:
        self.columns = columns
        self.keep_all = expected <= max_points
        self.size = 1 if self.keep_all else math.ceil(expected / max(1, max_points // 2))
        self.count = 0
        self._kept: list[tuple[np.ndarray, np.ndarray]] = []
        self._extremes = (
            _Extremes.empty(np.argmin, np.less, np.inf, columns),
            _Extremes.empty(np.argmax, np.greater, -np.inf, columns),
        )
        self._ends: list[tuple[int, float, np.ndarray]] = []  # (index, t, y) of the first and the latest sample

    def add(self, t: np.ndarray, y: np.ndarray) -> None:
        """The next samples: t (N,), y (N, columns)."""
        n = len(t)
        if n == 0:
            return
        t = np.asarray(t, dtype=float)
        y = np.asarray(y, dtype=float).reshape(n, self.columns)
        if self.keep_all:
            self._kept.append((t.copy(), y.copy()))
        else:
            for extremes in self._extremes:
                extremes.update(self.count // self.size, self.count, self.size, t, y, self.count % self.size)
            latest = (self.count + n - 1, float(t[-1]), y[-1].copy())
            self._ends = [self._ends[0] if self._ends else (0, float(t[0]), y[0].copy()), latest]
        self.count += n

    def curves(self) -> list[tuple[np.ndarray, np.ndarray]]:
        """(t, y) of every column, in sample order."""
        if self.keep_all or self.count == 0:
            t = np.concatenate([k[0] for k in self._kept]) if self._kept else np.zeros(0)
            y = np.concatenate([k[1] for k in self._kept]) if self._kept else np.zeros((0, self.columns))
            return [(t, y[:, j]) for j in range(self.columns)]
        curves = []
        for j in range(self.columns):
            picks = {index: (stamp, y[j]) for index, stamp, y in self._ends}
            for extremes in self._extremes:
                valid = extremes.index[:, j] >= 0
                picks.update(
                    zip(extremes.index[valid, j].tolist(), zip(extremes.t[valid, j], extremes.value[valid, j]))
                )
            order = sorted(picks)
            curves.append((np.array([picks[i][0] for i in order]), np.array([picks[i][1] for i in order])))
        return curves


def plan_curves(t: np.ndarray, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray, max_points: int = 4000):
    """The envelopes of q, q̇, q̈ (N, n) of a whole plan, as ``compare_figures.joint_trajectory_figure`` draws them."""
    rows = np.hstack([q, qd, qdd])
    curves = Envelope(len(t), max_points, rows.shape[1])
    curves.add(t, rows)
    return curves.curves()


class Stride:
    """Every k-th sample (k from the expected count, so at most about ``max_points`` come out) of (N, columns) rows."""

    def __init__(self, expected: int, max_points: int) -> None:
        self.step = max(1, math.ceil(expected / max_points))
        self.count = 0
        self._kept: list[np.ndarray] = []

    def add(self, rows: np.ndarray) -> None:
        """The next samples' rows."""
        first = (-self.count) % self.step
        self._kept.append(np.array(rows[first :: self.step]))
        self.count += len(rows)

    def rows(self, columns: int) -> np.ndarray:
        """The kept rows (K, columns)."""
        return np.concatenate(self._kept) if self._kept else np.zeros((0, columns))


@dataclass(eq=False)
class RunTraces:
    """The decimated curves of one run that ``compare_figures`` draws (``add`` every window's analysis in order)."""

    label: str
    key: str
    max_points: int
    counts: dict[str, int] = field(default_factory=dict)  # messages per topic of the whole bag (sizes the buckets)
    joint_names: tuple[str, ...] = ()
    joint_units: tuple[str, ...] = ()
    torque_units: tuple[str, ...] = ()
    plan: Envelope | None = None  # q, q̇, q̈ of every joint: columns (row · n + joint), rows q, q̇, q̈
    plan_joint_names: tuple[str, ...] = ()
    plan_digest: str = ""
    planned_poses: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))  # about 100 of /millbot/tool_path
    planned_frame: str = ""
    has_memberships: bool = False
    desired_digest: str = ""
    curves: dict[str, Envelope] = field(default_factory=dict)
    paths: dict[str, Stride] = field(default_factory=dict)
    _desired_hash: Any = field(default_factory=hashlib.sha1)  # over the desired tool positions so far

    def _envelope(self, name: str, topic: str, columns: int) -> Envelope:
        if name not in self.curves:
            self.curves[name] = Envelope(self.counts.get(topic, 0), self.max_points, columns)
        return self.curves[name]

    def _stride(self, name: str) -> Stride:
        if name not in self.paths:
            self.paths[name] = Stride(self.counts.get(Topic.JOINT_STATES, 0), self.max_points)
        return self.paths[name]

    def add(self, analysis: RunAnalysis) -> None:
        """The curves of the next window."""
        run = analysis.run
        n = len(run.joint_names)
        first = not self.joint_names
        if first:
            self.counts = run.message_counts
            self.joint_names, self.joint_units, self.torque_units = (
                run.joint_names,
                analysis.joint_units,
                analysis.torque_units,
            )
        self._envelope("position_error", Topic.JOINT_STATES, n).add(analysis.t, analysis.position_error)
        self._envelope("torque", Topic.JOINT_STATES, n).add(*applied_torque(analysis, first))
        tool = np.column_stack(
            [analysis.tool_position_error, analysis.tool_position_error_norm, analysis.tool_orientation_error]
        )
        self._envelope("tool_error", Topic.JOINT_STATES, 5).add(analysis.t, tool)
        self._stride("tool_position").add(analysis.tool_position)
        self._stride("tool_position_desired").add(analysis.tool_position_desired)
        self._desired_hash.update(np.ascontiguousarray(analysis.tool_position_desired).tobytes())
        self.desired_digest = self._desired_hash.hexdigest()
        wrench = run.cutting_wrench
        self._envelope("cutting_wrench", Topic.CUTTING_WRENCH, 6).add(wrench.t, wrench.values)
        state = run.controller_state
        memberships = state.memberships  # (N, terms, joints)
        self.has_memberships |= bool(len(state.t) and np.any(memberships))
        terms = memberships.shape[1]
        self._envelope("memberships", Topic.CONTROLLER_STATE, terms * n).add(
            state.t, memberships.reshape(len(state.t), terms * n)
        )

    def add_plan(
        self,
        trajectories: Iterable[Trajectory],
        waypoints: int,
        tool_paths: Iterable[ToolPathSeries],
        poses: int,
    ) -> None:
        """The plan, chunk by chunk in order (chunk k + 1 repeats chunk k's last waypoint): ``waypoints`` and
        ``poses`` in all."""
        digest = hashlib.sha1()
        for k, chunk in enumerate(trajectories):
            first = 0 if k == 0 else 1
            rows = np.hstack([chunk.q[first:], chunk.qd[first:], chunk.qdd[first:]])
            if self.plan is None:
                self.plan_joint_names = chunk.joint_names
                self.plan = Envelope(waypoints, self.max_points, rows.shape[1])
            self.plan.add(chunk.t[first:], rows)
            digest.update(np.ascontiguousarray(chunk.q[first:]).tobytes())
        self.plan_digest = digest.hexdigest() if self.plan is not None else ""
        sampled = Stride(poses, PLANNED_POSES)
        for k, chunk in enumerate(tool_paths):
            sampled.add(chunk.positions[0 if k == 0 else 1 :])
            self.planned_frame = chunk.frame_id
        self.planned_poses = sampled.rows(3)

    def curve(self, name: str) -> list[tuple[np.ndarray, np.ndarray]]:
        """(t, y) of every column of a curve ([] if the run had none)."""
        return self.curves[name].curves() if name in self.curves else []

    def path(self, name: str) -> np.ndarray:
        """The kept rows of a stride-sampled path (K, 3) [m]."""
        return self.paths[name].rows(3) if name in self.paths else np.zeros((0, 3))
