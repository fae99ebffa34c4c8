"""`millbot animate`: a Scene (``animation``) drawn with matplotlib's 3-D axes and written as MP4 or GIF (no rclpy).

Two views: the cell (robot, platform, part, planned path, actual tool trail) and a close-up of the part that follows
the jig; the time stamp and the tool-path error in the top-left corner. MP4: matplotlib's FFMpegWriter (H.264,
yuv420p) with the ffmpeg binary of the ``imageio-ffmpeg`` wheel (pinned in requirements.txt); GIF: PillowWriter.
The file is written under a temporary name in the output's directory and renamed when complete, so a failed or
interrupted render leaves no partial video.
"""

from __future__ import annotations

import math
import os
import tempfile
import time
import warnings
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import imageio_ffmpeg
import matplotlib
import numpy as np
from matplotlib.animation import FFMpegWriter, MovieWriter, PillowWriter
from matplotlib.figure import Figure
from mpl_toolkits.mplot3d.art3d import Poly3DCollection

from millbot_common.messages import Topic

from .animation import DEFAULT_FPS, Scene, in_frame, scene_of_windows, timing
from .bag_reader import mcap_file, read_run
from .bag_types import ToolPathSeries, WindowOrderError
from .bag_windows import BagPlan, read_windows
from .mcap_index import NotIndexedError, indexed

FORMATS = (".mp4", ".gif")
CLOSE_UP_MARGIN = 0.03  # m around the planned path and the tool in the close-up
ZOOM = 1.3  # of the 3-D box in its axes (matplotlib's 1 leaves a wide margin when the axis is not drawn)
FLOOR_GRID = 0.5  # m between the floor's grid lines
VIEW = {"elev": 22.0, "azim": -50.0}  # camera of both views [deg]


@dataclass(frozen=True)
class Video:
    """A written animation: its file, frame count, frame rate and the render's wall time [s]."""

    path: Path
    frames: int
    fps: float
    wall_s: float


def video_format(path: Path) -> str:
    """The container of an output name: '.mp4' or '.gif' (ValueError naming the file otherwise)."""
    suffix = path.suffix.lower()
    if suffix not in FORMATS:
        raise ValueError(f"{path}: unknown video format '{path.suffix}' (the output must end in .mp4 or .gif)")
    return suffix


def _writer(suffix: str, fps: float) -> MovieWriter:
    """PillowWriter for GIF, else FFMpegWriter with H.264 (matplotlib adds yuv420p and rounds the size to even)."""
    if suffix == ".gif":
        return PillowWriter(fps=fps)
    return FFMpegWriter(fps=fps, codec="h264")


def _cube(points: np.ndarray, margin: float) -> tuple[np.ndarray, float]:
    """Centre and half-width of the smallest cube around ``points`` (..., 3) plus ``margin`` (equal axis scales)."""
    flat = points.reshape(-1, 3)
    lower, upper = flat.min(axis=0), flat.max(axis=0)
    return (lower + upper) / 2, float((upper - lower).max()) / 2 + margin


def _limits(axes, centre: np.ndarray, half: float) -> None:
    axes.set_xlim(centre[0] - half, centre[0] + half)
    axes.set_ylim(centre[1] - half, centre[1] + half)
    axes.set_zlim(centre[2] - half, centre[2] + half)


def _floor(axes, centre: np.ndarray, half: float) -> None:
    """The floor z = 0 under the cell view, with grid lines every FLOOR_GRID metres."""
    lower, upper = centre[:2] - half, centre[:2] + half
    corners = [
        (lower[0], lower[1], 0.0),
        (upper[0], lower[1], 0.0),
        (upper[0], upper[1], 0.0),
        (lower[0], upper[1], 0.0),
    ]
    axes.add_collection3d(Poly3DCollection([corners], facecolor="0.93", edgecolor="none", zorder=0))
    for axis in (0, 1):
        for value in np.arange(np.ceil(lower[axis] / FLOOR_GRID), upper[axis] / FLOOR_GRID + 1e-9) * FLOOR_GRID:
            ends = np.array([[value, value], [lower[1 - axis], upper[1 - axis]], [0.0, 0.0]])
            axes.plot(*(ends if axis == 0 else ends[[1, 0, 2]]), color="0.8", linewidth=0.5, zorder=0)


