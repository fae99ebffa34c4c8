#!/usr/bin/env python3
"""Benchmark: in-process simulation (`millbot sim`) of the default 8-DOF fuzzy scenario at 1 kHz, sim s per wall s.

The figure is simulated seconds per wall second of ``millbot_bringup.simulation.simulate`` (the very
function behind `millbot sim`), measured on its stepping loop (SimResult.wall_time: lockstep plant +
controller, no planning, no bag), median over repeated runs (planned once: the repeats reuse the first
run's plan); the first run with its planning and one `millbot sim` command (process start, planning,
stepping, bag) are shown beside it.

Step cost in ABA-equivalents (issue 13): the step time over one ``pin.aba`` call on the same model in the same
process, for the compiled loop `millbot sim` runs (millbot_bringup.compiled_loop: CHUNK steps per call) and for the
per-step path the nodes run (ControllerRun.compute, then PlantRun.step; ``simulate(compiled=False)``), which gives the
same numbers.

Time splits, each from one more set of runs with perf_counter timers wrapped around methods the loop calls:
- the compiled loop: its kernel (``_run_chunk``), the plant's wrench tape of a chunk (Plant.period_wrenches: the
  plan's schedule, the cutting model, the disturbance), the /tf and tool-error sampling after the loop, and the
  chunks' set-up (the ID laws' predicted wrenches, the arrays);
- the per-step path: ControllerRun.compute (trajectory sample, law, τ_d, controller-state block), PlantRun.step (the
  compiled RK4 of 4 ABA calls and Q_cut, millbot_dynamics.articulated) and Plant._substep_wrenches (the tape read);
  bookkeeping is the rest of the loop (storing the series). The timers' own overhead shows as the instrumented
  loop's excess over the uninstrumented median;
- what bounds the per-step path: timers only around the compiled kernels a step calls (``KERNELS``); the rest is
  the Python around them (checks, small numpy operations, the laws' logic, storing the series).
Prints tables; asserts nothing.
"""

from __future__ import annotations

import subprocess
import sys
import tempfile
import time
from contextlib import ExitStack, contextmanager

from benchlib import Timers, machine_note, median, parser, print_table, record, timed

GOAL = 20.0  # simulated seconds per wall second (issue 7)
ABA_GOAL = 10.0  # one control step in pin.aba calls on the same model, same process (issue 13)


def aba_seconds(robot_name: str, calls: int = 20000) -> float:
    """Median over 5 rounds of one ``pin.aba`` call from Python on the scenario's model (its own Data)."""
    import numpy as np
    import pinocchio as pin

    from millbot_dynamics.model import load_robot

    robot = load_robot(robot_name)
    model, data = robot.model, robot.model.createData()
    q, v, tau = robot.home, np.full(model.nv, 0.1), np.ones(model.nv)
    rounds = []
    for _ in range(5):
        started = time.perf_counter()
        for _ in range(calls):
            pin.aba(model, data, q, v, tau)
        rounds.append((time.perf_counter() - started) / calls)
    return median(rounds)


@contextmanager
def planned_once():
    """simulate() plans on its first call only while open (the plan is the same for every repeat)."""
    from millbot_bringup import simulation

    original, memo = simulation.plan_run, []

    def plan_run(robot, values):
        if not memo:
            memo.append(original(robot, values))
        return memo[0]

    simulation.plan_run = plan_run
    try:
        yield
    finally:
        simulation.plan_run = original


def instrumented(scenario, compiled: bool):
    """(SimResult, Timers) of one simulate() with the methods of its loop timed (the compiled or per-step path)."""
    from millbot_bringup import compiled_loop
    from millbot_bringup.simulation import simulate
    from millbot_dynamics.plant import Plant
    from millbot_dynamics.plant_run import PlantRun
    from millbot_fuzzy_ctrl.controller_run import ControllerRun

    timers = Timers()
    with ExitStack() as stack:
        for owner, attribute, label in (
            (
                (compiled_loop, "_run_chunk", "kernel"),
                (Plant, "period_wrenches", "tape"),
                (PlantRun, "transforms_of_states", "sampling"),
                (ControllerRun, "tool_errors_of_states", "sampling"),
            )
            if compiled
            else (
                (ControllerRun, "compute", "controller"),
                (PlantRun, "step", "plant"),
                (Plant, "_substep_wrenches", "cutting"),
            )
        ):
            stack.enter_context(timers.wrap(owner, attribute, label))
        result = simulate(scenario, compiled=compiled)
    return result, timers


