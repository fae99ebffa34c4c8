#!/usr/bin/env python3
"""Benchmark: planned points per second of the planner (seed 002 Eqs. 10-16: IK of the tool pose in the jig frame).

Part 1, the default tool path (generators.default_toolpath, planner defaults: seed 004 Table 5 feed, 1 kHz):
points per second of the IK alone (solve_joint_trajectory: q by warm-started Newton, q̇ = J⁻¹ṗ,
q̈ = J⁻¹(p̈ − J̇q̇), condition numbers) and of time law + IK (tool path → plan_time_law → IK), robot6 and
robot8, medians over repeated runs.

Part 2, side by side on the same points (the first samples of the same plan): roboticstoolbox-python's
``DHRobot.ikine_LM`` (its Python Levenberg-Marquardt solver) and ``ETS.ik_LM`` (its C++ one) on an
``rtb.DHRobot`` built from the same DH table (config/robots/millbot.yaml, SI) and tool transform 6A_E,
warm-started from the previous solution like ours, tolerance E = ½|e|² < 1e-20 (|e| < 1.4e-10, like our
1e-10 per component). The 8-DOF platform motion is prescribed by the redundancy resolution (ik.py), so
both solvers solve the same 6 × 6 arm problem: rtb gets the target pose in the arm base frame,
0A_E = 0A_d(y_b, x_d) · dA_E(planned). Every rtb solution is checked in our Pinocchio model: its tool
pose in the jig frame must reproduce the planned pose. rtb lives in .venv-bench (next to numpy 1.26;
bench/setup_bench_venv.sh) and runs in a subprocess fed through an .npz file, returning JSON timings
(``--reference JOB OUT``). Note: our figure includes q̇, q̈ and condition numbers; rtb's only q.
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

from benchlib import BENCH_PYTHON, machine_note, median, parser, print_table, record, timed

GOAL_RATE = 20_000.0      # planned points per second (issue 3)
RTB_TOLERANCE = 1e-20     # rtb's E = ½ eᵀe bound
RTB_METHODS = ("ikine_LM", "ik_LM")


# ------------------------------------------------------------------------------------------------
# reference run (inside .venv-bench)


def reference_main(job_file: str, out_file: str) -> None:
    """Solve the job's targets with rtb ikine_LM and ik_LM, warm-started; q to out_file, timings as JSON."""
    import roboticstoolbox as rtb
    from spatialmath import SE3

    job = np.load(job_file)
    links = [rtb.RevoluteDH(d=d, a=a, alpha=alpha, qlim=[lo, hi])
             for (d, a, alpha), lo, hi in zip(job["dh"], job["lower"], job["upper"])]
    robot = rtb.DHRobot(links, tool=SE3(job["tool"], check=False), name="millbot_arm")
    solvers = {"ikine_LM": robot.ikine_LM, "ik_LM": robot.ets().ik_LM}
    targets, repeats = job["targets"], int(job["repeats"])
    result = {"versions": {"roboticstoolbox-python": rtb.__version__, "numpy": np.__version__},
              "dh_check": float(max(np.abs(robot.fkine(q).A - t).max() for q, t in zip(job["q_check"], job["t_check"])))}
    solutions = {}
    for name, solve in solvers.items():
        times = []
        for _ in range(repeats):
            q, qs, failures, iterations = job["q0"].copy(), np.empty((len(targets), len(links))), 0, 0
            start = time.perf_counter()
            for k, target in enumerate(targets):
                solution = solve(target, q0=q, tol=RTB_TOLERANCE)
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


