"""Compare recorded runs (no rclpy): error metrics table (Markdown + CSV) and the seeds' figures as PNG.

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

import csv
import hashlib
import math
import re
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from millbot_common.messages import MEMBERSHIP_TERMS, seconds_to_ns  # noqa: E402
from millbot_common.units import MM_PER_M  # noqa: E402
from millbot_dynamics import RobotModel, load_robot  # noqa: E402
from millbot_dynamics.trajectory import JointWaypoints  # noqa: E402

from .bag_reader import read_run  # noqa: E402
from .bag_recovery import recover  # noqa: E402
from .bag_types import BagError, Run, TruncatedBagError  # noqa: E402

DEFAULT_SETTLING_THRESHOLD_M = 10e-6
WRENCH_LABELS = (("F_x", "N"), ("F_y", "N"), ("F_z", "N"), ("M_x", "N·m"), ("M_y", "N·m"), ("M_z", "N·m"))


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


@dataclass(frozen=True, eq=False)
class Summary:
    """What ``compare_runs`` computed and wrote."""

    runs: tuple[RunMetrics, ...]
    files: tuple[Path, ...]
    settling_threshold_m: float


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


def _run_names(runs: Sequence[Run]) -> list[str]:
    names = [r.name for r in runs]
    return [f"{r.bag.parent.name}/{r.name}" if names.count(r.name) > 1 else r.name for r in runs]


def run_labels(runs: Sequence[Run]) -> list[str]:
    """'<bag name> (<law>)', with the parent folder added where bag names repeat."""
    return [f"{base} ({r.law})" if r.law else base for base, r in zip(_run_names(runs), runs)]


def run_file_keys(runs: Sequence[Run]) -> list[str]:
    """Distinct file-name-safe names of the runs (for per-run figures): the label's name part, numbered if needed."""
    keys = [re.sub(r"[^A-Za-z0-9_.-]+", "-", name).strip("-") or "run" for name in _run_names(runs)]
    return [f"{key}-{i}" if keys.count(key) > 1 else key for i, key in enumerate(keys)]


# ------------------------------------------------------------------------------------------- tables


def _number(value: float, digits: int = 4) -> str:
    return "—" if not math.isfinite(value) else f"{value:.{digits}g}"


def _run_rows(summary: Sequence[RunMetrics]) -> list[dict[str, str]]:
    rows = []
    for m in summary:
        row = {
            "run": m.label,
            "law": m.law,
            "complete": "yes" if m.complete else "no",
            "duration [s]": _number(m.duration_s),
            "samples": str(m.samples),
            "tool position RMS [mm]": _number(m.tool_position_error_rms_m * MM_PER_M),
            "tool position max [mm]": _number(m.tool_position_error_max_m * MM_PER_M),
            "tool orientation RMS [rad]": _number(m.tool_orientation_error_rms_rad),
            "tool orientation max [rad]": _number(m.tool_orientation_error_max_rad),
            "settling time [s]": _number(m.settling_time_s),
        }
        rows.append(row)
    return rows


def _joint_rows(summary: Sequence[RunMetrics]) -> list[dict[str, str]]:
    rows = []
    for m in summary:
        for j, (name, unit) in enumerate(zip(m.joint_names, m.joint_units)):
            torque_unit = "N" if unit == "m" else "N·m"
            rows.append(
                {
                    "run": m.label,
                    "joint": name,
                    "e RMS": f"{_number(m.position_error_rms[j])} {unit}",
                    "e max": f"{_number(m.position_error_max[j])} {unit}",
                    "τ peak": f"{_number(m.torque_peak[j])} {torque_unit}",
                    "τ RMS": f"{_number(m.torque_rms[j])} {torque_unit}",
                }
            )
    return rows


def _markdown_table(rows: list[dict[str, str]]) -> str:
    header = list(rows[0])
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(row[key] for key in header) + " |" for row in rows]
    return "\n".join(lines)


