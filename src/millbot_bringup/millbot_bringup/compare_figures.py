"""Figures of analysed runs (no rclpy): the seeds' figures as PNG (matplotlib, Agg backend); one colour per run."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from millbot_common.messages import MEMBERSHIP_TERMS  # noqa: E402
from millbot_common.units import MM_PER_M  # noqa: E402

from .compare_metrics import RunAnalysis  # noqa: E402

WRENCH_LABELS = (("F_x", "N"), ("F_y", "N"), ("F_z", "N"), ("M_x", "N·m"), ("M_y", "N·m"), ("M_z", "N·m"))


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


class Figures:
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
