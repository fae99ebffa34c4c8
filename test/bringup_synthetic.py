"""Synthetic millbot runs with known content, for the bag and compare tests (no DDS, no simulation)."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np
import pinocchio as pin

from millbot_bringup.bag_types import ControllerState, JointSeries, Run, Series, ToolPathSeries, Trajectory
from millbot_bringup.simulation import static_transforms, transform_series
from millbot_dynamics import load_robot
from millbot_dynamics.frame_tree import FrameTree
from millbot_planner.scene import Workpiece, box_mesh

JOINTS6 = tuple(f"joint_{i}" for i in range(1, 7))


def planned(t: np.ndarray, home: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A smooth plan around ``home``: q_d = home + 0.05·sin(0.5 t + j), with its exact derivatives."""
    phase = 0.5 * t[:, None] + np.arange(len(home))
    return home + 0.05 * np.sin(phase), 0.025 * np.cos(phase), -0.0125 * np.sin(phase)


def make_run(
    name: str = "run",
    *,
    duration: float = 1.0,
    dt: float = 1e-3,
    law: str = "id_pd",
    robot: str = "robot6",
    error: Callable[[np.ndarray], np.ndarray] | None = None,
    effort: Callable[[np.ndarray], np.ndarray] | None = None,
    tool_path: bool = True,
) -> Run:
    """A run on t_k = k·dt, k = 0..N-1 with q = q_d + error(t) and applied effort(t) (zeros at k = 0)."""
    model = load_robot(robot)
    n = model.n_joints
    t = np.arange(int(round(duration / dt))) * dt
    q_d, qd_d, qdd_d = planned(t, model.home)
    e = np.zeros((len(t), n)) if error is None else error(t)
    tau = np.outer(np.cos(t), np.arange(1, n + 1)) if effort is None else effort(t)
    applied = np.vstack([np.zeros((1, n)), tau[:-1]])
    block = np.zeros((len(t), 9, n))
    block[:, 0], block[:, 2], block[:, 3] = e, 0.1 * tau, 0.9 * tau
    if law.startswith("fuzzy"):
        block[:, 4 + 2] = 1.0 - 0.1 * np.abs(np.sin(t))[:, None]
        block[:, 4 + 3] = 0.1 * np.abs(np.sin(t))[:, None]
    wrench = np.column_stack([np.sin(t + i) * 100 * (i < 3) + (i == 5) * 2.0 for i in range(6)])
    poses = [model.tool_pose_in_jig(q) for q in q_d[:: max(1, len(t) // 50)]] if tool_path else []
    path = (
        ToolPathSeries(
            "jig",
            t[:: max(1, len(t) // 50)][: len(poses)],
            np.array([p[:3, 3] for p in poses]).reshape(-1, 3),
            np.array([pin.Quaternion(p[:3, :3]).coeffs() for p in poses]).reshape(-1, 4),
        )
        if tool_path
        else None
    )
    names = model.joint_names
    frames = FrameTree(model)
    tf = transform_series(t[::20], [frames.moving(q) for q in (q_d + e)[::20]])
    return Run(
        bag=Path(name),
        joint_states=JointSeries(t, q_d + e, qd_d, applied, names, ("",)),
        command=JointSeries(t, q_d, qd_d, tau, names, (law,)),
        controller_state=ControllerState(t, block),
        cutting_wrench=Series(t, wrench),
        generalized_force=Series(t, 0.01 * tau),
        clock=t,
        trajectory=Trajectory(names, t, q_d, qd_d, qdd_d),
        tool_path=path,
        plan_info={
            "robot": robot,
            "duration": float(t[-1]),
            "control_rate": 1.0 / dt,
            "spindle_speed_rpm": 5000.0,
            "spindle_direction": "cw",
            "cutting_intervals": [[0.1, float(t[-1])]],
            "tool_path_source": "synthetic",
        },
        run_info={"scenario": {"name": f"synthetic-{name}"}, "controller": {"law": law}},
        plant_status=(
            {"state": "running", "step": 0, "message": ""},
            {"state": "finished", "step": len(t) - 1, "message": "done"},
        ),
        robot_description="<robot name='millbot'/>",
        metadata={},
        message_counts={},
        scene=Workpiece(box_mesh(np.zeros(3), np.full(3, 0.1)), "stock box").message(),
        tool_error=Series(t[::20], (q_d + e)[::20, :3] * 1e-3),
        tf=tf,
        tf_static=static_transforms(model),
    )