def _clipped(faces: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """The faces with a corner inside the box [lower, upper], their corners moved into it (3-D axes do not clip)."""
    inside = np.all((faces > lower) & (faces < upper), axis=-1).any(axis=-1)
    return np.clip(faces[inside], lower, upper)


class _View:
    """The artists of one 3-D axes: part, planned path, trail, tool (and, in the cell, the arm and platform)."""

    def __init__(self, axes, scene: Scene, whole: bool) -> None:
        self.axes, self.scene, self.whole = axes, scene, whole
        axes.view_init(**VIEW)
        axes.set_box_aspect((1.0, 1.0, 1.0), zoom=ZOOM)
        axes.computed_zorder = False  # drawn in the order below: the path on the part's surface stays visible
        axes.set_axis_off()  # ticks and grids would double the time per frame; the titles give the view's size
        if whole:
            self.faces = scene.part
        else:  # around the path and the tool over the shown time span, in the jig frame
            tool = np.einsum("fji,fpj->fpi", scene.jig[:, :3, :3], scene.tool - scene.jig[:, None, :3, 3])
            self.centre, self.half = _cube(np.concatenate((scene.planned, tool.reshape(-1, 3))), CLOSE_UP_MARGIN)
            self.faces = _clipped(scene.part, self.centre - self.half, self.centre + self.half)
        self.part = axes.add_collection3d(  # shaded once: the jig only translates the part
            Poly3DCollection(
                in_frame(scene.jig[0], self.faces), facecolors="0.75", linewidths=0.0, shade=len(self.faces) > 0
            )
        )
        empty = ([], [], [])
        (self.planned,) = axes.plot(*empty, color="tab:blue", linewidth=2.5, alpha=0.6, label="planned path")
        (self.trail,) = axes.plot(*empty, color="tab:orange", linewidth=1.0, label="actual tool point")
        self.arm = self.platform = None
        if whole:
            (self.platform,) = axes.plot(*empty, color="tab:green", linewidth=4.0, marker="s", markersize=4)
            (self.arm,) = axes.plot(*empty, color="0.25", linewidth=5.0, marker="o", markersize=4)
        (self.tool,) = axes.plot(*empty, color="tab:red", linewidth=3.0 if whole else 4.0, solid_capstyle="round")
        if whole:
            points = [scene.arm, scene.tool, scene.platform]
            if len(scene.part):
                points.append(np.stack([in_frame(jig, scene.part) for jig in scene.jig[[0, -1]]]))
            self.centre, self.half = _cube(np.concatenate([p.reshape(-1, 3) for p in points]), 0.1)
            axes.legend(loc="lower left", fontsize=6, frameon=False)
            _floor(axes, self.centre, self.half)
        _limits(axes, self.centre, self.half)
        what = "cell" if whole else f"close-up: {scene.part_kind or 'tool path'}"
        axes.set_title(f"{what} (view {1e3 * 2 * self.half:.0f} mm wide)", fontsize=7)

    def update(self, f: int) -> None:
        """Move every artist to frame f."""
        scene, jig = self.scene, self.scene.jig[f]
        self.part.set_verts(in_frame(jig, self.faces))
        for line, points in (
            (self.planned, in_frame(jig, scene.planned)),
            (self.trail, in_frame(jig, scene.trail[: scene.trail_end[f]])),
            (self.tool, scene.tool[f]),
            (self.arm, scene.arm[f]),
            (self.platform, scene.platform[f]),
        ):
            if line is not None:
                line.set_data_3d(points[:, 0], points[:, 1], points[:, 2])
        if not self.whole:  # the close-up follows the jig (the platform moves it on robot8)
            _limits(self.axes, in_frame(jig, self.centre), self.half)


def _label(scene: Scene, f: int, decimals: int) -> str:
    """The corner text of frame f: the shown sample's time and the tool-path error (mm, or µm below 1 mm)."""
    error = scene.error[f]
    shown = "—" if np.isnan(error) else f"{1e3 * error:.3f} mm" if error >= 1e-3 else f"{1e6 * error:.2f} µm"
    return f"t = {scene.sample_times[f]:.{decimals}f} s\ntool-path error {shown}"


def _decimals(times: np.ndarray) -> int:
    """Decimals that tell successive frame times apart (at least 3): a GIF merges identical frames."""
    gap = float(np.diff(times).min()) if len(times) > 1 else 1.0
    return max(3, math.ceil(-math.log10(gap)))


def write_video(scene: Scene, path: Path, width: int = 960, height: int = 540, dpi: int = 100) -> Video:
    """Render every frame of ``scene`` into ``path`` (.mp4 or .gif), ``width`` × ``height`` pixels."""
    suffix = video_format(path)
    if width < 64 or height < 64 or dpi <= 0:
        raise ValueError(f"video size {width} × {height} px at {dpi} dpi: need at least 64 × 64 px and dpi > 0")
    started = time.perf_counter()
    figure = Figure(figsize=(width / dpi, height / dpi), dpi=dpi)
    cell = _View(figure.add_axes((0.0, 0.0, 0.55, 0.86), projection="3d"), scene, whole=True)
    close = _View(figure.add_axes((0.55, 0.0, 0.45, 0.86), projection="3d"), scene, whole=False)
    figure.suptitle(scene.title, fontsize=8, x=0.55, y=0.99)
    stamp = figure.text(0.01, 0.98, "", fontsize=8, family="monospace", va="top")
    decimals = _decimals(scene.sample_times)
    path.parent.mkdir(parents=True, exist_ok=True)
    handle, temporary = tempfile.mkstemp(dir=path.parent, prefix=f".{path.stem}.", suffix=suffix)
    os.close(handle)
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(temporary, 0o666 & ~umask)  # the permissions of a file opened for writing (mkstemp's are 0600)
    try:
        writer = _writer(suffix, scene.fps)
        with matplotlib.rc_context({"animation.ffmpeg_path": imageio_ffmpeg.get_ffmpeg_exe()}):
            with writer.saving(figure, temporary, dpi):
                for f in range(scene.frames):
                    cell.update(f)
                    close.update(f)
                    stamp.set_text(_label(scene, f, decimals))
                    writer.grab_frame()
        os.replace(temporary, path)
    finally:
        Path(temporary).unlink(missing_ok=True)
    return Video(path, scene.frames, scene.fps, time.perf_counter() - started)


def animate(
    bag: str | Path,
    output: str | Path,
    fps: float = DEFAULT_FPS,
    speed: float | None = None,
    start: float | None = None,
    end: float | None = None,
    width: int = 960,
    height: int = 540,
    dpi: int = 100,
) -> Video:
    """`millbot animate`: read a bag window by window (``bag_windows.read_windows``, twice: the stamps, then the frames'
    samples), build its Scene (``animation.timing`` options) and write the video. A bag without indexes is one
    window; one whose per-step messages are logged too far out of order for windows, or whose indexes cannot be
    trusted, is read whole."""
    output = Path(output)
    video_format(output)  # refuse a wrong name before reading the bag
    bag = Path(bag)
    try:
        t = np.concatenate([window.t for window in read_windows(bag)])  # the readers' own errors, as before
        windowed = indexed(mcap_file(bag))
    except (WindowOrderError, NotIndexedError) as exc:  # out of order, or indexes that cannot be trusted
        warnings.warn(f"{exc}; reading it whole (its memory is not bounded)", stacklevel=2)
        windowed = False
    if windowed:
        windows, tool_paths = (lambda: read_windows(bag)), (lambda: _tool_path_chunks(bag))
    else:  # no indexes (read_windows gave the whole run as one window) or messages out of order: read once, whole
        run = read_run(bag)
        t, windows, tool_paths = run.t, (lambda: [run]), (lambda: [run.tool_path] if run.tool_path is not None else [])
    try:
        spec = timing(t, fps, speed, start, end)
    except ValueError as exc:
        raise ValueError(f"{bag}: {exc}") from None
    return write_video(scene_of_windows(windows, tool_paths, t, spec), output, width, height, dpi)


def _tool_path_chunks(bag: Path) -> Iterator[ToolPathSeries]:
    """An indexed bag's /millbot/tool_path, chunk by chunk."""
    with BagPlan(bag) as index:
        yield from index.messages(Topic.TOOL_PATH)
