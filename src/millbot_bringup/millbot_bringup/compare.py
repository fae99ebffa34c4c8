"""Compare recorded runs (no rclpy): error metrics table (Markdown + CSV) and the seeds' figures as PNG.

``compare_runs`` reads each bag window by window (``bag_windows.read_windows``; ``bag_recovery`` for cut-off ones,
whole), analyses every window (``compare_metrics``, where the metrics are defined) into the run's metrics and its
figures' decimated curves (``compare_traces``), and writes the tables (``compare_tables``) and the figures
(``compare_figures``).
"""

from __future__ import annotations

import dataclasses
import re
import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from millbot_common.messages import Topic

from .bag_reader import bag_problems, read_run
from .bag_recovery import recover
from .bag_types import DamagedBagError, Run, ToolPathSeries, Trajectory, WindowOrderError
from .bag_windows import WINDOW_STEPS, BagPlan, read_windows
from .compare_figures import Figures
from .compare_metrics import DEFAULT_SETTLING_THRESHOLD_M, Kinematics, MetricsAccumulator, RunMetrics, analyse_run
from .compare_tables import write_csv, write_markdown
from .compare_traces import RunTraces
from .mcap_index import NotIndexedError


@dataclass(frozen=True, eq=False)
class Summary:
    """What ``compare_runs`` computed and wrote."""

    runs: tuple[RunMetrics, ...]
    files: tuple[Path, ...]
    settling_threshold_m: float


def _run_names(bags: Sequence[Path]) -> list[str]:
    names = [bag.name for bag in bags]
    return [f"{bag.parent.name}/{bag.name}" if names.count(bag.name) > 1 else bag.name for bag in bags]


def run_labels(bags: Sequence[Path], laws: Sequence[str]) -> list[str]:
    """'<bag name> (<law>)', with the parent folder added where bag names repeat."""
    return [f"{base} ({law})" if law else base for base, law in zip(_run_names(bags), laws)]


def run_file_keys(bags: Sequence[Path]) -> list[str]:
    """Distinct file-name-safe names of the runs (for per-run figures): the label's name part, numbered if needed."""
    keys = [re.sub(r"[^A-Za-z0-9_.-]+", "-", name).strip("-") or "run" for name in _run_names(bags)]
    return [f"{key}-{i}" if keys.count(key) > 1 else key for i, key in enumerate(keys)]


def _analysed(
    bag: Path,
    key: str,
    kinematics: Kinematics,
    threshold: float,
    max_points: int | None,
    recover_truncated: bool,
    steps: int,
    whole: bool = False,
    damaged: bool = False,
) -> tuple[MetricsAccumulator, RunTraces | None]:
    """A bag's windows analysed into its metrics and (``max_points``) its figures' curves. A cut-off or damaged bag
    (``recover_truncated``) is recovered whole (without what is damaged); a bag whose per-step messages are logged
    too far out of order for windows, or whose indexes cannot be trusted, is read whole."""
    accumulator = MetricsAccumulator(threshold)
    traces = None if max_points is None else RunTraces(bag.name, key, max_points)
    cut_off = damaged or bool(bag_problems(bag))
    whole = whole or (recover_truncated and cut_off)
    windows = [recover(bag) if cut_off else read_run(bag)] if whole else read_windows(bag, steps)
    try:
        for window in windows:
            analysis = analyse_run(window, bag.name, kinematics, key)
            accumulator.add(analysis)
            if traces is not None:
                traces.add(analysis)
    except (WindowOrderError, NotIndexedError) as exc:  # out of order, or indexes that cannot be trusted
        if whole:
            raise
        warnings.warn(f"{exc}; reading it whole (its memory is not bounded)", stacklevel=2)
        return _analysed(bag, key, kinematics, threshold, max_points, recover_truncated, steps, whole=True)
    except DamagedBagError as exc:
        if not recover_truncated or damaged:
            raise
        warnings.warn(f"{exc}; comparing what the rest of the bag holds", stacklevel=2)
        return _analysed(bag, key, kinematics, threshold, max_points, True, steps, whole=True, damaged=True)
    if traces is not None and whole:
        traces.add_plan(*_whole_plan(window))
    elif traces is not None:
        with BagPlan(bag) as plan:
            traces.add_plan(
                plan.messages(Topic.TRAJECTORY),
                plan.waypoints(Topic.TRAJECTORY),
                plan.messages(Topic.TOOL_PATH),
                plan.waypoints(Topic.TOOL_PATH),
            )
    return accumulator, traces


def _whole_plan(run: Run) -> tuple[list[Trajectory], int, list[ToolPathSeries], int]:
    """A whole run's plan as ``RunTraces.add_plan`` takes it."""
    trajectory, tool_path = run.trajectory, run.tool_path
    return (
        [trajectory] if trajectory else [],
        len(trajectory.t) if trajectory else 0,
        [tool_path] if tool_path else [],
        len(tool_path.t) if tool_path else 0,
    )


def bag_metrics(
    bag_dir: str | Path, label: str | None = None, settling_threshold_m: float = DEFAULT_SETTLING_THRESHOLD_M
) -> RunMetrics:
    """The `millbot compare` metrics of one complete bag (read window by window), labelled ``label`` (default: the
    bag's name)."""
    bag = Path(bag_dir)
    accumulator, _ = _analysed(bag, bag.name, Kinematics(), settling_threshold_m, None, False, WINDOW_STEPS)
    return accumulator.result(label)


def compare_runs(
    bag_dirs: Sequence[str | Path],
    out_dir: str | Path,
    *,
    settling_threshold_m: float = DEFAULT_SETTLING_THRESHOLD_M,
    figures: bool = True,
    max_plot_points: int = 4000,
    recover_truncated: bool = False,
    window_steps: int = WINDOW_STEPS,
) -> Summary:
    """Read the bags window by window, write summary.md, summary.csv and (``figures``) the PNGs into ``out_dir``.

    Memory: one window of each bag at a time (``window_steps`` states), the plans, and the figures' decimated curves.
    """
    if not bag_dirs:
        raise ValueError("compare needs at least one bag")
    if not settling_threshold_m > 0:
        raise ValueError(f"settling_threshold_m must be > 0, got {settling_threshold_m}")
    bags = [Path(b) for b in bag_dirs]
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    kinematics = Kinematics()
    analysed = [
        _analysed(
            bag,
            key,
            kinematics,
            settling_threshold_m,
            max_plot_points if figures else None,
            recover_truncated,
            window_steps,
        )
        for bag, key in zip(bags, run_file_keys(bags))
    ]
    laws = [accumulator.result().law for accumulator, _ in analysed]
    summary = [accumulator.result(label) for (accumulator, _), label in zip(analysed, run_labels(bags, laws))]
    files = [write_markdown(summary, out / "summary.md", settling_threshold_m), write_csv(summary, out / "summary.csv")]
    if figures:
        traces = [dataclasses.replace(curves, label=m.label) for (_, curves), m in zip(analysed, summary)]
        files += Figures(traces, out).all()
    return Summary(tuple(summary), tuple(files), settling_threshold_m)
