#!/usr/bin/env python3
"""Benchmark: planner waypoints per second, stage by stage and end to end (robot8, the whole seed-000 pocket, 1 kHz).

The case is soak.py's whole-pocket run: robot8, ``toolpath.source: pocket`` without approach, fixed tool spin,
the seed-000 cutting data (spindle speed, Z, S_z) through the scenario's preset, 1 kHz, the whole path. One
``plan_run`` call (the planner's whole-plan function; the node's first pass, plan_stream, costs the same) is timed
end to end and by stage, the stages timed where the planning looks them up: tool path (load_toolpath), time law
(TimeLaw.of and TimeLaw.sample; of which the run geometry, path_geometry.build_runs), tool spin (fix_part_heading),
IK alone (solve_part) and the rest of plan_run (plan_info, the copies into the whole arrays). Then the message
building stage (``build_messages``): the planner node's publishing pass, each chunk of a ``plan_stream`` made again and
serialized as its /millbot/trajectory and /millbot/tool_path messages (``chunk_waypoints`` waypoints each, one chunk
at a time as the node publishes them). End to end = plan_run + message building: the node's two passes. Every rate
is waypoints (plan samples) per second of that stage; medians over repeated runs.

Peak RSS: a child process (this script with ``--rss``) imports everything, plans the pocket once, then builds the
messages; it reports its resident set after the imports (VmRSS) and the kernel's high-water mark of its resident set
(VmHWM in /proc/self/status, whole process, imports included) during plan_run and during message building, the
mark reset before each (5 > /proc/self/clear_refs). (ru_maxrss would not do: a child starts with its parent's.)
It also prints the messages' total size: the planner node's transient-local DDS histories hold a copy of each, so
the node's own peak is about the message-building peak plus that. Prints tables; asserts nothing.
"""

from __future__ import annotations

import importlib
import json
import subprocess
import sys
from contextlib import ExitStack
from typing import TYPE_CHECKING, Any

from benchlib import Timers, machine_note, median, parser, print_table, record, timed

if TYPE_CHECKING:  # the project's modules are imported where they are used (--help stays fast)
    from millbot_dynamics.model import RobotModel
    from millbot_planner.planning import StreamedPlan

GOAL_RATE = 100_000.0  # waypoints per second end to end (issue 14)
GOAL_RSS_MB = 500.0  # peak RSS of planning the whole pocket
QUICK_DURATION = 20.0  # --quick: the pocket's first 20 s
STAGES = (  # (label, module[:class], attribute): the functions plan_run calls, timed where they are looked up
    ("tool path", "millbot_planner.planning", "load_toolpath"),
    ("time law", "millbot_planner.timelaw:TimeLaw", "of"),
    ("time law", "millbot_planner.timelaw:TimeLaw", "sample"),
    ("  of which run geometry", "millbot_planner.timelaw", "build_runs"),
    ("tool spin", "millbot_planner.planning", "fix_part_heading"),
    ("IK alone", "millbot_planner.planning", "solve_part"),
)
SUBSTAGES = {"  of which run geometry"}  # inside the stage above (not added again)


def pocket_values(duration: float = 0.0) -> dict[str, Any]:
    """Planner parameters of soak.py's whole-pocket run (robot8, pocket, fixed spin, seed-000 cutting data)."""
    from millbot_bringup.scenario import preset_parameters
    from millbot_common.parameters import validate
    from millbot_planner.planner_config import PLANNER_SCHEMA

    cutting, spindle_rpm = preset_parameters("seed000")
    return validate(
        PLANNER_SCHEMA,
        {
            "robot": "robot8",
            "control_rate": 1000.0,
            "duration": duration,
            "spindle_rpm": spindle_rpm,
            "flutes": cutting["cutting.flutes"],
            "feed_per_tooth_mm": cutting["cutting.feed_per_tooth_mm"],
            "toolpath.source": "pocket",
            "toolpath.approach_mm": 0.0,
            "redundancy.tool_spin": "fixed",
        },
        "bench_planner",
    )


# ------------------------------------------------------------------------------------------------
# message building hook: what turns a planned run into messages (timed as its own stage)


def build_messages(planned: StreamedPlan) -> int:
    """The planner node's publishing pass: each chunk of a StreamedPlan made again and serialized as its
    /millbot/trajectory and /millbot/tool_path messages, one chunk at a time; returns their total size in bytes (what
    the node's transient-local DDS histories then hold)."""
    from millbot_planner.planner_node import chunk_tool_path_message, chunk_trajectory_message

    total = 0
    for index in range(planned.chunk_count):
        chunk = planned.chunk(index)
        total += len(chunk_trajectory_message(chunk)) + len(chunk_tool_path_message(chunk))
    return total


# ------------------------------------------------------------------------------------------------