def tool_path(quick: bool):
    """(label, ToolPath): the default path, or for --quick a 30 mm line across the same part."""
    from millbot_planner.generators import default_part, default_toolpath, line_path, with_approach

    if not quick:
        return "default tool path", default_toolpath()
    part = default_part()
    cx, cy = part.surface.centre
    return "quick: 30 mm line across the default part", with_approach(
        line_path((cx - 0.015, cy), (cx + 0.015, cy), part.surface), clearance=0.010)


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
    """The rtb job: DH table, limits, tool, arm-base-frame targets of the plan samples, start guess."""
    description = robot.description
    targets = np.empty((len(plan.t), 4, 4))
    for k, q in enumerate(trajectory.q):
        in_jig = np.eye(4)
        in_jig[:3, :3], in_jig[:3, 3] = plan.rotation[k], plan.position[k]
        targets[k] = robot.jig_pose(q) @ in_jig
    check = trajectory.q[:: max(1, len(plan.t) // 20)]
    return {"dh": np.array([(row.d, row.a, row.alpha) for row in description.dh]),
            "lower": np.array([row.lower for row in description.dh]), "upper": np.array([row.upper for row in description.dh]),
            "tool": description.tool, "targets": targets, "q0": robot.home[:6], "repeats": np.array(repeats),
            "q_check": check[:, :6], "t_check": np.array([robot.tool_pose(q) for q in check])}


def run_reference(job: dict[str, np.ndarray]) -> tuple[dict | None, dict[str, np.ndarray], str]:
    """Run rtb in .venv-bench; (JSON result or None, solutions, note); the note starts with "failed" if it failed."""
    if not BENCH_PYTHON.exists():
        return None, {}, f"{BENCH_PYTHON} missing: run bench/setup_bench_venv.sh for roboticstoolbox-python"
    with tempfile.TemporaryDirectory() as tmp:
        job_file, out_file = Path(tmp) / "job.npz", Path(tmp) / "out.npz"
        np.savez(job_file, **job)
        proc = subprocess.run([str(BENCH_PYTHON), __file__, "--reference", str(job_file), str(out_file)],
                              capture_output=True, text=True, check=False)
        if proc.returncode:
            return None, {}, f"failed: reference run (exit {proc.returncode}):\n{proc.stderr[-2000:]}"
        result = json.loads(proc.stdout)
        with np.load(out_file) as out:
            solutions = {name: out[name] for name in out.files}
    note = "reference venv: " + ", ".join(f"{k} {v}" for k, v in result.pop("versions").items())
    return result, solutions, note + f"; DH model check |FK_rtb − FK_pinocchio| = {result.pop('dh_check'):.1e}"


def main() -> int:
    p = parser(__doc__.splitlines()[0])
    p.add_argument("--reference", nargs=2, metavar=("JOB", "OUT"), help="internal: run roboticstoolbox in .venv-bench")
    p.add_argument("--points", type=int, default=None, help="plan samples given to both solvers in part 2")
    args = p.parse_args()
    if args.reference:
        reference_main(*args.reference)
        return 0

    from millbot_dynamics import load_robot
    from millbot_planner.ik import IKSettings, solve_joint_trajectory
    from millbot_planner.planner_config import truncated
    from millbot_planner.timelaw import TimeLawConfig, plan_time_law

    repeats = args.repeats or (2 if args.quick else 3)
    points = args.points or (300 if args.quick else 1000)
    label, path = tool_path(args.quick)
    config, settings = TimeLawConfig(), IKSettings()
    print(f"{__doc__.splitlines()[0]}\n{machine_note()}\n{label}, {config.control_rate:g} Hz, "
          f"feed {config.cutting.feed_speed * 1e3:.2f} mm/s, medians of {repeats} runs")

    full_rows, side_rows, notes = [], [], []
    for name in ("robot6", "robot8"):
        robot = load_robot(name)
        law_times, ik_times = [], []
        for _ in range(repeats):
            seconds, plan = timed(lambda: plan_time_law(path, config))
            law_times.append(seconds)
            seconds, (trajectory, _) = timed(lambda: solve_joint_trajectory(robot, plan, settings))
            ik_times.append(seconds)
        count = len(plan.t)
        ik_rate = count / median(ik_times)
        both_rate = count / median([a + b for a, b in zip(law_times, ik_times)])
        full_rows.append((name, count, median(law_times), median(ik_times), ik_rate, both_rate,
                          "yes" if ik_rate >= GOAL_RATE else "no"))
        record(args.summary, f"planner IK, {name}, {label}", ik_rate, "points/s", "≥ 20,000 points/s", ik_rate >= GOAL_RATE)
        record(args.summary, f"planner time law + IK, {name}, {label}", both_rate, "points/s", "(≥ 20,000 points/s)",
               both_rate >= GOAL_RATE)

        subset = truncated(plan, (points - 1) / config.control_rate)
        sub_times = []
        for _ in range(repeats):
            seconds, (sub_trajectory, _) = timed(lambda: solve_joint_trajectory(robot, subset, settings))
            sub_times.append(seconds)
        ours_seconds = median(sub_times)
        ours_errors = pose_errors(robot, sub_trajectory.q, subset)
        side_rows.append((name, "ours: solve_joint_trajectory (q, q̇, q̈, cond.)", len(subset.t), ours_seconds,
                          len(subset.t) / ours_seconds, 1.0, ours_errors[0] * 1e6, ours_errors[1] * 1e6, 0.0, 0))
        result, solutions, note = run_reference(reference_job(robot, subset, sub_trajectory, repeats))
        notes.append(f"{name}: {note}")
        for method in RTB_METHODS if result else ():
            q = np.hstack((solutions[method], sub_trajectory.q[:, 6:]))
            errors = pose_errors(robot, q, subset)
            seconds = median(result[method]["seconds"])
            speedup = seconds / ours_seconds  # = (our points/s) / (rtb points/s)
            side_rows.append((name, f"roboticstoolbox {method} (q only)", len(subset.t), seconds, len(subset.t) / seconds,
                              1.0 / speedup, errors[0] * 1e6, errors[1] * 1e6,
                              float(np.abs(q - sub_trajectory.q).max()), result[method]["failures"]))
            record(args.summary, f"planner IK speed ÷ roboticstoolbox {method} speed, {name} (same {len(subset.t)} points)",
                   speedup, "×", "> 1 (faster than the library)", speedup > 1.0)

    print_table("Part 1: the planner on the whole path",
                ("robot", "points", "time law s", "IK s", "IK points/s", "law+IK points/s", "IK ≥ 20k/s"), full_rows)
    print_table(f"Part 2: same {points} points (first samples of the plan), warm-started, medians of {repeats} runs",
                ("robot", "solver", "points", "wall s", "points/s", "speed ÷ ours", "max |Δp| µm", "max |Δφ| µrad",
                 "max |q − q_ours|", "failures"), side_rows)
    print("pose errors: FK of the solution (Pinocchio, tool in jig frame) against the planned pose")
    for note in notes:
        print(note)
    return 1 if any(note.split(": ", 1)[1].startswith("failed") for note in notes) else 0


if __name__ == "__main__":
    sys.exit(main())
