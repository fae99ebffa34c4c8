"""Compare recorded runs (no rclpy): error metrics table (Markdown + CSV) and the seeds' figures as PNG.

``compare_runs`` reads the bags (``bag_reader``; ``bag_recovery`` for cut-off ones), analyses every run
(``compare_metrics``, where the metrics are defined) and writes the tables (``compare_tables``) and the
figures (``compare_figures``).
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

from .bag_reader import read_run
from .bag_recovery import recover
from .bag_types import Run, TruncatedBagError
from .compare_figures import Figures
from .compare_metrics import DEFAULT_SETTLING_THRESHOLD_M, Kinematics, RunMetrics, analyse_run, metrics
from .compare_tables import write_csv, write_markdown


@dataclass(frozen=True, eq=False)
class Summary:
    """What ``compare_runs`` computed and wrote."""

    runs: tuple[RunMetrics, ...]
    files: tuple[Path, ...]
    settling_threshold_m: float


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
        files += Figures(analyses, out, max_plot_points).all()
    return Summary(tuple(summary), tuple(files), settling_threshold_m)
