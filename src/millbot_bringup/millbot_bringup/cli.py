"""The `millbot` command: plan, run (node graph), sim (in-process), compare and animate (bags), reproduce (the seeds).

Every failure caused by the input (scenario, parameter file, tool path, bag) prints one message that says
what and where, and exits with status 2; a failed run (a node died, plant fault, Ctrl-C) exits with 1.
"""

from __future__ import annotations

import argparse
import signal
import sys
import time
from pathlib import Path

import numpy as np


def _plan(args: argparse.Namespace) -> int:
    from millbot_common.parameters import validate
    from millbot_dynamics.model import load_robot
    from millbot_planner.planner_config import PLANNER_SCHEMA
    from millbot_planner.planning import plan_run

    source = (
        "default"
        if args.toolpath == "default"
        else ("gcode" if Path(args.toolpath).suffix.lower() in (".ngc", ".nc", ".gcode", ".tap") else "csv")
    )
    values = validate(
        PLANNER_SCHEMA,
        {
            "robot": args.robot,
            "toolpath.source": source,
            "duration": args.duration,
            "control_rate": args.rate,
            "plan_rate": args.rate,
            "spindle_rpm": args.spindle_rpm,
            "flutes": args.flutes,
            "feed_per_tooth_mm": args.feed_per_tooth_mm,
            "redundancy.tool_spin": args.tool_spin,
            "toolpath.interpreter": args.interpreter,
            "toolpath.dialect": args.dialect,
            "toolpath.strict": args.strict,
            "toolpath.tool_table": args.tool_table,
            **({"toolpath.machine_home_mm": args.machine_home_mm} if args.machine_home_mm else {}),
            **({"toolpath.file": args.toolpath} if source != "default" else {}),
        },
        "millbot plan",
    )
    started = time.perf_counter()
    planned = plan_run(load_robot(args.robot), values)
    elapsed = time.perf_counter() - started
    trajectory = planned.trajectory
    out = Path(args.output) if Path(args.output).suffix in (".csv", ".npz") else Path(args.output).with_suffix(".npz")
    out.parent.mkdir(parents=True, exist_ok=True)
    if out.suffix == ".csv":
        names = trajectory.joint_names
        header = ",".join(
            ["t_s"] + [f"q_{n}" for n in names] + [f"qd_{n}" for n in names] + [f"qdd_{n}" for n in names]
        )
        np.savetxt(
            out,
            np.column_stack([trajectory.t, trajectory.q, trajectory.qd, trajectory.qdd]),
            delimiter=",",
            header=header,
            comments="",
        )
    else:
        np.savez(
            out,
            t=trajectory.t,
            q=trajectory.q,
            qd=trajectory.qd,
            qdd=trajectory.qdd,
            joint_names=np.array(trajectory.joint_names),
            position=planned.plan.position,
            rotation=planned.plan.rotation,
        )
    print(f"planned {len(trajectory.t)} samples ({trajectory.duration:.3f} s) in {elapsed:.2f} s: {out}")
    if args.plot:
        from .compare_figures import joint_trajectory_figure
        from .compare_traces import plan_curves

        figure = joint_trajectory_figure(
            plan_curves(trajectory.t, trajectory.q, trajectory.qd, trajectory.qdd),
            trajectory.joint_names,
            out.with_suffix(".png"),
            f"Joint trajectory: {planned.info.toolpath}",
        )
        print(f"figure: {figure}")
    return 0


def _scenario(args: argparse.Namespace):
    from .scenario import load_scenario

    overrides = {"duration": args.duration} if getattr(args, "duration", None) is not None else None
    return load_scenario(args.scenario, overrides, args.settings)


def _run(args: argparse.Namespace) -> int:
    from .runner import run_scenario

    scenario = _scenario(args)
    out = Path(args.output or f"results/runs/{scenario.name}-{time.strftime('%Y%m%d-%H%M%S')}")
    if args.params_only:  # for starting the nodes elsewhere (docs/MULTIHOST.md)
        from .runner import node_command, write_node_params

        for name, params_file in write_node_params(scenario, out).items():
            print(" ".join(node_command(name, params_file)))
        return 0
    started = time.perf_counter()
    bag = run_scenario(scenario, out, quiet=args.quiet)
    print(f"bag: {bag} ({time.perf_counter() - started:.1f} s wall)")
    return 0


def _sim(args: argparse.Namespace) -> int:
    from .simulation import simulate_to_bag

    scenario = _scenario(args)
    out = Path(args.output or f"results/sims/{scenario.name}-{time.strftime('%Y%m%d-%H%M%S')}")
    result = simulate_to_bag(scenario, out / "bag")
    print(
        f"simulated {result.simulated_time:.3f} s in {result.wall_time:.2f} s wall "
        f"({result.simulated_time / result.wall_time:.1f} sim s / wall s): {result.bag}"
    )
    return 0


