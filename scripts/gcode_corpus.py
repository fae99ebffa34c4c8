"""Plan every G-code program of a corpus (default: test/data/gcode) on a robot and print what each one did.

Each program goes through the whole planner (LinuxCNC's interpreter, time law, IK) as `millbot plan` runs it;
the outcome is ``planned`` (with air cuts noted), ``refused`` (a clean error naming a file and line or a path
sample: the message) or ``crashed`` (anything else: a defect). Prints a Markdown table and the totals; exits 1
if any program crashed.

    source scripts/env.sh && python scripts/gcode_corpus.py [--robot robot6] [--duration 0] [--plan-rate HZ] \
        [FILE|DIR ...]
"""

from __future__ import annotations

import argparse
import contextlib
import logging
import sys
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

from millbot_common.parameters import validate
from millbot_dynamics.model import load_robot
from millbot_planner.planner_config import PLANNER_SCHEMA
from millbot_planner.planning import plan_run

CORPUS = Path(__file__).resolve().parents[1] / "test" / "data" / "gcode"


@dataclass(frozen=True)
class Outcome:
    """What planning one program did."""

    program: Path
    result: str  # planned / refused / crashed
    detail: str
    seconds: float


class AirCuts(logging.Handler):
    """Collects the front end's air-cut warnings (one per program: the first such line)."""

    def __init__(self) -> None:
        super().__init__(logging.WARNING)
        self.lines: list[str] = []

    def emit(self, record: logging.LogRecord) -> None:
        self.lines.append(record.getMessage().split(": feed move")[0])

    @classmethod
    @contextlib.contextmanager
    def installed(cls) -> Iterator[AirCuts]:
        """A handler on the ``millbot.gcode`` logger (instead of stderr) while the context lasts."""
        handler, logger = cls(), logging.getLogger("millbot.gcode")
        logger.addHandler(handler)
        logger.propagate = False
        try:
            yield handler
        finally:
            logger.removeHandler(handler)
            logger.propagate = True


def plan_program(
    program: Path,
    robot: str,
    duration: float,
    tool_spin: str,
    air_cuts: AirCuts,
    dialect: str = "rs274ngc",
    plan_rate: float | None = None,
) -> Outcome:
    """Plan one program (waypoints at ``plan_rate``, default the planner's); never raises."""
    air_cuts.lines.clear()
    started = time.perf_counter()
    try:
        values = validate(
            PLANNER_SCHEMA,
            {
                "robot": robot,
                "toolpath.source": "gcode",
                "toolpath.file": str(program),
                "duration": duration,
                "redundancy.tool_spin": tool_spin,
                "toolpath.dialect": dialect,
                **({} if plan_rate is None else {"plan_rate": plan_rate}),
            },
            "gcode_corpus",
        )
        planned = plan_run(load_robot(robot), values)
    except ValueError as exc:  # GCodeError, PlanningError, ParameterError: clean, named refusals
        return Outcome(program, "refused", str(exc).splitlines()[0], time.perf_counter() - started)
    except Exception as exc:  # noqa: BLE001 (the point: anything else is a crash to report)
        return Outcome(program, "crashed", f"{type(exc).__name__}: {exc}", time.perf_counter() - started)
    note = f"; air cut from {air_cuts.lines[0]}" if air_cuts.lines else ""
    detail = f"{len(planned.trajectory.t)} waypoints, {planned.info.duration:.1f} s{note}"
    return Outcome(program, "planned", detail, time.perf_counter() - started)


def programs(paths: list[str]) -> list[Path]:
    """The .ngc/.nc files named or under the named folders, sorted."""
    found: list[Path] = []
    for name in paths or [str(CORPUS)]:
        path = Path(name)
        found += sorted(p for p in path.rglob("*") if p.suffix.lower() in (".ngc", ".nc")) if path.is_dir() else [path]
    return found


def main(argv: list[str] | None = None) -> int:
    """Plan the corpus and print the table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("paths", nargs="*", help=f"programs or folders (default {CORPUS})")
    parser.add_argument("--robot", default="robot6")
    parser.add_argument("--duration", type=float, default=0.0, help="plan only the first seconds (0: all)")
    parser.add_argument("--tool-spin", choices=("auto", "tangent", "fixed"), default="auto", help="as `millbot plan`")
    parser.add_argument("--plan-rate", type=float, default=None, help="waypoints per second (default the planner's)")
    args = parser.parse_args(argv)
    print("| program | result | detail | s |\n|---|---|---|---|")
    outcomes = []
    with AirCuts.installed() as air_cuts:
        for program in programs(args.paths):
            outcome = plan_program(
                program, args.robot, args.duration, args.tool_spin, air_cuts, plan_rate=args.plan_rate
            )
            outcomes.append(outcome)
            name = program.resolve().relative_to(CORPUS) if program.resolve().is_relative_to(CORPUS) else program
            detail = outcome.detail.replace("|", "/")
            print(f"| {name} | {outcome.result} | {detail} | {outcome.seconds:.1f} |", flush=True)
    totals = {result: sum(o.result == result for o in outcomes) for result in ("planned", "refused", "crashed")}
    share = 100.0 * totals["planned"] / max(len(outcomes), 1)
    counts = ", ".join(f"{n} {result}" for result, n in totals.items())
    print(f"\n{len(outcomes)} programs on {args.robot} (tool spin {args.tool_spin}): {counts} ({share:.0f} % planned)")
    return 1 if totals["crashed"] else 0


if __name__ == "__main__":
    sys.exit(main())
