"""Shared helpers of the bench/bench_*.py scripts: timers, medians, plain-text tables, the summary file.

Every benchmark prints its own table; with ``--summary FILE`` it also appends one JSON line per headline
figure (name, value, unit, goal, met) to FILE, and ``python bench/benchlib.py FILE`` prints those lines as
the Markdown table that bench/bench_all.sh ends with. Nothing here asserts anything.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import sys
import time
from collections import defaultdict
from contextlib import contextmanager
from pathlib import Path
from typing import Callable, Sequence

ROOT = Path(__file__).resolve().parents[1]
BENCH_PYTHON = ROOT / ".venv-bench" / "bin" / "python"


def parser(description: str) -> argparse.ArgumentParser:
    """Argument parser with the options every benchmark understands (--quick, --repeats, --summary)."""
    p = argparse.ArgumentParser(description=description)
    p.add_argument("--quick", action="store_true", help="a few-second version (smaller problem, fewer repeats)")
    p.add_argument("--repeats", type=int, default=None, help="repeated runs for each median")
    p.add_argument("--summary", type=Path, default=None, help="append the headline figures as JSON lines to this file")
    return p


class Timers:
    """Accumulated wall time and call count per label of functions wrapped where they are looked up."""

    def __init__(self) -> None:
        self.seconds: dict[str, float] = defaultdict(float)
        self.calls: dict[str, int] = defaultdict(int)

    @contextmanager
    def wrap(self, owner: object, attribute: str, label: str):
        """Time every call of owner.attribute (a class or module attribute) under ``label`` while the context is
        open."""
        original = getattr(owner, attribute)

        def timed_call(*args, **kwargs):
            start = time.perf_counter()
            try:
                return original(*args, **kwargs)
            finally:
                self.seconds[label] += time.perf_counter() - start
                self.calls[label] += 1

        setattr(owner, attribute, timed_call)
        try:
            yield
        finally:
            setattr(owner, attribute, original)


def timed(function: Callable[[], object]) -> tuple[float, object]:
    """(wall seconds, result) of one call."""
    start = time.perf_counter()
    result = function()
    return time.perf_counter() - start, result


def median(values: Sequence[float]) -> float:
    """Median of a non-empty sequence."""
    return float(statistics.median(values))


def print_table(title: str, header: Sequence[str], rows: Sequence[Sequence[object]]) -> None:
    """Print a left-aligned first column and right-aligned others, formatted with str()."""
    cells = [[str(c) for c in header]] + [[_cell(c) for c in row] for row in rows]
    widths = [max(len(r[i]) for r in cells) for i in range(len(header))]
    print(f"\n{title}")
    for index, row in enumerate(cells):
        print("  " + "  ".join(c.ljust(w) if i == 0 else c.rjust(w) for i, (c, w) in enumerate(zip(row, widths))))
        if index == 0:
            print("  " + "  ".join("-" * w for w in widths))


def _cell(value: object) -> str:
    if isinstance(value, float):
        if value == 0 or 1e-3 <= abs(value) < 1e5:
            return f"{value:,.3g}" if abs(value) < 100 else f"{value:,.0f}"
        return f"{value:.2e}"
    return str(value)


def machine_note() -> str:
    """One line describing the machine state the figures were taken in (cores, load average)."""
    load = os.getloadavg() if hasattr(os, "getloadavg") else (float("nan"),) * 3
    return (
        f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
        f"load average {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}, python {platform.python_version()}"
    )


def record(summary: Path | None, name: str, value: float, unit: str, goal: str = "", met: bool | None = None) -> None:
    """Append one headline figure to the summary file (no-op without --summary)."""
    if summary is None:
        return
    with open(summary, "a", encoding="utf-8") as out:
        out.write(json.dumps({"figure": name, "value": value, "unit": unit, "goal": goal, "met": met}) + "\n")


def markdown(lines: Sequence[str]) -> str:
    """The summary JSON lines as a Markdown table."""
    out = ["| figure | measured | goal | met |", "|---|---:|---|:---:|"]
    for line in lines:
        if not line.strip():
            continue
        row = json.loads(line)
        met = {True: "yes", False: "**no**", None: ""}[row["met"]]
        out.append(f"| {row['figure']} | {_cell(float(row['value']))} {row['unit']} | {row['goal']} | {met} |")
    return "\n".join(out)


def fuzzy_records(summary: Path, rows: Sequence[dict]) -> None:
    """Headline figures of bench_fuzzy.py's --json rows (issue 5 goals) into the summary file."""
    by_name = {row["implementation"]: row["us_per_step"] for row in rows}
    ours = by_name["ours: MamdaniController.adjustment (exact)"]
    record(summary, "fuzzy law, 8-joint step (MamdaniController, exact)", ours, "µs", "≤ 20 µs", ours <= 20.0)
    for name, us in by_name.items():
        if name.startswith("pyfuzzylite"):
            record(summary, f"fuzzy law speed ÷ {name}", us / ours, "×", "≥ 100×", us / ours >= 100.0)
        elif name.startswith("id_pd law.compute, pinocchio"):
            record(summary, f"{name} per step", us, "µs")


if __name__ == "__main__":
    if len(sys.argv) == 4 and sys.argv[1] == "--fuzzy":  # bench_all.sh: last line of bench_fuzzy.py --json
        fuzzy_records(
            Path(sys.argv[3]), json.loads(Path(sys.argv[2]).read_text(encoding="utf-8").strip().splitlines()[-1])
        )
    elif len(sys.argv) == 2:
        print(markdown(Path(sys.argv[1]).read_text(encoding="utf-8").splitlines()))
    else:
        sys.exit(
            "usage: python bench/benchlib.py SUMMARY_FILE          (prints the Markdown table)\n"
            "       python bench/benchlib.py --fuzzy LOG SUMMARY_FILE (adds bench_fuzzy.py --json figures)"
        )