def _sweep(args: argparse.Namespace) -> int:
    from .sweep import load_sweep, run_sweep

    sweep = load_sweep(args.sweep)  # every point validated before anything runs
    signal.signal(signal.SIGTERM, _interrupt)  # stop the running points like Ctrl-C does
    outcomes = run_sweep(sweep, Path(args.output), workers=args.workers, ray_address=args.ray, quiet=args.quiet)
    counts = {status: sum(o.status == status for o in outcomes) for status in ("done", "skipped", "failed", "stopped")}
    for o in outcomes:
        if o.status == "failed":
            print(
                f"millbot sweep: point {o.point.name} ({' '.join(o.point.settings)}) failed: {o.error}", file=sys.stderr
            )
    print(
        f"{len(outcomes)} points: {counts['done']} run, {counts['skipped']} already done, {counts['failed']} failed: "
        f"{Path(args.output) / 'sweep.csv'}"
    )
    return 1 if counts["failed"] or counts["stopped"] else 0


def _interrupt(signum: int, frame: object) -> None:
    raise KeyboardInterrupt


def _compare(args: argparse.Namespace) -> int:
    from .bag_reader import bag_problems
    from .compare import compare_runs

    for bag in args.bags if args.recover else ():
        problems = bag_problems(bag)
        if problems:
            print(
                f"millbot compare: {bag} is incomplete ({'; '.join(problems)}): comparing what it holds",
                file=sys.stderr,
            )
    summary = compare_runs(args.bags, args.output, figures=not args.no_figures, recover_truncated=args.recover)
    print((Path(args.output) / "summary.md").read_text())
    print(f"wrote {len(summary.files)} files to {args.output}")
    return 0


def _animate(args: argparse.Namespace) -> int:
    from .animation_video import animate

    output = args.output or Path(args.bag).parent / "animation.mp4"
    options = ("fps", "speed", "start", "end", "width", "height", "dpi")
    video = animate(args.bag, output, **{k: getattr(args, k) for k in options if getattr(args, k) is not None})
    print(
        f"wrote {video.frames} frames ({video.frames / video.fps:.1f} s at {video.fps:g} fps) in {video.wall_s:.1f} s "
        f"wall ({video.wall_s / video.frames:.3f} s per frame): {video.path}"
    )
    return 0


def _reproduce(args: argparse.Namespace) -> int:
    from .reproduce import reproduce

    report = reproduce(Path(args.out), quick=args.quick)
    print(f"report: {report}")
    return 0


