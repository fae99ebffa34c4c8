"""Compile the numba kernels once at build time (`make build`), so that no node or test pays numba's first-call
compilation (about 10 s for millbot_dynamics.articulated here) and several nodes started at once do not compile
the same kernels side by side. The compiled code lands in numba's cache next to the sources (``cache=True``)."""

from __future__ import annotations

import time

import numpy as np


def main() -> None:
    started = time.perf_counter()
    from millbot_cutting import cutting_wrench
    from millbot_cutting.presets import seed004_setup
    from millbot_dynamics import load_robot
    from millbot_dynamics.articulated import ChainArrays, forward_dynamics, generalized_force_of_tool_wrench, plant_step
    from millbot_fuzzy_ctrl.fuzzy import fuzzy_inference

    robot = load_robot("robot8")
    chain, n = ChainArrays.of_robot(robot), robot.n_joints
    q, zeros = robot.home, np.zeros(n)
    forward_dynamics(chain, q, zeros, zeros)
    generalized_force_of_tool_wrench(chain, q, np.ones(6))
    plant_step(chain, q, zeros, zeros, zeros, 1e-3, np.ones((1, 6)))
    setup = seed004_setup()
    cutting_wrench(setup.tool, setup.coefficients, setup.cut, 0.1, True)
    fuzzy_inference(zeros, zeros, np.ones(n), np.ones(n), np.ones(n))
    print(f"numba kernels compiled or loaded from the cache in {time.perf_counter() - started:.1f} s")


if __name__ == "__main__":
    main()
