"""Animation core (no rclpy, no matplotlib): what `millbot animate` draws in each frame, from a recorded Run alone.

Timing: frame f shows simulation time t_f = start + f·speed/fps (f = 0 … F−1, t_f ≤ end), speed in simulation
seconds per video second, with the state of the last /joint_states sample at or before t_f. Default: the whole run,
20 fps, speed max(1, span / 10 s), so a video lasts at most about 10 s whatever the run's length.

Geometry, in the robot's base frame [m], by Pinocchio forward kinematics of the recorded q (``RobotModel`` of the
robot named by /millbot/plan_info, seed 004 Eq. 10, seed 000 Eq. 4):

- arm: the origins of the joint frames 1 … 6 (the URDF's link cylinders run between them), then the flange and tool
  point {}^0r_E; tool: a segment of ``TOOL_LENGTH`` from the tool point along the tool axis z_E (out of the part);
- platform (robot8): the origins of the platform joints and the jig; jig pose {}^0A_d per frame, through which the
  part, the planned path (/millbot/tool_path, jig frame) and the trail of the actual tool point are drawn;
- trail: the actual tool point in the jig frame ({}^dr_E(q), seed 004 Eq. 13) at ``TRAIL_SUBSTEPS`` samples per
  frame, so fast-forwarded videos still follow the path;
- tool-path error ‖p − p_d‖ at each frame's sample: ``compare_metrics.analyse_run`` on those samples (NaN outside
  the plan);
- part: the workpiece of the bag's /millbot/scene (jig frame; the planner's mesh of the default part's surface, or the
  box around a program's cuts), none in a bag without it.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from millbot_common.messages import decode_triangle_marker, seconds_to_ns
from millbot_dynamics import RobotModel
from millbot_planner.ik_kernels import ARM_JOINTS

from .bag_types import BagError, JointSeries, Run, ToolPathSeries, control_law
from .compare_metrics import Kinematics, analyse_run

DEFAULT_FPS = 20.0
DEFAULT_VIDEO_S = 10.0  # the default speed fits the run into this much video (never slower than real time)
TRAIL_SUBSTEPS = 8  # trail samples per frame interval
TOOL_LENGTH = 0.08  # m: drawing length of the tool along z_E
MAX_PATH_POINTS = 4000  # the planned path is drawn through at most this many of its poses


@dataclass(frozen=True)
class Timing:
    """The frames' simulation times: ``fps`` frames per video second, ``speed`` sim s per video s, [start, end]."""

    fps: float
    speed: float
    start: float
    end: float

    @property
    def step(self) -> float:
        """Simulation time between two frames [s]."""
        return self.speed / self.fps

    def times(self) -> np.ndarray:
        """t_f = start + f·step for f = 0 … F−1 with t_f ≤ end (up to 1e-9 step of rounding)."""
        count = math.floor((self.end - self.start) / self.step + 1e-9) + 1
        return self.start + self.step * np.arange(count)


def timing(
    t: np.ndarray,
    fps: float = DEFAULT_FPS,
    speed: float | None = None,
    start: float | None = None,
    end: float | None = None,
) -> Timing:
    """The Timing of a run with /joint_states stamps ``t``; None: the whole run, speed max(1, span / 10 s)."""
    if len(t) < 2:
        raise ValueError(f"the run has {len(t)} /joint_states samples: an animation needs at least two")
    first, last = float(t[0]), float(t[-1])
    start = first if start is None else float(start)
    end = last if end is None else float(end)
    if not (first <= start < end <= last):
        raise ValueError(
            f"start {start:g} s and end {end:g} s must satisfy {first:g} <= start < end <= {last:g} s "
            "(the run's /joint_states samples)"
        )
    if not (math.isfinite(fps) and fps > 0):
        raise ValueError(f"fps must be > 0, got {fps:g}")
    speed = max(1.0, (end - start) / DEFAULT_VIDEO_S) if speed is None else float(speed)
    if not (math.isfinite(speed) and speed > 0):
        raise ValueError(f"speed must be > 0 (simulation seconds per video second), got {speed:g}")
    period = float(np.median(np.diff(t)))
    if speed / fps < period * (1 - 1e-9):
        raise ValueError(
            f"frames {speed / fps:g} s of simulation time apart are closer than the /joint_states samples "
            f"({period:g} s): raise speed or lower fps"
        )
    return Timing(float(fps), speed, start, end)


