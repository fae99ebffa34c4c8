#!/usr/bin/env python3
"""Benchmark: planned points per second of the planner (seed 002 Eqs. 10-16: IK of the tool pose in the jig frame).

Part 1, the default tool path with the planner's default parameters (PLANNER_SCHEMA: feed, 1 kHz),
through ``plan_run`` (the planner node's and `millbot plan`'s function): points per second
of the IK alone (solve_joint_trajectory inside plan_run, timed: q by warm-started Newton at every sample in one
compiled kernel, q̇ = J⁻¹ṗ, q̈ = J⁻¹(p̈ − J̇q̇), condition numbers, checks) and of the whole planner (tool path → time
law → IK), robot6 and robot8, medians over repeated runs of the first ``--duration`` seconds of the path; with
``--whole-path`` one attempt at the whole path, reported with its points per second or the planner's error.

Part 2, side by side on the same points (the first ``--points`` samples of the default path, planned by
plan_run): roboticstoolbox-python's ``DHRobot.ikine_LM`` (its Python Levenberg-Marquardt solver) and
``ETS.ik_LM`` (its C++ one) on an ``rtb.DHRobot`` built from the same DH table (config/robots/millbot.yaml,
SI) and tool transform 6A_E, warm-started from the previous solution like ours, with the tolerance of
ours: rtb stops at E = ½|e|² < ½(tol_p² + tol_φ²) (IKSettings: |Δp| < tol_p, |Δφ| < tol_φ). The 8-DOF platform motion is
prescribed by the redundancy resolution (ik.py), so
both solvers solve the same 6 × 6 arm problem: rtb gets the target pose in the arm base frame,
0A_E = 0A_d(y_b, x_d) · dA_E(planned). Every rtb solution is checked in our Pinocchio model: its tool
pose in the jig frame must reproduce the planned pose. rtb lives in .venv-bench (next to numpy 1.26;
bench/setup_bench_venv.sh) and runs in a subprocess fed through an .npz file, returning JSON timings
(``--reference JOB OUT``).
Note: our figures include q̇, q̈ and condition numbers; rtb's only q.
Prints tables; asserts nothing.
"""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from benchlib import BENCH_PYTHON, Timers, machine_note, median, parser, print_table, record, timed

GOAL_RATE = 20_000.0  # planned points per second (issue 3)
RTB_METHODS = ("ikine_LM", "ik_LM")


# ------------------------------------------------------------------------------------------------
# reference run (inside .venv-bench)


def reference_main(job_file: str, out_file: str) -> None:
    """Solve the job's targets with rtb ikine_LM and ik_LM, warm-started; q to out_file, timings as JSON."""
    import roboticstoolbox as rtb
    from spatialmath import SE3

    job = np.load(job_file)
    links = [
        rtb.RevoluteDH(d=d, a=a, alpha=alpha, qlim=[lo, hi])
        for (d, a, alpha), lo, hi in zip(job["dh"], job["lower"], job["upper"])
    ]
    robot = rtb.DHRobot(links, tool=SE3(job["tool"], check=False), name="millbot_arm")
    solvers = {"ikine_LM": robot.ikine_LM, "ik_LM": robot.ets().ik_LM}
    targets, repeats, tolerance = (
        job["targets"],
        int(job["repeats"]),
        float(job["tolerance"]),
    )  # (NpzFile reads on access)
    from roboticstoolbox.tools.p_servo import angle_axis

    blind = [angle for angle in np.logspace(-9, -5, 41) if not np.any(angle_axis(np.eye(4), SE3.Rx(angle).A)[3:])]
    result = {
        "versions": {"roboticstoolbox-python": rtb.__version__, "numpy": np.__version__},
        "blind_rotation": float(max(blind, default=0.0)),
        "dh_check": float(max(np.abs(robot.fkine(q).A - t).max() for q, t in zip(job["q_check"], job["t_check"]))),
    }
    solutions = {}
    for name, solve in solvers.items():
        times = []
        for _ in range(repeats):
            q, qs, failures, iterations = job["q0"].copy(), np.empty((len(targets), len(links))), 0, 0
            start = time.perf_counter()
            for k, target in enumerate(targets):
                solution = solve(target, q0=q, tol=tolerance)
                failures += not solution.success
                iterations += solution.iterations
                q = qs[k] = solution.q
            times.append(time.perf_counter() - start)
        solutions[name] = qs
        result[name] = {"seconds": times, "failures": failures, "iterations": iterations}
    np.savez(out_file, **solutions)
    json.dump(result, sys.stdout)


# ------------------------------------------------------------------------------------------------
# main run (project venv)


