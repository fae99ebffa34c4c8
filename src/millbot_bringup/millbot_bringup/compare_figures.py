"""Figures of analysed runs (no rclpy): the seeds' figures as PNG (matplotlib, Agg backend); one colour per run.

They draw the decimated curves of ``compare_traces.RunTraces``, so a figure costs the same for any run length.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from millbot_common.messages import MEMBERSHIP_TERMS  # noqa: E402
from millbot_common.units import MM_PER_M  # noqa: E402

from .compare_traces import RunTraces  # noqa: E402

WRENCH_LABELS = (("F_x", "N"), ("F_y", "N"), ("F_z", "N"), ("M_x", "N·m"), ("M_y", "N·m"), ("M_z", "N·m"))


def joint_trajectory_figure(
    curves: Sequence[tuple[np.ndarray, np.ndarray]], joint_names: Sequence[str], path: Path, title: str
) -> Path:
    """q, q̇, q̈ of every joint over time (seed 002 Fig. 4); ``curves``: (t, y) of q of every joint, then q̇, then q̈
    (``compare_traces.plan_curves``)."""
    fig, axes = plt.subplots(3, 1, figsize=(10, 9), sharex=True, layout="constrained")
    fig.suptitle(title)
    n = len(joint_names)
    for j, name in enumerate(joint_names):
        unit = "m" if name.startswith("platform") else "rad"
        for row, ax in enumerate(axes):
            ax.plot(*curves[row * n + j], linewidth=0.9, label=f"{name} [{unit}]")
    for ax, label in zip(axes, ("q [rad, m]", "q̇ [rad/s, m/s]", "q̈ [rad/s², m/s²]")):
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
    axes[-1].set_xlabel("t [s]")
    fig.legend(*axes[0].get_legend_handles_labels(), loc="outside lower center", ncols=min(8, n), fontsize="small")
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return Path(path)


class Figures:
    """Writes the PNG figures; one colour per run in every figure."""

    def __init__(self, traces: Sequence[RunTraces], out_dir: Path) -> None:
        self.traces = traces
        self.out_dir = out_dir
        cycle = plt.rcParams["axes.prop_cycle"].by_key()["color"]
        self.colours = [cycle[i % len(cycle)] for i in range(len(traces))]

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

    def per_joint(self, name: str, title: str, curve: str, units: Callable[[RunTraces], tuple[str, ...]]) -> Path:
        """One panel per joint, every run's ``curve`` overlaid."""
        first = self.traces[0]
        fig, axes = self._grid(len(first.joint_names), title)
        for traces, colour in zip(self.traces, self.colours):
            for ax, (t, y) in zip(axes, traces.curve(curve)):
                ax.plot(t, y, linewidth=0.9, color=colour, label=traces.label)
        for j, ax in enumerate(axes):
            ax.set_ylabel(f"{first.joint_names[j]} [{units(first)[j]}]")
        self._legend(fig, axes)
        return self._save(fig, name)

    def joint_errors(self) -> Path:
        """Joint position errors of every run, one panel per joint (seed 000 Figs. 11, 13)."""
        return self.per_joint(
            "joint_position_errors.png", "Joint position error e = q − q_d", "position_error", lambda r: r.joint_units
        )

    def joint_torques(self) -> Path:
        """Applied joint torques of every run (seed 004 Fig. 9)."""
        return self.per_joint("joint_torques.png", "Applied joint torque τ", "torque", lambda r: r.torque_units)

    def tool_path_error(self) -> Path:
        """Tool-path error in the jig frame over time (seed 000 Figs. 12, 14, 19, 20)."""
        fig, axes = plt.subplots(5, 1, figsize=(10, 11), sharex=True, layout="constrained")
        fig.suptitle("Tool-path error in the jig frame (actual − desired)")
        for traces, colour in zip(self.traces, self.colours):
            for i, (ax, (t, y)) in enumerate(zip(axes, traces.curve("tool_error"))):
                scale = 1.0 if i == 4 else MM_PER_M
                ax.plot(t, y * scale, linewidth=0.9, color=colour, **({"label": traces.label} if i == 3 else {}))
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
        desired_paths: dict[str, tuple[str, np.ndarray]] = {}
        for traces, colour in zip(self.traces, self.colours):
            desired_paths.setdefault(
                traces.desired_digest, (traces.label, traces.path("tool_position_desired") * MM_PER_M)
            )
            actual = traces.path("tool_position") * MM_PER_M
            ax3.plot(*actual.T, color=colour, linewidth=1.2, label=f"actual {traces.label}")
            ax2.plot(actual[:, 0], actual[:, 1], color=colour, linewidth=1.2, label=f"actual {traces.label}")
        for i, (label, desired) in enumerate(desired_paths.values()):  # drawn last: dashed on top
            name = "desired" if len(desired_paths) == 1 else f"desired ({label})"
            style = {"color": "k", "linestyle": (0, (4, 3 + i)), "linewidth": 0.9, "label": name, "zorder": 5}
            ax3.plot(*desired.T, **style)
            ax2.plot(desired[:, 0], desired[:, 1], **style)
        planned = next((r for r in self.traces if len(r.planned_poses)), None)
        if planned is not None:  # the planner's own poses: should sit on the desired line
            points = planned.planned_poses * MM_PER_M
            marker = {
                "marker": "o",
                "s": 9,
                "facecolors": "none",
                "edgecolors": "0.4",
                "zorder": 6,
                "label": f"planned poses (/millbot/tool_path, frame {planned.planned_frame})",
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
        with_data = [(r, c) for r, c in zip(self.traces, self.colours) if len(r.curve("cutting_wrench")[0][0])]
        if not with_data:
            return None
        fig, axes = plt.subplots(3, 2, figsize=(11, 8), sharex=True, layout="constrained")
        fig.suptitle("Cutting wrench on the tool (tool frame E)")
        flat = axes.T.ravel()
        for traces, colour in with_data:
            for ax, (t, y) in zip(flat, traces.curve("cutting_wrench")):
                ax.plot(t, y, linewidth=0.9, color=colour, label=traces.label)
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
        for traces in self.traces:
            if traces.plan is None or traces.plan_digest in seen:
                continue
            seen.add(traces.plan_digest)
            suffix = "" if not paths else f"_{traces.key}"
            paths.append(
                joint_trajectory_figure(
                    traces.plan.curves(),
                    traces.plan_joint_names,
                    self.out_dir / f"joint_trajectories{suffix}.png",
                    f"Planned joint trajectory: {traces.label}",
                )
            )
        return paths

    def memberships(self) -> list[Path]:
        """Output-term activations μ_NB..μ_PB of u(t) per joint, for each fuzzy run (seed 000 Figs. 17–18)."""
        paths = []
        for traces in self.traces:
            if not traces.has_memberships:
                continue
            n = len(traces.joint_names)
            fig, axes = self._grid(n, f"Output-term memberships of u(t): {traces.label}")
            curves = traces.curve("memberships")  # term-major: column term · n + joint
            for j, ax in enumerate(axes):
                for i, term in enumerate(MEMBERSHIP_TERMS):
                    ax.plot(*curves[i * n + j], linewidth=0.9, label=f"μ_{term}")
                ax.set_ylabel(f"{traces.joint_names[j]} μ [-]")
                ax.set_ylim(-0.05, 1.05)
            self._legend(fig, axes)
            paths.append(self._save(fig, f"memberships_{traces.key}.png"))
        return paths

    def all(self) -> list[Path]:
        """Every figure that the data allows."""
        files = [self.joint_errors(), self.tool_path_error(), self.tool_path(), self.joint_torques()]
        wrench = self.cutting_wrench()
        files += ([wrench] if wrench else []) + self.joint_trajectories() + self.memberships()
        return files
