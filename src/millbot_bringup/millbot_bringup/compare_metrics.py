"""Metrics of recorded runs (no rclpy): desired trajectory, joint and tool-path errors, settling time, torques.

Definitions (every run separately, on its /joint_states samples t_k):

- desired joint position q_d(t_k): the planned trajectory (/millbot/trajectory, time_from_start = simulation
  time) interpolated as the controller does (quintic Hermite through q, q̇, q̈; exact at the waypoints);
  samples outside the plan's time span are not evaluated. Without a trajectory in the bag, the q_d of the
  /millbot/command with the same stamp is used.
- joint position error e = q − q_d (seed 000 Figs. 11, 13): RMS and max |e| per joint [rad, m].
- tool-path error in the jig frame (seed 000 Figs. 12, 14, 19, 20): the actual tool pose
  {}^dA_E(q) and the desired {}^dA_E(q_d) from the robot named by plan_info ``robot``
  (``millbot_dynamics.load_robot``, seed 004 Eq. 13); position error p − p_d [m, reported in mm] and
  orientation error = rotation angle of R_dᵀR [rad], from ‖R − R_d‖_F = 2√2·sin(θ/2).
- settling time: the first time (from the first evaluated sample) after which the tool position error
  norm stays below ``settling_threshold_m`` (default 10 µm) until the end; NaN when it never does.
- joint torque: the applied effort of /joint_states without the k = 0 zeros; peak max|τ| and RMS per
  joint [N·m, N] (seed 004 Fig. 9).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from millbot_common.messages import Topic, seconds_to_ns
from millbot_dynamics import RobotModel, load_robot
from millbot_dynamics.trajectory import JointWaypoints
from millbot_planner import ik_kernels

from .bag_types import BagError, Run, control_law

DEFAULT_SETTLING_THRESHOLD_M = 10e-6


@dataclass(frozen=True, eq=False)
class RunAnalysis:
    """The evaluated samples of one run: desired q_d, errors and tool poses in the jig frame."""

    run: Run
    label: str
    key: str
    joint_units: tuple[str, ...]
    t: np.ndarray
    q_desired: np.ndarray
    position_error: np.ndarray
    tool_position: np.ndarray
    tool_position_desired: np.ndarray
    tool_orientation_error: np.ndarray

    @property
    def tool_position_error(self) -> np.ndarray:
        """p − p_d in the jig frame, (N, 3) [m]."""
        return self.tool_position - self.tool_position_desired

    @property
    def tool_position_error_norm(self) -> np.ndarray:
        """‖p − p_d‖ (N,) [m]."""
        return np.linalg.norm(self.tool_position_error, axis=1)

    @property
    def torque_units(self) -> tuple[str, ...]:
        """N·m for revolute joints, N for prismatic ones."""
        return tuple("N" if unit == "m" else "N·m" for unit in self.joint_units)


@dataclass(frozen=True, eq=False)
class RunMetrics:
    """The summary numbers of one run (SI; see the module docstring for the definitions)."""

    label: str
    bag: Path
    law: str
    complete: bool
    duration_s: float
    samples: int
    joint_names: tuple[str, ...]
    joint_units: tuple[str, ...]
    position_error_rms: np.ndarray
    position_error_max: np.ndarray
    tool_position_error_rms_m: float
    tool_position_error_max_m: float
    tool_orientation_error_rms_rad: float
    tool_orientation_error_max_rad: float
    settling_time_s: float
    torque_peak: np.ndarray
    torque_rms: np.ndarray


def orientation_error(rotation: np.ndarray, rotation_desired: np.ndarray) -> np.ndarray:
    """Rotation angle θ of R_dᵀR for stacks (N, 3, 3), via ‖R − R_d‖_F = 2√2 sin(θ/2) (accurate for small θ)."""
    chord = np.linalg.norm(rotation - rotation_desired, axis=(1, 2)) / (2.0 * math.sqrt(2.0))
    return 2.0 * np.arcsin(np.clip(chord, 0.0, 1.0))


class Kinematics:
    """Robot models by name (each loaded once) and the tool poses of joint trajectories."""

    def __init__(self) -> None:
        self._robots: dict[str, RobotModel] = {}

    def robot(self, name: str) -> RobotModel:
        """``millbot_dynamics.load_robot(name)``, loaded once."""
        if name not in self._robots:
            self._robots[name] = load_robot(name)
        return self._robots[name]

    def joint_units(self, name: str) -> tuple[str, ...]:
        """'m' for prismatic joints, 'rad' for revolute ones, in q order."""
        model = self.robot(name).model
        return tuple("m" if j.shortname().startswith("JointModelP") else "rad" for j in model.joints[1:])

    def tool_poses(self, name: str, q: np.ndarray) -> np.ndarray:
        """{}^dA_E(q_k) for every row, (N, 4, 4) (compiled: ``ik_kernels.tool_poses``)."""
        poses = np.empty((len(q), 4, 4))
        geometry = ik_kernels.robot_geometry(self.robot(name))
        ik_kernels.tool_poses(*geometry.arrays, np.ascontiguousarray(q, float), poses)
        return poses


def _desired(run: Run) -> tuple[np.ndarray, np.ndarray]:
    """(mask of evaluated /joint_states samples, q_d at those samples)."""
    plan = run.trajectory
    if plan is not None and len(plan.t) >= 2:
        if np.any(np.diff(plan.t) <= 0):
            raise BagError(f"{run.bag}: /millbot/trajectory times are not increasing")
        stamps, plan_span = seconds_to_ns(run.t), seconds_to_ns(plan.t[[0, -1]])
        mask = (stamps >= plan_span[0]) & (stamps <= plan_span[-1])
        times = run.t[mask]
        if len(times) == 0:
            return mask, np.zeros((0, len(plan.joint_names)))
        # the waypoints around these samples only (the Hermite of a sample uses its interval's two ends)
        first = max(int(np.searchsorted(plan.t, times.min(), side="right")) - 2, 0)
        end = min(int(np.searchsorted(plan.t, times.max(), side="left")) + 2, len(plan.t))
        part = slice(first, end)
        reference = JointWaypoints(plan.joint_names, plan.t[part], plan.q[part], plan.qd[part], plan.qdd[part])
        return mask, reference.sample_many(times)[0]  # the controller's quintic Hermite, exact at waypoints
    command = run.command
    if len(command.t) == 0 and run.message_counts.get(Topic.COMMAND):  # a window of a bag with commands elsewhere
        return np.zeros(len(run.t), bool), np.zeros((0, len(run.joint_names)))
    if len(command.t) == 0:
        raise BagError(f"{run.bag}: neither /millbot/trajectory nor /millbot/command gives the desired q_d")
    stamps, command_stamps = seconds_to_ns(run.t), seconds_to_ns(command.t)
    index = np.clip(np.searchsorted(command_stamps, stamps), 0, len(command_stamps) - 1)
    mask = command_stamps[index] == stamps
    return mask, command.position[index[mask]]


def analyse_run(run: Run, label: str, kinematics: Kinematics | None = None, key: str | None = None) -> RunAnalysis:
    """Desired trajectory, joint errors and tool-path errors of one run (see the module docstring)."""
    kinematics = kinematics or Kinematics()
    robot = run.plan_info.get("robot")
    if not isinstance(robot, str) or not robot:
        raise BagError(f"{run.bag}: /millbot/plan_info has no 'robot' (needed for the tool pose)")
    if kinematics.robot(robot).joint_names != run.joint_names:
        raise BagError(
            f"{run.bag}: robot '{robot}' has joints {kinematics.robot(robot).joint_names}, "
            f"/joint_states has {run.joint_names}"
        )
    mask, q_desired = _desired(run)
    q = run.q[mask]
    actual = kinematics.tool_poses(robot, q)
    desired = kinematics.tool_poses(robot, q_desired)
    units = kinematics.joint_units(robot)
    return RunAnalysis(
        run,
        label,
        key or run.name,
        units,
        run.t[mask],
        q_desired,
        q - q_desired,
        actual[:, :3, 3],
        desired[:, :3, 3],
        orientation_error(actual[:, :3, :3], desired[:, :3, :3]),
    )


class _Moments:
    """Running RMS and max |x| of the columns of samples added in pieces (NaN without samples)."""

    def __init__(self) -> None:
        self.count = 0
        self.squares: np.ndarray | float = 0.0
        self.largest: np.ndarray | float = 0.0

    def add(self, values: np.ndarray) -> None:
        if len(values):
            self.squares = self.squares + np.sum(np.square(values), axis=0)
            self.largest = np.maximum(self.largest, np.max(np.abs(values), axis=0))
            self.count += len(values)

    def rms(self, columns: int) -> np.ndarray:
        return np.sqrt(self.squares / self.count) if self.count else np.full(columns, np.nan)

    def max(self, columns: int) -> np.ndarray:
        return np.asarray(self.largest, dtype=float) if self.count else np.full(columns, np.nan)


class _Settling:
    """The settling time of an error added in pieces: the time of the sample after the last one not below the
    threshold, from the first sample; 0 if none is above, NaN if the last sample is."""

    def __init__(self, threshold: float) -> None:
        self.threshold = threshold
        self.start = math.nan
        self.settled_at: float | None = None  # None: not settled (so far)
        self.pending = False  # the last sample so far is above: settles at the next sample, if one comes

    def add(self, t: np.ndarray, error: np.ndarray) -> None:
        if len(t) == 0:
            return
        if math.isnan(self.start):
            self.start, self.settled_at = float(t[0]), float(t[0])
        if self.pending:
            self.settled_at, self.pending = float(t[0]), False
        above = np.flatnonzero(~(np.asarray(error) < self.threshold))
        if len(above) and above[-1] == len(t) - 1:
            self.settled_at, self.pending = None, True
        elif len(above):
            self.settled_at = float(t[above[-1] + 1])

    def time(self) -> float:
        return math.nan if self.settled_at is None or math.isnan(self.start) else self.settled_at - self.start


def settling_time(t: np.ndarray, error: np.ndarray, threshold: float) -> float:
    """First time (from t[0]) after which ``error`` stays below ``threshold``; NaN if it never settles."""
    settling = _Settling(threshold)
    settling.add(np.asarray(t), error)
    return settling.time()


@dataclass(frozen=True)
class _RunIdentity:
    """What the summary says of a run besides its numbers (from its first window)."""

    label: str
    bag: Path
    run_info: dict
    complete: bool
    joint_names: tuple[str, ...]
    joint_units: tuple[str, ...]


class MetricsAccumulator:
    """The summary numbers of one run analysed window by window (``add`` every window's analysis in order)."""

    def __init__(self, settling_threshold_m: float = DEFAULT_SETTLING_THRESHOLD_M) -> None:
        self.settling = _Settling(settling_threshold_m)
        self.position_error, self.tool_error, self.orientation_error, self.torque = (_Moments() for _ in range(4))
        self.identity: _RunIdentity | None = None
        self.span = (math.nan, math.nan)
        self.samples = 0
        self.law_frames: set[str] = set()

    def add(self, analysis: RunAnalysis) -> None:
        """The next window."""
        run = analysis.run
        first = self.identity is None
        if first:
            self.identity = _RunIdentity(
                analysis.label, run.bag, run.run_info, run.complete, run.joint_names, analysis.joint_units
            )
        if len(run.t):
            self.span = (run.t[0] if math.isnan(self.span[0]) else self.span[0], run.t[-1])
        error_norm = analysis.tool_position_error_norm
        self.samples += len(analysis.t)
        self.position_error.add(analysis.position_error)
        self.tool_error.add(error_norm[:, None])
        self.orientation_error.add(analysis.tool_orientation_error[:, None])
        self.torque.add(applied_torque(analysis, first)[1])
        self.settling.add(analysis.t, error_norm)
        self.law_frames |= set(run.command.frame_ids)

    def result(self, label: str | None = None) -> RunMetrics:
        """The run's RunMetrics (``label``: instead of the analyses' label)."""
        if self.identity is None:
            raise ValueError("no window was added")
        run = self.identity
        n = len(run.joint_names)
        return RunMetrics(
            label=run.label if label is None else label,
            bag=run.bag,
            law=control_law(self.law_frames, run.run_info),
            complete=run.complete,
            duration_s=float(self.span[1] - self.span[0]) if not math.isnan(self.span[0]) else 0.0,
            samples=self.samples,
            joint_names=run.joint_names,
            joint_units=run.joint_units,
            position_error_rms=self.position_error.rms(n),
            position_error_max=self.position_error.max(n),
            tool_position_error_rms_m=float(self.tool_error.rms(1)[0]),
            tool_position_error_max_m=float(self.tool_error.max(1)[0]),
            tool_orientation_error_rms_rad=float(self.orientation_error.rms(1)[0]),
            tool_orientation_error_max_rad=float(self.orientation_error.max(1)[0]),
            settling_time_s=self.settling.time(),
            torque_peak=self.torque.max(n),
            torque_rms=self.torque.rms(n),
        )


def applied_torque(analysis: RunAnalysis, first_window: bool) -> tuple[np.ndarray, np.ndarray]:
    """(t, τ) of the applied torques of a window, without the zeros of k = 0 in the run's first window."""
    skip = 1 if first_window else 0
    return analysis.run.t[skip:], analysis.run.applied_effort[skip:]


def metrics(analysis: RunAnalysis, settling_threshold_m: float = DEFAULT_SETTLING_THRESHOLD_M) -> RunMetrics:
    """Summary numbers of one analysed run."""
    accumulator = MetricsAccumulator(settling_threshold_m)
    accumulator.add(analysis)
    return accumulator.result()