def pose_errors(robot, q: np.ndarray, plan) -> tuple[float, float]:
    """Max position (m) and rotation (rad) error of the tool pose in the jig frame of q against the plan."""
    import pinocchio as pin

    position, rotation = 0.0, 0.0
    for k, qk in enumerate(q):
        pose = robot.tool_pose_in_jig(qk)
        position = max(position, float(np.abs(pose[:3, 3] - plan.position[k]).max()))
        rotation = max(rotation, float(np.linalg.norm(pin.log3(plan.rotation[k].T @ pose[:3, :3]))))
    return position, rotation


def reference_job(robot, plan, trajectory, repeats: int) -> dict[str, np.ndarray]:
    """The rtb job: DH table, limits, tool, arm-base-frame targets of the plan samples, start guess, tolerance."""
    from millbot_planner.ik import IKSettings

    settings, description = IKSettings(), robot.description
    targets = np.empty((len(plan.t), 4, 4))
    for k, q in enumerate(trajectory.q):
        in_jig = np.eye(4)
        in_jig[:3, :3], in_jig[:3, 3] = plan.rotation[k], plan.position[k]
        targets[k] = robot.jig_pose(q) @ in_jig
    check = trajectory.q[:: max(1, len(plan.t) // 20)]
    return {
        "dh": np.array([(row.d, row.a, row.alpha) for row in description.dh]),
        "lower": np.array([row.lower for row in description.dh]),
        "upper": np.array([row.upper for row in description.dh]),
        "tool": description.tool,
        "targets": targets,
        "q0": robot.home[:6],
        "repeats": np.array(repeats),
        "tolerance": np.array(0.5 * (settings.position_tolerance**2 + settings.orientation_tolerance**2)),
        "q_check": check[:, :6],
        "t_check": np.array([robot.tool_pose(q) for q in check]),
    }


def run_reference(job: dict[str, np.ndarray]) -> tuple[dict | None, dict[str, np.ndarray], str]:
    """Run rtb in .venv-bench; (JSON result or None, solutions, note); the note starts with "failed" if it failed."""
    if not BENCH_PYTHON.exists():
        return None, {}, f"{BENCH_PYTHON} missing: run bench/setup_bench_venv.sh for roboticstoolbox-python"
    with tempfile.TemporaryDirectory() as tmp:
        job_file, out_file = Path(tmp) / "job.npz", Path(tmp) / "out.npz"
        np.savez(job_file, **job)
        proc = subprocess.run(
            [str(BENCH_PYTHON), __file__, "--reference", str(job_file), str(out_file)],
            capture_output=True,
            text=True,
            check=False,
        )
        if proc.returncode:
            return None, {}, f"failed: reference run (exit {proc.returncode}):\n{proc.stderr[-2000:]}"
        result = json.loads(proc.stdout)
        with np.load(out_file) as out:
            solutions = {name: out[name] for name in out.files}
    note = "reference venv: " + ", ".join(f"{k} {v}" for k, v in result.pop("versions").items())
    note += f"; DH model check |FK_rtb − FK_pinocchio| = {result.pop('dh_check'):.1e}"
    return (
        result,
        solutions,
        note
        + (
            f"; rtb's angle-axis pose error reads 0 for rotations up to {result.pop('blind_rotation'):.2g} "
            "rad, so its orientation converges only to about that"
        ),
    )


def planner_runs(robot, values: dict, repeats: int):
    """([(plan_run s, IK s)] of repeated plan_run calls, the last PlannedRun)."""
    from millbot_planner import planning

    times = []
    for _ in range(repeats):
        timers = Timers()
        with timers.wrap(planning, "solve_part", "ik"):
            seconds, planned = timed(lambda: planning.plan_run(robot, values))
        times.append((seconds, timers.seconds["ik"]))
    return times, planned


def main() -> int:
    p = parser(__doc__.splitlines()[0])
    p.add_argument("--reference", nargs=2, metavar=("JOB", "OUT"), help="internal: run roboticstoolbox in .venv-bench")
    p.add_argument(
        "--duration", type=float, default=None, help="planned seconds of the default path (default 30, quick 3)"
    )
    p.add_argument("--points", type=int, default=None, help="plan samples given to both solvers in part 2")
    p.add_argument("--whole-path", action="store_true", help="also try the whole default path once (part 1b)")
    args = p.parse_args()
    if args.reference:
        reference_main(*args.reference)
        return 0

    from millbot_common.parameters import validate
    from millbot_dynamics import load_robot
    from millbot_planner.ik import PlanningError
    from millbot_planner.planner_config import PLANNER_SCHEMA

    repeats = args.repeats or (2 if args.quick else 5)
    duration = args.duration or (3.0 if args.quick else 30.0)
    points = args.points or (300 if args.quick else 1000)
    defaults = validate(PLANNER_SCHEMA, {}, "bench_ik")
    feed = defaults["spindle_rpm"] * defaults["flutes"] * defaults["feed_per_tooth_mm"] / 60
    print(
        f"{__doc__.splitlines()[0]}\n{machine_note()}\ndefault tool path, planner defaults "
        f"({defaults['control_rate']:g} Hz, "
        f"feed {feed:.2f} mm/s), first {duration:g} s, medians of {repeats} runs"
    )

    rows, whole_rows, side_rows, notes = [], [], [], []
    for name in ("robot6", "robot8"):
        robot = load_robot(name)
        times, planned = planner_runs(robot, {**defaults, "robot": name, "duration": duration}, repeats)
        count = len(planned.plan.t)
        ik_rate, both_rate = count / median([ik for _, ik in times]), count / median([total for total, _ in times])
        rows.append(
            (
                name,
                count,
                median([total - ik for total, ik in times]),
                median([ik for _, ik in times]),
                ik_rate,
                both_rate,
                "yes" if ik_rate >= GOAL_RATE else "no",
            )
        )
        record(
            args.summary,
            f"planner IK, {name}, default path (first {duration:g} s)",
            ik_rate,
            "points/s",
            "≥ 20,000 points/s",
            ik_rate >= GOAL_RATE,
        )
        record(
            args.summary,
            f"planner tool path + time law + IK, {name}, default path (first {duration:g} s)",
            both_rate,
            "points/s",
            "(≥ 20,000 points/s)",
            both_rate >= GOAL_RATE,
        )
        if args.whole_path:
            try:
                (whole,), full = planner_runs(robot, {**defaults, "robot": name}, 1)
                whole_rows.append((name, len(full.plan.t), whole[0], len(full.plan.t) / whole[1], "planned"))
            except PlanningError as exc:
                whole_rows.append((name, "", "", "", f"PlanningError: {exc}"))

        sub_times, short = planner_runs(
            robot, {**defaults, "robot": name, "duration": (points - 1) / defaults["control_rate"]}, repeats
        )
        subset, sub_trajectory = short.plan, short.trajectory
        ours_seconds = median([ik for _, ik in sub_times])
        ours_errors = pose_errors(robot, sub_trajectory.q, subset)
        side_rows.append(
            (
                name,
                "ours: solve_joint_trajectory (q, q̇, q̈, cond.)",
                len(subset.t),
                ours_seconds,
                len(subset.t) / ours_seconds,
                1.0,
                ours_errors[0] * 1e6,
                ours_errors[1] * 1e6,
                0.0,
                "",
                0,
            )
        )
        result, solutions, note = run_reference(reference_job(robot, subset, sub_trajectory, repeats))
        notes.append(f"{name}: {note}")
        for method in RTB_METHODS if result else ():
            q = np.hstack((solutions[method], sub_trajectory.q[:, 6:]))
            errors = pose_errors(robot, q, subset)
            seconds = median(result[method]["seconds"])
            speedup = seconds / ours_seconds  # = (our points/s) / (rtb points/s)
            side_rows.append(
                (
                    name,
                    f"roboticstoolbox {method} (q only)",
                    len(subset.t),
                    seconds,
                    len(subset.t) / seconds,
                    1.0 / speedup,
                    errors[0] * 1e6,
                    errors[1] * 1e6,
                    float(np.abs(q - sub_trajectory.q).max()),
                    result[method]["iterations"] / len(subset.t),
                    result[method]["failures"],
                )
            )
            record(
                args.summary,
                f"planner IK speed ÷ roboticstoolbox {method} speed, {name} (same {len(subset.t)} points)",
                speedup,
                "×",
                "> 1 (faster than the library)",
                speedup > 1.0,
            )

    print_table(
        f"Part 1: plan_run on the first {duration:g} s of the default path",
        (
            "robot",
            "points",
            "path + time law s",
            "IK s",
            "IK points/s",
            "planner points/s",
            "IK ≥ 20k/s",
        ),
        rows,
    )
    if whole_rows:
        print_table(
            "Part 1b: the whole default path, once",
            ("robot", "points", "plan_run s", "IK points/s", "outcome"),
            whole_rows,
        )
    print_table(
        f"Part 2: same {points} points (first samples of the plan), warm-started, medians of {repeats} runs",
        (
            "robot",
            "solver",
            "points",
            "wall s",
            "points/s",
            "speed ÷ ours",
            "max |Δp| µm",
            "max |Δφ| µrad",
            "max |q − q_ours|",
            "iterations / point",
            "failures",
        ),
        side_rows,
    )
    print("pose errors: FK of the solution (Pinocchio, tool in jig frame) against the planned pose")
    for note in notes:
        print(note)
    return 1 if any(note.split(": ", 1)[1].startswith("failed") for note in notes) else 0


if __name__ == "__main__":
    sys.exit(main())