def write_markdown(summary: Sequence[RunMetrics], path: Path, settling_threshold_m: float) -> Path:
    """summary.md: one table per run, one per run and joint."""
    text = (
        f"# millbot run comparison\n\nTool-path errors in the jig frame; settling time = first time after which "
        f"the tool position error stays below {settling_threshold_m * 1e6:g} µm (— = never).\n\n"
        f"{_markdown_table(_run_rows(summary))}\n\n## Joints\n\nJoint position error e = q − q_d; applied "
        f"joint torque τ.\n\n{_markdown_table(_joint_rows(summary))}\n"
    )
    path.write_text(text)
    return path


def write_csv(summary: Sequence[RunMetrics], path: Path) -> Path:
    """summary.csv: one row per run, SI numbers in full precision, units in the column names."""
    rows = []
    for m in summary:
        row: dict[str, object] = {
            "run": m.label,
            "bag": str(m.bag),
            "law": m.law,
            "complete": m.complete,
            "duration_s": m.duration_s,
            "samples": m.samples,
            "tool_position_error_rms_mm": m.tool_position_error_rms_m * MM_PER_M,
            "tool_position_error_max_mm": m.tool_position_error_max_m * MM_PER_M,
            "tool_orientation_error_rms_rad": m.tool_orientation_error_rms_rad,
            "tool_orientation_error_max_rad": m.tool_orientation_error_max_rad,
            "settling_time_s": m.settling_time_s,
        }
        for j, (name, unit) in enumerate(zip(m.joint_names, m.joint_units)):
            torque_unit = "N" if unit == "m" else "Nm"
            row[f"e_rms_{name}_{unit}"] = m.position_error_rms[j]
            row[f"e_max_{name}_{unit}"] = m.position_error_max[j]
            row[f"tau_peak_{name}_{torque_unit}"] = m.torque_peak[j]
            row[f"tau_rms_{name}_{torque_unit}"] = m.torque_rms[j]
        rows.append(row)
    columns = list(dict.fromkeys(key for row in rows for key in row))
    with path.open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=columns, restval="")
        writer.writeheader()
        writer.writerows(
            {k: (repr(float(v)) if isinstance(v, (float, np.floating)) else v) for k, v in row.items()} for row in rows
        )
    return path


# ------------------------------------------------------------------------------------------ figures