def parser() -> argparse.ArgumentParser:
    """Argument parser of the `millbot` command."""
    top = argparse.ArgumentParser(prog="millbot", description=__doc__.splitlines()[0])
    sub = top.add_subparsers(dest="command", required=True)
    plan = sub.add_parser(
        "plan", help="tool path (CSV, G-code or 'default') -> joint trajectory file (+ seed 002 Fig. 4)"
    )
    plan.add_argument("toolpath")
    plan.add_argument("--robot", default="robot6")
    plan.add_argument("-o", "--output", default="results/plan/trajectory.npz", help="trajectory file (.npz or .csv)")
    plan.add_argument("--plot", action="store_true", help="also write the q, q̇, q̈ figure (PNG)")
    plan.add_argument("--duration", type=float, default=0.0, help="plan only the first seconds (0: all)")
    plan.add_argument("--rate", type=float, default=1000.0, help="waypoint rate of the plan (Hz)")
    plan.add_argument("--spindle-rpm", type=float, default=4000.0)
    plan.add_argument("--flutes", type=int, default=2)
    plan.add_argument("--feed-per-tooth-mm", type=float, default=0.1)
    plan.add_argument(
        "--tool-spin",
        choices=("auto", "tangent", "fixed"),
        default="auto",
        help="tool frame about its axis: on the path tangent (seed 002), at a fixed heading, or auto (fixed for "
        "G-code, tangent otherwise)",
    )
    plan.add_argument(
        "--interpreter",
        choices=("linuxcnc", "builtin"),
        default="linuxcnc",
        help="G-code interpreter: LinuxCNC's reference RS274/NGC interpreter, or the built-in strict subset",
    )
    plan.add_argument(
        "--dialect",
        choices=("rs274ngc", "fanuc"),
        default="rs274ngc",
        help="G-code dialect: fanuc bridges Fanuc behaviour LinuxCNC rejects (README, G-code)",
    )
    plan.add_argument("--strict", action="store_true", help="refuse feed moves with the spindle stopped (air cuts)")
    plan.add_argument("--tool-table", default="", help="LinuxCNC tool table (T, Z length, D diameter; mm)")
    plan.add_argument(
        "--machine-home-mm",
        type=float,
        nargs=3,
        metavar=("X", "Y", "Z"),
        help="machine home (G28, G53 zero) in the jig frame [mm]; default 50 mm above the part's program zero",
    )
    plan.set_defaults(func=_plan)
    for name, func, text in (
        ("run", _run, "run a scenario through the node graph (separate processes, DDS)"),
        ("sim", _sim, "run a scenario in one process (same cores, no DDS)"),
    ):
        command = sub.add_parser(name, help=text)
        command.add_argument("scenario", help="scenario file or name in config/scenarios")
        command.add_argument("-o", "--output", help="output directory (the bag goes to <output>/bag)")
        command.add_argument("--duration", type=float, help="override the scenario's duration (s)")
        command.add_argument(
            "--set",
            dest="settings",
            action="append",
            default=[],
            metavar="KEY=VALUE",
            help="change one scenario key (repeatable; dotted keys reach into a section, e.g. "
            "control_rate=16000, controller_overrides.controller.u_scale=5); validated like the file",
        )
        if name == "run":
            command.add_argument("--quiet", action="store_true", help="no progress bar")
            command.add_argument(
                "--params-only",
                action="store_true",
                help="only write <output>/params/<node>.yaml and print each node's command line",
            )
        command.set_defaults(func=func)
    sweep = sub.add_parser("sweep", help="run a scenario over a grid of settings (local cores or a Ray cluster)")
    sweep.add_argument("sweep", help="sweep file (YAML, see config/sweeps)")
    sweep.add_argument(
        "-o", "--output", default="results/sweep", help="output directory (points/<point>/bag, sweep.csv)"
    )
    sweep.add_argument("--workers", type=int, help="local processes at once (default: the number of cores)")
    sweep.add_argument(
        "--ray", metavar="ADDRESS", help="run the points as tasks on the Ray cluster at ADDRESS (host:port)"
    )
    sweep.add_argument("--quiet", action="store_true", help="no progress line")
    sweep.set_defaults(func=_sweep)
    compare = sub.add_parser("compare", help="compare recorded bags offline: summary table + figures")
    compare.add_argument("bags", nargs="+")
    compare.add_argument("-o", "--output", default="results/compare")
    compare.add_argument("--no-figures", action="store_true")
    compare.add_argument("--recover", action="store_true", help="read what truncated or damaged bags still hold")
    compare.set_defaults(func=_compare)
    animate = sub.add_parser("animate", help="3-D animation of a recorded run (robot, part, tool path) -> .mp4 or .gif")
    animate.add_argument("bag")
    animate.add_argument("-o", "--output", help="video file, .mp4 or .gif (default: animation.mp4 beside the bag)")
    animate.add_argument("--fps", type=float, help="frames per second of video (default 20)")
    animate.add_argument(
        "--speed", type=float, help="simulation seconds per video second (default: max(1, span / 10 s))"
    )
    animate.add_argument("--start", type=float, help="first simulation time shown [s] (default: the run's first)")
    animate.add_argument("--end", type=float, help="last simulation time shown [s] (default: the run's last)")
    animate.add_argument("--width", type=int, help="video width [px] (default 960)")
    animate.add_argument("--height", type=int, help="video height [px] (default 540)")
    animate.add_argument(
        "--dpi", type=int, help="pixels per inch of the figure: text and lines scale with it (default 100)"
    )
    animate.set_defaults(func=_animate)
    reproduce = sub.add_parser("reproduce", help="run every experiment of the seeds and write results/report.md")
    reproduce.add_argument("--out", default="results")
    reproduce.add_argument("--quick", action="store_true", help="short durations (for tests)")
    reproduce.set_defaults(func=_reproduce)
    return top


def main(argv: list[str] | None = None) -> int:
    """Entry point of `millbot`."""
    args = parser().parse_args(argv)
    from millbot_common.parameters import ParameterError

    from .bag_types import BagError
    from .scenario import RunError

    try:
        return args.func(args)
    except RunError as exc:
        print(f"\nmillbot {args.command}: run failed: {exc}", file=sys.stderr)
        return 1
    except (ParameterError, BagError, ValueError, OSError) as exc:
        print(f"millbot {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"\nmillbot {args.command}: interrupted", file=sys.stderr)
        return 1


if __name__ == "__main__":
    raise SystemExit(main())
