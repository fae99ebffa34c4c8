"""Compile the numba kernels once at build time (`make build`), so that no node or test pays numba's first-call
compilation (about 10 s for millbot_dynamics.articulated here) and several nodes started at once do not compile
the same kernels side by side. The compiled code lands in numba's cache next to the sources (``cache=True``).

The objects that use the kernels load them when they are built (Plant, CuttingModel, MamdaniController, ControllerRun),
so building one of each compiles every kernel with the argument types the nodes use; forward_dynamics, the batch
trajectory sampler and the batch tool poses are the tests' and the analyses' entries; a short `millbot sim` compiles
its compiled loop and, through its planner, the IK kernels."""

from __future__ import annotations

import time

import numpy as np


def main() -> None:
    started = time.perf_counter()
    from millbot_bringup.scenario import load_scenario
    from millbot_bringup.simulation import simulate
    from millbot_cutting import cutting_model
    from millbot_cutting.presets import seed004_setup
    from millbot_dynamics import load_robot
    from millbot_dynamics.articulated import ChainArrays, forward_dynamics
    from millbot_dynamics.plant import Plant, PlantSettings
    from millbot_fuzzy_ctrl.fuzzy import FuzzyDomains, MamdaniController

    robot = load_robot("robot8")
    n = robot.n_joints
    Plant(robot, PlantSettings())
    setup = seed004_setup()
    cutting_model(setup.tool, setup.coefficients, setup.cut)
    MamdaniController(FuzzyDomains.from_ranges(np.ones(n), np.ones(n), np.ones(n), n, 1.0))
    forward_dynamics(ChainArrays.of_robot(robot), robot.home, np.zeros(n), np.zeros(n))
    simulate(load_scenario("default", {"duration": 0.01}))  # ControllerRun, the compiled loop
    simulate(load_scenario("seed000_pd1", {"duration": 0.01}))  # the ID law's cutting prediction
    simulated = simulate(load_scenario("default", {"duration": 0.01}), compiled=False)  # the per-step path
    simulated.planned.trajectory.sample_many(np.zeros(2))
    from millbot_bringup.compare_metrics import Kinematics

    Kinematics().tool_poses("robot8", np.zeros((1, n)))  # compare's tool poses (ik_kernels.tool_poses)
    print(f"numba kernels compiled or loaded from the cache in {time.perf_counter() - started:.1f} s")


if __name__ == "__main__":
    main()
