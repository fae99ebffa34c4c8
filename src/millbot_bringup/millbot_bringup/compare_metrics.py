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

import hashlib
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from millbot_common.messages import seconds_to_ns
from millbot_dynamics import RobotModel, load_robot
from millbot_dynamics.trajectory import JointWaypoints

from .bag_types import BagError, Run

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


def _rms(values: np.ndarray, axis: int = 0) -> np.ndarray:
    return np.sqrt(np.mean(np.square(values), axis=axis)) if len(values) else np.full(values.shape[1:], np.nan)


def _max_abs(values: np.ndarray, axis: int = 0) -> np.ndarray:
    return np.max(np.abs(values), axis=axis) if len(values) else np.full(values.shape[1:], np.nan)


def settling_time(t: np.ndarray, error: np.ndarray, threshold: float) -> float:
    """First time (from t[0]) after which ``error`` stays below ``threshold``; NaN if it never settles."""
    if len(t) == 0:
        return math.nan
    above = np.flatnonzero(~(np.asarray(error) < threshold))
    if len(above) == 0:
        return 0.0
    if above[-1] == len(t) - 1:
        return math.nan
    return float(t[above[-1] + 1] - t[0])


def orientation_error(rotation: np.ndarray, rotation_desired: np.ndarray) -> np.ndarray:
    """Rotation angle θ of R_dᵀR for stacks (N, 3, 3), via ‖R − R_d‖_F = 2√2 sin(θ/2) (accurate for small θ)."""
    chord = np.linalg.norm(rotation - rotation_desired, axis=(1, 2)) / (2.0 * math.sqrt(2.0))
    return 2.0 * np.arcsin(np.clip(chord, 0.0, 1.0))


class Kinematics:
    """Robot models by name and the tool poses of joint trajectories, cached (runs often share a plan)."""

    def __init__(self) -> None:
        self._robots: dict[str, RobotModel] = {}
        self._poses: dict[tuple[str, str], np.ndarray] = {}

    def robot(self, name: str) -> RobotModel:
        """``millbot_dynamics.load_robot(name)``, loaded once."""
        if name not in self._robots:
            self._robots[name] = load_robot(name)
        return self._robots[name]

    def joint_units(self, name: str) -> tuple[str, ...]:
        """'m' for prismatic joints, 'rad' for revolute ones, in q order."""
        model = self.robot(name).model
        return tuple("m" if j.shortname().startswith("JointModelP") else "rad" for j in model.joints[1:])

    def tool_poses(self, name: str, q: np.ndarray, cache: bool = False) -> np.ndarray:
        """{}^dA_E(q_k) for every row, (N, 4, 4); ``cache`` keeps the result for an identical q."""
        key = (name, hashlib.sha1(np.ascontiguousarray(q).tobytes()).hexdigest())
        if key in self._poses:
            return self._poses[key]
        robot = self.robot(name)
        poses = np.empty((len(q), 4, 4))
        for k, row in enumerate(q):
            poses[k] = robot.tool_pose_in_jig(row)
        if cache:
            self._poses[key] = poses
        return poses


def _desired(run: Run) -> tuple[np.ndarray, np.ndarray]:
    """(mask of evaluated /joint_states samples, q_d at those samples)."""
    plan = run.trajectory
    if plan is not None and len(plan.t) >= 2:
        if np.any(np.diff(plan.t) <= 0):
            raise BagError(f"{run.bag}: /millbot/trajectory times are not increasing")
        stamps, plan_stamps = seconds_to_ns(run.t), seconds_to_ns(plan.t)
        mask = (stamps >= plan_stamps[0]) & (stamps <= plan_stamps[-1])
        reference = JointWaypoints(plan.joint_names, plan.t, plan.q, plan.qd, plan.qdd)
        return mask, reference.sample_many(run.t[mask])[0]  # the controller's quintic Hermite, exact at waypoints
    command = run.command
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
    desired = kinematics.tool_poses(robot, q_desired, cache=True)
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


def metrics(analysis: RunAnalysis, settling_threshold_m: float = DEFAULT_SETTLING_THRESHOLD_M) -> RunMetrics:
    """Summary numbers of one analysed run."""
    run = analysis.run
    torque = run.applied_effort[1:]
    error_norm = analysis.tool_position_error_norm
    return RunMetrics(
        label=analysis.label,
        bag=run.bag,
        law=run.law,
        complete=run.complete,
        duration_s=float(run.t[-1] - run.t[0]) if len(run.t) else 0.0,
        samples=len(analysis.t),
        joint_names=run.joint_names,
        joint_units=analysis.joint_units,
        position_error_rms=_rms(analysis.position_error),
        position_error_max=_max_abs(analysis.position_error),
        tool_position_error_rms_m=float(_rms(error_norm[:, None])[0]),
        tool_position_error_max_m=float(_max_abs(error_norm[:, None])[0]),
        tool_orientation_error_rms_rad=float(_rms(analysis.tool_orientation_error[:, None])[0]),
        tool_orientation_error_max_rad=float(_max_abs(analysis.tool_orientation_error[:, None])[0]),
        settling_time_s=settling_time(analysis.t, error_norm, settling_threshold_m),
        torque_peak=_max_abs(torque),
        torque_rms=_rms(torque),
    )