KERNELS = (  # (module, attribute where the cores look it up, label): the compiled calls of a step
    ("millbot_dynamics.plant", "plant_step", "plant kernel (articulated.plant_step: RK4 of 4 ABA, Q_cut)"),
    ("millbot_dynamics.cutting_load", "generalized_force_of_tool_wrench", "Q̂_cut kernel (ID+PD prediction)"),
    ("millbot_cutting.model", "_element_forces", "cutting model kernel"),
    ("millbot_fuzzy_ctrl.fuzzy", "_infer", "Mamdani kernel"),
    ("millbot_dynamics.articulated", "inverse_dynamics", "RNEA kernel (RobotModel.inverse_dynamics)"),
    ("millbot_dynamics.trajectory", "_sample_one", "trajectory sampler kernel (quintic Hermite)"),
)


def kernels_timed(scenario):
    """(SimResult, Timers) of one per-step simulate() with the compiled kernels of a step timed."""
    import importlib

    from millbot_bringup.simulation import simulate

    timers = Timers()
    with ExitStack() as stack:
        for module_name, attribute, label in KERNELS:
            owner = importlib.import_module(module_name)
            *path, name = attribute.split(".")
            for part in path:
                owner = getattr(owner, part)
            stack.enter_context(timers.wrap(owner, name, label))
        result = simulate(scenario, compiled=False)
    return result, timers


