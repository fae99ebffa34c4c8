#!/usr/bin/env python3
"""Benchmark: peak RSS against the run's length of `millbot sim` and `millbot compare` (issue 13, bounded memory).

For each duration D, `millbot sim SCENARIO --duration D` writes a bag, then `millbot compare BAG --no-figures` and
`millbot compare BAG` (with figures) read it; each command runs in its own process and its peak RSS (ru_maxrss of
the child, from os.wait4) and wall time are printed. The ratio column is each peak over the shortest run's. The
default scenario's plan is the whole seed-000 pocket (411.3 s), so a longer D simulates that much; ``--set
planner.spindle_rpm=200`` slows its feed so that the plan lasts 986.8 s. Prints tables; asserts nothing.
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from benchlib import machine_note, parser, print_table, record


def peak_rss(command: list[str]) -> tuple[float, float]:
    """(peak RSS [MB], wall s) of a command run to its end; exits the bench if it fails."""
    started = time.perf_counter()
    process = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    _, status, usage = os.wait4(process.pid, 0)
    process.returncode = os.waitstatus_to_exitcode(status)
    wall = time.perf_counter() - started
    if process.returncode:
        sys.exit(f"{' '.join(command)} failed (exit {process.returncode}):\n{process.stderr.read().decode()[-2000:]}")
    return usage.ru_maxrss / 1e3, wall


def main() -> int:
    p = parser(__doc__.splitlines()[0])
    p.add_argument("--durations", type=float, nargs="+", default=None, help="simulated seconds (default 60 300 600)")
    p.add_argument("--scenario", default="default")
    p.add_argument(
        "--set", action="append", default=[], metavar="KEY=VALUE", help="change a scenario key (millbot sim)"
    )
    args = p.parse_args()
    durations = args.durations or ([5.0, 20.0] if args.quick else [60.0, 300.0, 600.0])
    settings = [item for setting in args.set for item in ("--set", setting)]
    print(
        f"{__doc__.splitlines()[0]}\n{machine_note()}\nscenario {args.scenario} {' '.join(args.set)}, "
        f"durations {durations}"
    )
    rows = []
    with tempfile.TemporaryDirectory() as tmp_name:
        tmp = Path(tmp_name)
        for duration in durations:
            out = tmp / f"d{duration:g}"
            sim = peak_rss(["millbot", "sim", args.scenario, "--duration", f"{duration:g}", *settings, "-o", str(out)])
            bag = out / "bag"
            size = sum(f.stat().st_size for f in bag.rglob("*") if f.is_file()) / 1e6
            tables = peak_rss(["millbot", "compare", str(bag), "-o", str(tmp / "tables"), "--no-figures"])
            figures = peak_rss(["millbot", "compare", str(bag), "-o", str(tmp / "figures")])
            rows.append((duration, size, sim, tables, figures))
    first = rows[0]
    table = [
        (
            f"{duration:g}",
            f"{size:.0f}",
            *(f"{rss:.0f} MB ({rss / first[2 + i][0]:.2f}×), {wall:.1f} s" for i, (rss, wall) in enumerate(parts)),
        )
        for duration, size, *parts in rows
    ]
    print_table(
        "Peak RSS by run length (ratio to the shortest run), wall time",
        ("D [s]", "bag MB", "millbot sim", "millbot compare --no-figures", "millbot compare (figures)"),
        table,
    )
    last = rows[-1]
    for i, name in enumerate(("millbot sim", "millbot compare --no-figures", "millbot compare")):
        record(
            args.summary, f"peak RSS of {name}, {last[0]:g} s", last[2 + i][0], "MB", "≤ 500 MB", last[2 + i][0] <= 500
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
