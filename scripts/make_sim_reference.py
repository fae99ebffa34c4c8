"""Store short `millbot sim` runs, and the joint waypoints they followed, as the reference of test_sim_reference.py
(issue 13: a faster simulator must give today's numbers within 1e-12), or compare today's runs on those waypoints, and
today's plans, with it. Made once, before the speed work, at the commit the
test's docstring names, on an AVX2 (x86-64-v3) machine.

The numbers depend on the machine's instruction set at the ulp level, and the closed loops amplify an ulp to the
tolerances below: measured on an AVX-512 machine (2026-12-20), the fuzzy cases moved by 4e-10 and seed000_pd1 by
2.2e-12 of their magnitude with native dispatch. The three libraries that pick kernels at run time are therefore
pinned to their AVX2 paths (``PINNED_ENVIRONMENT``: OpenBLAS' Haswell kernels, numba's haswell target, numpy without
its AVX-512 loops); with them that machine reproduces the reference within 8.2e-12 (fuzzy) and 3.1e-14 (ID+PD).

Usage: python scripts/make_sim_reference.py           (writes test/data/sim_reference.npz)
       python scripts/make_sim_reference.py --compare (prints, as JSON, each case's worst relative difference)
Either re-runs itself with PINNED_ENVIRONMENT when it is not set.
"""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path

PINNED_ENVIRONMENT = {
    "OPENBLAS_CORETYPE": "Haswell",
    "NUMBA_CPU_NAME": "haswell",
    "NPY_DISABLE_CPU_FEATURES": "X86_V4 AVX512_ICL AVX512_SPR",
}
REFERENCE = Path(__file__).resolve().parents[1] / "test" / "data" / "sim_reference.npz"

# (scenario, control rate Hz, duration s, relative tolerance of the test): fuzzy, fuzzy with seeded force noise,
# ID+PD with the cutting prediction, 6 DOF. The fuzzy law's gain is about u half-width / e half-width (~1e6 N m/rad
# on Table 6's domains, far more on its narrow joints), so a few ulps of q_d move its torque by far more than its
# state: the compiled quintic Hermite (millbot_dynamics.trajectory, 2026-12-20; another order of the same sums) moved
# q_d by a few ulps, and with it q by 2.5e-15, q̇ by 5.7e-12, the torques by 2.7e-10 and the controller state by
# 4.3e-10: 1e-9 there.
# The fuzzy runs are at 4 kHz: at 1 kHz the closed loop amplifies a change of one ulp about 1e10-fold in 0.3 s (a
# reordered sum in the cutting kernel moved q by 5e-6 of its size), at 4 and 16 kHz q stays within 1e-15.
CASES = (
    ("default", 4000.0, 0.15, 1e-9),
    ("seed000_fuzzy_noise", 4000.0, 0.15, 1e-9),
    ("seed000_pd1", 1000.0, 0.3, 1e-12),
    ("seed004_id_pd", 1000.0, 0.3, 1e-12),
)
FIELDS = ("q", "qd", "applied_torque", "command", "controller_state", "tool_wrench", "generalized_force")
# The joint waypoints the reference runs followed (added 2026-12-21 from the planner of a139929, whose runs matched the
# reference within the CASES' tolerances, its waypoints within 1e-15 of their magnitude with or without the pinning):
# the simulator is compared on them, so a change of the plan within the IK's tolerance (the compiled IK, 2026-12-21:
# 5e-13 to 8e-13 rad here, which the fuzzy and PD1 loops turned into 1.6e-9 and 9.5e-10 of their torques) is told
# apart from one of the simulator.
PLAN_FIELDS = ("plan_t", "plan_q", "plan_qd", "plan_qdd")
PLAN_TOLERANCE = 1e-8  # today's plan against the waypoints: IK converged to 1e-9 m / rad both times (q in rad, m)


def simulated(name: str, rate: float, duration: float, waypoints: dict | None = None) -> dict[str, object]:
    """The FIELDS of one case's run and its planned waypoints (PLAN_FIELDS); with ``waypoints`` (PLAN_FIELDS arrays)
    the run follows those instead of today's plan."""
    import dataclasses

    from millbot_bringup.scenario import load_scenario
    from millbot_bringup.simulation import plan_key, simulate
    from millbot_dynamics import load_robot
    from millbot_dynamics.trajectory import JointWaypoints
    from millbot_planner.planning import plan_run

    scenario = load_scenario(name, {"duration": duration, "control_rate": rate})
    values = scenario.node_parameters["planner"]
    planned = plan_run(load_robot(values["robot"]), values)
    planned_fields = {field: getattr(planned.trajectory, field.removeprefix("plan_")) for field in PLAN_FIELDS}
    if waypoints is not None:
        given = JointWaypoints(planned.trajectory.joint_names, *(waypoints[field] for field in PLAN_FIELDS))
        planned = dataclasses.replace(planned, trajectory=given)
    result = simulate(scenario, {plan_key(values): planned})
    if result.planned is not planned:  # Simulation planned again: the runs would not follow the given waypoints
        raise SystemExit(f"{name}: the simulation did not take the given plan (Simulation's plan key changed?)")
    return {field: getattr(result, field) for field in FIELDS} | planned_fields


def compare() -> dict[str, dict[str, float]]:
    """Per case and field: max |today − reference| / max |reference|, today's simulator run on the reference's
    waypoints; the PLAN_FIELDS compare today's plan with them (absolute for q and t)."""
    import numpy as np

    reference = np.load(REFERENCE)
    worst: dict[str, dict[str, float]] = {}
    for name, rate, duration, _ in CASES:
        waypoints = {field: reference[f"{name}/{field}"] for field in PLAN_FIELDS}
        for field, got in simulated(name, rate, duration, waypoints).items():
            want = reference[f"{name}/{field}"]
            if got.shape != want.shape:
                raise SystemExit(f"{name}: {field} has shape {got.shape}, the reference {want.shape}")
            scale = 1.0 if field in ("plan_t", "plan_q") else max(float(np.max(np.abs(want))), 1e-300)
            worst.setdefault(name, {})[field] = float(np.max(np.abs(got - want))) / scale
    return worst


def main() -> None:
    if any(os.environ.get(key) != value for key, value in PINNED_ENVIRONMENT.items()):
        os.execve(sys.executable, [sys.executable, *sys.argv], {**os.environ, **PINNED_ENVIRONMENT})
    if sys.argv[1:] == ["--compare"]:
        print(json.dumps(compare()))
        return
    import numpy as np

    arrays = {
        f"{name}/{field}": value
        for name, rate, duration, _ in CASES
        for field, value in simulated(name, rate, duration).items()
    }
    np.savez_compressed(REFERENCE, **arrays)
    print(f"{REFERENCE}: {len(arrays)} arrays, {REFERENCE.stat().st_size} bytes")


if __name__ == "__main__":
    main()