def main() -> int:
    p = parser(__doc__.splitlines()[0])
    p.add_argument("--duration", type=float, default=None, help="simulated seconds per run (default 10, quick 1)")
    p.add_argument("--scenario", default="default")
    args = p.parse_args()
    from millbot_bringup.scenario import load_scenario
    from millbot_bringup.simulation import simulate

    duration = args.duration or (1.0 if args.quick else 10.0)
    repeats = args.repeats or (2 if args.quick else 5)
    scenario = load_scenario(args.scenario, {"duration": duration})
    plant = scenario.node_parameters["plant"]
    rate = float(plant["control_rate"])
    print(
        f"{__doc__.splitlines()[0]}\n{machine_note()}\nscenario {scenario.name} ({plant['robot']}, "
        f"{scenario.node_parameters['controller']['controller.type']}, {rate:g} Hz, {duration:g} s simulated), "
        f"medians of {repeats} runs"
    )

    with planned_once():
        first, result = timed(lambda: simulate(scenario))
        loops = [simulate(scenario).wall_time for _ in range(repeats)]  # the first run was the warm-up
        step_loops = [simulate(scenario, compiled=False).wall_time for _ in range(repeats)]
        compiled_splits = [instrumented(scenario, True) for _ in range(max(1, repeats // 2))]
        splits = [instrumented(scenario, False) for _ in range(max(1, repeats // 2))]
        kernel_runs = [kernels_timed(scenario) for _ in range(max(1, repeats // 2))]
    simulated = result.simulated_time
    steps = len(result.stamps_ns)
    loop_rate = simulated / median(loops)

    speed_rows = [
        ("simulate(): stepping loop (the figure)", median(loops), loop_rate, "yes" if loop_rate >= GOAL else "no"),
        ("simulate(): first run, with planning", first, simulated / first, ""),
    ]
    cli_note, cli_failed = "(--quick: the `millbot sim` command is not run)", False
    if not args.quick:
        with tempfile.TemporaryDirectory() as tmp:
            command = ["millbot", "sim", args.scenario, "--duration", str(duration), "-o", tmp]
            cli_seconds, proc = timed(lambda: subprocess.run(command, capture_output=True, text=True, check=False))
        cli_failed = proc.returncode != 0
        cli_note = "millbot sim said: " + (
            f"failed: {proc.stderr[-500:]}" if cli_failed else proc.stdout.strip().splitlines()[-1]
        )
        speed_rows.append(
            ("`millbot sim` command, once (start-up, planning, bag)", cli_seconds, simulated / cli_seconds, "")
        )
    print_table(
        "Speed (simulated s per wall s)", ("measurement", "wall s", "sim s / wall s", f"goal ≥ {GOAL:g}"), speed_rows
    )
    print(f"  {cli_note}")
    aba = aba_seconds(plant["robot"])
    step, per_step = median(loops) / steps, median(step_loops) / steps
    print_table(
        "Step cost in ABA-equivalents (the figure of issue 13; absolute times drift 2-3x on this machine)",
        ("path", "one pin.aba call µs", "one control step µs", "ABA-equivalents per step", f"goal ≤ {ABA_GOAL:g}"),
        [
            (
                "compiled loop (`millbot sim`)",
                aba * 1e6,
                step * 1e6,
                step / aba,
                "yes" if step / aba <= ABA_GOAL else "no",
            ),
            ("per-step path (the nodes' cores)", aba * 1e6, per_step * 1e6, per_step / aba, ""),
        ],
    )
    record(
        args.summary,
        f"in-process sim step, {scenario.name} {plant['robot']}, {rate:g} Hz",
        step / aba,
        "ABA-equivalents",
        f"≤ {ABA_GOAL:g}",
        step / aba <= ABA_GOAL,
    )
    record(
        args.summary,
        f"per-step path (nodes' cores) step, {scenario.name} {plant['robot']}, {rate:g} Hz",
        per_step / aba,
        "ABA-equivalents",
    )
    record(
        args.summary,
        f"in-process sim (`millbot sim`), {scenario.name} {plant['robot']} fuzzy, {rate:g} Hz",
        loop_rate,
        "sim s / wall s",
        f"≥ {GOAL:g}",
        loop_rate >= GOAL,
    )

    compiled_loop = median([r.wall_time for r, _ in compiled_splits])

    def compiled_part(label: str) -> float:
        return median([t.seconds[label] for _, t in compiled_splits])

    kernel, tape, sampling = compiled_part("kernel"), compiled_part("tape"), compiled_part("sampling")
    print_table(
        f"Time split of the compiled loop per control step ({len(compiled_splits)} instrumented runs)",
        ("part", "µs / step", "share of loop"),
        [
            (name, seconds / steps * 1e6, f"{seconds / compiled_loop:.1%}")
            for name, seconds in (
                ("compiled chunk kernel (_run_chunk: sample, law, τ_d, plant RK4 + Q_cut, stores)", kernel),
                ("plant's wrench tape (Plant.period_wrenches)", tape),
                ("/tf and tool-error sampling", sampling),
                ("chunk set-up (predicted wrenches, arrays)", compiled_loop - kernel - tape - sampling),
            )
        ]
        + [("loop total (instrumented)", compiled_loop / steps * 1e6, "100.0%")],
    )

    loop = median([r.wall_time for r, _ in splits])

    def part(label: str) -> float:
        return median([t.seconds[label] for _, t in splits])

    controller, plant_step, cutting = part("controller"), part("plant"), part("cutting")
    rows = [
        ("controller compute (ControllerRun.compute)", controller),
        ("plant step without the wrench (compiled RK4 + Q_cut)", plant_step - cutting),
        ("cutting wrench (Plant._substep_wrenches: the tape)", cutting),
        ("bookkeeping (rest of the loop)", loop - controller - plant_step),
    ]
    print_table(
        f"Time split of the per-step path per control step ({len(splits)} instrumented runs, {steps} steps each)",
        ("part", "µs / step", "share of loop"),
        [(name, seconds / steps * 1e6, f"{seconds / loop:.1%}") for name, seconds in rows]
        + [
            ("loop total (instrumented)", loop / steps * 1e6, "100.0%"),
            ("loop total (uninstrumented median)", per_step * 1e6, f"{median(step_loops) / loop:.1%}"),
        ],
    )
    kernel_loop = median([r.wall_time for r, _ in kernel_runs])
    kernel_rows = [
        (
            label,
            median([t.seconds[label] for _, t in kernel_runs]) / steps,
            median([t.calls[label] for _, t in kernel_runs]),
        )
        for _, _, label in KERNELS
    ]
    compiled = sum(seconds for _, seconds, _ in kernel_rows)
    print_table(
        f"What bounds the per-step path: the compiled calls vs the Python around them ({len(kernel_runs)} runs "
        "with only these timed; each timer adds ~0.3 µs per call)",
        ("part", "µs / step", "calls / step", "ABA-equivalents"),
        [(label, seconds * 1e6, calls / steps, seconds / aba) for label, seconds, calls in kernel_rows if calls]
        + [
            ("all compiled calls", compiled * 1e6, "", compiled / aba),
            (
                "Python around them (rest of the loop)",
                (kernel_loop / steps - compiled) * 1e6,
                "",
                (kernel_loop / steps - compiled) / aba,
            ),
        ],
    )
    for label, name in (
        ("controller", "controller compute"),
        ("plant", "plant step incl. cutting load"),
        ("cutting", "cutting load"),
    ):
        record(args.summary, f"in-process sim: {name} per step", part(label) / steps * 1e6, "µs")
    return 1 if cli_failed else 0


if __name__ == "__main__":
    sys.exit(main())