@dataclass(frozen=True, eq=False)
class Scene:
    """Everything the video draws, per frame f (F frames) and fixed (SI, base frame unless named jig)."""

    title: str
    fps: float  # frames per video second
    times: np.ndarray  # (F,) frame times t_f [s]
    sample_times: np.ndarray  # (F,) stamp of the /joint_states sample shown [s]
    samples: np.ndarray  # (F,) its index in /joint_states
    arm: np.ndarray  # (F, 8, 3) joint origins 1 … 6, flange, tool point
    tool: np.ndarray  # (F, 2, 3) tool point and the tool's far end along z_E
    platform: np.ndarray  # (F, P, 3) platform joint origins and the jig origin (P = 0 without a platform)
    jig: np.ndarray  # (F, 4, 4) {}^0A_d
    trail: np.ndarray  # (G, 3) actual tool point in the jig frame at the trail samples
    trail_end: np.ndarray  # (F,) trail[: trail_end[f]] is drawn in frame f
    planned: np.ndarray  # (K, 3) planned tool path in the jig frame over [start, end]
    part: np.ndarray  # (Q, V, 3) the workpiece's polygons in the jig frame (/millbot/scene)
    part_kind: str  # what they show (the marker's namespace: workpiece surface, workpiece stock box; "": none)
    error: np.ndarray  # (F,) tool-path position error ‖p − p_d‖ [m] (NaN where not evaluated)

    @property
    def frames(self) -> int:
        """Number of frames F."""
        return len(self.times)


def sample_indices(t: np.ndarray, times: np.ndarray) -> np.ndarray:
    """Index of the last sample at or before each time (integer ns, as the stamps are)."""
    return np.maximum(np.searchsorted(seconds_to_ns(t), seconds_to_ns(times), side="right") - 1, 0)


@dataclass(frozen=True, eq=False)
class Placements:
    """Frames of N configurations in the base frame: joint origins, flange, tool and jig poses [m]."""

    joints: np.ndarray  # (N, n, 3) origins of the joint frames
    flange: np.ndarray  # (N, 3) origin of link_6 (DH frame 6)
    tool: np.ndarray  # (N, 4, 4) {}^0A_E
    jig: np.ndarray  # (N, 4, 4) {}^0A_d


def placements(robot: RobotModel, q: np.ndarray) -> Placements:
    """The Placements of the configurations q (N, n) by Pinocchio forward kinematics (seed 004 Eq. 10)."""
    model, data, frames = robot.model, robot.data, robot.frames
    q = np.asarray(q, float)
    joints, flange = np.empty((len(q), model.njoints - 1, 3)), np.empty((len(q), 3))
    tool, jig = np.empty((len(q), 4, 4)), np.empty((len(q), 4, 4))
    for k, row in enumerate(q):
        pin.forwardKinematics(model, data, row)
        pin.updateFramePlacements(model, data)
        joints[k] = [data.oMi[j].translation for j in range(1, model.njoints)]
        flange[k] = data.oMf[frames.links[ARM_JOINTS - 1]].translation
        tool[k] = data.oMf[frames.tool].homogeneous
        jig[k] = data.oMf[frames.jig].homogeneous
    return Placements(joints, flange, tool, jig)