def envelope(t: np.ndarray, y: np.ndarray, max_points: int) -> tuple[np.ndarray, np.ndarray]:
    """At most ``max_points`` (+2) samples of (t, y) keeping each bucket's min and max (peaks stay visible)."""
    n = len(t)
    if n <= max_points:
        return t, y
    size = math.ceil(n / (max_points // 2))
    buckets = math.ceil(n / size)
    padded = np.concatenate([y, np.full(buckets * size - n, y[-1])]).reshape(buckets, size)
    first = np.arange(buckets) * size
    index = np.unique(np.concatenate([[0, n - 1], first + padded.argmin(axis=1), first + padded.argmax(axis=1)]))
    index = index[index < n]
    return t[index], y[index]


def joint_trajectory_figure(plan, path: Path, title: str, max_points: int = 4000) -> Path:
    """q, q̇, q̈ of every joint over time (seed 002 Fig. 4); ``plan`` has t, q, qd, qdd and joint_names."""
    fig, axes = plt.subplots(3, 1, figsize=(10, 9), sharex=True, layout="constrained")
    fig.suptitle(title)
    for j, name in enumerate(plan.joint_names):
        unit = "m" if name.startswith("platform") else "rad"
        for ax, values in zip(axes, (plan.q, plan.qd, plan.qdd)):
            ax.plot(*envelope(plan.t, values[:, j], max_points), linewidth=0.9, label=f"{name} [{unit}]")
    for ax, label in zip(axes, ("q [rad, m]", "q̇ [rad/s, m/s]", "q̈ [rad/s², m/s²]")):
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
    axes[-1].set_xlabel("t [s]")
    fig.legend(
        *axes[0].get_legend_handles_labels(),
        loc="outside lower center",
        ncols=min(8, len(plan.joint_names)),
        fontsize="small",
    )
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return Path(path)


class _Figures:
    """Writes the PNG figures; one colour per run in every figure."""

    def __init__(self, analyses: Sequence[RunAnalysis], out_dir: Path, max_points: int) -> None:
        self.analyses = analyses
        self.out_dir = out_dir
        self.max_points = max_points
        cycle = plt.rcParams["axes.prop_cycle"].by_key()["color"]
        self.colours = [cycle[i % len(cycle)] for i in range(len(analyses))]

    def _plot(self, ax, t: np.ndarray, y: np.ndarray, **style) -> None:
        ax.plot(*envelope(t, y, self.max_points), linewidth=0.9, **style)

    def _save(self, fig, name: str) -> Path:
        path = self.out_dir / name
        fig.savefig(path, dpi=110)
        plt.close(fig)
        return path

    def _grid(self, count: int, title: str, width: float = 11.0):
        columns = 2 if count > 3 else 1
        rows = math.ceil(count / columns)
        fig, axes = plt.subplots(
            rows, columns, figsize=(width, 1.0 + 2.1 * rows), sharex=True, squeeze=False, layout="constrained"
        )
        fig.suptitle(title)
        flat = axes.ravel()
        for ax in flat[count:]:
            ax.set_visible(False)
        for ax in flat[:count]:
            ax.grid(True, alpha=0.3)
        for ax in axes[-1]:
            ax.set_xlabel("t [s]")
        if count % columns and rows > 1:
            axes[-2, -1].xaxis.set_tick_params(labelbottom=True)
            axes[-2, -1].set_xlabel("t [s]")
        return fig, flat[:count]

    def _legend(self, fig, axes) -> None:
        handles, labels = axes[0].get_legend_handles_labels()
        if handles:
            fig.legend(handles, labels, loc="outside lower center", ncols=min(4, len(labels)), fontsize="small")

    def per_joint(self, name: str, title: str, values, unit_of) -> Path:
        """One panel per joint, every run overlaid: values(analysis) -> (t, (N, n))."""
        first = self.analyses[0]
        fig, axes = self._grid(len(first.run.joint_names), title)
        for analysis, colour in zip(self.analyses, self.colours):
            t, y = values(analysis)
            for j, ax in enumerate(axes[: y.shape[1]]):
                self._plot(ax, t, y[:, j], color=colour, label=analysis.label)
        for j, ax in enumerate(axes):
            ax.set_ylabel(f"{first.run.joint_names[j]} [{unit_of(first)[j]}]")
        self._legend(fig, axes)
        return self._save(fig, name)

    def joint_errors(self) -> Path:
        """Joint position errors of every run, one panel per joint (seed 000 Figs. 11, 13)."""
        return self.per_joint(
            "joint_position_errors.png",
            "Joint position error e = q − q_d",
            lambda a: (a.t, a.position_error),
            lambda a: a.joint_units,
        )

    def joint_torques(self) -> Path:
        """Applied joint torques of every run (seed 004 Fig. 9)."""
        return self.per_joint(
            "joint_torques.png",
            "Applied joint torque τ",
            lambda a: (a.run.t[1:], a.run.applied_effort[1:]),
            lambda a: a.torque_units,
        )

    def tool_path_error(self) -> Path:
        """Tool-path error in the jig frame over time (seed 000 Figs. 12, 14, 19, 20)."""
        fig, axes = plt.subplots(5, 1, figsize=(10, 11), sharex=True, layout="constrained")
        fig.suptitle("Tool-path error in the jig frame (actual − desired)")
        for analysis, colour in zip(self.analyses, self.colours):
            error = analysis.tool_position_error * MM_PER_M
            for i in range(3):
                self._plot(axes[i], analysis.t, error[:, i], color=colour)
            self._plot(
                axes[3], analysis.t, analysis.tool_position_error_norm * MM_PER_M, color=colour, label=analysis.label
            )
            self._plot(axes[4], analysis.t, analysis.tool_orientation_error, color=colour)
        for ax, label in zip(axes, ("e_x [mm]", "e_y [mm]", "e_z [mm]", "‖e‖ [mm]", "orientation error [rad]")):
            ax.set_ylabel(label)
            ax.grid(True, alpha=0.3)
        axes[-1].set_xlabel("t [s]")
        self._legend(fig, axes[3:4])
        return self._save(fig, "tool_path_error.png")

    def tool_path(self) -> Path:
        """Desired and actual tool paths in the jig frame, 3-D and top view (seed 000 Fig. 15)."""
        fig = plt.figure(figsize=(12, 5.5), layout="constrained")
        fig.suptitle("Tool path in the jig frame")
        ax3 = fig.add_subplot(1, 2, 1, projection="3d")
        ax2 = fig.add_subplot(1, 2, 2)
        desired_paths: dict[bytes, tuple[str, np.ndarray]] = {}
        for analysis, colour in zip(self.analyses, self.colours):
            step = max(1, math.ceil(len(analysis.t) / self.max_points))
            desired = analysis.tool_position_desired[::step] * MM_PER_M
            desired_paths.setdefault(analysis.tool_position_desired.tobytes(), (analysis.label, desired))
            actual = analysis.tool_position[::step] * MM_PER_M
            ax3.plot(*actual.T, color=colour, linewidth=1.2, label=f"actual {analysis.label}")
            ax2.plot(actual[:, 0], actual[:, 1], color=colour, linewidth=1.2, label=f"actual {analysis.label}")
        for i, (label, desired) in enumerate(desired_paths.values()):  # drawn last: dashed on top
            name = "desired" if len(desired_paths) == 1 else f"desired ({label})"
            style = {"color": "k", "linestyle": (0, (4, 3 + i)), "linewidth": 0.9, "label": name, "zorder": 5}
            ax3.plot(*desired.T, **style)
            ax2.plot(desired[:, 0], desired[:, 1], **style)
        planned = next(
            (a.run.tool_path for a in self.analyses if a.run.tool_path is not None and len(a.run.tool_path.t)), None
        )
        if planned is not None:  # the planner's own poses: should sit on the desired line
            points = planned.positions[:: max(1, math.ceil(len(planned.t) / 100))] * MM_PER_M
            marker = {
                "marker": "o",
                "s": 9,
                "facecolors": "none",
                "edgecolors": "0.4",
                "zorder": 6,
                "label": f"planned poses (/millbot/tool_path, frame {planned.frame_id})",
            }
            ax3.scatter(*points.T, **marker)
            ax2.scatter(points[:, 0], points[:, 1], **marker)
        ax3.set_xlabel("x_d [mm]")
        ax3.set_ylabel("y_d [mm]")
        ax3.set_zlabel("z_d [mm]")
        ax2.set_xlabel("x_d [mm]")
        ax2.set_ylabel("y_d [mm]")
        ax2.set_aspect("equal", adjustable="datalim")
        ax2.grid(True, alpha=0.3)
        ax2.legend(fontsize="small")
        return self._save(fig, "tool_path.png")

    def cutting_wrench(self) -> Path | None:
        """Cutting forces and torques on the tool, frame E (seed 000 Fig. 10, seed 004 Fig. 8)."""
        with_data = [(a, c) for a, c in zip(self.analyses, self.colours) if len(a.run.cutting_wrench.t)]
        if not with_data:
            return None
        fig, axes = plt.subplots(3, 2, figsize=(11, 8), sharex=True, layout="constrained")
        fig.suptitle("Cutting wrench on the tool (tool frame E)")
        flat = axes.T.ravel()
        for analysis, colour in with_data:
            wrench = analysis.run.cutting_wrench
            for i, ax in enumerate(flat):
                self._plot(ax, wrench.t, wrench.values[:, i], color=colour, label=analysis.label)
        for ax, (name, unit) in zip(flat, WRENCH_LABELS):
            ax.set_ylabel(f"{name} [{unit}]")
            ax.grid(True, alpha=0.3)
        for ax in axes[-1]:
            ax.set_xlabel("t [s]")
        self._legend(fig, flat)
        return self._save(fig, "cutting_wrench.png")

    def joint_trajectories(self) -> list[Path]:
        """Planned q, q̇, q̈ of every distinct plan (seed 002 Fig. 4)."""
        paths, seen = [], set()
        for analysis in self.analyses:
            plan = analysis.run.trajectory
            if plan is None or plan.q.tobytes() in seen:
                continue
            seen.add(plan.q.tobytes())
            suffix = "" if not paths else f"_{analysis.key}"
            paths.append(
                joint_trajectory_figure(
                    plan,
                    self.out_dir / f"joint_trajectories{suffix}.png",
                    f"Planned joint trajectory: {analysis.label}",
                    self.max_points,
                )
            )
        return paths

    def memberships(self) -> list[Path]:
        """Output-term activations μ_NB..μ_PB of u(t) per joint, for each fuzzy run (seed 000 Figs. 17–18)."""
        paths = []
        for analysis in self.analyses:
            state = analysis.run.controller_state
            if len(state.t) == 0 or not np.any(state.memberships):
                continue
            fig, axes = self._grid(len(analysis.run.joint_names), f"Output-term memberships of u(t): {analysis.label}")
            for j, ax in enumerate(axes):
                for term, values in zip(MEMBERSHIP_TERMS, np.moveaxis(state.memberships[:, :, j], 1, 0)):
                    self._plot(ax, state.t, values, label=f"μ_{term}")
                ax.set_ylabel(f"{analysis.run.joint_names[j]} μ [-]")
                ax.set_ylim(-0.05, 1.05)
            self._legend(fig, axes)
            paths.append(self._save(fig, f"memberships_{analysis.key}.png"))
        return paths

    def all(self) -> list[Path]:
        """Every figure that the data allows."""
        files = [self.joint_errors(), self.tool_path_error(), self.tool_path(), self.joint_torques()]
        wrench = self.cutting_wrench()
        files += ([wrench] if wrench else []) + self.joint_trajectories() + self.memberships()
        return files


def load_runs(bag_dirs: Iterable[str | Path], recover_truncated: bool = False) -> list[Run]:
    """Read every bag (``recover`` for cut-off ones when ``recover_truncated``)."""
    runs = []
    for bag in bag_dirs:
        try:
            runs.append(read_run(bag))
        except TruncatedBagError:
            if not recover_truncated:
                raise
            runs.append(recover(bag))
    return runs


def compare_runs(
    bag_dirs: Sequence[str | Path],
    out_dir: str | Path,
    *,
    settling_threshold_m: float = DEFAULT_SETTLING_THRESHOLD_M,
    figures: bool = True,
    max_plot_points: int = 4000,
    recover_truncated: bool = False,
) -> Summary:
    """Read the bags, write summary.md, summary.csv and (``figures``) the PNGs into ``out_dir``."""
    if not bag_dirs:
        raise ValueError("compare needs at least one bag")
    if not settling_threshold_m > 0:
        raise ValueError(f"settling_threshold_m must be > 0, got {settling_threshold_m}")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    runs = load_runs(bag_dirs, recover_truncated)
    kinematics = Kinematics()
    analyses = [
        analyse_run(run, label, kinematics, key) for run, label, key in zip(runs, run_labels(runs), run_file_keys(runs))
    ]
    summary = [metrics(a, settling_threshold_m) for a in analyses]
    files = [write_markdown(summary, out / "summary.md", settling_threshold_m), write_csv(summary, out / "summary.csv")]
    if figures:
        files += _Figures(analyses, out, max_plot_points).all()
    return Summary(tuple(summary), tuple(files), settling_threshold_m)