def one_run(robot: RobotModel, values: dict[str, Any]) -> tuple[dict[str, float], int]:
    """Seconds per stage of one plan_run + message building, and the number of waypoints."""
    from millbot_planner import planning

    timers = Timers()
    with ExitStack() as stack:
        for label, owner, attribute in STAGES:
            module, _, name = owner.partition(":")
            found = importlib.import_module(module)
            stack.enter_context(timers.wrap(getattr(found, name) if name else found, attribute, label))
        plan_seconds, planned = timed(lambda: planning.plan_run(robot, values))
    streamed = planning.plan_stream(robot, values)  # the node's first pass (as long as plan_run), not timed again
    message_seconds, _ = timed(lambda: build_messages(streamed))
    seconds = {label: timers.seconds[label] for label, _, _ in STAGES}
    seconds["rest of plan_run (plan_info)"] = plan_seconds - sum(v for k, v in seconds.items() if k not in SUBSTAGES)
    seconds["message building"] = message_seconds
    seconds["end to end"] = plan_seconds + message_seconds
    return seconds, len(planned.plan.t)


def _rss_mb(field: str) -> float:
    """VmRSS (resident now) or VmHWM (high-water mark of the resident set) of this process from /proc, in MB."""
    with open("/proc/self/status", encoding="ascii") as status:
        kib = next(int(line.split()[1]) for line in status if line.startswith(field + ":"))
    return kib / 1024.0


def _reset_peak() -> None:
    """Reset VmHWM to the current resident set (Linux ≥ 4.0: 5 > /proc/self/clear_refs)."""
    with open("/proc/self/clear_refs", "w", encoding="ascii") as clear:
        clear.write("5")


def rss_main(duration: float) -> None:
    """Child process: RSS (MB) after the imports and the peaks of plan_run and of message building, as JSON."""
    from millbot_dynamics import load_robot
    from millbot_planner.planning import plan_run, plan_stream

    values = pocket_values(duration)
    robot = load_robot(values["robot"])
    result = {"imports": _rss_mb("VmRSS")}
    _reset_peak()
    planned = plan_run(robot, values)
    result["plan_run"] = _rss_mb("VmHWM")
    del planned
    _reset_peak()
    result["message_mb"] = build_messages(plan_stream(robot, values)) / 2**20
    result["messages"] = _rss_mb("VmHWM")
    json.dump(result, sys.stdout)


def main() -> int:
    p = parser(__doc__.splitlines()[0])
    p.add_argument("--rss", action="store_true", help="internal: the peak-RSS child process")
    p.add_argument("--duration", type=float, default=None, help="the pocket's first seconds (default all, quick 20)")
    args = p.parse_args()
    duration = args.duration if args.duration is not None else (QUICK_DURATION if args.quick else 0.0)
    if args.rss:
        rss_main(duration)
        return 0

    from millbot_dynamics import load_robot

    repeats = args.repeats or (2 if args.quick else 3)
    values = pocket_values(duration)
    robot = load_robot(values["robot"])
    what = f"first {duration:g} s of the pocket" if duration else "the whole pocket"
    print(
        f"{__doc__.splitlines()[0]}\n{machine_note()}\nrobot8, {what} (seed 000: {values['spindle_rpm']:g} rpm, "
        f"Z = {values['flutes']}, S_z = {values['feed_per_tooth_mm']:g} mm), {values['control_rate']:g} Hz, "
        f"fixed tool spin; medians of {repeats} runs"
    )
    runs = [one_run(robot, values) for _ in range(repeats)]
    count = runs[-1][1]
    labels = list(runs[0][0])
    seconds = {label: median([run[label] for run, _ in runs]) for label in labels}
    total = seconds["end to end"]
    rows = [
        (
            label,
            count,
            seconds[label],
            count / seconds[label] if seconds[label] > 0 else float("inf"),
            100.0 * seconds[label] / total,
        )
        for label in labels
    ]
    print_table(f"Stages ({count:,} waypoints)", ("stage", "waypoints", "s", "waypoints/s", "% of end to end"), rows)

    proc = subprocess.run(
        [sys.executable, __file__, "--rss", "--duration", str(duration)], capture_output=True, text=True, check=False
    )
    rss = json.loads(proc.stdout) if proc.returncode == 0 else None
    if rss is None:
        print(f"peak RSS child failed (exit {proc.returncode}):\n{proc.stderr[-2000:]}")
    else:
        print_table(
            "RSS of a child process (/proc/self/status, imports included)",
            ("", "MB"),
            [
                ("after the imports (VmRSS)", rss["imports"]),
                ("peak during plan_run (VmHWM)", rss["plan_run"]),
                ("peak during plan_stream + message building, one chunk at a time (VmHWM)", rss["messages"]),
                ("the messages' total size (the planner node's DDS histories hold it)", rss["message_mb"]),
            ],
        )
    rate = count / total
    print(
        f"\nend to end {rate:,.0f} waypoints/s (goal ≥ {GOAL_RATE:,.0f}); IK alone "
        f"{count / seconds['IK alone']:,.0f} waypoints/s"
    )
    record(
        args.summary,
        f"planner end to end (tool path + time law + spin + IK + messages), robot8, {what}",
        rate,
        "waypoints/s",
        "≥ 100,000 waypoints/s",
        rate >= GOAL_RATE,
    )
    record(args.summary, f"planner IK alone, robot8, {what}", count / seconds["IK alone"], "waypoints/s")
    if rss is not None:
        record(
            args.summary,
            f"planner peak RSS, robot8, {what}",
            rss["plan_run"],
            "MB",
            "< 500 MB",
            rss["plan_run"] < GOAL_RSS_MB,
        )
    return 0 if rss is not None else 1


if __name__ == "__main__":
    sys.exit(main())
