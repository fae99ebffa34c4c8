#!/usr/bin/env python3
"""Benchmark: `millbot compare` on three 60 s bags (default scenario with the fuzzy, PD1 and PD2 controllers): wall
time.

The three bags are made first with the in-process simulation (simulate + write_bag: the bag `millbot sim`
writes; 60 s at 1 kHz each, 60,001 steps per topic). Then the `millbot compare BAG BAG BAG -o DIR`
command (process start, reading, metrics, summary, figures) is timed end to end, median over repeated
runs, and `compare_runs` in this process is timed with its parts (reading and decoding the bags' windows:
bag_windows.read_chunks and step_fields; analyse_run: tool poses and errors; the figures) and without figures.
Prints tables; asserts nothing.
"""

from __future__ import annotations

import subprocess
import sys
import tempfile
from contextlib import ExitStack
from pathlib import Path

from benchlib import Timers, machine_note, median, parser, print_table, record, timed

CONTROLLERS = ("fuzzy.yaml", "pd1.yaml", "pd2.yaml")


def make_bags(directory: Path, scenario_name: str, duration: float) -> tuple[list[Path], list[tuple]]:
    """Simulate the scenario with each controller and write its bag; (bags, table rows)."""
    from millbot_bringup.scenario import load_scenario
    from millbot_bringup.simulation import simulate, write_bag

    bags, rows = [], []
    for controller in CONTROLLERS:
        scenario = load_scenario(scenario_name, {"duration": duration, "controller": controller})
        sim_seconds, result = timed(lambda: simulate(scenario))
        bag_seconds, bag = timed(lambda: write_bag(result, scenario, directory / Path(controller).stem / "bag"))
        size = sum(f.stat().st_size for f in bag.rglob("*") if f.is_file())
        bags.append(bag)
        rows.append((controller, len(result.stamps_ns), sim_seconds, bag_seconds, size / 1e6))
    return bags, rows


def main() -> int:
    p = parser(__doc__.splitlines()[0])
    p.add_argument("--duration", type=float, default=None, help="simulated seconds per bag (default 60, quick 5)")
    p.add_argument("--scenario", default="default")
    args = p.parse_args()
    from millbot_bringup import bag_windows, compare, compare_figures

    duration = args.duration or (2.0 if args.quick else 60.0)
    figures = not args.quick  # --quick: no PNGs (matplotlib alone takes seconds)
    repeats = args.repeats or (1 if args.quick else 3)
    print(
        f"{__doc__.splitlines()[0]}\n{machine_note()}\nbags: {args.scenario} × {CONTROLLERS}, {duration:g} s each; "
        f"medians of {repeats} runs"
    )
    with tempfile.TemporaryDirectory() as tmp_name:
        tmp = Path(tmp_name)
        bags, bag_rows = make_bags(tmp, args.scenario, duration)
        print_table(
            "The bags (made with simulate + write_bag)",
            ("controller", "steps", "simulate s", "write_bag s", "bag MB"),
            bag_rows,
        )

        command = ["millbot", "compare", *map(str, bags), "-o", str(tmp / "compare_cli")] + (
            [] if figures else ["--no-figures"]
        )
        cli = []
        for _ in range(repeats):
            seconds, proc = timed(lambda: subprocess.run(command, capture_output=True, text=True, check=False))
            if proc.returncode:
                print(f"millbot compare failed (exit {proc.returncode}):\n{proc.stderr[-2000:]}")
                return 1
            cli.append(seconds)

        parts, without = [], []
        for _ in range(repeats):
            timers = Timers()
            with ExitStack() as stack:
                for owner, attribute, label in (
                    (bag_windows, "read_chunks", "read"),
                    (bag_windows, "step_fields", "read"),
                    (compare, "analyse_run", "analyse"),
                    (compare_figures.Figures, "all", "figures"),
                ):
                    stack.enter_context(timers.wrap(owner, attribute, label))
                total, _ = timed(lambda: compare.compare_runs(bags, tmp / "compare_api", figures=figures))
            measured = (timers.seconds["read"], timers.seconds["analyse"], timers.seconds["figures"])
            parts.append((total, *measured, total - sum(measured)))
            if figures:
                without.append(timed(lambda: compare.compare_runs(bags, tmp / "compare_nofig", figures=False))[0])

    def part(i: int) -> float:
        return median([row[i] for row in parts])

    total = part(0)
    with_figures = "with figures" if figures else "--no-figures (--quick)"
    rows = [
        (f"`millbot compare` command, 3 bags, {with_figures} (the figure)", median(cli), ""),
        (f"compare_runs() in-process, {with_figures}", total, "100%"),
        ("  read + decode the bags (window by window)", part(1), f"{part(1) / total:.0%}"),
        ("  analyse_run: tool poses, errors", part(2), f"{part(2) / total:.0%}"),
        ("  figures (PNG)", part(3), f"{part(3) / total:.0%}"),
        ("  metrics, summary.md/csv (rest)", part(4), f"{part(4) / total:.0%}"),
    ]
    if without:
        rows.append(("compare_runs() in-process, figures=False", median(without), ""))
    print_table(
        f"millbot compare on 3 × {duration:g} s bags (wall s, medians of {repeats} runs)",
        ("measurement", "wall s", "share"),
        rows,
    )
    record(args.summary, f"`millbot compare` on three {duration:g} s bags ({with_figures})", median(cli), "s wall")
    if without:
        record(
            args.summary,
            f"compare_runs on three {duration:g} s bags, figures=False (in-process)",
            median(without),
            "s wall",
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