def in_frame(pose: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Points (..., 3) given in the frame of ``pose`` (4, 4), in the parent frame: R p + o."""
    return points @ pose[:3, :3].T + pose[:3, 3]


def part_polygons(run: Run) -> tuple[str, np.ndarray]:
    """The workpiece of the bag's /millbot/scene in the jig frame: its marker namespace and triangles (T, 3, 3)."""
    if run.scene is None:
        return "", np.zeros((0, 3, 3))
    triangles, namespace, frame = decode_triangle_marker(run.scene)
    if len(triangles) and frame != "jig":
        raise BagError(f"{run.bag}: /millbot/scene is in frame '{frame}', expected 'jig'")
    return namespace, triangles


def _planned(chunks: Callable[[], Iterable[ToolPathSeries]], start: float, end: float) -> np.ndarray:
    """The planned tool path (jig frame) over [start, end], through at most MAX_PATH_POINTS of its poses: every k-th
    and the last; ``chunks`` gives the plan's tool path chunk by chunk (consecutive chunks share a pose), twice."""

    def in_span() -> Iterator[np.ndarray]:
        for number, chunk in enumerate(chunks()):
            shared = 1 if number else 0  # the pose the chunk before ends with
            inside = (chunk.t[shared:] >= start) & (chunk.t[shared:] <= end)
            yield chunk.positions[shared:][inside]

    count = sum(len(positions) for positions in in_span())
    stride = max(1, math.ceil(count / MAX_PATH_POINTS))
    picked, seen = [], 0
    for positions in in_span():
        index = seen + np.arange(len(positions))
        picked.append(positions[(index % stride == 0) | (index == count - 1)])
        seen += len(positions)
    return np.concatenate(picked) if picked else np.zeros((0, 3))


def _subset(run: Run, rows: np.ndarray) -> Run:
    """The run with only the /joint_states samples ``rows`` (for analyse_run at those samples)."""
    js = run.joint_states
    subset = JointSeries(
        js.t[rows], js.position[rows], js.velocity[rows], js.effort[rows], js.joint_names, js.frame_ids
    )
    return dataclasses.replace(run, joint_states=subset)


def tool_path_error(run: Run, rows: np.ndarray, kinematics: Kinematics) -> np.ndarray:
    """‖p − p_d‖ [m] at the /joint_states samples ``rows`` (compare_metrics' definition; NaN outside the plan)."""
    unique, inverse = np.unique(rows, return_inverse=True)
    analysis = analyse_run(_subset(run, unique), run.name, kinematics)
    error = np.full(len(unique), np.nan)
    error[np.searchsorted(run.t[unique], analysis.t)] = analysis.tool_position_error_norm
    return error[inverse]


def _scenario_name(run: Run) -> str:
    """run_info's scenario name, else the bag directory's."""
    scenario = run.run_info.get("scenario")
    name = scenario.get("name") if isinstance(scenario, dict) else None
    return str(name) if name else run.name


def build_scene(run: Run, spec: Timing, kinematics: Kinematics | None = None) -> Scene:
    """The Scene of a run at the frame times of ``spec`` (module docstring)."""
    tool_paths = [run.tool_path] if run.tool_path is not None else []
    return scene_of_windows(lambda: [run], lambda: tool_paths, run.t, spec, kinematics)


def scene_of_windows(
    windows: Callable[[], Iterable[Run]],
    tool_paths: Callable[[], Iterable[ToolPathSeries]],
    t: np.ndarray,
    spec: Timing,
    kinematics: Kinematics | None = None,
) -> Scene:
    """``build_scene`` of a run given as consecutive windows (``bag_windows.read_windows``, each with the plan part it
    spans; read twice: the stamps ``t`` of the whole run first) and its planned tool path chunk by chunk: the frames'
    q and tool-path errors are taken window by window, so the memory is that of the frames, not of the run."""
    kinematics = kinematics or Kinematics()
    times = spec.times()
    grid = spec.start + (spec.step / TRAIL_SUBSTEPS) * np.arange((len(times) - 1) * TRAIL_SUBSTEPS + 1)
    grid_rows = sample_indices(t, grid)
    frame_of = np.arange(len(times)) * TRAIL_SUBSTEPS  # frame f is grid point f·S
    rows = grid_rows[frame_of]
    latched, q, error, frame_ids, offset = None, [], [], [], 0
    for window in windows():
        if latched is None:  # what every window holds alike (not the window itself: its arrays would stay)
            latched = (window.plan_info, window.run_info, part_polygons(window), _scenario_name(window))
        span = offset + len(window.t)
        q.append(window.q[grid_rows[(grid_rows >= offset) & (grid_rows < span)] - offset])
        mine = rows[(rows >= offset) & (rows < span)] - offset
        if mine.size:  # also checks plan_info's robot against /joint_states
            error.append(tool_path_error(window, mine, kinematics))
        frame_ids += [f for f in window.command.frame_ids if f not in frame_ids]
        offset = span
    plan_info, run_info, (kind, faces), scenario = latched
    name = plan_info["robot"]
    robot = kinematics.robot(name)
    frames = placements(robot, np.concatenate(q))
    tool, jig = frames.tool[frame_of], frames.jig[frame_of]
    tip = tool[:, :3, 3]
    arm = np.concatenate((frames.joints[frame_of, :ARM_JOINTS], frames.flange[frame_of, None], tip[:, None]), axis=1)
    platform = (
        np.concatenate((frames.joints[frame_of, ARM_JOINTS:], jig[:, None, :3, 3]), axis=1)
        if robot.description.has_platform
        else np.zeros((len(times), 0, 3))
    )
    relative = frames.tool[:, :3, 3] - frames.jig[:, :3, 3]
    trail = np.einsum("gji,gj->gi", frames.jig[:, :3, :3], relative)  # {}^dr_E = R_dᵀ (r_E − r_d)
    law = control_law(tuple(frame_ids), run_info)
    return Scene(
        title=f"{scenario}: {name}, {law or 'no law'}",
        fps=spec.fps,
        times=times,
        sample_times=t[rows],
        samples=rows,
        arm=arm,
        tool=np.stack((tip, tip + TOOL_LENGTH * tool[:, :3, 2]), axis=1),
        platform=platform,
        jig=jig,
        trail=trail,
        trail_end=frame_of + 1,
        planned=_planned(tool_paths, spec.start, spec.end),
        part=faces,
        part_kind=kind,
        error=np.concatenate(error),
    )
